#include "adpro/diffusion/chamfer_guidance.h"

#include <algorithm>
#include <array>
#include <limits>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/task/place_twin.h"

namespace adpro {
namespace {

TEST(Rotation6dGradientTest, MatchesFiniteDifferencesOffTheOrthonormalPoint) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 20; ++trial) {
    Eigen::Matrix<double, 6, 1> a;
    for (int k = 0; k < 6; ++k) a[k] = normal(rng);
    Eigen::Matrix3d g;
    for (int k = 0; k < 9; ++k) g(k / 3, k % 3) = normal(rng);
    const auto loss = [&](const Eigen::Matrix<double, 6, 1>& v) {
      Rotation6d r6;
      for (int k = 0; k < 6; ++k) r6[k] = v[k];
      return (g.array() * RotationFromRotation6d(r6)->array()).sum();  // <G, R(a)>
    };
    const auto analytic = Rotation6dGradient(a, g);
    for (int k = 0; k < 6; ++k) {
      Eigen::Matrix<double, 6, 1> plus = a, minus = a;
      plus[k] += 1e-6;
      minus[k] -= 1e-6;
      EXPECT_NEAR(analytic[k], (loss(plus) - loss(minus)) / 2e-6, 1e-6) << "trial " << trial << " k " << k;
    }
  }
}

class ChamferGuidanceTest : public ::testing::TestWithParam<ChamferVariant> {};

TEST_P(ChamferGuidanceTest, GradientMatchesFiniteDifferences) {
  auto episode = task::GeneratePlaceTwin({}, 7);
  ASSERT_TRUE(episode.ok());
  const WorkspaceBounds bounds = task::PlaceTwinWorkspace();
  ChamferOptions options;
  options.variant = GetParam();
  const ChamferGuidance guidance(episode->gripper, episode->world_T_gripper_current, episode->scene, bounds, options);
  // A candidate near the target, off by a little (nearest neighbours stay put under the
  // finite-difference step almost everywhere).
  Pose candidate = episode->world_T_gripper_target;
  candidate.position += Vector3(0.006, -0.004, 0.003);
  candidate.orientation = Quaternion(candidate.Rotation() * Eigen::AngleAxisd(0.05, Eigen::Vector3d(1, 2, 3).normalized()));
  auto base = ActionFromPose(bounds, candidate);
  base[4] *= 1.1f;  // off the orthonormal point as a sampler's a0_hat is
  auto value = guidance.Evaluate(base.data());
  ASSERT_TRUE(value.ok());
  EXPECT_GT(value->loss, 0);
  for (int k = 0; k < 9; ++k) {
    const float h = 2e-4f;
    auto plus = base, minus = base;
    plus[static_cast<std::size_t>(k)] += h;
    minus[static_cast<std::size_t>(k)] -= h;
    const double numeric = (guidance.Evaluate(plus.data())->loss - guidance.Evaluate(minus.data())->loss) /
                           (static_cast<double>(plus[static_cast<std::size_t>(k)]) - minus[static_cast<std::size_t>(k)]);
    EXPECT_NEAR(value->gradient[k], numeric, 0.03 * std::abs(numeric) + 2e-6) << "component " << k;
  }
}

TEST_P(ChamferGuidanceTest, DescentMovesTowardsTheTarget) {
  // The symmetric variant also pulls the gripper towards every other object and the table
  // (the scene holds far more than the gripper), so it does not point at the twin: that is
  // why gripper -> scene is the default.
  if (GetParam() == ChamferVariant::kSymmetric) GTEST_SKIP() << "not expected for the symmetric variant";
  auto episode = task::GeneratePlaceTwin({}, 11);
  ASSERT_TRUE(episode.ok());
  const WorkspaceBounds bounds = task::PlaceTwinWorkspace();
  ChamferOptions options;
  options.variant = GetParam();
  const ChamferGuidance guidance(episode->gripper, episode->world_T_gripper_current, episode->scene, bounds, options);
  Pose off = episode->world_T_gripper_target;
  off.position += Vector3(0.015, 0.01, 0.0);
  auto action = ActionFromPose(bounds, off);
  const double start = guidance.Evaluate(action.data())->loss;
  // Gradient descent with a fixed small step lowers the loss and moves towards the target.
  for (int i = 0; i < 50; ++i) {
    const auto v = guidance.Evaluate(action.data());
    const double norm = v->gradient.norm();
    for (int k = 0; k < 9; ++k) action[static_cast<std::size_t>(k)] -= static_cast<float>(0.002 * v->gradient[k] / norm);
  }
  EXPECT_LT(guidance.Evaluate(action.data())->loss, start);
  const Pose after = *PoseFromAction(bounds, action.data());
  EXPECT_LT((Eigen::Vector3d(after.position) - Eigen::Vector3d(episode->world_T_gripper_target.position)).norm(),
            (Eigen::Vector3d(off.position) - Eigen::Vector3d(episode->world_T_gripper_target.position)).norm());
}

// The guidance looks the scene up in a crop around its first evaluation's gripper, and in the
// whole scene only where the crop cannot prove its answer: the loss is the brute-force one
// wherever the gripper goes, and near the first pose few points need the whole scene (those
// of the palm far above everything), far from it many.
TEST(ChamferGuidanceCropTest, GivesTheWholeScenesNearestPointsWhereverTheGripperGoes) {
  auto episode = task::GeneratePlaceTwin({}, 5);
  ASSERT_TRUE(episode.ok());
  const WorkspaceBounds bounds = task::PlaceTwinWorkspace();
  const ChamferGuidance guidance(episode->gripper, episode->world_T_gripper_current, episode->scene, bounds, {});
  const Pose gripper_T_world = episode->world_T_gripper_current.Inverse();
  const auto brute_force_loss = [&](const Pose& action) {
    double loss = 0.0;
    for (const auto& g : episode->gripper.points) {
      const Eigen::Vector3f local = gripper_T_world.Apply(g.cast<double>()).cast<float>();
      const Eigen::Vector3d x = action.Rotation() * local.cast<double>() + Eigen::Vector3d(action.position);
      double best = std::numeric_limits<double>::infinity();
      for (const auto& q : episode->scene.points) best = std::min(best, (x - q.cast<double>()).squaredNorm());
      loss += best / static_cast<double>(episode->gripper.size());
    }
    return loss;
  };
  const auto expect_brute_force = [&](const Pose& pose) {
    const auto action = ActionFromPose(bounds, pose);
    const auto value = guidance.Evaluate(action.data());
    ASSERT_TRUE(value.ok());
    // The action as the guidance decodes it (the float round trip).
    const Pose decoded = *PoseFromAction(bounds, action.data());
    EXPECT_NEAR(value->loss, brute_force_loss(decoded), 1e-9 + 1e-6 * value->loss);
  };
  Pose near = episode->world_T_gripper_target;
  expect_brute_force(near);  // the crop is built here
  near.position += Vector3(0.01, -0.008, 0.004);
  expect_brute_force(near);
  const std::size_t near_queries = guidance.whole_scene_queries();
  EXPECT_LT(near_queries, 2 * episode->gripper.size() / 10);
  Pose far = episode->world_T_gripper_target;
  far.position += Vector3(-0.15, 0.2, 0.08);
  far.orientation = Quaternion(far.Rotation() * Eigen::AngleAxisd(1.2, Eigen::Vector3d(0, 0, 1)));
  expect_brute_force(far);
  EXPECT_GT(guidance.whole_scene_queries() - near_queries, episode->gripper.size() / 4);
}

// Evaluations from several threads at once, the first of them building the crop, give what
// one thread gives.
TEST(ChamferGuidanceCropTest, ConcurrentEvaluationsGiveTheSequentialValues) {
  auto episode = task::GeneratePlaceTwin({}, 9);
  ASSERT_TRUE(episode.ok());
  const WorkspaceBounds bounds = task::PlaceTwinWorkspace();
  std::vector<std::array<float, 9>> actions;
  for (int k = 0; k < 8; ++k) {
    Pose pose = episode->world_T_gripper_target;
    pose.position += Vector3(0.004 * k, -0.003 * k, 0.0);
    actions.push_back(ActionFromPose(bounds, pose));
  }
  const ChamferGuidance sequential(episode->gripper, episode->world_T_gripper_current, episode->scene, bounds, {});
  std::vector<double> expected;
  for (const auto& a : actions) expected.push_back(sequential.Evaluate(a.data())->loss);
  const ChamferGuidance shared(episode->gripper, episode->world_T_gripper_current, episode->scene, bounds, {});
  std::vector<double> got(actions.size());
  std::vector<std::thread> threads;
  for (std::size_t k = 0; k < actions.size(); ++k) {
    threads.emplace_back([&, k] { got[k] = shared.Evaluate(actions[k].data())->loss; });
  }
  for (auto& t : threads) t.join();
  for (std::size_t k = 0; k < actions.size(); ++k) EXPECT_NEAR(got[k], expected[k], 1e-12 + 1e-9 * expected[k]) << k;
}

INSTANTIATE_TEST_SUITE_P(Variants, ChamferGuidanceTest,
                         ::testing::Values(ChamferVariant::kGripperToScene, ChamferVariant::kSymmetric,
                                           ChamferVariant::kRobust));

}  // namespace
}  // namespace adpro
