#include "server_config.h"

#include "adpro/pipeline/policy_config.h"
#include "adpro/pipeline/policy_keys.h"
#include "adpro/usable_cpus.h"

#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace adpro::server {
namespace {

// The configuration README's main command starts the server with.
TEST(ServerConfigTest, TheShippedConfigParsesWithTheSelfFilterOn) {
  const auto c = ReadServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->policy.inc_self_filter.enabled);
  EXPECT_DOUBLE_EQ(c->policy.inc_self_filter.palm_underside_z_m, 0.03);
  EXPECT_DOUBLE_EQ(c->policy.inc_self_filter.margin_m, 0.0005);
  EXPECT_DOUBLE_EQ(c->policy.registration.features.normal_radius_m, 0.012);
  EXPECT_DOUBLE_EQ(c->policy.registration.features.feature_radius_m, 0.03);
  EXPECT_EQ(c->policy.inc_start_step, 3);
  EXPECT_EQ(c->policy.sampler.steps, 3);
  EXPECT_EQ(c->policy.registration.max_attempts, 3);
  EXPECT_EQ(c->policy.registration.refinement.max_points, 512u);
  EXPECT_EQ(c->policy.registration.num_points, 3072u);
  EXPECT_DOUBLE_EQ(c->policy.registration.retry_below_fitness, 0.7);
  EXPECT_TRUE(c->policy.Validate(100).ok());
}

// adpro-eval evaluates the policy the server serves: both read the same section with the
// same code, and get the same options.
TEST(ServerConfigTest, TheEvaluatorReadsTheSamePolicy) {
  const std::string path = std::string(ADPRO_DEPLOY_DIR) + "/server.yaml";
  const auto served = ReadServerConfig(path);
  const auto evaluated = ReadPolicyFromServerConfig(path);
  ASSERT_TRUE(served.ok() && evaluated.ok());
  EXPECT_EQ(DifferingPolicyKeys(served->policy, *evaluated), std::vector<std::string>{});
}

TEST(ServerConfigTest, EngineThreadsDefaultToTheUsableCpus) {
  const auto c = ReadServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(c.ok());
  const EngineOptions e = c->engine.Resolved();
  EXPECT_EQ(e.threads, UsableCpuCount());
  EXPECT_EQ(e.registration_workers, e.threads);
  EXPECT_EQ(e.step_threads, e.threads >= 2 ? 2 : 1);
  EXPECT_FALSE(e.wait_for_arrivals);  // a request alone starts without the batching delay
  const auto wait = ParseServerConfig("model:\n  repository: /tmp\nengine:\n  wait_for_arrivals: true\n", "/tmp");
  ASSERT_TRUE(wait.ok()) << wait.status().ToString();
  EXPECT_TRUE(wait->engine.wait_for_arrivals);
  const auto bad = ParseServerConfig("model:\n  repository: /tmp\nengine:\n  threads: -1\n", "/tmp");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("engine.threads"), std::string::npos) << bad.status().message();
}

TEST(ServerConfigTest, RegistrationAttemptsBeyondTheLimitNameTheFieldAndTheLimit) {
  std::ifstream in(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string shipped = "registration_max_attempts: 3";
  const auto at = text.find(shipped);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, shipped.size(), "registration_max_attempts: 40");
  const auto c = ParseServerConfig(text, ADPRO_DEPLOY_DIR);
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("max_attempts must be in [1, 16]"), std::string::npos) << c.status().message();
}

TEST(ServerConfigTest, AWrongTypeOrAnUnknownPolicyKeyNamesTheKey) {
  const auto wrong = ParseServerConfig("policy:\n  gripper_self_filter: maybe\n", "/tmp");
  ASSERT_FALSE(wrong.ok());
  EXPECT_NE(wrong.status().message().find("policy.gripper_self_filter"), std::string::npos)
      << wrong.status().message();
  const auto unknown = ParseServerConfig("policy:\n  margin_m: 0.001\n", "/tmp");
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("policy.margin_m: unknown key"), std::string::npos)
      << unknown.status().message();
}

TEST(ServerConfigTest, HeapArenasDefaultToGlibcsAndOutOfRangeNamesTheField) {
  const auto shipped = ReadServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(shipped.ok());
  EXPECT_EQ(shipped->heap_arenas, -1);
  const std::string base = "model:\n  repository: /models\n";
  EXPECT_EQ(ParseServerConfig(base, "/")->heap_arenas, -1);
  const auto per_core = ParseServerConfig(base + "heap_arenas: 0\n", "/");
  ASSERT_TRUE(per_core.ok()) << per_core.status().ToString();
  EXPECT_EQ(per_core->heap_arenas, 0);
  const auto bad = ParseServerConfig(base + "heap_arenas: -2\n", "/");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("heap_arenas: -2 is outside [-1, 1024]"), std::string::npos)
      << bad.status().message();
}

TEST(ServerConfigTest, MetricsAreOffByDefaultAndAPortOutOfRangeNamesTheField) {
  const auto shipped = ReadServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(shipped.ok());
  EXPECT_FALSE(shipped->metrics.enabled());
  EXPECT_EQ(shipped->metrics.address, "127.0.0.1");
  const std::string base = "model:\n  repository: /models\n";
  const auto on = ParseServerConfig(base + "metrics:\n  port: 9464\n  address: 0.0.0.0\n", "/");
  ASSERT_TRUE(on.ok()) << on.status().ToString();
  EXPECT_TRUE(on->metrics.enabled());
  EXPECT_EQ(on->metrics.port, 9464);
  EXPECT_EQ(on->metrics.address, "0.0.0.0");
  const auto bad = ParseServerConfig(base + "metrics:\n  port: 70000\n", "/");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("metrics.port: 70000 is outside [0, 65535]"), std::string::npos)
      << bad.status().message();
  const auto typo = ParseServerConfig(base + "metrics:\n  prot: 9464\n", "/");
  ASSERT_FALSE(typo.ok());
  EXPECT_NE(typo.status().message().find("metrics.prot"), std::string::npos) << typo.status().message();
}

}  // namespace
}  // namespace adpro::server
