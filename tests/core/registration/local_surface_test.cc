#include "local_surface.h"

#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <gtest/gtest.h>

namespace adpro::internal {
namespace {

LocalOffsets RandomOffsets(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-0.03, 0.03);
  LocalOffsets out;
  for (int j = 0; j < count; ++j) {
    out.x.push_back(u(rng));
    out.y.push_back(u(rng));
    out.z.push_back(0.2 * u(rng));
  }
  out.n = count;
  return out;
}

// The sums as the header defines them, one scalar partial sum per lane: what the vector
// lanes and the tail must reproduce bit for bit.
double LaneSum(const std::vector<double>& terms) {
  double lane[kSurfaceLanes] = {};
  for (std::size_t j = 0; j < terms.size(); ++j) lane[j % kSurfaceLanes] += terms[j];
  double s = lane[0];
  for (int l = 1; l < kSurfaceLanes; ++l) s += lane[l];
  return s;
}

TEST(LocalSurfaceTest, GathersTheOffsetsWithinTheRadiusOnly) {
  PointCloud cloud;
  cloud.points = {{0.f, 0.f, 0.f}, {0.01f, 0.f, 0.f}, {0.f, 0.03f, 0.f}, {0.f, 0.f, -0.005f}};
  const std::vector<Neighbor> found = {{0, 0.f}, {1, 1e-4f}, {2, 9e-4f}, {3, 2.5e-5f}};
  LocalOffsets offsets;
  GatherLocalOffsets(cloud, 0, found.data(), found.data() + found.size(), 2e-4f, &offsets);
  ASSERT_EQ(offsets.count(), 3);
  EXPECT_EQ(offsets.x[1], static_cast<double>(0.01f));
  EXPECT_EQ(offsets.z[2], static_cast<double>(-0.005f));
  // Reused for a point with fewer neighbours: the entries beyond its count are not summed.
  const std::vector<Neighbor> two = {{1, 0.f}, {0, 1e-4f}};
  GatherLocalOffsets(cloud, 1, two.data(), two.data() + two.size(), 2e-4f, &offsets);
  LocalOffsets fresh;
  GatherLocalOffsets(cloud, 1, two.data(), two.data() + two.size(), 2e-4f, &fresh);
  ASSERT_EQ(offsets.count(), 2);
  EXPECT_EQ(SumOffsetMoments(offsets).sum, SumOffsetMoments(fresh).sum);
  EXPECT_EQ(SumOffsetMoments(offsets).second, SumOffsetMoments(fresh).second);
  EXPECT_EQ(SumOffsetMoments(fresh).sum.x(), static_cast<double>(-0.01f));
}

TEST(LocalSurfaceTest, MomentsAreTheLaneSumsBitForBitAtEveryTail) {
  for (int count : {0, 1, 3, 4, 5, 7, 8, 13, 64, 99}) {
    const LocalOffsets d = RandomOffsets(count, 10u + static_cast<unsigned>(count));
    const OffsetMoments m = SumOffsetMoments(d);
    std::vector<double> xy(d.x.size()), zz(d.x.size());
    for (int j = 0; j < count; ++j) {
      xy[j] = d.x[j] * d.y[j];
      zz[j] = d.z[j] * d.z[j];
    }
    EXPECT_EQ(m.sum.x(), LaneSum(d.x)) << count;
    EXPECT_EQ(m.sum.z(), LaneSum(d.z)) << count;
    EXPECT_EQ(m.second(0, 1), LaneSum(xy)) << count;
    EXPECT_EQ(m.second(1, 0), m.second(0, 1)) << count;
    EXPECT_EQ(m.second(2, 2), LaneSum(zz)) << count;
  }
}

TEST(LocalSurfaceTest, QuadricNormalEquationsAreTheSumsOfTheBasisProducts) {
  const LocalOffsets d = RandomOffsets(37, 5);
  const Eigen::Matrix3d frame = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d mean(0.001, -0.002, 0.0005);
  const QuadricNormalEquations e = SumQuadricNormalEquations(d, frame, mean);
  Eigen::Matrix<double, 6, 6> normal_matrix = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> moment = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<double> huv;
  for (int j = 0; j < d.count(); ++j) {
    const Eigen::Vector3d q = frame.transpose() * (Eigen::Vector3d(d.x[j], d.y[j], d.z[j]) - mean);
    Eigen::Matrix<double, 6, 1> b;
    b << 1.0, q.y(), q.z(), q.y() * q.y(), q.y() * q.z(), q.z() * q.z();
    normal_matrix += b * b.transpose();
    moment += b * q.x();
  }
  EXPECT_EQ(e.normal_matrix(0, 0), 37.0);
  EXPECT_TRUE(e.normal_matrix.isApprox(normal_matrix, 1e-12));
  EXPECT_TRUE(e.normal_matrix.isApprox(e.normal_matrix.transpose(), 0.0));
  EXPECT_TRUE(e.moment.isApprox(moment, 1e-12));
}

TEST(LocalSurfaceTest, TheNormalEquationsRecoverAnExactQuadric) {
  // Offsets on h = c . (1, u, v, u^2, uv, v^2) in a turned frame: the least squares must give c back.
  const Eigen::Matrix<double, 6, 1> c = (Eigen::Matrix<double, 6, 1>() << 2e-4, 0.05, -0.03, 3.0, -1.5, 2.0).finished();
  const Eigen::Matrix3d frame = Eigen::AngleAxisd(1.1, Eigen::Vector3d(-1, 0.5, 2).normalized()).toRotationMatrix();
  const Eigen::Vector3d mean(0.002, 0.001, -0.001);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> uniform(-0.02, 0.02);
  LocalOffsets d;
  for (int j = 0; j < 41; ++j) {
    const double u = uniform(rng), v = uniform(rng);
    const double h = c.dot((Eigen::Matrix<double, 6, 1>() << 1.0, u, v, u * u, u * v, v * v).finished());
    const Eigen::Vector3d offset = mean + frame * Eigen::Vector3d(h, u, v);
    d.x.push_back(offset.x());
    d.y.push_back(offset.y());
    d.z.push_back(offset.z());
  }
  d.n = static_cast<int>(d.x.size());
  const QuadricNormalEquations e = SumQuadricNormalEquations(d, frame, mean);
  const Eigen::Matrix<double, 6, 1> solved = e.normal_matrix.ldlt().solve(e.moment);
  EXPECT_TRUE(solved.isApprox(c, 1e-6)) << solved.transpose();
}

}  // namespace
}  // namespace adpro::internal
