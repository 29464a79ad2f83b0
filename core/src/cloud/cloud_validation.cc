#include "adpro/cloud/cloud_validation.h"

#include <cmath>
#include <string>

#include <fmt/format.h>

namespace adpro {
namespace {

const char* const kAxisName[3] = {"x", "y", "z"};

Status CheckCount(std::size_t n, const CloudLimits& limits, const std::string& field) {
  if (n < limits.min_points) {
    return InvalidArgument(field + ": " + std::to_string(n) + " points, need at least " +
                           std::to_string(limits.min_points));
  }
  if (n > limits.max_points) {
    return InvalidArgument(field + ": " + std::to_string(n) + " points exceeds the limit of " +
                           std::to_string(limits.max_points));
  }
  return Status::Ok();
}

Status CheckValue(float v, std::size_t point, int axis, const CloudLimits& limits,
                  const std::string& field) {
  if (!std::isfinite(v)) {
    return InvalidArgument(fmt::format("{}: point {} has a non-finite {} ({})", field, point, kAxisName[axis], v));
  }
  if (std::abs(static_cast<double>(v)) > limits.max_abs_coordinate_m) {
    return InvalidArgument(fmt::format("{}: point {} has |{}| = {:.6g} m, beyond the limit of {:g} m", field, point,
                                       kAxisName[axis], std::abs(v), limits.max_abs_coordinate_m));
  }
  return Status::Ok();
}

}  // namespace

Status CloudLimits::Validate() const {
  if (max_points < min_points) {
    return InvalidArgument("cloud limits: max_points must be >= min_points");
  }
  if (!(max_abs_coordinate_m > 0.0)) {
    return InvalidArgument("cloud limits: max_abs_coordinate_m must be > 0");
  }
  return Status::Ok();
}

Status ValidateXyz(const std::vector<float>& xyz, const CloudLimits& limits, const char* field) {
  const std::string name(field);
  if (xyz.size() % 3 != 0) {
    return InvalidArgument(name + ": length " + std::to_string(xyz.size()) +
                           " is not a multiple of 3 (flat x y z triples)");
  }
  if (Status s = CheckCount(xyz.size() / 3, limits, name); !s.ok()) return s;
  for (std::size_t i = 0; i < xyz.size(); ++i) {
    if (Status s = CheckValue(xyz[i], i / 3, static_cast<int>(i % 3), limits, name); !s.ok()) {
      return s;
    }
  }
  return Status::Ok();
}

Status ValidateCloud(const PointCloud& cloud, const CloudLimits& limits, const char* field) {
  const std::string name(field);
  if (Status s = CheckCount(cloud.size(), limits, name); !s.ok()) return s;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int axis = 0; axis < 3; ++axis) {
      if (Status s = CheckValue(cloud.points[i][axis], i, axis, limits, name); !s.ok()) return s;
    }
  }
  return Status::Ok();
}

}  // namespace adpro
