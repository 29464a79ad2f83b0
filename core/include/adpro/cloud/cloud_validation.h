// Validation of clouds arriving from outside (the wire, files). Each failure is a
// kInvalidArgument status whose message starts with the field name and states the limit,
// e.g. "scene_cloud: 2000000 points exceeds the limit of 1048576".
#pragma once

#include <cstddef>
#include <vector>

#include "adpro/cloud/point_cloud.h"
#include "adpro/status.h"

namespace adpro {

struct CloudLimits {
  std::size_t min_points = 1;
  std::size_t max_points = std::size_t{1} << 20;  // ~12 MB of floats
  // Rejects coordinates that are finite but absurd (sensor garbage, unit mix-ups).
  double max_abs_coordinate_m = 1000.0;

  Status Validate() const;
};

// Flat x y z triples: length a multiple of 3, point count within limits, every value finite
// and within max_abs_coordinate_m.
Status ValidateXyz(const std::vector<float>& xyz, const CloudLimits& limits, const char* field);
Status ValidateCloud(const PointCloud& cloud, const CloudLimits& limits, const char* field);

}  // namespace adpro
