#include "adpro/serving/model_registry.h"

#include <gtest/gtest.h>

namespace adpro {
namespace {

std::shared_ptr<const ServedModel> Fake(const std::string& name, std::uint64_t version) {
  auto model = std::make_shared<ServedModel>();
  model->name = name;
  model->version = version;
  return model;
}

TEST(ModelRegistryTest, ServesTheNewestSwapAndPinsLoadedVersions) {
  ModelRegistry registry({"m", 3});
  EXPECT_EQ(registry.Resolve("", 0).status().code(), StatusCode::kModelUnavailable);
  registry.Serve(Fake("m", 1));
  registry.Serve(Fake("m", 2));
  EXPECT_EQ((*registry.Resolve("", 0))->version, 2u);
  EXPECT_EQ((*registry.Resolve("m", 1))->version, 1u);
  const auto missing = registry.Resolve("m", 7);
  EXPECT_EQ(missing.status().code(), StatusCode::kModelUnavailable);
  EXPECT_NE(missing.status().message().find("loaded: 1, 2"), std::string::npos) << missing.status().message();
  ASSERT_TRUE(registry.Rollback("m").ok());
  EXPECT_EQ(registry.Serving("m")->version, 1u);
  EXPECT_EQ(registry.Rollback("m").code(), StatusCode::kNotFound);
}

TEST(ModelRegistryTest, KeepsABoundedNumberOfVersionsButNeverTheServingOrPrevious) {
  ModelRegistry registry({"m", 2});
  auto first = Fake("m", 1);
  registry.Serve(first);
  for (std::uint64_t v = 2; v <= 5; ++v) registry.Serve(Fake("m", v));
  const auto loaded = registry.Loaded();
  ASSERT_EQ(loaded.size(), 2u);
  EXPECT_EQ(loaded[0].version, 4u);
  EXPECT_EQ(loaded[1].version, 5u);
  EXPECT_TRUE(loaded[1].serving);
  EXPECT_EQ(first.use_count(), 1) << "an evicted version must be freed once nobody uses it";
}

}  // namespace
}  // namespace adpro
