// safetensors (https://huggingface.co/docs/safetensors): an 8-byte little-endian header
// length N, N bytes of JSON {"name": {"dtype", "shape", "data_offsets": [begin, end]}, ...,
// "__metadata__": {string: string}}, then the raw little-endian tensor bytes. The JSON goes
// through nlohmann-json; everything else is checked here, and every refusal names the
// tensor and the rule it broke.
#pragma once
#include <cstddef>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "adpro/status.h"

namespace adpro {

enum class DType { kF32, kF64, kI32, kI64, kU8 };
const char* DTypeName(DType dtype);  // "F32", ...
std::size_t DTypeSize(DType dtype);

struct TensorInfo {
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  std::size_t begin = 0;  // byte offsets into the data section
  std::size_t end = 0;
  std::int64_t ElementCount() const;
};

// A whole safetensors file held in memory.
class SafetensorsFile {
 public:
  // kNotFound when the file is missing; kInvalidArgument for a malformed file, with the
  // reason (truncated, bad header JSON, bad dtype/shape/offsets of tensor X, ...).
  static StatusOr<SafetensorsFile> Read(const std::string& path);
  static StatusOr<SafetensorsFile> Parse(std::vector<unsigned char> bytes, const std::string& label);

  const std::map<std::string, TensorInfo>& tensors() const { return tensors_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }
  bool Has(const std::string& name) const { return tensors_.count(name) != 0; }

  // The tensor's values as float / int64 (any integer dtype is widened); fails when the
  // tensor is missing or has another dtype kind.
  StatusOr<std::vector<float>> Floats(const std::string& name) const;
  StatusOr<std::vector<std::int64_t>> Integers(const std::string& name) const;

 private:
  std::vector<unsigned char> bytes_;
  std::size_t data_start_ = 0;
  std::map<std::string, TensorInfo> tensors_;
  std::map<std::string, std::string> metadata_;
};

struct TensorToWrite {
  std::string name;
  DType dtype = DType::kF32;
  std::vector<std::int64_t> shape;
  std::vector<unsigned char> data;  // little-endian, ElementCount * DTypeSize bytes
};
TensorToWrite FloatTensor(std::string name, std::vector<std::int64_t> shape, const std::vector<float>& values);
TensorToWrite Int64Tensor(std::string name, std::vector<std::int64_t> shape,
                          const std::vector<std::int64_t>& values);

// Writes to `path` + ".partial" and renames, so a reader never sees half a file.
Status WriteSafetensors(const std::string& path, const std::vector<TensorToWrite>& tensors,
                        const std::map<std::string, std::string>& metadata = {});

}  // namespace adpro
