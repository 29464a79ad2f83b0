#include "adpro/registration/features.h"

#include <cmath>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "registration_test_util.h"

namespace adpro {
namespace {

FeatureOptions FixedRadii() {
  FeatureOptions o;
  o.normal_radius_m = 0.012;
  o.feature_radius_m = 0.025;
  o.threads = 2;
  return o;
}

TEST(FeaturesTest, AreInvariantUnderRigidMotion) {
  const PointCloud shape = test::AsymmetricShape(3000, 1);
  const PointCloud moved = test::Transformed(shape, test::MakeTransform(2.1, {1, -2, 0.5}, {0.4, 0.1, -0.3}));
  const auto a = ComputeFeatures(shape, FixedRadii());
  const auto b = ComputeFeatures(moved, FixedRadii());
  ASSERT_TRUE(a.ok()) << a.status().ToString();
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(a->fpfh.cols(), b->fpfh.cols());
  // Same points in the same order: per-point features agree up to float rounding in the
  // neighbour search and normals (a few points near a radius boundary may differ more).
  int close = 0;
  for (Eigen::Index i = 0; i < a->fpfh.cols(); ++i) {
    if ((a->fpfh.col(i) - b->fpfh.col(i)).norm() < 1e-2 * a->fpfh.col(i).norm() + 1e-3) ++close;
  }
  EXPECT_GT(close, 0.97 * static_cast<double>(a->fpfh.cols()));
  // The normals are consistently oriented: rotating one set gives the other.
  const Eigen::Matrix3f r = test::MakeTransform(2.1, {1, -2, 0.5}, {0.4, 0.1, -0.3}).topLeftCorner<3, 3>().cast<float>();
  int agree = 0;
  for (std::size_t i = 0; i < a->size(); ++i) agree += (r * a->normals[i]).dot(b->normals[i]) > 0.9f;
  EXPECT_GT(agree, static_cast<int>(0.97 * static_cast<double>(a->size())));
}

TEST(FeaturesTest, HistogramBlocksSumToTwoHundred) {
  // Each 11-bin block is the neighbours' normalized sum (100) plus the point's own SPFH (100).
  const auto f = ComputeFeatures(test::AsymmetricShape(2000, 2), FixedRadii());
  ASSERT_TRUE(f.ok());
  for (Eigen::Index i = 0; i < f->fpfh.cols(); i += 97) {
    if (!f->valid[static_cast<std::size_t>(i)]) continue;
    for (int b = 0; b < 3; ++b) EXPECT_NEAR(f->fpfh.col(i).segment<11>(11 * b).sum(), 200.f, 0.05f);
  }
}

TEST(FeaturesTest, RadiiDeriveFromTheScale) {
  const PointCloud small = test::AsymmetricShape(2000, 3);
  const PointCloud big = test::Transformed(small, Eigen::Matrix4d::Identity());
  PointCloud scaled;
  for (const auto& p : big.points) scaled.points.push_back(20.f * p);  // a 4 m "room"
  const auto fs = ComputeFeatures(small, FeatureOptions{});
  const auto fb = ComputeFeatures(scaled, FeatureOptions{});
  ASSERT_TRUE(fs.ok());
  ASSERT_TRUE(fb.ok());
  EXPECT_NEAR(fb->feature_radius_m / fs->feature_radius_m, 20.0, 0.5);
  EXPECT_GT(fs->ValidCount(), 1900u);
  EXPECT_GT(fb->ValidCount(), 1900u);
}

TEST(FeaturesTest, TooFewPointsIsAnError) {
  PointCloud two;
  two.points = {Eigen::Vector3f(0, 0, 0), Eigen::Vector3f(1, 0, 0)};
  const auto f = ComputeFeatures(two, FeatureOptions{});
  ASSERT_FALSE(f.ok());
  EXPECT_EQ(f.status().code(), StatusCode::kFailedPrecondition);
  FeatureOptions bad;
  bad.max_feature_neighbors = 1;
  EXPECT_EQ(ComputeFeatures(test::AsymmetricShape(100, 1), bad).status().code(), StatusCode::kInvalidArgument);
}

// A sphere of radius 5 cm sampled with 2 mm of noise: the smoothed points keep the
// surface (no shrinkage, which a plane through each neighbourhood's centroid would give)
// and lose most of the noise.
TEST(FeaturesTest, SmoothedPointsLieOnTheSurfaceWithLessNoise) {
  constexpr double kRadius = 0.05, kNoise = 0.002;
  std::mt19937_64 rng(4);
  std::normal_distribution<double> gauss(0.0, 1.0);
  PointCloud sphere;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d dir = Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)).normalized();
    sphere.points.push_back((dir * (kRadius + kNoise * gauss(rng))).cast<float>());
  }
  FeatureOptions options;
  options.threads = 2;
  const auto f = ComputeFeatures(sphere, options);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  ASSERT_EQ(f->smoothed_points.size(), sphere.size());
  const auto radial_error = [&](const std::vector<Eigen::Vector3f>& points, double* mean, double* rms) {
    double sum = 0.0, sum2 = 0.0;
    for (const auto& p : points) {
      const double e = p.cast<double>().norm() - kRadius;
      sum += e;
      sum2 += e * e;
    }
    *mean = sum / static_cast<double>(points.size());
    *rms = std::sqrt(sum2 / static_cast<double>(points.size()));
  };
  double raw_mean, raw_rms, smooth_mean, smooth_rms;
  radial_error(sphere.points, &raw_mean, &raw_rms);
  radial_error(f->smoothed_points, &smooth_mean, &smooth_rms);
  EXPECT_NEAR(raw_rms, kNoise, 2e-4);
  EXPECT_LT(smooth_rms, 0.4 * raw_rms);
  EXPECT_LT(std::abs(smooth_mean), 0.15 * kNoise);
}

// Without descriptors the refinement's inputs are the same (normals up to their sign,
// which a point-to-plane residual ignores), and there are no FPFH columns to match.
TEST(FeaturesTest, WithoutDescriptorsTheSurfaceIsTheSameAndThereIsNoFpfh) {
  const PointCloud shape = test::WithNoise(test::AsymmetricShape(3000, 4), 0.0005, 5);
  FeatureOptions surface = FixedRadii();
  surface.descriptors = false;
  const auto full = ComputeFeatures(shape, FixedRadii());
  const auto only = ComputeFeatures(shape, surface);
  ASSERT_TRUE(full.ok() && only.ok()) << only.status().ToString();
  EXPECT_EQ(only->fpfh.size(), 0);
  EXPECT_EQ(full->fpfh.cols(), static_cast<Eigen::Index>(shape.size()));
  ASSERT_EQ(only->size(), full->size());
  EXPECT_DOUBLE_EQ(only->smoothing_radius_m, full->smoothing_radius_m);
  std::size_t compared = 0;
  for (std::size_t i = 0; i < shape.size(); ++i) {
    // FPFH drops points whose neighbours give no pair feature; the surface keeps them.
    if (!full->valid[i]) continue;
    ASSERT_TRUE(only->valid[i]) << i;
    EXPECT_GT(std::abs(only->normals[i].dot(full->normals[i])), 0.9999f) << i;
    EXPECT_NEAR(only->surface_variation[i], full->surface_variation[i], 1e-5f) << i;
    EXPECT_LT((only->smoothed_points[i] - full->smoothed_points[i]).norm(), 1e-6f) << i;
    ++compared;
  }
  EXPECT_GT(compared, shape.size() * 9 / 10);
}

TEST(FeaturesTest, SmoothingRadiusIsValidated) {
  FeatureOptions options;
  options.smoothing_radius_voxels = 0.0;
  EXPECT_EQ(ComputeFeatures(test::AsymmetricShape(500, 1), options).status().code(), StatusCode::kInvalidArgument);
  options = FeatureOptions{};
  options.smoothing_radius_m = -1.0;
  EXPECT_EQ(ComputeFeatures(test::AsymmetricShape(500, 1), options).status().code(), StatusCode::kInvalidArgument);
}

// The neighbour lists, the SPFH matrix and the quadric fit's buffers are kept by the calling
// thread between clouds (up to a bound; larger clouds get slots of their own). What a larger
// cloud left in them must not reach a smaller one's features: the small cloud computed
// after a large one with more neighbours per point gives the same bits as on a thread that
// never computed anything.
TEST(FeaturesTest, BuffersKeptBetweenCloudsChangeNoResult) {
  const PointCloud large = test::WithNoise(test::AsymmetricShape(4000, 7), 0.0004, 8);
  const PointCloud small = test::WithNoise(test::AsymmetricShape(900, 9), 0.0004, 10);
  FeatureOptions options = FixedRadii();
  options.threads = 1;  // everything on the calling thread, whose buffers are the ones kept
  FeatureOptions wide = options;
  wide.feature_radius_m = 0.04;  // more neighbours per point: fuller slots
  StatusOr<CloudFeatures> fresh = FailedPrecondition("not run");
  std::thread([&] { fresh = ComputeFeatures(small, options); }).join();
  ASSERT_TRUE(fresh.ok()) << fresh.status().ToString();
  ASSERT_TRUE(ComputeFeatures(large, wide).ok());
  // Past the kept buffers' bound (6000 x 100 neighbour slots): slots of its own.
  const auto huge = ComputeFeatures(test::AsymmetricShape(6000, 11), options);
  ASSERT_TRUE(huge.ok()) << huge.status().ToString();
  EXPECT_GT(huge->ValidCount(), std::size_t{5400});
  const auto reused = ComputeFeatures(small, options);
  ASSERT_TRUE(reused.ok()) << reused.status().ToString();
  ASSERT_EQ(reused->size(), fresh->size());
  EXPECT_EQ(reused->valid, fresh->valid);
  for (std::size_t i = 0; i < fresh->size(); ++i) {
    ASSERT_EQ(reused->normals[i], fresh->normals[i]) << i;
    ASSERT_EQ(reused->smoothed_points[i], fresh->smoothed_points[i]) << i;
  }
  EXPECT_TRUE(reused->fpfh == fresh->fpfh);
  EXPECT_GT(fresh->ValidCount(), small.size() * 9 / 10);
}

}  // namespace
}  // namespace adpro
