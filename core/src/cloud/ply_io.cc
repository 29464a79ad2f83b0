#include "adpro/cloud/ply_io.h"

#include <cmath>
#include <exception>
#include <fstream>

#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

namespace adpro {

Status WriteColoredPly(const std::string& path, const std::vector<ColoredCloud>& parts) {
  pcl::PointCloud<pcl::PointXYZRGB> out;
  for (std::size_t part = 0; part < parts.size(); ++part) {
    const ColoredCloud& c = parts[part];
    for (std::size_t i = 0; i < c.cloud.size(); ++i) {
      const Eigen::Vector3f& p = c.cloud.points[i];
      if (!p.allFinite()) {
        return InvalidArgument(path + ": part " + std::to_string(part) + ", point " + std::to_string(i) +
                               " is not finite (NaN or Inf)");
      }
      pcl::PointXYZRGB q(c.color.red, c.color.green, c.color.blue);
      q.x = p.x();
      q.y = p.y();
      q.z = p.z();
      out.push_back(q);
    }
  }
  if (out.empty()) return InvalidArgument(path + ": no points to write");
  out.is_dense = true;
  // PCL says why it cannot open a file only on its console; trying first gives the caller
  // the reason, without PCL's line on stderr.
  if (!std::ofstream(path, std::ios::binary | std::ios::trunc)) return Internal(path + ": cannot open for writing");
  try {
    // No camera element (PCL's own: sensor origin and viewport, an element other readers
    // must skip); without it PCL writes only obj_info header lines, which PLY readers ignore.
    pcl::PLYWriter writer;
    if (writer.write(path, out, /*binary=*/true, /*use_camera=*/false) < 0) {
      return Internal(path + ": cannot write PLY");
    }
  } catch (const std::exception& e) {
    return Internal(path + ": cannot write PLY: " + e.what());
  }
  return Status::Ok();
}

}  // namespace adpro
