// One tuned policy: what deploy/server.yaml serves, core's PolicyOptions defaults and
// adpro-eval's "adp3" agree key by key, and the ablations differ only in what they ablate.
#include "eval/configuration.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "adpro/pipeline/policy_config.h"
#include "adpro/pipeline/policy_keys.h"

namespace adpro::eval {
namespace {

using Keys = std::vector<std::string>;

PolicyOptions Shipped() {
  auto p = ReadPolicyFromServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? *p : PolicyOptions{};
}

TEST(EvalConfigurationTest, TheShippedPolicyCoresDefaultsAndAdp3AreOnePolicy) {
  const PolicyOptions shipped = Shipped();
  EXPECT_EQ(DifferingPolicyKeys(shipped, PolicyOptions{}), Keys{});
  const auto adp3 = ParseConfiguration("adp3", shipped);
  ASSERT_TRUE(adp3.ok()) << adp3.status().ToString();
  EXPECT_EQ(DifferingPolicyKeys(adp3->options, shipped), Keys{});
  EXPECT_FALSE(adp3->registration_only);
  const auto from_defaults = ParseConfiguration("adp3", PolicyOptions{});
  ASSERT_TRUE(from_defaults.ok());
  EXPECT_EQ(DifferingPolicyKeys(from_defaults->options, shipped), Keys{});
}

// The comparison sees every key: a change to any one of them is reported by its name.
TEST(EvalConfigurationTest, EveryKeyThatDiffersIsNamed) {
  const PolicyOptions base;
  std::vector<std::string> keys;
  VisitPolicyKeys([&keys](const char* key, const auto&) { keys.push_back(key); }, base);
  ASSERT_EQ(keys.size(), 41u);
  PolicyOptions other = base;
  other.registration.screen_outer_iterations += 1;
  other.inc_self_filter.enabled = !other.inc_self_filter.enabled;
  other.twin_choice.turn_disagreement_deg += 1;
  other.inc_probe_start.min_fitness += 0.1;
  other.inc_probe_start.search_crop_refine_min_fitness = 0.0;
  other.inc_probe_start.draws = 1;
  EXPECT_EQ(DifferingPolicyKeys(base, other),
            (Keys{"registration_screen_iterations", "gripper_self_filter", "twin_choice_turn_disagreement_deg",
                  "probe_start_min_fitness", "probe_start_draws", "probe_start_search_crop_refine_min_fitness"}));
}

TEST(EvalConfigurationTest, AnAblationChangesOnlyWhatItsNameSays) {
  const PolicyOptions shipped = Shipped();
  const auto noinc = ParseConfiguration("adp3-noinc", shipped);
  const auto nosgc = ParseConfiguration("adp3-nosgc:step_size=30", shipped);
  const auto noog = ParseConfiguration("adp3-noog:inc_start=20", shipped);
  const auto ddpm = ParseConfiguration("ddpm100", shipped);
  ASSERT_TRUE(noinc.ok() && nosgc.ok() && noog.ok() && ddpm.ok());
  EXPECT_EQ(DifferingPolicyKeys(noinc->options, shipped), (Keys{"use_inc"}));
  EXPECT_EQ(DifferingPolicyKeys(nosgc->options, shipped), (Keys{"use_sgc", "step_size"}));
  EXPECT_EQ(DifferingPolicyKeys(noog->options, shipped), (Keys{"inc_start_step", "use_og"}));
  EXPECT_EQ(DifferingPolicyKeys(ddpm->options, shipped), (Keys{"steps", "use_inc", "use_og", "use_sgc"}));
}

TEST(EvalConfigurationTest, ABadNameIsRefusedNamingIt) {
  const PolicyOptions base;
  for (const char* bad : {"adp", "adp99999999999999", "adp10x", "foo10", "ddpm100-noinc", "adp10-nope",
                          "adp10:step=3", "adp10:step_size=abc"}) {
    const auto c = ParseConfiguration(bad, base);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_EQ(c.status().code(), StatusCode::kInvalidArgument);
    EXPECT_NE(c.status().message().find("configuration '"), std::string::npos) << c.status().message();
  }
}

}  // namespace
}  // namespace adpro::eval
