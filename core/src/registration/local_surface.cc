#include "local_surface.h"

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

ADPRO_SIMD_CLONES
OffsetMoments SumOffsetMoments(const LocalOffsets& offsets) {
  const int n = offsets.count();
  const double* xs = offsets.x.data();
  const double* ys = offsets.y.data();
  const double* zs = offsets.z.data();
  Lanes sx{}, sy{}, sz{}, sxx{}, sxy{}, sxz{}, syy{}, syz{}, szz{};
  int j = 0;
  for (; j + kSurfaceLanes <= n; j += kSurfaceLanes) {
    Lanes x, y, z;
    Load(xs + j, &x);
    Load(ys + j, &y);
    Load(zs + j, &z);
    sx += x;
    sy += y;
    sz += z;
    sxx += x * x;
    sxy += x * y;
    sxz += x * z;
    syy += y * y;
    syz += y * z;
    szz += z * z;
  }
  for (; j < n; ++j) {  // the same operations, into the lane of j
    const int l = j % kSurfaceLanes;
    const double x = xs[j], y = ys[j], z = zs[j];
    sx[l] += x;
    sy[l] += y;
    sz[l] += z;
    sxx[l] += x * x;
    sxy[l] += x * y;
    sxz[l] += x * z;
    syy[l] += y * y;
    syz[l] += y * z;
    szz[l] += z * z;
  }
  OffsetMoments m;
  m.sum << Total(sx), Total(sy), Total(sz);
  m.second(0, 0) = Total(sxx);
  m.second(1, 1) = Total(syy);
  m.second(2, 2) = Total(szz);
  m.second(0, 1) = m.second(1, 0) = Total(sxy);
  m.second(0, 2) = m.second(2, 0) = Total(sxz);
  m.second(1, 2) = m.second(2, 1) = Total(syz);
  return m;
}

namespace {

// The sums of SumQuadricNormalEquations, in this order: the monomials in (u, v) of degree 1
// to 4, then h times those of degree 0 to 2.
enum QuadricSum { kU, kV, kUU, kUV, kVV, kUUU, kUUV, kUVV, kVVV, kUUUU, kUUUV, kUUVV, kUVVV, kVVVV,
                  kH, kHU, kHV, kHUU, kHUV, kHVV, kQuadricSums };

struct FrameAndMean {
  double a0, a1, a2;  // the normal
  double b0, b1, b2;  // tangent u
  double c0, c1, c2;  // tangent v
  double m0, m1, m2;
};

// T: Lanes for kSurfaceLanes offsets at once, double for one.
template <typename T>
__attribute__((always_inline)) inline void AccumulateQuadric(const T& x, const T& y, const T& z, const FrameAndMean& f, T* s) {
  const T ex = x - f.m0, ey = y - f.m1, ez = z - f.m2;
  // frame^T (d - mean): row r of frame^T is column r of frame.
  const T h = f.a0 * ex + f.a1 * ey + f.a2 * ez;
  const T u = f.b0 * ex + f.b1 * ey + f.b2 * ez;
  const T v = f.c0 * ex + f.c1 * ey + f.c2 * ez;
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

}  // namespace

ADPRO_SIMD_CLONES
QuadricNormalEquations SumQuadricNormalEquations(const LocalOffsets& offsets, const Eigen::Matrix3d& frame,
                                                 const Eigen::Vector3d& mean) {
  const int n = offsets.count();
  const double* xs = offsets.x.data();
  const double* ys = offsets.y.data();
  const double* zs = offsets.z.data();
  const FrameAndMean f{frame(0, 0), frame(1, 0), frame(2, 0), frame(0, 1), frame(1, 1), frame(2, 1),
                       frame(0, 2), frame(1, 2), frame(2, 2), mean.x(),    mean.y(),    mean.z()};
  Lanes s[kQuadricSums] = {};
  int j = 0;
  for (; j + kSurfaceLanes <= n; j += kSurfaceLanes) {
    Lanes x, y, z;
    Load(xs + j, &x);
    Load(ys + j, &y);
    Load(zs + j, &z);
    AccumulateQuadric(x, y, z, f, s);
  }
  for (; j < n; ++j) {  // the same operations, into the lane of j
    const int l = j % kSurfaceLanes;
    double t[kQuadricSums];
    for (int k = 0; k < kQuadricSums; ++k) t[k] = s[k][l];
    AccumulateQuadric(xs[j], ys[j], zs[j], f, t);
    for (int k = 0; k < kQuadricSums; ++k) s[k][l] = t[k];
  }
  double t[kQuadricSums];
  for (int k = 0; k < kQuadricSums; ++k) t[k] = Total(s[k]);
  QuadricNormalEquations e;
  // b = (1, u, v, u^2, u v, v^2)
  e.normal_matrix << static_cast<double>(n), t[kU], t[kV], t[kUU], t[kUV], t[kVV],  //
      t[kU], t[kUU], t[kUV], t[kUUU], t[kUUV], t[kUVV],                              //
      t[kV], t[kUV], t[kVV], t[kUUV], t[kUVV], t[kVVV],                              //
      t[kUU], t[kUUU], t[kUUV], t[kUUUU], t[kUUUV], t[kUUVV],                        //
      t[kUV], t[kUUV], t[kUVV], t[kUUUV], t[kUUVV], t[kUVVV],                        //
      t[kVV], t[kUVV], t[kVVV], t[kUUVV], t[kUVVV], t[kVVVV];
  e.moment << t[kH], t[kHU], t[kHV], t[kHUU], t[kHUV], t[kHVV];
  return e;
}

}  // namespace adpro::internal
