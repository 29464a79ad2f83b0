#include "adpro/task/place_twin.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

#include "adpro/task/shapes.h"

namespace adpro::task {
namespace {

TEST(ShapeLibraryTest, HoldsAtLeastSixObjectsOfFiveToTwelveCentimeters) {
  const auto& library = ShapeLibrary();
  ASSERT_GE(library.size(), 6u);
  std::set<std::string> names;
  for (const Shape& shape : library) {
    names.insert(shape.name);
    const Eigen::Vector3d extent = shape.BoundsMax() - shape.BoundsMin();
    EXPECT_GE(extent.maxCoeff(), 0.05) << shape.name;
    EXPECT_LE(extent.maxCoeff(), 0.12) << shape.name;
    EXPECT_NEAR(shape.BoundsMin().z(), 0.0, 1e-12) << shape.name << " must rest on z = 0";
  }
  EXPECT_EQ(names.size(), library.size());
}

TEST(ShapeLibraryTest, NoShapeLooksTheSameAfterATurnAboutTheVerticalAxis) {
  // Asymmetric under yaw: turning a shape's surface by 90 or 180 degrees moves it away from
  // itself by much more than the sampling spacing.
  for (const Shape& shape : ShapeLibrary()) {
    std::mt19937_64 rng(3);
    const PointCloud surface = SampleSurface(shape, 20000, false, rng);
    for (const double angle : {M_PI / 2, M_PI}) {
      const Pose turn = Pose::FromRotationTranslation(
          Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix(), Eigen::Vector3d::Zero());
      PointCloud turned;
      for (const auto& p : surface.points) turned.points.push_back(turn.Apply(p.cast<double>()).cast<float>());
      EXPECT_GT(ChamferRms(surface, turned), 0.004) << shape.name << " turned by " << angle;
    }
  }
}

TEST(ShapeLibraryTest, SurfaceSamplesLieOnTheSurface) {
  for (const Shape& shape : ShapeLibrary()) {
    std::mt19937_64 rng(1);
    const PointCloud surface = SampleSurface(shape, 20000, true, rng);
    ASSERT_GT(surface.size(), 100u) << shape.name;
    for (const auto& p : surface.points) {
      ASSERT_FALSE(shape.Contains(p.cast<double>(), 1e-3)) << shape.name << " has an interior sample";
      ASSERT_GT(p.z(), -1e-9);
    }
  }
}

TEST(PlaceTwinTest, SameSeedGivesTheSameEpisode) {
  PlaceTwinOptions options;
  auto a = GeneratePlaceTwin(options, 42);
  auto b = GeneratePlaceTwin(options, 42);
  auto c = GeneratePlaceTwin(options, 43);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->scene.points, b->scene.points);
  EXPECT_EQ(a->gripper.points, b->gripper.points);
  EXPECT_EQ(a->instruction, b->instruction);
  EXPECT_EQ(a->world_T_gripper_target.Matrix(), b->world_T_gripper_target.Matrix());
  EXPECT_NE(a->scene.points, c->scene.points);
}

TEST(PlaceTwinTest, GroundTruthLaysTheHeldObjectOntoTheTwin) {
  for (const int copies : {1, 2}) {
    PlaceTwinOptions options;
    options.copies = copies;
    for (std::uint64_t seed = 0; seed < 20; ++seed) {
      auto episode = GeneratePlaceTwin(options, seed);
      ASSERT_TRUE(episode.ok()) << episode.status().ToString();
      const PointCloud twin = TargetTwin(*episode);
      const double placed = ChamferRms(HeldObjectAt(*episode, episode->world_T_gripper_target), twin);
      // Two independent samplings of the same surface at 35000 points/m^2: a few mm.
      EXPECT_LT(placed, 0.003) << "seed " << seed;
      Pose off = episode->world_T_gripper_target;
      off.position.x() += 0.01;
      EXPECT_GT(ChamferRms(HeldObjectAt(*episode, off), twin), placed + 0.002);
      EXPECT_GT(ChamferRms(HeldObjectAt(*episode, episode->world_T_gripper_current), twin), 0.05);
      EXPECT_TRUE(EvaluatePlacement(*episode, episode->world_T_gripper_target).success);
    }
  }
}

TEST(PlaceTwinTest, EpisodesHaveTheDocumentedContents) {
  PlaceTwinOptions options;
  options.copies = 2;
  const auto& library = ShapeLibrary();
  for (std::uint64_t seed = 100; seed < 130; ++seed) {
    auto e = GeneratePlaceTwin(options, seed);
    ASSERT_TRUE(e.ok());
    ASSERT_GE(e->objects.size(), 3u);
    ASSERT_LE(e->objects.size(), 5u);
    int twins = 0;
    for (const auto& o : e->objects) twins += o.shape_index == e->held_shape;
    EXPECT_EQ(twins, 2);
    EXPECT_EQ(e->objects[static_cast<std::size_t>(e->target_object)].shape_index, e->held_shape);
    EXPECT_NE(e->instruction_text.find(library[static_cast<std::size_t>(e->held_shape)].name), std::string::npos);
    double norm = 0;
    for (const float v : e->instruction) norm += v * v;
    EXPECT_NEAR(norm, 1.0, 1e-5);
    EXPECT_EQ(e->instruction.size(), static_cast<std::size_t>(kInstructionDim));
    // The selector picks the right twin.
    const auto& target = e->objects[static_cast<std::size_t>(e->target_object)].world_T_object.position;
    const auto& other = e->objects[static_cast<std::size_t>(1 - e->target_object)].world_T_object.position;
    switch (e->selector) {
      case TwinSelector::kLeft: EXPECT_GT(target.y(), other.y() + 0.079); break;
      case TwinSelector::kRight: EXPECT_LT(target.y(), other.y() - 0.079); break;
      case TwinSelector::kNearest: EXPECT_LT(target.head<2>().norm(), other.head<2>().norm() - 0.079); break;
      case TwinSelector::kFarthest: EXPECT_GT(target.head<2>().norm(), other.head<2>().norm() + 0.079); break;
      case TwinSelector::kOnly: ADD_FAILURE() << "copies = 2 needs a selector";
    }
    // Targets are inside the model's workspace.
    const WorkspaceBounds bounds = PlaceTwinWorkspace();
    for (int k = 0; k < 3; ++k) {
      EXPECT_GT(e->world_T_gripper_target.position[k], bounds.min_m[k]);
      EXPECT_LT(e->world_T_gripper_target.position[k], bounds.max_m[k]);
    }
    EXPECT_GT(e->scene.size(), 1024u);
    EXPECT_GT(e->gripper.size(), 256u);
  }
}

TEST(PlaceTwinTest, SameInstructionPhraseSameDirectionParaphrasesDiffer) {
  std::mt19937_64 rng(5);
  const auto a = ParaphraseEmbedding("put the mug on the other mug", 0.1, rng);
  const auto b = ParaphraseEmbedding("put the mug on the other mug", 0.1, rng);
  const auto c = PhraseEmbedding("put the post on the other post");
  double ab = 0, ac = 0;
  for (int i = 0; i < kInstructionDim; ++i) {
    ab += a[static_cast<std::size_t>(i)] * b[static_cast<std::size_t>(i)];
    ac += a[static_cast<std::size_t>(i)] * c[static_cast<std::size_t>(i)];
  }
  EXPECT_GT(ab, 0.97);
  EXPECT_LT(ab, 0.9999);
  EXPECT_LT(std::abs(ac), 0.2);
}

TEST(PlaceTwinTest, SplitsNeverOverlapAndOptionsAreChecked) {
  const SeedRange train = SplitSeeds(Split::kTrain);
  const SeedRange validation = SplitSeeds(Split::kValidation);
  const SeedRange test = SplitSeeds(Split::kTest);
  EXPECT_LE(train.end, validation.begin);
  EXPECT_LE(validation.end, test.begin);
  EXPECT_EQ(*ParseSplit("test"), Split::kTest);
  EXPECT_FALSE(ParseSplit("dev").ok());
  PlaceTwinOptions options;
  options.copies = 3;
  EXPECT_NE(GeneratePlaceTwin(options, 1).status().message().find("copies"), std::string::npos);
  options = PlaceTwinOptions{};
  options.sensor_noise_m = -1;
  EXPECT_FALSE(GeneratePlaceTwin(options, 1).ok());
}

}  // namespace
}  // namespace adpro::task
