// internal: the Darboux-frame pair features of one point against many neighbours, binned
// for the SPFH (features.h), as one loop over structure-of-arrays inputs that the compiler
// vectorizes (8 pairs per AVX2 instruction) instead of one call per pair.
#pragma once

#include <cstdint>

namespace adpro::internal {

inline constexpr int kSpfhBins = 11;

// The neighbours' positions and normals, one array per coordinate.
struct NeighborArrays {
  const float* x;
  const float* y;
  const float* z;
  const float* nx;
  const float* ny;
  const float* nz;
};

// For each neighbour j < count, the pair features (f1 = theta, f2 = alpha, f3 = phi) of
// (p, n) against (q_j, m_j), as PCL's computePairFeatures and Open3D's
// ComputePairFeatures define them (the frame's source is whichever point has its normal
// more aligned with the connecting line, which makes the triple independent of the
// pair's order), each mapped to one of kSpfhBins bins: bin_f1[j], bin_f2[j], bin_f3[j].
// usable[j] is 0 where the pair has no frame (coincident points, or a line parallel to
// the normal); its bins are then 0. atan2 is a minimax polynomial (within ~1e-5 rad).
void BinPairFeatures(const float p[3], const float n[3], const NeighborArrays& q, int count, std::int32_t* bin_f1,
                     std::int32_t* bin_f2, std::int32_t* bin_f3, std::int32_t* usable);

// acc[k] += histograms[index[j] * dims + k] / squared_distance[j] for every j < count and
// k < dims: the distance-weighted sum of neighbour SPFHs in the FPFH, summed in the order
// given (the same sums as one neighbour at a time).
void SumWeightedHistograms(const float* histograms, int dims, const std::uint32_t* index,
                           const float* squared_distance, int count, float* acc);

}  // namespace adpro::internal
