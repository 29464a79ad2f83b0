#include "adpro/task/place_twin.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "adpro/random.h"
#include "adpro/task/shapes.h"

namespace adpro::task {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kObjectGap = 0.01;           // clearance between resting objects
constexpr double kFingerClearance = 0.001;    // fingers close to 1 mm of the object
constexpr double kReleaseOpening = 0.02;      // opening beyond the object's width to let go
constexpr double kGraspHeightFraction = 0.6;  // the fingers close at 60% of the height
constexpr int kMaxLayoutAttempts = 1000;

double Uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * UniformUnit(rng);
}

Eigen::Matrix3d Yaw(double angle) {
  return Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

PointCloud Transformed(const PointCloud& cloud, const Pose& pose) {
  const Eigen::Matrix3f r = pose.Rotation().cast<float>();
  const Eigen::Vector3f t = Eigen::Vector3d(pose.position).cast<float>();
  PointCloud out;
  out.points.reserve(cloud.size());
  for (const Eigen::Vector3f& p : cloud.points) out.points.push_back(r * p + t);
  return out;
}

void Append(const PointCloud& from, PointCloud* to) {
  to->points.insert(to->points.end(), from.points.begin(), from.points.end());
}

void AddNoise(double sigma, std::mt19937_64& rng, PointCloud* cloud) {
  if (sigma <= 0) return;
  for (Eigen::Vector3f& p : cloud->points) {
    for (int k = 0; k < 3; ++k) p[k] += static_cast<float>(sigma * StandardNormal(rng));
  }
}

// Half of the object's extent along the gripper's closing axis (y), given the grasp.
double HalfWidthInFingers(const Shape& shape, const Pose& gripper_T_object) {
  const Eigen::Vector3d lo = shape.BoundsMin();
  const Eigen::Vector3d hi = shape.BoundsMax();
  double half = 0;
  for (int corner = 0; corner < 8; ++corner) {
    const Eigen::Vector3d p((corner & 1) ? hi.x() : lo.x(), (corner & 2) ? hi.y() : lo.y(),
                            (corner & 4) ? hi.z() : lo.z());
    half = std::max(half, std::abs(gripper_T_object.Apply(p).y()));
  }
  return half;
}

// Fingers and palm in the gripper frame (origin between the fingertips' centers, z up
// towards the palm, fingers closing along y) for an inner opening of `width_m`.
std::vector<Box> GripperParts(double width_m) {
  Box left, right, palm;
  const double finger_half_thickness = 0.005;
  left.center_m = Vector3(0, width_m / 2 + finger_half_thickness, 0);
  left.half_extent_m = Vector3(0.01, finger_half_thickness, 0.03);
  right.center_m = Vector3(0, -(width_m / 2 + finger_half_thickness), 0);
  right.half_extent_m = left.half_extent_m;
  palm.center_m = Vector3(0, 0, 0.04);
  palm.half_extent_m = Vector3(0.015, width_m / 2 + 2 * finger_half_thickness, 0.01);
  return {left, right, palm};
}

struct Layout {
  std::vector<PlacedObject> objects;
  int target = 0;
  TwinSelector selector = TwinSelector::kOnly;
};

double HorizontalDistance(const Pose& pose) { return Eigen::Vector3d(pose.position).head<2>().norm(); }

// Picks the twin the selector names among the first two objects (the twins), or fails
// when the two are too close in that criterion to tell apart.
bool ChooseTwin(const Layout& layout, TwinSelector selector, double min_gap, int* target) {
  const Pose& a = layout.objects[0].world_T_object;
  const Pose& b = layout.objects[1].world_T_object;
  double key_a = 0, key_b = 0;
  bool pick_larger = false;
  switch (selector) {
    case TwinSelector::kLeft: key_a = a.position.y(); key_b = b.position.y(); pick_larger = true; break;
    case TwinSelector::kRight: key_a = a.position.y(); key_b = b.position.y(); break;
    case TwinSelector::kNearest: key_a = HorizontalDistance(a); key_b = HorizontalDistance(b); break;
    case TwinSelector::kFarthest:
      key_a = HorizontalDistance(a); key_b = HorizontalDistance(b); pick_larger = true; break;
    case TwinSelector::kOnly: *target = 0; return true;
  }
  if (std::abs(key_a - key_b) < min_gap) return false;
  *target = ((key_a > key_b) == pick_larger) ? 0 : 1;
  return true;
}

StatusOr<Layout> PlaceObjects(const PlaceTwinOptions& options, int held_shape,
                              std::mt19937_64& rng) {
  const auto& library = ShapeLibrary();
  const TableArea table = PlaceTwinTable();
  const int object_count =
      options.min_objects +
      static_cast<int>(UniformIndex(rng, static_cast<std::uint64_t>(options.max_objects - options.min_objects + 1)));
  // Shapes: the twins first, then distinct distractors of other shapes.
  std::vector<int> shapes(static_cast<std::size_t>(options.copies), held_shape);
  std::vector<int> others;
  for (int s = 0; s < static_cast<int>(library.size()); ++s) {
    if (s != held_shape) others.push_back(s);
  }
  for (std::size_t i = others.size(); i > 1; --i) {  // Fisher-Yates with the portable draw
    std::swap(others[i - 1], others[UniformIndex(rng, i)]);
  }
  for (int i = options.copies; i < object_count; ++i) {
    shapes.push_back(others[static_cast<std::size_t>(i - options.copies)]);
  }
  const TwinSelector selector =
      options.copies == 1 ? TwinSelector::kOnly
                          : static_cast<TwinSelector>(1 + UniformIndex(rng, 4));

  for (int attempt = 0; attempt < kMaxLayoutAttempts; ++attempt) {
    Layout layout;
    layout.selector = selector;
    bool placed_all = true;
    for (const int shape_index : shapes) {
      const double radius = library[static_cast<std::size_t>(shape_index)].FootprintRadius();
      bool placed = false;
      for (int tries = 0; tries < 100 && !placed; ++tries) {
        const Eigen::Vector3d position(Uniform(rng, table.min_x + radius, table.max_x - radius),
                                       Uniform(rng, table.min_y + radius, table.max_y - radius), 0);
        placed = std::all_of(layout.objects.begin(), layout.objects.end(), [&](const PlacedObject& o) {
          const double other = library[static_cast<std::size_t>(o.shape_index)].FootprintRadius();
          return (Eigen::Vector3d(o.world_T_object.position) - position).norm() > radius + other + kObjectGap;
        });
        if (placed) {
          PlacedObject object;
          object.shape_index = shape_index;
          object.world_T_object = Pose::FromRotationTranslation(Yaw(Uniform(rng, -kPi, kPi)), position);
          layout.objects.push_back(object);
        }
      }
      if (!placed) {
        placed_all = false;
        break;
      }
    }
    if (placed_all && ChooseTwin(layout, selector, options.min_selector_gap_m, &layout.target)) {
      return layout;
    }
  }
  return Status(StatusCode::kInternal, "place-twin: no layout found after " +
                                           std::to_string(kMaxLayoutAttempts) + " attempts");
}

}  // namespace

Status PlaceTwinOptions::Validate() const {
  if (copies != 1 && copies != 2) {
    return Status(StatusCode::kInvalidArgument, "copies must be 1 or 2, got " + std::to_string(copies));
  }
  const int library_size = static_cast<int>(ShapeLibrary().size());
  if (min_objects < copies || max_objects < min_objects || max_objects > library_size - 1 + copies) {
    return Status(StatusCode::kInvalidArgument,
                  "objects: need copies <= min_objects <= max_objects <= " +
                      std::to_string(library_size - 1 + copies));
  }
  const double values[] = {object_density_per_m2, table_density_per_m2, sensor_noise_m,
                           paraphrase_noise, grasp_yaw_jitter_rad, grasp_offset_jitter_m,
                           max_gripper_tilt_rad, min_selector_gap_m};
  for (const double v : values) {
    if (!std::isfinite(v) || v < 0) {
      return Status(StatusCode::kInvalidArgument, "place-twin options must be finite and >= 0");
    }
  }
  if (object_density_per_m2 <= 0) {
    return Status(StatusCode::kInvalidArgument, "object_density_per_m2 must be > 0");
  }
  return Status::Ok();
}

TableArea PlaceTwinTable() { return TableArea{}; }

WorkspaceBounds PlaceTwinWorkspace() {
  // Targets lie above the table area, up to the grasp height of the tallest object.
  WorkspaceBounds bounds;
  bounds.min_m = Vector3(0.25, -0.30, -0.05);
  bounds.max_m = Vector3(0.75, 0.30, 0.15);
  return bounds;
}

StatusOr<Episode> GeneratePlaceTwin(const PlaceTwinOptions& options, std::uint64_t seed) {
  if (Status s = options.Validate(); !s.ok()) return s;
  const auto& library = ShapeLibrary();
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(options.copies));

  Episode episode;
  episode.seed = seed;
  episode.copies = options.copies;
  episode.held_shape = static_cast<int>(UniformIndex(rng, library.size()));
  const Shape& held = library[static_cast<std::size_t>(episode.held_shape)];

  auto layout = PlaceObjects(options, episode.held_shape, rng);
  if (!layout.ok()) return layout.status();
  episode.objects = layout->objects;
  episode.target_object = layout->target;
  episode.selector = layout->selector;
  episode.instruction_text = InstructionText(
      held.name, episode.selector,
      static_cast<int>(UniformIndex(rng, static_cast<std::uint64_t>(InstructionTemplateCount(episode.selector)))));
  episode.instruction = ParaphraseEmbedding(episode.instruction_text, options.paraphrase_noise, rng);

  // The grasp: held upright, closing at 60% of its height, with some slack in yaw/offset.
  const double height = held.BoundsMax().z();
  const Eigen::Vector3d grasp_offset(
      Uniform(rng, -options.grasp_offset_jitter_m, options.grasp_offset_jitter_m), 0,
      -kGraspHeightFraction * height +
          Uniform(rng, -options.grasp_offset_jitter_m, options.grasp_offset_jitter_m));
  episode.gripper_T_object = Pose::FromRotationTranslation(
      Yaw(Uniform(rng, -options.grasp_yaw_jitter_rad, options.grasp_yaw_jitter_rad)), grasp_offset);
  const double half_width = HalfWidthInFingers(held, episode.gripper_T_object);
  episode.gripper_width_current_m = 2 * (half_width + kFingerClearance);
  episode.gripper_width_target_m = 2 * half_width + kReleaseOpening;

  // Current gripper pose: above the table, any yaw, tilted a little.
  const Eigen::Vector3d position(Uniform(rng, 0.35, 0.65), Uniform(rng, -0.20, 0.20),
                                 Uniform(rng, 0.20, 0.32));
  const double tilt_direction = Uniform(rng, -kPi, kPi);
  const Eigen::Matrix3d tilt =
      Eigen::AngleAxisd(Uniform(rng, 0, options.max_gripper_tilt_rad),
                        Eigen::Vector3d(std::cos(tilt_direction), std::sin(tilt_direction), 0))
          .toRotationMatrix();
  episode.world_T_gripper_current =
      Pose::FromRotationTranslation(tilt * Yaw(Uniform(rng, -kPi, kPi)), position);

  const PlacedObject& twin = episode.objects[static_cast<std::size_t>(episode.target_object)];
  episode.world_T_gripper_target = twin.world_T_object * episode.gripper_T_object.Inverse();

  // Scene cloud: table (minus what objects cover) and the objects' visible surfaces.
  const TableArea table = PlaceTwinTable();
  const double table_area = (table.max_x - table.min_x) * (table.max_y - table.min_y);
  const auto table_points = static_cast<std::size_t>(table_area * options.table_density_per_m2);
  for (std::size_t i = 0; i < table_points; ++i) {
    const Eigen::Vector3d p(Uniform(rng, table.min_x, table.max_x), Uniform(rng, table.min_y, table.max_y), 0);
    const bool covered = std::any_of(episode.objects.begin(), episode.objects.end(), [&](const PlacedObject& o) {
      const Eigen::Vector3d local = o.world_T_object.Inverse().Apply(p + Eigen::Vector3d(0, 0, 1e-3));
      return library[static_cast<std::size_t>(o.shape_index)].Contains(local);
    });
    if (!covered) episode.scene.points.push_back(p.cast<float>());
  }
  for (const PlacedObject& o : episode.objects) {
    const PointCloud surface = SampleSurface(library[static_cast<std::size_t>(o.shape_index)],
                                             options.object_density_per_m2, /*skip_base=*/true, rng);
    Append(Transformed(surface, o.world_T_object), &episode.scene);
  }
  AddNoise(options.sensor_noise_m, rng, &episode.scene);

  // Gripper cloud: fingers, palm and the held object, moved to the current pose.
  PointCloud in_gripper;
  for (const Box& part : GripperParts(episode.gripper_width_current_m)) {
    Append(SampleBoxSurface(part, options.object_density_per_m2, rng), &in_gripper);
  }
  Append(Transformed(SampleSurface(held, options.object_density_per_m2, /*skip_base=*/false, rng),
                     episode.gripper_T_object),
         &in_gripper);
  episode.gripper = Transformed(in_gripper, episode.world_T_gripper_current);
  AddNoise(options.sensor_noise_m, rng, &episode.gripper);
  return episode;
}

SeedRange SplitSeeds(Split split) {
  switch (split) {
    case Split::kTrain: return {0, 1'000'000};
    case Split::kValidation: return {1'000'000, 1'100'000};
    case Split::kTest: break;
  }
  return {2'000'000, 2'100'000};
}

StatusOr<Split> ParseSplit(const std::string& name) {
  if (name == "train") return Split::kTrain;
  if (name == "validation") return Split::kValidation;
  if (name == "test") return Split::kTest;
  return Status(StatusCode::kInvalidArgument,
                "split must be train, validation or test, got '" + name + "'");
}

const char* SplitName(Split split) {
  switch (split) {
    case Split::kTrain: return "train";
    case Split::kValidation: return "validation";
    case Split::kTest: break;
  }
  return "test";
}

PointCloud HeldObjectAt(const Episode& episode, const Pose& world_T_gripper, std::uint64_t sample_seed) {
  std::mt19937_64 rng(sample_seed);
  const Shape& shape = ShapeLibrary()[static_cast<std::size_t>(episode.held_shape)];
  const PointCloud surface = SampleSurface(shape, 35000, /*skip_base=*/false, rng);
  return Transformed(surface, world_T_gripper * episode.gripper_T_object);
}

PointCloud TargetTwin(const Episode& episode, std::uint64_t sample_seed) {
  std::mt19937_64 rng(sample_seed);
  const PlacedObject& twin = episode.objects[static_cast<std::size_t>(episode.target_object)];
  const Shape& shape = ShapeLibrary()[static_cast<std::size_t>(twin.shape_index)];
  return Transformed(SampleSurface(shape, 35000, /*skip_base=*/false, rng), twin.world_T_object);
}

double ChamferRms(const PointCloud& a, const PointCloud& b) {
  if (a.empty() || b.empty()) return std::numeric_limits<double>::infinity();
  const auto mean_nearest = [](const PointCloud& from, const PointCloud& to) {
    double sum = 0;
    for (const Eigen::Vector3f& p : from.points) {
      float best = std::numeric_limits<float>::max();
      for (const Eigen::Vector3f& q : to.points) best = std::min(best, (p - q).squaredNorm());
      sum += best;
    }
    return sum / static_cast<double>(from.size());
  };
  return std::sqrt(0.5 * (mean_nearest(a, b) + mean_nearest(b, a)));
}

PlacementResult EvaluatePlacement(const Episode& episode, const Pose& world_T_gripper,
                                  const PlacementCriteria& criteria) {
  const PoseError error = PoseDistance(episode.world_T_gripper_target, world_T_gripper);
  PlacementResult result;
  result.position_error_m = error.translation_m;
  result.rotation_error_rad = error.rotation_rad;
  result.success = error.translation_m < criteria.max_position_error_m &&
                   error.rotation_rad < criteria.max_rotation_error_rad;
  return result;
}

}  // namespace adpro::task
