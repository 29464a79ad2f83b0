// Hot swap in-process, on copies of the real default model in a temporary repository:
// newer versions are swapped in, every kind of broken version is refused while the old one
// keeps serving, refusals are retried only when the files change, rollback sticks, pinned
// versions resolve, and a version removed while in use keeps working for its users.
#include "adpro/serving/model_manager.h"

#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "adpro/tensor/safetensors.h"
#include "testing/model_versions.h"

namespace adpro {
namespace {

namespace fs = std::filesystem;

class ModelManagerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("adpro_repo_" + std::to_string(getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_ / "m");
    AddVersion(1);
  }
  void TearDown() override { fs::remove_all(root_); }

  fs::path VersionDir(std::uint64_t v) const { return root_ / "m" / std::to_string(v); }

  // The documented rule: write elsewhere, then rename into place.
  void AddVersion(std::uint64_t v, const std::function<void(const fs::path&)>& spoil = {}) {
    testing::PublishModelVersion(ADPRO_DEFAULT_MODEL_DIR, root_ / "m", v, spoil);
  }

  std::unique_ptr<ModelManager> Manager() {
    return std::make_unique<ModelManager>(ModelManagerOptions{root_.string(), "m", 0, 0}, &registry_);
  }

  std::string StateOf(const ModelManager& m, std::uint64_t v, std::string* message = nullptr) const {
    for (const auto& s : m.List()) {
      if (s.version != v) continue;
      if (message) *message = s.message;
      return VersionStateName(s.state);
    }
    return "absent";
  }

  ModelRegistry registry_{{"m", 4}};
  fs::path root_;
};

void RewriteTensors(const fs::path& dir, const std::function<void(std::vector<TensorToWrite>&)>& edit) {
  auto file = SafetensorsFile::Read((dir / "model.safetensors").string());
  ASSERT_TRUE(file.ok());
  std::vector<TensorToWrite> tensors;
  for (const auto& [name, info] : file->tensors()) tensors.push_back(FloatTensor(name, info.shape, *file->Floats(name)));
  edit(tensors);
  ASSERT_TRUE(WriteSafetensors((dir / "model.safetensors").string(), tensors).ok());
}

void EditConfig(const fs::path& dir, const std::function<void(nlohmann::json&)>& edit) {
  std::ifstream in(dir / "config.json");
  nlohmann::json config = nlohmann::json::parse(in);
  edit(config);
  std::ofstream(dir / "config.json") << config.dump(2);
}

TEST_F(ModelManagerTest, ServesTheNewestAndSwapsInNewVersionsWhileOldRequestsKeepTheirs) {
  auto manager = Manager();
  ASSERT_EQ(*manager->LoadAndServe(0), 1u);
  auto in_flight = registry_.Resolve("", 0);  // a request admitted on version 1
  ASSERT_TRUE(in_flight.ok());
  AddVersion(2);
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 2u);
  EXPECT_EQ((*registry_.Resolve("", 0))->version, 2u);
  EXPECT_EQ((*in_flight)->version, 1u);
  EXPECT_TRUE(RunCanaryInference(*(*in_flight)->predictor).ok()) << "the old version must still run";
  EXPECT_EQ(StateOf(*manager, 2), "serving");
  EXPECT_EQ(StateOf(*manager, 1), "loaded");
  // Pinned: version 1 still resolves while 2 serves.
  EXPECT_EQ((*registry_.Resolve("m", 1))->version, 1u);
}

struct Breakage {
  const char* name;
  std::function<void(const fs::path&)> spoil;
  const char* reason;  // must appear in the refusal
};

TEST_F(ModelManagerTest, EveryBrokenVersionIsRefusedWhileTheOldOneServes) {
  auto manager = Manager();
  ASSERT_TRUE(manager->LoadAndServe(0).ok());
  const std::vector<Breakage> breakages = {
      {"truncated weights",
       [](const fs::path& d) { fs::resize_file(d / "model.safetensors", fs::file_size(d / "model.safetensors") / 3); },
       "truncated"},
      {"wrong shape",
       [](const fs::path& d) {
         RewriteTensors(d, [](auto& t) {
           for (auto& x : t) {
             if (x.name == "time1.weight") x.shape = {x.shape[0] / 2, x.shape[1] * 2};
           }
         });
       },
       "time1.weight"},
      {"NaN weight",
       [](const fs::path& d) {
         RewriteTensors(d, [](auto& t) {
           const float nan = std::nanf("");
           std::memcpy(t[3].data.data(), &nan, 4);
         });
       },
       "non-finite"},
      {"inconsistent config", [](const fs::path& d) { EditConfig(d, [](auto& c) { c["ffn_dim"] = 300; }); },
       "config.json implies"},
      {"config missing a field", [](const fs::path& d) { EditConfig(d, [](auto& c) { c.erase("heads"); }); }, "heads"},
      {"config not JSON", [](const fs::path& d) { std::ofstream(d / "config.json") << "{ not json"; }, "config"},
  };
  std::uint64_t v = 2;
  for (const auto& b : breakages) {
    AddVersion(v, b.spoil);
    manager->Rescan();
    EXPECT_EQ(manager->serving_version(), 1u) << b.name << " was swapped in";
    std::string message;
    EXPECT_EQ(StateOf(*manager, v, &message), "refused") << b.name;
    EXPECT_NE(message.find(b.reason), std::string::npos) << b.name << ": " << message;
    EXPECT_EQ(manager->LoadAndServe(v).status().code() == StatusCode::kOk, false) << b.name;
    EXPECT_EQ(manager->serving_version(), 1u);
    fs::remove_all(VersionDir(v));
    ++v;
  }
  EXPECT_TRUE(RunCanaryInference(*registry_.Serving("m")->predictor).ok());
}

TEST_F(ModelManagerTest, AHalfWrittenVersionIsNeverLoaded) {
  auto manager = Manager();
  ASSERT_TRUE(manager->LoadAndServe(0).ok());
  // Being written under a temporary name: ignored.
  fs::create_directories(root_ / "m" / ".2.tmp");
  fs::copy_file(fs::path(ADPRO_DEFAULT_MODEL_DIR) / "config.json", root_ / "m" / ".2.tmp" / "config.json");
  // Being written in place against the rule: incomplete, then truncated; never served.
  fs::create_directories(VersionDir(3));
  fs::copy_file(fs::path(ADPRO_DEFAULT_MODEL_DIR) / "config.json", VersionDir(3) / "config.json");
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 1u);
  EXPECT_EQ(StateOf(*manager, 2), "absent");
  EXPECT_EQ(StateOf(*manager, 3), "refused");
  {
    std::ifstream in(fs::path(ADPRO_DEFAULT_MODEL_DIR) / "model.safetensors", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(VersionDir(3) / "model.safetensors", std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
  }
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 1u);
  const std::uint64_t refusals = manager->refusals();
  manager->Rescan();  // unchanged files: not tried again
  EXPECT_EQ(manager->refusals(), refusals);
  // The writer finishes: the version changes, is tried again and serves.
  fs::copy_file(fs::path(ADPRO_DEFAULT_MODEL_DIR) / "model.safetensors", VersionDir(3) / "model.safetensors",
                fs::copy_options::overwrite_existing);
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 3u);
}

TEST_F(ModelManagerTest, RollbackSticksUntilAnExplicitLoad) {
  auto manager = Manager();
  ASSERT_TRUE(manager->LoadAndServe(0).ok());
  AddVersion(2);
  manager->Rescan();
  ASSERT_EQ(manager->serving_version(), 2u);
  ASSERT_EQ(*manager->Rollback(), 1u);
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 1u) << "polling must not undo a rollback";
  ASSERT_EQ(*manager->LoadAndServe(2), 2u);
  EXPECT_EQ(manager->LoadAndServe(9).status().code(), StatusCode::kNotFound);
}

TEST_F(ModelManagerTest, RemovingAVersionInUseLetsItsRequestsFinish) {
  auto manager = Manager();
  ASSERT_TRUE(manager->LoadAndServe(0).ok());
  AddVersion(2);
  manager->Rescan();
  auto in_use = registry_.Resolve("", 0);
  ASSERT_EQ((*in_use)->version, 2u);
  fs::remove_all(VersionDir(2));
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 1u) << "the remaining version serves";
  EXPECT_TRUE(RunCanaryInference(*(*in_use)->predictor).ok()) << "a request on the removed version still runs";
  AddVersion(3);
  fs::remove_all(VersionDir(1));
  manager->Rescan();
  EXPECT_EQ(manager->serving_version(), 3u);
  for (const auto& l : registry_.Loaded()) EXPECT_NE(l.version, 1u) << "a removed version stayed loaded";
}

}  // namespace
}  // namespace adpro
