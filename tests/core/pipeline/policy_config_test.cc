#include "adpro/pipeline/policy_config.h"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

namespace adpro {
namespace {

TEST(PolicyConfigTest, ReadsTheServersDefaultPolicy) {
  const auto p = ReadPolicyFromServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->inc_start_step, 3);
  EXPECT_EQ(p->sampler.steps, 3);
  EXPECT_TRUE(p->inc_self_filter.enabled);
  EXPECT_DOUBLE_EQ(p->registration.features.normal_radius_m, 0.012);
  EXPECT_DOUBLE_EQ(p->registration.features.feature_radius_m, 0.03);
  EXPECT_EQ(p->registration.max_attempts, 3);
  EXPECT_TRUE(p->registration.retry_when_fgr_fails);
  EXPECT_TRUE(p->Validate(100).ok());
}

TEST(PolicyConfigTest, AbsentKeysKeepTheirValueAndUnknownOnesAreRefused) {
  PolicyOptions p;
  p.guidance_points = 77;
  ASSERT_TRUE(ReadPolicySection(YAML::Load("steps: 5\nregistration_voxel_m: 0.004\n"), &p).ok());
  EXPECT_EQ(p.sampler.steps, 5);
  EXPECT_DOUBLE_EQ(p.registration.voxel_size_m, 0.004);
  EXPECT_EQ(p.guidance_points, 77u);
  ASSERT_TRUE(ReadPolicySection(YAML::Load("registration_refine_points: 512\nregistration_refine_iterations: 6\n"
                                           "registration_screen_points: 256\nregistration_screen_iterations: 4\n"
                                           "registration_retry_when_fgr_fails: false\n"),
                                &p)
                  .ok());
  EXPECT_EQ(p.registration.refinement.max_points, 512u);
  EXPECT_EQ(p.registration.refinement.outer_iterations, 6);
  EXPECT_EQ(p.registration.screen_points, 256u);
  EXPECT_EQ(p.registration.screen_outer_iterations, 4);
  EXPECT_FALSE(p.registration.retry_when_fgr_fails);
  const Status unknown = ReadPolicySection(YAML::Load("guidance_pionts: 3\n"), &p);
  EXPECT_EQ(unknown.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(unknown.message().find("policy.guidance_pionts: unknown key"), std::string::npos) << unknown.message();
  const Status wrong = ReadPolicySection(YAML::Load("gripper_self_filter: maybe\n"), &p);
  EXPECT_NE(wrong.message().find("policy.gripper_self_filter"), std::string::npos) << wrong.message();
}

TEST(PolicyConfigTest, FileErrorsNameTheFile) {
  EXPECT_EQ(ReadPolicyFromServerConfig("/nonexistent/server.yaml").status().code(), StatusCode::kNotFound);
  const std::string path = (std::filesystem::temp_directory_path() / "adpro_policy_config_test.yaml").string();
  std::ofstream(path) << "policy: [unclosed\n";
  const auto bad = ReadPolicyFromServerConfig(path);
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find(path), std::string::npos) << bad.status().message();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace adpro
