#include "adpro/cloud/pcd_io.h"

#include <cmath>
#include <exception>
#include <filesystem>
#include <string>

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

}  // namespace

StatusOr<PcdReadResult> ReadPcd(const std::string& path, const PcdReadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return NotFound(path + ": no such file");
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
    pcl::PointCloud<pcl::PointXYZ> xyz;
    pcl::fromPCLPointCloud2(blob, xyz);

    PcdReadResult result;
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
