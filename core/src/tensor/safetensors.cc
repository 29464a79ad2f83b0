#include "adpro/tensor/safetensors.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <numeric>

#include <nlohmann/json.hpp>

namespace adpro {
namespace {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE 754 floats expected");

// The format is little-endian; so is every machine adpro targets (x86-64, aarch64).
constexpr std::uint64_t kMaxHeaderBytes = 100u << 20;

Status Malformed(const std::string& label, const std::string& what) {
  return InvalidArgument(label + ": " + what);
}

StatusOr<DType> ParseDType(const std::string& name) {
  if (name == "F32") return DType::kF32;
  if (name == "F64") return DType::kF64;
  if (name == "I32") return DType::kI32;
  if (name == "I64") return DType::kI64;
  if (name == "U8") return DType::kU8;
  return InvalidArgument("unsupported dtype '" + name + "'");
}

bool IsFloat(DType d) { return d == DType::kF32 || d == DType::kF64; }

}  // namespace

const char* DTypeName(DType dtype) {
  switch (dtype) {
    case DType::kF32: return "F32";
    case DType::kF64: return "F64";
    case DType::kI32: return "I32";
    case DType::kI64: return "I64";
    case DType::kU8: break;
  }
  return "U8";
}

std::size_t DTypeSize(DType dtype) {
  switch (dtype) {
    case DType::kF32: case DType::kI32: return 4;
    case DType::kF64: case DType::kI64: return 8;
    case DType::kU8: break;
  }
  return 1;
}

std::int64_t TensorInfo::ElementCount() const {
  return std::accumulate(shape.begin(), shape.end(), std::int64_t{1}, std::multiplies<>());
}

StatusOr<SafetensorsFile> SafetensorsFile::Read(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFound(path + ": cannot open");
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) return InvalidArgument(path + ": read error");
  return Parse(std::move(bytes), path);
}

StatusOr<SafetensorsFile> SafetensorsFile::Parse(std::vector<unsigned char> bytes, const std::string& label) {
  if (bytes.size() < 8) {
    return Malformed(label, "truncated: " + std::to_string(bytes.size()) + " bytes, no header length");
  }
  std::uint64_t header_bytes = 0;
  for (int i = 7; i >= 0; --i) header_bytes = (header_bytes << 8) | bytes[static_cast<std::size_t>(i)];
  if (header_bytes > kMaxHeaderBytes || header_bytes > bytes.size() - 8) {
    return Malformed(label, "truncated or bad header: header length " + std::to_string(header_bytes) +
                                " exceeds the file (" + std::to_string(bytes.size()) + " bytes)");
  }
  SafetensorsFile file;
  file.data_start_ = 8 + static_cast<std::size_t>(header_bytes);
  const std::size_t data_bytes = bytes.size() - file.data_start_;
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes.begin() + 8, bytes.begin() + static_cast<std::ptrdiff_t>(file.data_start_));
  } catch (const nlohmann::json::exception& e) {
    return Malformed(label, std::string("bad header JSON: ") + e.what());
  }
  if (!header.is_object()) return Malformed(label, "bad header: not a JSON object");

  std::vector<std::pair<std::size_t, std::size_t>> ranges;
  for (const auto& [name, entry] : header.items()) {
    if (name == "__metadata__") {
      if (!entry.is_object()) return Malformed(label, "__metadata__ is not an object");
      for (const auto& [key, value] : entry.items()) {
        if (!value.is_string()) return Malformed(label, "__metadata__." + key + " is not a string");
        file.metadata_[key] = value.get<std::string>();
      }
      continue;
    }
    const std::string where = "tensor '" + name + "': ";
    if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") ||
        !entry.contains("data_offsets")) {
      return Malformed(label, where + "needs dtype, shape and data_offsets");
    }
    if (!entry["dtype"].is_string()) return Malformed(label, where + "dtype is not a string");
    auto dtype = ParseDType(entry["dtype"].get<std::string>());
    if (!dtype.ok()) return Malformed(label, where + dtype.status().message());
    TensorInfo info;
    info.dtype = *dtype;
    const auto& shape = entry["shape"];
    if (!shape.is_array()) return Malformed(label, where + "shape is not an array");
    for (const auto& dim : shape) {
      if (!dim.is_number_unsigned() && !(dim.is_number_integer() && dim.get<std::int64_t>() >= 0)) {
        return Malformed(label, where + "shape holds a non-integer or negative dimension");
      }
      info.shape.push_back(dim.get<std::int64_t>());
    }
    const auto& offsets = entry["data_offsets"];
    if (!offsets.is_array() || offsets.size() != 2 || !offsets[0].is_number_unsigned() ||
        !offsets[1].is_number_unsigned()) {
      return Malformed(label, where + "data_offsets must be two non-negative integers");
    }
    info.begin = offsets[0].get<std::size_t>();
    info.end = offsets[1].get<std::size_t>();
    if (info.begin > info.end || info.end > data_bytes) {
      return Malformed(label, where + "data_offsets [" + std::to_string(info.begin) + ", " +
                                  std::to_string(info.end) + "] outside the data section (" +
                                  std::to_string(data_bytes) + " bytes): truncated file?");
    }
    const auto expected = static_cast<std::size_t>(info.ElementCount()) * DTypeSize(info.dtype);
    if (info.end - info.begin != expected) {
      return Malformed(label, where + "holds " + std::to_string(info.end - info.begin) +
                                  " bytes, its dtype and shape need " + std::to_string(expected));
    }
    ranges.emplace_back(info.begin, info.end);
    file.tensors_[name] = info;
  }
  // The format requires the tensors to tile the data section without gaps or overlaps.
  std::sort(ranges.begin(), ranges.end());
  std::size_t cursor = 0;
  for (const auto& [begin, end] : ranges) {
    if (begin != cursor) return Malformed(label, "tensor data overlaps or leaves a gap at byte " + std::to_string(begin));
    cursor = end;
  }
  if (cursor != data_bytes) {
    return Malformed(label, std::to_string(data_bytes - cursor) + " trailing bytes after the last tensor");
  }
  file.bytes_ = std::move(bytes);
  return file;
}

StatusOr<std::vector<float>> SafetensorsFile::Floats(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) return NotFound("tensor '" + name + "' is missing");
  const TensorInfo& info = it->second;
  if (!IsFloat(info.dtype)) {
    return InvalidArgument("tensor '" + name + "' has dtype " + DTypeName(info.dtype) + ", expected F32");
  }
  const unsigned char* data = bytes_.data() + data_start_ + info.begin;
  std::vector<float> values(static_cast<std::size_t>(info.ElementCount()));
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (info.dtype == DType::kF32) {
      std::memcpy(&values[i], data + 4 * i, 4);
    } else {
      double v;
      std::memcpy(&v, data + 8 * i, 8);
      values[i] = static_cast<float>(v);
    }
  }
  return values;
}

StatusOr<std::vector<std::int64_t>> SafetensorsFile::Integers(const std::string& name) const {
  const auto it = tensors_.find(name);
  if (it == tensors_.end()) return NotFound("tensor '" + name + "' is missing");
  const TensorInfo& info = it->second;
  if (IsFloat(info.dtype)) {
    return InvalidArgument("tensor '" + name + "' has dtype " + DTypeName(info.dtype) + ", expected an integer");
  }
  const unsigned char* data = bytes_.data() + data_start_ + info.begin;
  std::vector<std::int64_t> values(static_cast<std::size_t>(info.ElementCount()));
  for (std::size_t i = 0; i < values.size(); ++i) {
    switch (info.dtype) {
      case DType::kI32: { std::int32_t v; std::memcpy(&v, data + 4 * i, 4); values[i] = v; break; }
      case DType::kI64: { std::memcpy(&values[i], data + 8 * i, 8); break; }
      default: values[i] = data[i]; break;
    }
  }
  return values;
}

TensorToWrite FloatTensor(std::string name, std::vector<std::int64_t> shape, const std::vector<float>& values) {
  TensorToWrite t{std::move(name), DType::kF32, std::move(shape), {}};
  t.data.resize(values.size() * 4);
  if (!values.empty()) std::memcpy(t.data.data(), values.data(), t.data.size());
  return t;
}

TensorToWrite Int64Tensor(std::string name, std::vector<std::int64_t> shape,
                          const std::vector<std::int64_t>& values) {
  TensorToWrite t{std::move(name), DType::kI64, std::move(shape), {}};
  t.data.resize(values.size() * 8);
  if (!values.empty()) std::memcpy(t.data.data(), values.data(), t.data.size());
  return t;
}

Status WriteSafetensors(const std::string& path, const std::vector<TensorToWrite>& tensors,
                        const std::map<std::string, std::string>& metadata) {
  nlohmann::json header = nlohmann::json::object();
  if (!metadata.empty()) header["__metadata__"] = metadata;
  std::size_t offset = 0;
  for (const TensorToWrite& t : tensors) {
    const auto count = std::accumulate(t.shape.begin(), t.shape.end(), std::int64_t{1}, std::multiplies<>());
    if (t.data.size() != static_cast<std::size_t>(count) * DTypeSize(t.dtype)) {
      return InvalidArgument("tensor '" + t.name + "': data size does not match its shape");
    }
    header[t.name] = {{"dtype", DTypeName(t.dtype)}, {"shape", t.shape}, {"data_offsets", {offset, offset + t.data.size()}}};
    offset += t.data.size();
  }
  std::string text = header.dump();
  text.append((8 - text.size() % 8) % 8, ' ');  // keep the data 8-byte aligned
  const std::string partial = path + ".partial";
  {
    std::ofstream out(partial, std::ios::binary | std::ios::trunc);
    if (!out) return InvalidArgument(partial + ": cannot open for writing");
    unsigned char length[8];
    std::uint64_t n = text.size();
    for (unsigned char& byte : length) { byte = static_cast<unsigned char>(n & 0xff); n >>= 8; }
    out.write(reinterpret_cast<const char*>(length), 8);
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    for (const TensorToWrite& t : tensors) {
      out.write(reinterpret_cast<const char*>(t.data.data()), static_cast<std::streamsize>(t.data.size()));
    }
    if (!out) return Status(StatusCode::kInternal, partial + ": write failed");
  }
  if (std::rename(partial.c_str(), path.c_str()) != 0) {
    return Status(StatusCode::kInternal, "cannot rename " + partial + " to " + path);
  }
  return Status::Ok();
}

}  // namespace adpro
