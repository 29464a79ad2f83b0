#include "pair_features.h"

#include <cmath>
#include <cstddef>

#include "simd_clones.h"

namespace adpro::internal {
namespace {

constexpr float kPi = 3.14159265358979f;

// floor(kSpfhBins * normalized) clamped to [0, kSpfhBins - 1]; normalized is in [0, 1] up
// to rounding. Truncation equals floor here: negative values clamp to 0 either way.
inline std::int32_t Bin(float normalized) {
  float b = static_cast<float>(kSpfhBins) * normalized;
  b = b > 0.f ? b : 0.f;
  b = b < static_cast<float>(kSpfhBins - 1) ? b : static_cast<float>(kSpfhBins - 1);
  return static_cast<std::int32_t>(b);
}

}  // namespace

// Written without branches or early exits (every choice is a select) so that GCC
// vectorizes the loop; the file is compiled with -O3 -fno-math-errno -fno-trapping-math
// (sqrt and the selects need them to vectorize; neither changes a value). The operations and their
// order are those of the one-pair form they replace, so the bins are the same.
ADPRO_SIMD_CLONES
void BinPairFeatures(const float p[3], const float n[3], const NeighborArrays& q, int count, std::int32_t* bin_f1,
                     std::int32_t* bin_f2, std::int32_t* bin_f3, std::int32_t* usable) {
  const float px = p[0], py = p[1], pz = p[2];
  const float n1x = n[0], n1y = n[1], n1z = n[2];
  for (int j = 0; j < count; ++j) {
    float dx = q.x[j] - px, dy = q.y[j] - py, dz = q.z[j] - pz;
    const float n2x = q.nx[j], n2y = q.ny[j], n2z = q.nz[j];
    const float distance = __builtin_sqrtf(dx * dx + dy * dy + dz * dz);
    const bool apart = distance != 0.f;
    const float safe_distance = apart ? distance : 1.f;
    const float angle1 = (n1x * dx + n1y * dy + n1z * dz) / safe_distance;
    const float angle2 = (n2x * dx + n2y * dy + n2z * dz) / safe_distance;
    // acos(|a1|) > acos(|a2|)  <=>  |a1| < |a2|: then the neighbour is the frame's source.
    const bool swap = __builtin_fabsf(angle1) < __builtin_fabsf(angle2);
    const float ux = swap ? n2x : n1x, uy = swap ? n2y : n1y, uz = swap ? n2z : n1z;
    const float ox = swap ? n1x : n2x, oy = swap ? n1y : n2y, oz = swap ? n1z : n2z;
    dx = swap ? -dx : dx;
    dy = swap ? -dy : dy;
    dz = swap ? -dz : dz;
    const float f3 = swap ? -angle2 : angle1;
    // v = dp x u, normalized; w = u x v.
    float vx = dy * uz - dz * uy, vy = dz * ux - dx * uz, vz = dx * uy - dy * ux;
    const float v_norm = __builtin_sqrtf(vx * vx + vy * vy + vz * vz);
    const bool framed = apart & (v_norm != 0.f);
    const float safe_norm = framed ? v_norm : 1.f;
    vx /= safe_norm;
    vy /= safe_norm;
    vz /= safe_norm;
    const float wx = uy * vz - uz * vy, wy = uz * vx - ux * vz, wz = ux * vy - uy * vx;
    const float f2 = vx * ox + vy * oy + vz * oz;
    // f1 = atan2(w . o, u . o): a minimax polynomial for atan on [0, 1] with octant folding.
    const float ay_signed = wx * ox + wy * oy + wz * oz;
    const float ax_signed = ux * ox + uy * oy + uz * oz;
    const float ax = __builtin_fabsf(ax_signed), ay = __builtin_fabsf(ay_signed);
    const float hi = ax > ay ? ax : ay;
    const float lo = ax > ay ? ay : ax;
    const float z = lo / (hi != 0.f ? hi : 1.f);
    const float z2 = z * z;
    float a = z * (0.99997726f + z2 * (-0.33262347f + z2 * (0.19354346f + z2 * (-0.11643287f +
                                       z2 * (0.05265332f + z2 * -0.01172120f)))));
    a = ay > ax ? 1.57079633f - a : a;
    a = ax_signed < 0.f ? 3.14159265f - a : a;
    a = ay_signed < 0.f ? -a : a;
    const float f1 = hi != 0.f ? a : 0.f;
    bin_f1[j] = framed ? Bin((f1 + kPi) / (2.f * kPi)) : 0;
    bin_f2[j] = framed ? Bin((f2 + 1.f) * 0.5f) : 0;
    bin_f3[j] = framed ? Bin((f3 + 1.f) * 0.5f) : 0;
    usable[j] = framed ? 1 : 0;
  }
}

// The inner loop over k vectorizes (dims = 33: four AVX2 vectors and one remainder); the
// division stays a division so that the sums are those of the plain form.
ADPRO_SIMD_CLONES
void SumWeightedHistograms(const float* histograms, int dims, const std::uint32_t* index,
                           const float* squared_distance, int count, float* acc) {
  for (int j = 0; j < count; ++j) {
    const float* __restrict h = histograms + static_cast<std::size_t>(index[j]) * static_cast<std::size_t>(dims);
    const float d2 = squared_distance[j];
    float* __restrict a = acc;
    for (int k = 0; k < dims; ++k) a[k] += h[k] / d2;
  }
}

}  // namespace adpro::internal
