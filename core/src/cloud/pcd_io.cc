#include "adpro/cloud/pcd_io.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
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

// The bytes PCL's readHeader reserves for the body, from the header's own words: POINTS (or
// WIDTH x HEIGHT) times the sum of SIZE x COUNT. PCL sizes its buffer so before it reads a byte
// of the body, so a header may ask for any amount of memory. 0 when the header does not say
// (PCL then refuses it itself).
long double DeclaredBodyBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::vector<long double> sizes, counts;
  long double width = 0, height = 1, points = 0;
  std::string line;
  auto numbers = [](std::istringstream& words) {
    std::vector<long double> out;
    std::string word;
    while (words >> word) out.push_back(std::strtold(word.c_str(), nullptr));
    return out;
  };
  for (int lines = 0; lines < 1000 && std::getline(in, line); ++lines) {
    std::istringstream words(line);
    std::string key;
    if (!(words >> key) || key[0] == '#') continue;
    if (key == "DATA") break;
    const std::vector<long double> values = numbers(words);
    if (key == "SIZE") sizes = values;
    else if (key == "COUNT") counts = values;
    else if (key == "WIDTH" && !values.empty()) width = values[0];
    else if (key == "HEIGHT" && !values.empty()) height = values[0];
    else if (key == "POINTS" && !values.empty()) points = values[0];
  }
  long double point_step = 0;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    point_step += std::abs(sizes[i]) * (i < counts.size() ? std::abs(counts[i]) : 1.0L);
  }
  const long double declared = std::max(std::abs(width) * std::abs(height), std::abs(points));
  return declared * point_step;
}

}  // namespace

StatusOr<PcdReadResult> ReadPcd(const std::string& path, const PcdReadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFound(path + ": no such file");
  }
  const long double file_bytes = static_cast<long double>(std::filesystem::file_size(path, ec));
  const long double body_bytes = DeclaredBodyBytes(path);
  if (!(body_bytes <= kMaxBodyExpansion * file_bytes + 4096)) {
    return InvalidArgument(path + ": header declares a body of " + std::to_string(static_cast<double>(body_bytes)) +
                           " bytes, more than a file of " + std::to_string(static_cast<std::uintmax_t>(file_bytes)) +
                           " bytes can hold");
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
