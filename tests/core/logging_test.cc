#include "adpro/logging.h"

#include <gtest/gtest.h>
#include <spdlog/spdlog.h>

namespace adpro {
namespace {

TEST(LoggingTest, SetsKnownLevelsAndRejectsUnknownOnes) {
  ASSERT_TRUE(SetLogLevel("debug").ok());
  EXPECT_EQ(spdlog::get_level(), spdlog::level::debug);
  ASSERT_TRUE(SetLogLevel("off").ok());
  EXPECT_EQ(spdlog::get_level(), spdlog::level::off);
  const Status bad = SetLogLevel("verbose");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("trace|debug"), std::string::npos);
  EXPECT_EQ(spdlog::get_level(), spdlog::level::off);  // unchanged
}

TEST(StatusTest, CarriesCodeAndMessage) {
  const Status s = InvalidArgument("scene_cloud: too big");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.ToString(), "invalid_argument: scene_cloud: too big");
  StatusOr<int> v = 3;
  ASSERT_TRUE(v.ok());
  EXPECT_EQ(*v, 3);
  StatusOr<int> e = NotFound("x");
  EXPECT_EQ(e.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace adpro
