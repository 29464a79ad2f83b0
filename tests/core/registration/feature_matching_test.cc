#include "adpro/registration/feature_matching.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "matching_kernel.h"
#include "registration_test_util.h"

namespace adpro {
namespace {

CloudFeatures RandomFeatures(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  CloudFeatures f;
  f.fpfh.resize(kFpfhDimension, static_cast<Eigen::Index>(n));
  for (Eigen::Index i = 0; i < f.fpfh.size(); ++i) f.fpfh.data()[i] = static_cast<float>(100.0 * UniformUnit(rng));
  f.valid.assign(n, 1);
  f.cloud.points.assign(n, Eigen::Vector3f::Zero());
  return f;
}

std::size_t NaiveNearest(const Eigen::MatrixXf& set, const Eigen::VectorXf& q) {
  std::size_t best = 0;
  float best_d = std::numeric_limits<float>::infinity();
  for (Eigen::Index i = 0; i < set.cols(); ++i) {
    const float d = (set.col(i) - q).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = static_cast<std::size_t>(i);
    }
  }
  return best;
}

TEST(FeatureMatchingTest, MutualMatchesEqualANaiveSearch) {
  CloudFeatures s = RandomFeatures(700, 1);
  CloudFeatures t = RandomFeatures(900, 2);
  s.valid[5] = 0;  // invalid points take no part
  // Plant exact twins so that some mutual pairs certainly exist.
  for (int k = 0; k < 50; ++k) t.fpfh.col(3 * k) = s.fpfh.col(7 * k + 1);
  const auto matches = MutualFeatureMatches(s, t, 2);

  std::vector<Correspondence> expected;
  Eigen::MatrixXf sv(kFpfhDimension, 699);
  std::vector<std::uint32_t> sidx;
  for (std::uint32_t i = 0, k = 0; i < 700; ++i) {
    if (i == 5) continue;
    sv.col(k++) = s.fpfh.col(i);
    sidx.push_back(i);
  }
  for (std::size_t k = 0; k < sidx.size(); ++k) {
    const std::size_t j = NaiveNearest(t.fpfh, sv.col(static_cast<Eigen::Index>(k)));
    if (NaiveNearest(sv, t.fpfh.col(static_cast<Eigen::Index>(j))) == k) {
      expected.push_back({sidx[k], static_cast<std::uint32_t>(j)});
    }
  }
  ASSERT_EQ(matches.size(), expected.size());
  for (std::size_t k = 0; k < matches.size(); ++k) {
    EXPECT_EQ(matches[k].source, expected[k].source);
    EXPECT_EQ(matches[k].target, expected[k].target);
  }
  EXPECT_GE(matches.size(), 50u);
}

// Switches the AVX-512 kernel off for a scope, and back on however the scope is left.
class PortableMatchingKernel {
 public:
  PortableMatchingKernel() { internal::DisableMatchingAvx512(true); }
  ~PortableMatchingKernel() { internal::DisableMatchingAvx512(false); }
  PortableMatchingKernel(const PortableMatchingKernel&) = delete;
  PortableMatchingKernel& operator=(const PortableMatchingKernel&) = delete;
};

// Every distance kernel sums the dimensions in increasing order, each term one IEEE subtract,
// multiply and add (no fused multiply-add), so the kernel this CPU runs and the portable one
// both give the bits of the plain loop below (this file, like feature_matching.cc, is built
// with -ffp-contract=off), and the matches cannot depend on the CPU. 1037 targets: not a
// multiple of any tile. (On an AVX2 machine the portable kernel is the AVX2 clone; the
// baseline clone runs only on CPUs without AVX2.)
TEST(FeatureMatchingTest, TheChosenAndThePortableKernelGiveThePlainLoopsBits) {
  const CloudFeatures t = RandomFeatures(1037, 6);
  const CloudFeatures s = RandomFeatures(9, 5);
  const auto plain = [&](Eigen::Index q, Eigen::Index c) {
    float sum = 0.f;
    for (int k = 0; k < kFpfhDimension; ++k) {
      const float d = t.fpfh(k, c) - s.fpfh(k, q);
      sum = sum + d * d;
    }
    return sum;
  };
  const auto check = [&](const char* kernel) {
    for (Eigen::Index q = 0; q < s.fpfh.cols(); ++q) {
      const std::vector<float> d = internal::MatchingDistances(t.fpfh, s.fpfh.col(q));
      ASSERT_EQ(d.size(), 1037u);
      for (Eigen::Index c = 0; c < t.fpfh.cols(); ++c) {
        ASSERT_EQ(d[static_cast<std::size_t>(c)], plain(q, c)) << "query " << q << " target " << c << ", " << kernel;
      }
    }
  };
  check("the chosen kernel");
  PortableMatchingKernel portable;
  ASSERT_FALSE(internal::MatchingUsesAvx512());
  check("the portable kernel");
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
TEST(FeatureMatchingTest, TheAvx512KernelIsChosenWhereTheCpuHasIt) {
  EXPECT_EQ(internal::MatchingUsesAvx512(), static_cast<bool>(__builtin_cpu_supports("avx512f")));
}
#endif

void ExpectSameMatches(const std::vector<Correspondence>& actual, const std::vector<Correspondence>& expected,
                       const std::string& what) {
  ASSERT_EQ(actual.size(), expected.size()) << what;
  for (std::size_t k = 0; k < actual.size(); ++k) {
    ASSERT_EQ(actual[k].source, expected[k].source) << what << ", match " << k;
    ASSERT_EQ(actual[k].target, expected[k].target) << what << ", match " << k;
  }
}

// The screened search must return the exhaustive search's matches on any input, with every
// kernel and thread count: checked on the features of two noisy views of one shape.
TEST(FeatureMatchingTest, TheScreenedSearchFindsTheExhaustiveSearchsMatchesOnRealFeatures) {
  const PointCloud shape = test::AsymmetricShape(3000, 11);
  const PointCloud moved =
      test::WithNoise(test::Transformed(shape, test::MakeTransform(0.7, {1, 2, 3}, {0.05, 0, 0.1})), 0.001, 12);
  const auto s = ComputeFeatures(shape, FeatureOptions{});
  const auto t = ComputeFeatures(moved, FeatureOptions{});
  ASSERT_TRUE(s.ok() && t.ok());
  const auto expected = internal::ExhaustiveMutualFeatureMatches(*s, *t, 1);
  EXPECT_GE(expected.size(), 30u);
  for (int threads : {1, 2, 3}) {
    ExpectSameMatches(MutualFeatureMatches(*s, *t, threads), expected, "threads " + std::to_string(threads));
  }
  PortableMatchingKernel portable;
  ExpectSameMatches(MutualFeatureMatches(*s, *t, 2), expected, "portable kernels");
}

// Exact ties and pairs a few ulps apart: the screened distances cannot order them, so the
// exact recomputation must, with ties to the lower index on both sides as in the
// exhaustive scan. 40 identical sources exceed a column's candidate slots (the exact
// column scan); targets repeat and come in near-twins.
TEST(FeatureMatchingTest, TheScreenedSearchBreaksTiesAndNearTiesAsTheExhaustiveSearch) {
  CloudFeatures s = RandomFeatures(600, 21);
  CloudFeatures t = RandomFeatures(700, 22);
  std::mt19937_64 rng(23);
  for (int k = 0; k < 120; ++k) {
    const Eigen::Index from = static_cast<Eigen::Index>(UniformIndex(rng, 600));
    const Eigen::Index to = static_cast<Eigen::Index>(UniformIndex(rng, 700));
    t.fpfh.col(to) = s.fpfh.col(from);
    // A near-twin of that target, one coordinate a few ulps away, and a near-twin source.
    const Eigen::Index twin = static_cast<Eigen::Index>(UniformIndex(rng, 700));
    t.fpfh.col(twin) = s.fpfh.col(from);
    const int dim = static_cast<int>(UniformIndex(rng, kFpfhDimension));
    for (int ulp = 0; ulp < 1 + k % 3; ++ulp) {
      t.fpfh(dim, twin) = std::nextafter(t.fpfh(dim, twin), k % 2 ? 1e9f : -1e9f);
    }
    const Eigen::Index near_source = static_cast<Eigen::Index>(UniformIndex(rng, 600));
    s.fpfh.col(near_source) = t.fpfh.col(twin);
    s.fpfh(dim, near_source) = std::nextafter(s.fpfh(dim, near_source), 1e9f);
  }
  // Features no other point has: one target and 40 equal sources, one source and 6 equal targets.
  const CloudFeatures fresh = RandomFeatures(3, 24);
  t.fpfh.col(7) = fresh.fpfh.col(0);
  for (int k = 0; k < 40; ++k) s.fpfh.col(200 + k) = t.fpfh.col(7);
  s.fpfh.col(9) = fresh.fpfh.col(1);
  for (int k = 0; k < 6; ++k) t.fpfh.col(300 + k) = s.fpfh.col(9);
  // 40 sources that approach one target an ulp at a time, the nearest last: only an exact
  // scan of its column, after its candidate slots overflowed, finds it.
  t.fpfh.col(8) = fresh.fpfh.col(2);
  for (int k = 0; k < 40; ++k) {
    s.fpfh.col(240 + k) = t.fpfh.col(8);
    for (int ulp = 0; ulp < 40 - k; ++ulp) s.fpfh(0, 240 + k) = std::nextafter(s.fpfh(0, 240 + k), 1e9f);
  }
  s.valid[201] = 0;
  const auto expected = internal::ExhaustiveMutualFeatureMatches(s, t, 1);
  EXPECT_GE(expected.size(), 100u);
  const auto has = [&](std::uint32_t source, std::uint32_t target) {
    for (const auto& m : expected) {
      if (m.source == source && m.target == target) return true;
    }
    return false;
  };
  EXPECT_TRUE(has(200, 7));  // the lowest of the equal sources
  EXPECT_TRUE(has(9, 300));  // and of the equal targets
  EXPECT_TRUE(has(279, 8));
  for (int threads : {1, 2}) {
    ExpectSameMatches(MutualFeatureMatches(s, t, threads), expected, "threads " + std::to_string(threads));
  }
  PortableMatchingKernel portable;
  ExpectSameMatches(MutualFeatureMatches(s, t, 2), expected, "portable kernels");
}

// Features the screening's bound does not cover (non-finite) go through the exhaustive scan.
TEST(FeatureMatchingTest, NonFiniteFeaturesAreMatchedByTheExhaustiveSearch) {
  CloudFeatures s = RandomFeatures(100, 31);
  CloudFeatures t = RandomFeatures(120, 32);
  for (int k = 0; k < 30; ++k) t.fpfh.col(2 * k) = s.fpfh.col(3 * k);
  s.fpfh(4, 50) = std::numeric_limits<float>::infinity();
  const auto matches = MutualFeatureMatches(s, t, 2);
  ExpectSameMatches(matches, internal::ExhaustiveMutualFeatureMatches(s, t, 2), "inf in a source");
  EXPECT_GE(matches.size(), 30u);
}

TEST(FeatureMatchingTest, TupleTestKeepsRigidMatchesAndDropsRandomOnes) {
  const PointCloud shape = test::AsymmetricShape(500, 3);
  const PointCloud moved = test::Transformed(shape, test::MakeTransform(1.0, {0, 0, 1}, {0.1, 0, 0}));
  std::vector<Correspondence> good, bad;
  std::mt19937_64 rng(4);
  for (std::uint32_t i = 0; i < 500; ++i) {
    good.push_back({i, i});
    bad.push_back({i, static_cast<std::uint32_t>(UniformIndex(rng, 500))});
  }
  TupleTestOptions options;
  const auto kept_good = TupleTest(good, shape, moved, options);
  EXPECT_EQ(kept_good.size(), 3u * static_cast<std::size_t>(options.maximum_tuple_count));
  const auto kept_bad = TupleTest(bad, shape, moved, options);
  // Random pairs pass the 3-edge test rarely; every kept pair must satisfy it.
  EXPECT_LT(kept_bad.size(), kept_good.size() / 2);
  EXPECT_EQ(TupleTest(good, shape, moved, options).size(), kept_good.size());  // seeded
}

}  // namespace
}  // namespace adpro
