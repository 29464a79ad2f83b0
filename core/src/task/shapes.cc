#include "adpro/task/shapes.h"

#include <algorithm>
#include <cmath>

#include "adpro/random.h"

namespace adpro::task {
namespace {

constexpr double kPi = 3.14159265358979323846;

Box MakeBox(double cx, double cy, double cz, double sx, double sy, double sz) {
  // Arguments are the center and the full size in meters; stored as half extents.
  Box box;
  box.center_m = Vector3(cx, cy, cz);
  box.half_extent_m = Vector3(sx / 2, sy / 2, sz / 2);
  return box;
}

// A box standing on the plane z = base: center and full size.
Box StandingBox(double cx, double cy, double base, double sx, double sy, double sz) {
  return MakeBox(cx, cy, base + sz / 2, sx, sy, sz);
}

Cylinder MakeCylinder(double cx, double cy, double base, double radius, double height) {
  Cylinder cylinder;
  cylinder.base_center_m = Vector3(cx, cy, base);
  cylinder.radius_m = radius;
  cylinder.height_m = height;
  return cylinder;
}

bool BoxContains(const Box& box, const Eigen::Vector3d& p, double margin) {
  const Eigen::Vector3d d = (p - Eigen::Vector3d(box.center_m)).cwiseAbs();
  return (d.array() < Eigen::Array3d(box.half_extent_m) - margin).all();
}

bool CylinderContains(const Cylinder& c, const Eigen::Vector3d& p, double margin) {
  const Eigen::Vector3d d = p - Eigen::Vector3d(c.base_center_m);
  return d.z() > margin && d.z() < c.height_m - margin &&
         d.head<2>().norm() < c.radius_m - margin;
}

// Stochastic rounding keeps the expected count exact for small faces.
std::size_t PointCount(double area, double density, std::mt19937_64& rng) {
  const double expected = area * density;
  const double whole = std::floor(expected);
  return static_cast<std::size_t>(whole) + (UniformUnit(rng) < expected - whole ? 1 : 0);
}

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * UniformUnit(rng);
}

// Samples of one primitive's surface; `keep` decides per point (base and union culling).
template <typename Keep>
void SampleBox(const Box& box, double density, std::mt19937_64& rng, const Keep& keep,
               PointCloud* out) {
  const Eigen::Vector3d c = box.center_m;
  const Eigen::Vector3d h = box.half_extent_m;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3;
    const int v = (axis + 2) % 3;
    const double area = 4.0 * h[u] * h[v];
    for (const double side : {-1.0, 1.0}) {
      const std::size_t n = PointCount(area, density, rng);
      for (std::size_t i = 0; i < n; ++i) {
        Eigen::Vector3d p = c;
        p[axis] += side * h[axis];
        p[u] += Uniform(rng, -h[u], h[u]);
        p[v] += Uniform(rng, -h[v], h[v]);
        if (keep(p, axis, side)) out->points.push_back(p.cast<float>());
      }
    }
  }
}

template <typename Keep>
void SampleCylinder(const Cylinder& cylinder, double density, std::mt19937_64& rng,
                    const Keep& keep, PointCloud* out) {
  const Eigen::Vector3d base = cylinder.base_center_m;
  const double r = cylinder.radius_m;
  const std::size_t side_count = PointCount(2 * kPi * r * cylinder.height_m, density, rng);
  for (std::size_t i = 0; i < side_count; ++i) {
    const double angle = Uniform(rng, 0, 2 * kPi);
    const Eigen::Vector3d p =
        base + Eigen::Vector3d(r * std::cos(angle), r * std::sin(angle),
                               Uniform(rng, 0, cylinder.height_m));
    if (keep(p, -1, 0.0)) out->points.push_back(p.cast<float>());
  }
  for (const double side : {-1.0, 1.0}) {
    const std::size_t n = PointCount(kPi * r * r, density, rng);
    for (std::size_t i = 0; i < n; ++i) {
      const double radius = r * std::sqrt(UniformUnit(rng));  // uniform over the disk
      const double angle = Uniform(rng, 0, 2 * kPi);
      const Eigen::Vector3d p =
          base + Eigen::Vector3d(radius * std::cos(angle), radius * std::sin(angle),
                                 side > 0 ? cylinder.height_m : 0.0);
      if (keep(p, 2, side)) out->points.push_back(p.cast<float>());
    }
  }
}

std::vector<Shape> BuildLibrary() {
  std::vector<Shape> library;
  {  // A bar with an upright block at one end.
    Shape s{"L-block", {StandingBox(0, 0, 0, 0.10, 0.04, 0.03),
                        StandingBox(0.035, 0, 0.03, 0.03, 0.04, 0.05)}, {}};
    library.push_back(s);
  }
  {  // Three steps of rising height.
    Shape s{"stairs", {StandingBox(-0.03, 0, 0, 0.03, 0.05, 0.02),
                       StandingBox(0.0, 0, 0, 0.03, 0.05, 0.04),
                       StandingBox(0.03, 0, 0, 0.03, 0.05, 0.06)}, {}};
    library.push_back(s);
  }
  {  // A cylinder with a handle.
    Shape s{"mug", {StandingBox(0.043, 0, 0.025, 0.016, 0.012, 0.05)},
            {MakeCylinder(0, 0, 0, 0.035, 0.09)}};
    library.push_back(s);
  }
  {  // A seat with a back and one arm.
    Shape s{"chair", {StandingBox(0, 0, 0, 0.08, 0.08, 0.02),
                      StandingBox(-0.0325, 0, 0.02, 0.015, 0.08, 0.06),
                      StandingBox(0.0075, -0.0325, 0.02, 0.065, 0.015, 0.025)}, {}};
    library.push_back(s);
  }
  {  // A block with a smaller block on one corner.
    Shape s{"tower", {StandingBox(0, 0, 0, 0.06, 0.06, 0.04),
                      StandingBox(0.015, 0.015, 0.04, 0.03, 0.03, 0.05)}, {}};
    library.push_back(s);
  }
  {  // A slab on a square leg and a round leg of the same height.
    Shape s{"bridge", {StandingBox(0, 0, 0.04, 0.11, 0.05, 0.015),
                       StandingBox(-0.045, 0, 0, 0.02, 0.05, 0.04)},
            {MakeCylinder(0.04, 0, 0, 0.012, 0.04)}};
    library.push_back(s);
  }
  {  // A tall post with a low block beside it.
    Shape s{"post", {StandingBox(0.04, 0, 0, 0.04, 0.04, 0.03)},
            {MakeCylinder(-0.005, 0, 0, 0.025, 0.10)}};
    library.push_back(s);
  }
  return library;
}

}  // namespace

Eigen::Vector3d Shape::BoundsMin() const {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9);
  for (const Box& b : boxes) {
    lo = lo.cwiseMin(Eigen::Vector3d(b.center_m - b.half_extent_m));
  }
  for (const Cylinder& c : cylinders) {
    lo = lo.cwiseMin(Eigen::Vector3d(c.base_center_m) -
                     Eigen::Vector3d(c.radius_m, c.radius_m, 0));
  }
  return lo;
}

Eigen::Vector3d Shape::BoundsMax() const {
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-1e9);
  for (const Box& b : boxes) {
    hi = hi.cwiseMax(Eigen::Vector3d(b.center_m + b.half_extent_m));
  }
  for (const Cylinder& c : cylinders) {
    hi = hi.cwiseMax(Eigen::Vector3d(c.base_center_m) +
                     Eigen::Vector3d(c.radius_m, c.radius_m, c.height_m));
  }
  return hi;
}

double Shape::FootprintRadius() const {
  double radius = 0;
  for (const Box& b : boxes) {
    const Eigen::Vector2d c = Eigen::Vector3d(b.center_m).head<2>();
    const Eigen::Vector2d h = Eigen::Vector3d(b.half_extent_m).head<2>();
    radius = std::max(radius, (c.cwiseAbs() + h).norm());
  }
  for (const Cylinder& c : cylinders) {
    radius = std::max(radius, Eigen::Vector3d(c.base_center_m).head<2>().norm() + c.radius_m);
  }
  return radius;
}

bool Shape::Contains(const Eigen::Vector3d& point, double margin_m) const {
  return std::any_of(boxes.begin(), boxes.end(),
                     [&](const Box& b) { return BoxContains(b, point, margin_m); }) ||
         std::any_of(cylinders.begin(), cylinders.end(),
                     [&](const Cylinder& c) { return CylinderContains(c, point, margin_m); });
}

const std::vector<Shape>& ShapeLibrary() {
  static const std::vector<Shape> library = BuildLibrary();
  return library;
}

PointCloud SampleSurface(const Shape& shape, double density_per_m2, bool skip_base,
                         std::mt19937_64& rng) {
  // A surface point of one primitive is kept unless another primitive swallows it (the
  // shared faces of touching primitives are inside neither, so a tiny margin drops them
  // only where they are really interior) or it lies on the base.
  constexpr double kInteriorMargin = 1e-4;
  const auto keep = [&](const Eigen::Vector3d& p, int axis, double side) {
    if (skip_base && axis == 2 && side < 0 && std::abs(p.z()) < 1e-9) return false;
    // Nudge along the outward normal: a point on a face shared with a neighbour is inside
    // the neighbour after the nudge and is dropped.
    Eigen::Vector3d probe = p;
    if (axis >= 0) probe[axis] += side * 2 * kInteriorMargin;
    return !shape.Contains(probe, kInteriorMargin / 2);
  };
  PointCloud cloud;
  for (const Box& box : shape.boxes) SampleBox(box, density_per_m2, rng, keep, &cloud);
  for (const Cylinder& c : shape.cylinders) {
    // Cylinder sides: probe outward radially.
    const auto keep_cylinder = [&](const Eigen::Vector3d& p, int axis, double side) {
      if (axis >= 0) return keep(p, axis, side);
      Eigen::Vector3d radial = p - Eigen::Vector3d(c.base_center_m);
      radial.z() = 0;
      const Eigen::Vector3d probe = p + radial.normalized() * 2 * kInteriorMargin;
      return !shape.Contains(probe, kInteriorMargin / 2);
    };
    SampleCylinder(c, density_per_m2, rng, keep_cylinder, &cloud);
  }
  return cloud;
}

PointCloud SampleBoxSurface(const Box& box, double density_per_m2, std::mt19937_64& rng) {
  PointCloud cloud;
  SampleBox(box, density_per_m2, rng, [](const Eigen::Vector3d&, int, double) { return true; },
            &cloud);
  return cloud;
}

}  // namespace adpro::task
