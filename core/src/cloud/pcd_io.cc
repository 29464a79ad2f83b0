#include "adpro/cloud/pcd_io.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_types.h>

namespace adpro {
namespace {

bool HasField(const pcl::PCLPointCloud2& cloud, const std::string& name) {
  for (const auto& f : cloud.fields) {
    if (f.name == name) return true;
  }
  return false;
}

// PCL's conversion to PointXYZ copies 4 bytes of each of x, y, z from the field's offset,
// whatever SIZE the header gave it: a field of SIZE 1 or 3 at the end of the point reads past
// the body. Each must be one 4-byte float (TYPE F, SIZE 4, COUNT 1) inside the point; the
// first axis that is not, else nullptr.
const char* BadXyzField(const pcl::PCLPointCloud2& cloud) {
  for (const char* axis : {"x", "y", "z"}) {
    for (const auto& f : cloud.fields) {
      if (f.name != axis) continue;
      if (f.datatype != pcl::PCLPointField::FLOAT32 || f.count > 1 ||
          static_cast<std::uint64_t>(f.offset) + 4 > cloud.point_step) {
        return axis;
      }
    }
  }
  return nullptr;
}

// A PCD body decodes to at most this many times its size in the file: binary 1, ascii less
// than 4 (a value takes at least 2 characters, at most 8 bytes), binary_compressed (LZF) less
// than 89 (a back-reference copies at most 264 bytes and takes 3).
constexpr long double kMaxBodyExpansion = 100;

// The header as PCD v0.7 lays it out, checked before PCL's readHeader sees it: PCL trusts it
// and misbehaves on some (it corrupts its heap on repeated or out-of-order FIELDS / SIZE /
// TYPE / COUNT lines, and reserves POINTS x point size bytes before it reads the body). Each
// keyword at most once, FIELDS first, SIZE / TYPE / COUNT after it with one entry per field,
// POINTS after them; sizes 1, 2, 4 or 8, types F, U or I, counts and point counts plain
// integers; and the body it declares no larger than the file can hold. Empty when it is so.
std::string PcdHeaderError(const std::string& path, std::uintmax_t file_bytes) {
  std::ifstream in(path, std::ios::binary);
  std::map<std::string, std::vector<std::string>> seen;
  std::string line;
  auto integer = [](const std::string& word, unsigned long long max, unsigned long long* value) {
    if (word.empty() || word.size() > 19 || word.find_first_not_of("0123456789") != std::string::npos) return false;
    *value = std::stoull(word);
    return *value <= max;
  };
  bool data = false;
  // PCL's parser reads on after DATA (skipping comments and empty lines) and takes every line
  // that starts with a keyword as part of the header, until one does not: so does this.
  while (std::getline(in, line)) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key) || key[0] == '#') continue;
    std::vector<std::string> values;
    for (std::string word; words >> word;) values.push_back(word);
    // PCL matches keywords by prefix ("SIZEx" is SIZE).
    static const char* const kKeys[] = {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT",
                                        "WIDTH", "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
    const auto known = std::find_if(std::begin(kKeys), std::end(kKeys),
                                    [&](const char* k) { return key.rfind(k, 0) == 0; });
    if (known == std::end(kKeys)) {
      if (data) break;  // the body: PCL's header parser stops here too
      return "header line " + key.substr(0, 32) + " is not a PCD keyword before DATA";
    }
    key = *known;
    if (key == "DATA") data = true;
    if (key == "COLUMNS") key = "FIELDS";
    if (seen.count(key)) return "header line " + key + " given twice";
    if (key == "DATA") {
      seen[key] = values;
      continue;
    }
    const bool fields_known = seen.count("FIELDS") != 0;
    if ((key == "SIZE" || key == "TYPE" || key == "COUNT") &&
        (!fields_known || values.size() != seen["FIELDS"].size())) {
      return "header line " + key + " does not follow FIELDS with one entry per field";
    }
    if (key == "FIELDS" && (seen.count("SIZE") || seen.count("TYPE") || seen.count("COUNT") || seen.count("POINTS"))) {
      return "header line FIELDS comes after SIZE, TYPE, COUNT or POINTS";
    }
    if ((key == "SIZE" || key == "TYPE" || key == "COUNT") && seen.count("POINTS")) {
      return "header line " + key + " comes after POINTS";
    }
    seen[key] = values;
  }
  if (!data) return "header has no DATA line";
  long double point_bytes = 0;
  const auto& fields = seen["FIELDS"];
  const auto& sizes = seen["SIZE"];
  const auto& types = seen["TYPE"];
  const auto& counts = seen["COUNT"];
  for (std::size_t i = 0; i < fields.size(); ++i) {
    unsigned long long size = 4, count = 1;
    if (i < sizes.size() && (!integer(sizes[i], 8, &size) || (size != 1 && size != 2 && size != 4 && size != 8))) {
      return "field " + fields[i] + ": SIZE " + sizes[i] + " is not 1, 2, 4 or 8";
    }
    if (i < types.size() && types[i] != "F" && types[i] != "U" && types[i] != "I") {
      return "field " + fields[i] + ": TYPE " + types[i] + " is not F, U or I";
    }
    if (i < counts.size() && !integer(counts[i], 0xffffffffull, &count)) {
      return "field " + fields[i] + ": COUNT " + counts[i] + " is not a 32-bit count";
    }
    point_bytes += static_cast<long double>(size) * count;
  }
  long double points = 0;
  for (const char* key : {"WIDTH", "HEIGHT", "POINTS"}) {
    if (!seen.count(key)) continue;
    unsigned long long n = 0;
    if (seen[key].size() != 1 || !integer(seen[key][0], 0xffffffffull, &n)) {
      return std::string("header line ") + key + " is not one 32-bit count";
    }
    points = std::max(points, static_cast<long double>(n));
  }
  if (seen.count("WIDTH") && seen.count("HEIGHT")) {
    points = std::max(points, std::stold(seen["WIDTH"][0]) * std::stold(seen["HEIGHT"][0]));
  }
  const long double body_bytes = points * point_bytes;
  if (body_bytes > kMaxBodyExpansion * static_cast<long double>(file_bytes) + 4096) {
    return "header declares a body of " + std::to_string(static_cast<double>(body_bytes)) + " bytes, more than a file of " +
           std::to_string(file_bytes) + " bytes can hold";
  }
  return "";
}

}  // namespace

StatusOr<PcdReadResult> ReadPcd(const std::string& path, const PcdReadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFound(path + ": no such file");
  }
  if (std::string error = PcdHeaderError(path, std::filesystem::file_size(path, ec)); !error.empty()) {
    return InvalidArgument(path + ": " + error);
  }
  try {
    pcl::PCDReader reader;
    pcl::PCLPointCloud2 header;
    Eigen::Vector4f origin;
    Eigen::Quaternionf orientation;
    int version = 0;
    int data_type = 0;
    unsigned int data_index = 0;
    // Header first, so that a malformed header or a point count beyond the limit is refused
    // before the body is parsed. (PCL's readHeader already sizes the data buffer from the
    // declared count; an absurd count ends in std::bad_alloc, caught below.)
    if (reader.readHeader(path, header, origin, orientation, version, data_type, data_index) < 0) {
      return InvalidArgument(path + ": malformed PCD header");
    }
    const std::size_t declared = static_cast<std::size_t>(header.width) * header.height;
    if (declared > options.max_points) {
      return InvalidArgument(path + ": header declares " + std::to_string(declared) +
                             " points, beyond the limit of " + std::to_string(options.max_points));
    }
    for (const char* axis : {"x", "y", "z"}) {
      if (!HasField(header, axis)) {
        return InvalidArgument(path + ": PCD has no '" + axis + "' field");
      }
    }
    pcl::PCLPointCloud2 blob;
    if (reader.read(path, blob) < 0) {
      return InvalidArgument(path + ": PCD body is truncated or malformed");
    }
    const std::size_t expected_bytes =
        static_cast<std::size_t>(blob.width) * blob.height * blob.point_step;
    if (static_cast<std::size_t>(blob.width) * blob.height != declared ||
        blob.data.size() < expected_bytes) {
      return InvalidArgument(path + ": PCD body holds fewer points than the header's " +
                             std::to_string(declared));
    }
    if (const char* axis = BadXyzField(blob)) {
      return InvalidArgument(path + ": PCD field '" + axis +
                             "' is not one 4-byte float (TYPE F, SIZE 4, COUNT 1) inside the point");
    }
    PcdReadResult result;
    // A file with no points is an empty cloud (WritePcd writes such files); PCL's conversion
    // would take the address of point 0 of an empty vector.
    if (declared == 0) return result;
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pcl::fromPCLPointCloud2(blob, xyz);

    result.cloud.points.reserve(xyz.size());
    for (std::size_t i = 0; i < xyz.size(); ++i) {
      const auto& p = xyz[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
        if (options.non_finite == NonFinitePolicy::kReject) {
          return InvalidArgument(path + ": point " + std::to_string(i) +
                                 " is not finite (NaN or Inf); read with non-finite points "
                                 "dropped to skip such points");
        }
        ++result.dropped_non_finite;
        continue;
      }
      result.cloud.points.emplace_back(p.x, p.y, p.z);
    }
    return result;
  } catch (const std::exception& e) {
    // PCL throws pcl::IOException and friends on some malformed bodies.
    return InvalidArgument(path + ": cannot read PCD: " + e.what());
  }
}

Status WritePcd(const std::string& path, const PointCloud& cloud, PcdEncoding encoding) {
  pcl::PointCloud<pcl::PointXYZ> xyz;
  xyz.resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    xyz[i].x = cloud.points[i].x();
    xyz[i].y = cloud.points[i].y();
    xyz[i].z = cloud.points[i].z();
  }
  xyz.width = static_cast<std::uint32_t>(cloud.size());
  xyz.height = 1;
  xyz.is_dense = true;
  try {
    pcl::PCDWriter writer;
    int rc = 0;
    if (cloud.empty()) {
      // PCL refuses to write an empty cloud in binary form; ascii works for all readers.
      rc = writer.writeASCII(path, xyz);
    } else {
      switch (encoding) {
        case PcdEncoding::kAscii: rc = writer.writeASCII(path, xyz, 9); break;
        case PcdEncoding::kBinary: rc = writer.writeBinary(path, xyz); break;
        case PcdEncoding::kBinaryCompressed: rc = writer.writeBinaryCompressed(path, xyz); break;
      }
    }
    if (rc < 0) return Internal(path + ": cannot write PCD");
  } catch (const std::exception& e) {
    return Internal(path + ": cannot write PCD: " + e.what());
  }
  return Status::Ok();
}

}  // namespace adpro
