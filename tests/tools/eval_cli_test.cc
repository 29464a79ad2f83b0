// adpro-eval as a user runs it: a real process on a few validation episodes, its
// results.json, and its refusals.
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "adpro/pipeline/policy_config.h"
#include "server_process.h"

namespace adpro::testing {
namespace {

namespace fs = std::filesystem;

class EvalCliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    out_ = fs::temp_directory_path() / ("adpro_eval_" + std::to_string(getpid()));
    fs::remove_all(out_);
  }
  void TearDown() override { fs::remove_all(out_); }

  ToolRun Eval(const std::string& configs) {
    return RunTool({ADPRO_EVAL_EXE, "--split", "validation", "--episodes", "2", "--copies", "1", "--configs", configs,
                    "--out", out_.string()});
  }
  nlohmann::json Results() {
    std::ifstream in(out_ / "results.json");
    return nlohmann::json::parse(in);
  }
  fs::path out_;
};

// Without flags adpro-eval's adp3 is the server's policy (deploy/server.yaml), and a knob in
// a configuration's name changes that configuration alone.
TEST_F(EvalCliTest, Adp3IsTheServersPolicyAndAKnobSetsOneConfiguration) {
  const ToolRun run = Eval("adp3,adp3-nosgc,adp3-nosgc:step_size=30,adp3-noog:inc_start=20:inc_min_fitness=0.5");
  ASSERT_EQ(run.exit_code, 0) << run.output;
  const auto served = ReadPolicyFromServerConfig(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml");
  ASSERT_TRUE(served.ok()) << served.status().message();
  const nlohmann::json results = Results();
  EXPECT_EQ(fs::path(results["settings"]["policy_config"].get<std::string>()),
            fs::path(std::string(ADPRO_DEPLOY_DIR) + "/server.yaml"));
  std::map<std::string, nlohmann::json> rows;
  for (const auto& row : results["rows"]) rows[row["config"].get<std::string>()] = row;
  ASSERT_EQ(rows.size(), 4u) << results.dump(2);
  const nlohmann::json& adp3 = rows["adp3"];
  EXPECT_EQ(adp3["inc_start"], served->inc_start_step);
  EXPECT_EQ(adp3["inc_min_fitness"], served->inc_min_fitness);
  EXPECT_EQ(adp3["guidance_rate"], served->guidance.guidance_rate);
  EXPECT_EQ(adp3["step_size"], served->guidance.step_size);
  EXPECT_TRUE(adp3["use_inc"] && adp3["use_og"] && adp3["use_sgc"]);
  EXPECT_FALSE(rows["adp3-nosgc"]["use_sgc"].get<bool>());
  EXPECT_EQ(rows["adp3-nosgc"]["step_size"], served->guidance.step_size);
  EXPECT_EQ(rows["adp3-nosgc:step_size=30"]["step_size"], 30.0);
  EXPECT_EQ(rows["adp3-nosgc:step_size=30"]["guidance_rate"], served->guidance.guidance_rate);
  const nlohmann::json& noog = rows["adp3-noog:inc_start=20:inc_min_fitness=0.5"];
  EXPECT_FALSE(noog["use_og"].get<bool>());
  EXPECT_EQ(noog["inc_start"], 20);
  EXPECT_EQ(noog["inc_min_fitness"], 0.5);
}

TEST_F(EvalCliTest, AnUnknownOrMalformedKnobIsRefusedNamingIt) {
  ToolRun run = Eval("adp3:bogus=1");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("unknown knob 'bogus' (step_size, guidance_rate, inc_start, inc_min_fitness)"),
            std::string::npos)
      << run.output;
  run = Eval("adp3-nosgc:step_size=3x");
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("knob 'step_size=3x' is not key=number"), std::string::npos) << run.output;
  run = Eval("adp3-nosgc:step_size=5000");  // the option's own limit still applies
  EXPECT_EQ(run.exit_code, 2);
  EXPECT_NE(run.output.find("step_size must be in [0, 1000]"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace adpro::testing
