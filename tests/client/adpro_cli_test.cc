// The `adpro` command line against a real server: denoise from PCD and JSON files (what
// adpro-task --dump writes) prints the reply as JSON and with --save-scene writes its
// picture; status prints the server's status; bad input fails with a message naming what is
// wrong. One server and one dumped episode serve every test of the suite.
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <algorithm>
#include <map>
#include <memory>
#include <tuple>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include "server_process.h"

namespace adpro::testing {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> Connection(const ServerProcess& server) {
  return {"--domain", std::to_string(TestDomain()), "--service", server.service(), "--profiles", TestProfiles(),
          "--profile", "adpro_test"};
}

class AdproCliTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("adpro_cli_episode_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    ASSERT_EQ(RunTool({ADPRO_TASK_EXE, "--split", "test", "--dump", "3", "--out", dir_.string()}).exit_code, 0);
    server_ = std::make_unique<ServerProcess>(TestService("cli"));
    ASSERT_TRUE(server_->Start());
  }
  static void TearDownTestSuite() {
    server_.reset();
    fs::remove_all(dir_);
  }
  // A failed suite set-up fails each test instead of leaving it a null server.
  void SetUp() override {
    if (!server_) GTEST_FAIL() << "the suite's set-up failed (episode dump or server start)";
  }

  // `adpro denoise` of the dumped episode, with its current pose, against the suite's server.
  static std::vector<std::string> DenoiseCommand() {
    std::ifstream episode_file(dir_ / "episode.json");
    const nlohmann::json episode = nlohmann::json::parse(episode_file);
    std::vector<std::string> pose_args;
    for (const auto& v : episode["gripper_current"]["position"]) pose_args.push_back(std::to_string(v.get<double>()));
    for (const auto& v : episode["gripper_current"]["orientation_xyzw"]) pose_args.push_back(std::to_string(v.get<double>()));
    EXPECT_EQ(pose_args.size(), 7u) << episode.dump();
    std::vector<std::string> denoise = {ADPRO_CLI_EXE, "denoise", "--gripper", (dir_ / "gripper.pcd").string(),
                                        "--scene", (dir_ / "scene.pcd").string(), "--embedding",
                                        (dir_ / "instruction_embedding.json").string(), "--seed", "4", "--wait-ms", "60000"};
    denoise.push_back("--pose");
    denoise.insert(denoise.end(), pose_args.begin(), pose_args.end());
    for (const auto& a : Connection(*server_)) denoise.push_back(a);
    return denoise;
  }

  static std::size_t PcdPoints(const fs::path& path) {
    pcl::PointCloud<pcl::PointXYZ> cloud;
    EXPECT_EQ(pcl::io::loadPCDFile(path.string(), cloud), 0) << path;
    return cloud.size();
  }

  static inline fs::path dir_;
  static inline std::unique_ptr<ServerProcess> server_;
};

TEST_F(AdproCliTest, DenoiseAndStatusPrintJsonAndBadInputFailsClearly) {
  const fs::path& dir = dir_;
  const ServerProcess& server = *server_;
  std::vector<std::string> denoise = DenoiseCommand();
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
}

// The picture holds, in order, the scene (grey), the gripper at its pose (blue) and the
// gripper moved to the action (green), every point of both input files; a folder that does
// not exist is refused before anything is sent.
TEST_F(AdproCliTest, SaveSceneWritesTheSceneAndTheGripperNowAndAtTheAction) {
  const fs::path picture = dir_ / "x.ply";
  std::vector<std::string> denoise = DenoiseCommand();
  denoise.insert(denoise.end(), {"--save-scene", picture.string()});
  const ToolRun ok = RunTool(denoise);
  ASSERT_EQ(ok.exit_code, 0) << ok.output << server_->Log();
  const nlohmann::json reply = nlohmann::json::parse(ok.output.substr(ok.output.find('{')));
  ASSERT_EQ(reply["actions"].size(), 1u);

  pcl::PointCloud<pcl::PointXYZRGB> cloud;
  ASSERT_EQ(pcl::io::loadPLYFile(picture.string(), cloud), 0);
  const std::size_t scene = PcdPoints(dir_ / "scene.pcd"), gripper = PcdPoints(dir_ / "gripper.pcd");
  ASSERT_EQ(cloud.size(), scene + 2 * gripper);
  using Colour = std::tuple<int, int, int>;
  auto colour = [&](std::size_t i) { return Colour{cloud[i].r, cloud[i].g, cloud[i].b}; };
  const Colour grey = colour(0), blue = colour(scene), green = colour(scene + gripper);
  EXPECT_EQ(std::get<0>(grey), std::get<1>(grey));  // grey: r = g = b
  EXPECT_EQ(std::get<1>(grey), std::get<2>(grey));
  EXPECT_GT(std::get<2>(blue), std::max(std::get<0>(blue), std::get<1>(blue)));
  EXPECT_GT(std::get<1>(green), std::max(std::get<0>(green), std::get<2>(green)));
  std::map<Colour, std::size_t> counts;
  for (std::size_t i = 0; i < cloud.size(); ++i) ++counts[colour(i)];
  EXPECT_EQ(counts.size(), 3u);
  EXPECT_EQ(counts[grey], scene);
  EXPECT_EQ(counts[blue], gripper);
  EXPECT_EQ(counts[green], gripper);
  for (std::size_t i = scene; i < scene + gripper; ++i) ASSERT_EQ(colour(i), blue) << "point " << i;

  // The green gripper is the blue one moved as a rigid body from the current pose to the
  // action's: green = world_T_action * inverse(world_T_current) * blue.
  auto pose_of = [](const std::vector<double>& v) {  // x y z qx qy qz qw
    Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
    t.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
    t.linear() = Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized().toRotationMatrix();
    return t;
  };
  const auto at = static_cast<std::size_t>(std::find(denoise.begin(), denoise.end(), "--pose") - denoise.begin()) + 1;
  std::vector<double> current, action;
  for (std::size_t i = 0; i < 7; ++i) current.push_back(std::stod(denoise[at + i]));
  const auto& a = reply["actions"][0]["pose"];
  for (const auto& v : a["position"]) action.push_back(v.get<double>());
  for (const auto& v : a["orientation_xyzw"]) action.push_back(v.get<double>());
  ASSERT_EQ(action.size(), 7u);
  const Eigen::Isometry3d motion = pose_of(action) * pose_of(current).inverse();
  for (std::size_t i = 0; i < gripper; i += 7) {
    const Eigen::Vector3d expected = motion * cloud[scene + i].getVector3fMap().cast<double>();
    EXPECT_LT((cloud[scene + gripper + i].getVector3fMap().cast<double>() - expected).norm(), 1e-4) << "point " << i;
  }
  EXPECT_LT(action[2], current[2]);  // placing: lower than the gripper is now

  std::vector<std::string> nowhere = DenoiseCommand();
  nowhere.insert(nowhere.end(), {"--save-scene", (dir_ / "no_such_folder" / "x.ply").string()});
  const ToolRun refused = RunTool(nowhere);
  EXPECT_EQ(refused.exit_code, 2) << refused.output;
  EXPECT_NE(refused.output.find("--save-scene"), std::string::npos) << refused.output;
}

}  // namespace
}  // namespace adpro::testing
