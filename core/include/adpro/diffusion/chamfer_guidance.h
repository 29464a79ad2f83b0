// Observation guidance (OG) of ADP: the Chamfer distance between the gripper cloud moved by
// a candidate action and the scene, and its gradient with respect to the normalized 9-D
// action in closed form (ALGORITHMS.md §5): through the position normalization and through
// the Gram-Schmidt decoding of the 6-D rotation. Nearest neighbours are held fixed per
// evaluation (the Chamfer distance is piecewise smooth). Each evaluation finds them in a
// kd-tree over the scene near the moved gripper (ScenePointsNear); the whole scene's tree is
// built only when a point's nearest scene point may lie outside that crop.
//
// The gripper cloud arrives in world frame at the current gripper pose; it is carried into
// the gripper frame once (s_i = world_T_gripper_current^-1 g_i), and an action A =
// world_T_gripper moves it to x_i = R s_i + t.
#pragma once
#include <atomic>
#include <memory>
#include <mutex>
#include <vector>

#include <Eigen/Core>

#include "adpro/cloud/kdtree.h"
#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/action_normalization.h"
#include "adpro/geometry/pose.h"
#include "adpro/status.h"

namespace adpro {

enum class ChamferVariant {
  kGripperToScene,  // (1/N) sum_i d(x_i, scene)^2: the scene holds much more than the gripper
  kSymmetric,       // plus (1/M) sum_j d(q_j, moved gripper)^2 over the scene
  kRobust,          // gripper -> scene with Geman-McClure mu d^2 / (mu + d^2) per point
};

struct ChamferOptions {
  ChamferVariant variant = ChamferVariant::kGripperToScene;
  double robust_mu_m2 = 1e-4;  // kRobust: (1 cm)^2, distances well beyond it stop pulling
};

struct ChamferValue {
  double loss = 0.0;                             // m^2
  Eigen::Matrix<double, 9, 1> gradient = Eigen::Matrix<double, 9, 1>::Zero();  // d loss / d action
};

class ChamferGuidance {
 public:
  ChamferGuidance(const PointCloud& gripper_world, const Pose& world_T_gripper_current, const PointCloud& scene_world,
                  const WorkspaceBounds& bounds, const ChamferOptions& options);
  ~ChamferGuidance();

  // Loss and gradient at a normalized action (9 floats: position in [-1, 1]^3, 6-D
  // rotation). kInvalidArgument when the 6-D part does not define a rotation. Safe to call
  // from several threads at once.
  StatusOr<ChamferValue> Evaluate(const float* action) const;

  // Tests: how many nearest points the whole scene's tree answered so far (0 while no
  // evaluation needed it, so the tree was not built).
  std::size_t whole_scene_queries() const;

 private:
  // The scene index nearest to each of `queries` (the same point as a search of the whole
  // scene, up to exact ties between two scene points: then either may come back, which of
  // them depending on where the crop lies).
  std::vector<std::uint32_t> NearestScenePoints(const std::vector<Eigen::Vector3f>& queries) const;
  const PointKdTree& WholeSceneTree() const;

  // The scene inside the first evaluation's moved gripper box widened by kCropMarginM: the
  // later evaluations move the gripper little (with INC the first is already near the
  // registered start; without it the crop answers less and the whole scene's tree more).
  struct Crop {
    Eigen::Vector3f lo, hi;
    std::vector<std::uint32_t> index;  // scene index of each crop point
    std::unique_ptr<PointKdTree> tree;
  };
  const Crop& CropAround(const std::vector<Eigen::Vector3f>& queries) const;

  PointCloud gripper_local_;
  PointCloud scene_;
  WorkspaceBounds bounds_;
  ChamferOptions options_;
  mutable std::once_flag crop_once_;
  mutable Crop crop_;
  mutable std::once_flag scene_tree_once_;
  mutable std::unique_ptr<PointKdTree> scene_tree_;  // built on first need
  mutable std::atomic<std::size_t> whole_scene_queries_{0};
};

// d L / d (a1, a2) of the Gram-Schmidt 6-D rotation, given G = d L / d R (3x3, entries
// d L / d R_kl) at the point a = (a1, a2). Exposed for the finite-difference test.
Eigen::Matrix<double, 6, 1> Rotation6dGradient(const Eigen::Matrix<double, 6, 1>& a, const Eigen::Matrix3d& dl_dr);

}  // namespace adpro
