// The `adpro` command line against a real server: denoise from PCD and JSON files (what
// adpro-task --dump writes) prints the reply as JSON; status prints the server's status;
// bad input fails with a message naming what is wrong.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server_process.h"

namespace adpro::testing {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> Connection(const ServerProcess& server) {
  return {"--domain", std::to_string(TestDomain()), "--service", server.service(), "--profiles", TestProfiles(),
          "--profile", "adpro_test"};
}

TEST(AdproCliTest, DenoiseAndStatusPrintJsonAndBadInputFailsClearly) {
  const fs::path dir = fs::temp_directory_path() / ("adpro_cli_episode_" + std::to_string(getpid()));
  fs::remove_all(dir);
  ASSERT_EQ(RunTool({ADPRO_TASK_EXE, "--split", "test", "--dump", "3", "--out", dir.string()}).exit_code, 0);
  ServerProcess server(TestService("cli"));
  ASSERT_TRUE(server.Start());

  std::ifstream episode_file(dir / "episode.json");
  const nlohmann::json episode = nlohmann::json::parse(episode_file);
  std::vector<std::string> pose_args;
  for (const auto& v : episode["gripper_current"]["position"]) pose_args.push_back(std::to_string(v.get<double>()));
  for (const auto& v : episode["gripper_current"]["orientation_xyzw"]) pose_args.push_back(std::to_string(v.get<double>()));
  ASSERT_EQ(pose_args.size(), 7u) << episode.dump();

  std::vector<std::string> denoise = {ADPRO_CLI_EXE, "denoise", "--gripper", (dir / "gripper.pcd").string(),
                                      "--scene", (dir / "scene.pcd").string(), "--embedding",
                                      (dir / "instruction_embedding.json").string(), "--seed", "4", "--wait-ms", "60000"};
  denoise.push_back("--pose");
  denoise.insert(denoise.end(), pose_args.begin(), pose_args.end());
  for (const auto& a : Connection(server)) denoise.push_back(a);
  const ToolRun ok = RunTool(denoise);
  ASSERT_EQ(ok.exit_code, 0) << ok.output << server.Log();
  const nlohmann::json reply = nlohmann::json::parse(ok.output.substr(ok.output.find('{')));
  EXPECT_EQ(reply["status"], "OK");
  EXPECT_EQ(reply["actions"].size(), 1u);
  EXPECT_EQ(reply["model_name"], "adp-reference");
  EXPECT_GT(reply["timing_ms"]["total"].get<double>(), 0.0);

  std::vector<std::string> status = {ADPRO_CLI_EXE, "status"};
  for (const auto& a : Connection(server)) status.push_back(a);
  const ToolRun st = RunTool(status);
  ASSERT_EQ(st.exit_code, 0) << st.output;
  EXPECT_TRUE(nlohmann::json::parse(st.output.substr(st.output.find('{')))["ready"].get<bool>());

  // A missing file: a usage error naming the option, nothing sent.
  std::vector<std::string> missing = denoise;
  missing[3] = (dir / "nope.pcd").string();
  const ToolRun bad = RunTool(missing);
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.output.find("--gripper"), std::string::npos) << bad.output;
  // A malformed quaternion: the server's INVALID_ARGUMENT, exit status 3.
  std::vector<std::string> bad_pose = denoise;
  const auto at = std::find(bad_pose.begin(), bad_pose.end(), "--pose") - bad_pose.begin();
  bad_pose[static_cast<std::size_t>(at) + 7] = "0.2";  // w
  const ToolRun invalid = RunTool(bad_pose);
  EXPECT_EQ(invalid.exit_code, 3) << invalid.output;
  EXPECT_NE(invalid.output.find("gripper_pose"), std::string::npos) << invalid.output;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace adpro::testing
