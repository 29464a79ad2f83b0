#include "pair_features.h"

#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace adpro::internal {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Reference {
  bool usable = false;
  double f[3] = {0, 0, 0};
};

// The pair features from their definition (PCL's computePairFeatures), in double with
// std::atan2: what the vectorized float kernel approximates.
Reference PairFeatures(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1, const Eigen::Vector3d& p2,
                       const Eigen::Vector3d& n2) {
  Reference r;
  Eigen::Vector3d dp = p2 - p1;
  const double d = dp.norm();
  if (d == 0) return r;
  const double a1 = n1.dot(dp) / d, a2 = n2.dot(dp) / d;
  Eigen::Vector3d u = n1, other = n2;
  if (std::abs(a1) < std::abs(a2)) {
    std::swap(u, other);
    dp = -dp;
    r.f[2] = -a2;
  } else {
    r.f[2] = a1;
  }
  Eigen::Vector3d v = dp.cross(u);
  if (v.norm() == 0) return r;
  v.normalize();
  const Eigen::Vector3d w = u.cross(v);
  r.f[1] = v.dot(other);
  r.f[0] = std::atan2(w.dot(other), u.dot(other));
  r.usable = true;
  return r;
}

double Normalized(int k, double f) { return k == 0 ? (f + kPi) / (2 * kPi) : (f + 1) * 0.5; }

TEST(PairFeaturesTest, BinsMatchTheDefinitionExceptWithinRoundingOfABinEdge) {
  std::mt19937 rng(5);
  std::normal_distribution<float> g(0.f, 1.f);
  const int count = 203;  // not a multiple of any vector width
  std::vector<float> x(count), y(count), z(count), nx(count), ny(count), nz(count);
  const Eigen::Vector3f p(0.1f, -0.2f, 0.3f);
  const Eigen::Vector3f n = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
  for (int j = 0; j < count; ++j) {
    const Eigen::Vector3f q = p + 0.02f * Eigen::Vector3f(g(rng), g(rng), g(rng));
    const Eigen::Vector3f m = Eigen::Vector3f(g(rng), g(rng), g(rng)).normalized();
    x[j] = q.x(), y[j] = q.y(), z[j] = q.z(), nx[j] = m.x(), ny[j] = m.y(), nz[j] = m.z();
  }
  // Degenerate pairs: the point itself, and a neighbour straight above it whose normal
  // points along the line joining them (it becomes the frame's source: no frame).
  x[7] = p.x(), y[7] = p.y(), z[7] = p.z();
  x[11] = p.x(), y[11] = p.y(), z[11] = p.z() + 0.01f, nx[11] = 0.f, ny[11] = 0.f, nz[11] = 1.f;
  std::vector<std::int32_t> b1(count), b2(count), b3(count), usable(count);
  BinPairFeatures(p.data(), n.data(), {x.data(), y.data(), z.data(), nx.data(), ny.data(), nz.data()}, count,
                  b1.data(), b2.data(), b3.data(), usable.data());
  EXPECT_EQ(usable[7], 0);
  EXPECT_EQ(usable[11], 0);
  int compared = 0;
  for (int j = 0; j < count; ++j) {
    const Reference r = PairFeatures(p.cast<double>(), n.cast<double>(),
                                     Eigen::Vector3d(x[j], y[j], z[j]), Eigen::Vector3d(nx[j], ny[j], nz[j]));
    if (j == 7 || j == 11) continue;
    ASSERT_TRUE(r.usable) << j;
    ASSERT_EQ(usable[j], 1) << j;
    const std::int32_t bins[3] = {b1[j], b2[j], b3[j]};
    for (int k = 0; k < 3; ++k) {
      const double scaled = kSpfhBins * Normalized(k, r.f[k]);
      const int expected = std::clamp(static_cast<int>(std::floor(scaled)), 0, kSpfhBins - 1);
      // The kernel works in float with a polynomial atan2 (1e-5 rad): only values that
      // close to an edge may land in the neighbouring bin.
      if (std::abs(scaled - std::round(scaled)) < 1e-3) continue;
      EXPECT_EQ(bins[k], expected) << "pair " << j << " feature " << k << " value " << r.f[k];
      ++compared;
    }
  }
  EXPECT_GT(compared, 3 * (count - 2) * 9 / 10);
}

}  // namespace
}  // namespace adpro::internal
