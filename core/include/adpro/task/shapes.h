// The object library of the place-twin task (DESIGN.md §6): rigid shapes built as unions of
// boxes and upright cylinders, 5-12 cm across, none of them symmetric under a rotation
// about the vertical axis (so a twin's yaw is well defined).
//
// Object frame: z up, the shape rests on the plane z = 0, its footprint centered near the
// origin. Grasps close along the object's y axis.
#pragma once
#include <random>
#include <string>
#include <vector>
#include <Eigen/Core>
#include "adpro/cloud/point_cloud.h"
#include "adpro/geometry/pose.h"

namespace adpro::task {

struct Box {
  Vector3 center_m = Vector3::Zero();
  Vector3 half_extent_m = Vector3::Constant(0.01);
};

// Axis along z, from base_center_m.z() to base_center_m.z() + height_m.
struct Cylinder {
  Vector3 base_center_m = Vector3::Zero();
  double radius_m = 0.01;
  double height_m = 0.01;
};

struct Shape {
  std::string name;  // one word or hyphenated, used in instructions ("mug", "L-block")
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;

  // Half extent of the axis-aligned bounding box and its center (object frame).
  Eigen::Vector3d BoundsMin() const;
  Eigen::Vector3d BoundsMax() const;
  // Radius of the smallest origin-centered circle that holds the footprint: the clearance
  // a resting object needs from its neighbours.
  double FootprintRadius() const;
  // True when the point lies inside some primitive by more than `margin_m`.
  bool Contains(const Eigen::Vector3d& point, double margin_m = 0.0) const;
};

// The fixed library, in a fixed order (indices are part of the task's definition).
const std::vector<Shape>& ShapeLibrary();

// Points on the shape's outer surface, about `density_per_m2` per square meter, in object
// coordinates and without noise. Faces lying on z = 0 are skipped when `skip_base` (they
// rest on the table and no sensor sees them); points inside another primitive are dropped.
PointCloud SampleSurface(const Shape& shape, double density_per_m2, bool skip_base,
                         std::mt19937_64& rng);

// Same for a single box (used for the gripper's fingers and palm).
PointCloud SampleBoxSurface(const Box& box, double density_per_m2, std::mt19937_64& rng);

}  // namespace adpro::task
