// PCD files through PCL (ascii, binary and binary_compressed). Only the x y z fields are
// read; other fields (normals, colour) are ignored. Errors never crash and name the
// problem: a missing file, a malformed header, a body shorter than the header says,
// missing x/y/z fields, or non-finite points.
#pragma once

#include <cstddef>
#include <string>

#include "adpro/cloud/point_cloud.h"
#include "adpro/status.h"

namespace adpro {

enum class NonFinitePolicy {
  kReject,  // a NaN or Inf point is an error naming the first one
  kDrop,    // NaN/Inf points are removed and counted (organized sensor scans mark holes so)
};

struct PcdReadOptions {
  NonFinitePolicy non_finite = NonFinitePolicy::kReject;
  // Files declaring more points than this are refused before their body is read.
  std::size_t max_points = std::size_t{50'000'000};
};

struct PcdReadResult {
  PointCloud cloud;
  std::size_t dropped_non_finite = 0;  // with NonFinitePolicy::kDrop
};

StatusOr<PcdReadResult> ReadPcd(const std::string& path, const PcdReadOptions& options = {});

enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };

// Writes x y z as a dense (height 1) cloud.
Status WritePcd(const std::string& path, const PointCloud& cloud,
                PcdEncoding encoding = PcdEncoding::kBinary);

}  // namespace adpro
