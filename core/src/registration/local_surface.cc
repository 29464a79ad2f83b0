#include "local_surface.h"

#include <array>
#include <cstring>

#include "simd_clones.h"

namespace adpro::internal {
namespace {

// One partial sum per lane (GCC and clang vector extensions: lane-wise IEEE operations,
// lowered to two SSE2 registers on the baseline and one AVX register in the AVX2 clone).
typedef double Lanes __attribute__((vector_size(kSurfaceLanes * sizeof(double))));

// (Vectors travel by pointer and reference only: by value, their ABI differs between the
// clones' targets.)
inline void Load(const double* p, Lanes* v) { std::memcpy(v, p, sizeof *v); }

// The lanes added in lane order.
inline double Total(const Lanes& v) {
  double s = v[0];
  for (int l = 1; l < kSurfaceLanes; ++l) s += v[l];
  return s;
}

}  // namespace

void GatherLocalOffsets(const PointCloud& cloud, std::size_t i, const Neighbor* first, const Neighbor* last,
                        float radius2, LocalOffsets* out) {
  const std::size_t capacity = static_cast<std::size_t>(last - first);
  if (out->x.size() < capacity) {
    out->x.resize(capacity);
    out->y.resize(capacity);
    out->z.resize(capacity);
  }
  double* xs = out->x.data();
  double* ys = out->y.data();
  double* zs = out->z.data();
  const Eigen::Vector3f p = cloud.points[i];
  int n = 0;
  // Every neighbour is written and only those within the radius advance n: no branch to
  // mispredict where about half of them are within it. (A NaN distance counts as within,
  // as it always did here.)
  for (const Neighbor* nb = first; nb != last; ++nb) {
    const Eigen::Vector3f& q = cloud.points[nb->index];
    xs[n] = static_cast<double>(q.x() - p.x());
    ys[n] = static_cast<double>(q.y() - p.y());
    zs[n] = static_cast<double>(q.z() - p.z());
    n += nb->squared_distance > radius2 ? 0 : 1;
  }
  out->n = n;
}

namespace {

// Runs `terms` (a functor whose operator() adds one offset's terms into K running sums,
// templated on Lanes for kSurfaceLanes offsets at once and on double for one) over every
// offset, offset j into lane j % kSurfaceLanes: whole blocks as vectors, the tail lane by
// lane with the same operations. Returns each sum's lanes added in lane order.
template <int K, typename Terms>
__attribute__((always_inline)) inline std::array<double, K> SumInLanes(const LocalOffsets& offsets,
                                                                        const Terms& terms) {
  const int n = offsets.count();
  const double* xs = offsets.x.data();
  const double* ys = offsets.y.data();
  const double* zs = offsets.z.data();
  Lanes s[K] = {};
  int j = 0;
  for (; j + kSurfaceLanes <= n; j += kSurfaceLanes) {
    Lanes x, y, z;
    Load(xs + j, &x);
    Load(ys + j, &y);
    Load(zs + j, &z);
    terms(x, y, z, s);
  }
  for (; j < n; ++j) {
    const int l = j % kSurfaceLanes;
    double t[K];
    for (int k = 0; k < K; ++k) t[k] = s[k][l];
    terms(xs[j], ys[j], zs[j], t);
    for (int k = 0; k < K; ++k) s[k][l] = t[k];
  }
  std::array<double, K> total;
  for (int k = 0; k < K; ++k) total[static_cast<std::size_t>(k)] = Total(s[k]);
  return total;
}

// The offset moments' sums, in this order.
enum MomentSum { kX, kY, kZ, kXX, kXY, kXZ, kYY, kYZ, kZZ, kMomentSums };

struct MomentTerms {
  template <typename T>
  __attribute__((always_inline)) void operator()(const T& x, const T& y, const T& z, T* s) const {
    s[kX] += x;
    s[kY] += y;
    s[kZ] += z;
    s[kXX] += x * x;
    s[kXY] += x * y;
    s[kXZ] += x * z;
    s[kYY] += y * y;
    s[kYZ] += y * z;
    s[kZZ] += z * z;
  }
};

// The quadric's sums, in this order: the monomials in (u, v) of degree 1 to 4, then h times
// those of degree 0 to 2.
enum QuadricSum { kU, kV, kUU, kUV, kVV, kUUU, kUUV, kUVV, kVVV, kUUUU, kUUUV, kUUVV, kUVVV, kVVVV,
                  kH, kHU, kHV, kHUU, kHUV, kHVV, kQuadricSums };

struct QuadricTerms {
  double a0, a1, a2;  // the normal
  double b0, b1, b2;  // tangent u
  double c0, c1, c2;  // tangent v
  double m0, m1, m2;  // the mean
  template <typename T>
  __attribute__((always_inline)) void operator()(const T& x, const T& y, const T& z, T* s) const {
    const T ex = x - m0, ey = y - m1, ez = z - m2;
    // frame^T (d - mean): row r of frame^T is column r of frame.
    const T h = a0 * ex + a1 * ey + a2 * ez;
    const T u = b0 * ex + b1 * ey + b2 * ez;
    const T v = c0 * ex + c1 * ey + c2 * ez;
    const T uu = u * u, uv = u * v, vv = v * v;
    s[kU] += u;
    s[kV] += v;
    s[kUU] += uu;
    s[kUV] += uv;
    s[kVV] += vv;
    s[kUUU] += uu * u;
    s[kUUV] += uu * v;
    s[kUVV] += vv * u;
    s[kVVV] += vv * v;
    s[kUUUU] += uu * uu;
    s[kUUUV] += uu * uv;
    s[kUUVV] += uu * vv;
    s[kUVVV] += uv * vv;
    s[kVVVV] += vv * vv;
    s[kH] += h;
    s[kHU] += h * u;
    s[kHV] += h * v;
    s[kHUU] += h * uu;
    s[kHUV] += h * uv;
    s[kHVV] += h * vv;
  }
};

}  // namespace

ADPRO_SIMD_CLONES
OffsetMoments SumOffsetMoments(const LocalOffsets& offsets) {
  const std::array<double, kMomentSums> t = SumInLanes<kMomentSums>(offsets, MomentTerms{});
  OffsetMoments m;
  m.sum << t[kX], t[kY], t[kZ];
  m.second << t[kXX], t[kXY], t[kXZ],  //
      t[kXY], t[kYY], t[kYZ],          //
      t[kXZ], t[kYZ], t[kZZ];
  return m;
}

ADPRO_SIMD_CLONES
QuadricNormalEquations SumQuadricNormalEquations(const LocalOffsets& offsets, const Eigen::Matrix3d& frame,
                                                 const Eigen::Vector3d& mean) {
  const QuadricTerms terms{frame(0, 0), frame(1, 0), frame(2, 0), frame(0, 1), frame(1, 1), frame(2, 1),
                           frame(0, 2), frame(1, 2), frame(2, 2), mean.x(),    mean.y(),    mean.z()};
  const std::array<double, kQuadricSums> t = SumInLanes<kQuadricSums>(offsets, terms);
  QuadricNormalEquations e;
  // b = (1, u, v, u^2, u v, v^2)
  e.normal_matrix << static_cast<double>(offsets.count()), t[kU], t[kV], t[kUU], t[kUV], t[kVV],  //
      t[kU], t[kUU], t[kUV], t[kUUU], t[kUUV], t[kUVV],                                          //
      t[kV], t[kUV], t[kVV], t[kUUV], t[kUVV], t[kVVV],                                          //
      t[kUU], t[kUUU], t[kUUV], t[kUUUU], t[kUUUV], t[kUUVV],                                    //
      t[kUV], t[kUUV], t[kUVV], t[kUUUV], t[kUUVV], t[kUVVV],                                    //
      t[kVV], t[kUVV], t[kVVV], t[kUUVV], t[kUVVV], t[kVVVV];
  e.moment << t[kH], t[kHU], t[kHV], t[kHUU], t[kHUV], t[kHVV];
  return e;
}

}  // namespace adpro::internal
