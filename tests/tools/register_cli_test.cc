// adpro-register as a user runs it: a real process, its stdout, stderr and exit status.
#include <sys/wait.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

struct ToolRun {
  int exit_code = -1;
  std::string out, err;
};

std::string Slurp(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

ToolRun Register(const std::string& args) {
  const auto dir = std::filesystem::temp_directory_path();
  const std::string tag = std::to_string(::getpid()) + "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name();
  const std::string out = (dir / ("adpro_cli_" + tag + ".out")).string();
  const std::string err = (dir / ("adpro_cli_" + tag + ".err")).string();
  const std::string cmd = std::string(ADPRO_REGISTER_EXE) + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  ToolRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(out);
  r.err = Slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

const std::string kData = ADPRO_TEST_DATA_DIR;

TEST(RegisterCliTest, JsonOutputHasTheDocumentedFields) {
  const ToolRun r = Register(kData + "/bun0.pcd " + kData + "/bun4.pcd --json --seed 3");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["transform"].size(), 4u);
  ASSERT_EQ(j["transform"][0].size(), 4u);
  EXPECT_DOUBLE_EQ(j["transform"][3][3].get<double>(), 1.0);
  // bun0 -> bun4 is a ~34 degree turn about y: R00 = cos(34 deg) ~ 0.83.
  EXPECT_NEAR(j["transform"][0][0].get<double>(), 0.825, 0.03);
  EXPECT_GT(j["fitness"].get<double>(), 0.5);
  EXPECT_GT(j["rmse"].get<double>(), 0.0);
  for (const char* part : {"features", "matching", "fgr", "refine", "total"}) {
    EXPECT_GE(j["time_ms"][part].get<double>(), 0.0) << part;
  }
}

TEST(RegisterCliTest, NoRefineSkipsTheRefinement) {
  const ToolRun r = Register(kData + "/bun0.pcd " + kData + "/bun4.pcd --json --no-refine --iterations 10");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_FALSE(j["refined"].get<bool>());
  EXPECT_EQ(j["fgr"]["iterations"].get<int>(), 10);
}

TEST(RegisterCliTest, TextOutputPrintsTheTransform) {
  const ToolRun r = Register(kData + "/bun0.pcd " + kData + "/bun4.pcd");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("transform"), std::string::npos);
  EXPECT_NE(r.out.find("fitness"), std::string::npos);
  EXPECT_NE(r.out.find("time_ms"), std::string::npos);
}

TEST(RegisterCliTest, BadInputExitsNonZeroWithAClearMessage) {
  ToolRun r = Register(kData + "/no_such.pcd " + kData + "/bun4.pcd");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("SOURCE"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no such file"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty());

  const std::string garbage = (std::filesystem::temp_directory_path() / "adpro_cli_garbage.pcd").string();
  std::ofstream(garbage) << "not a pcd\n";
  r = Register(kData + "/bun0.pcd " + garbage);
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("TARGET"), std::string::npos) << r.err;
  std::filesystem::remove(garbage);

  r = Register(kData + "/bun0.pcd " + kData + "/bun4.pcd --iterations 0");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("iterations"), std::string::npos) << r.err;

  r = Register(kData + "/bun0.pcd " + kData + "/bun4.pcd --log-level loud");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("log level"), std::string::npos) << r.err;
}

}  // namespace
