// Parity of the C++ predictor with PyTorch on committed golden data (train/export_golden.py),
// and refusal of every kind of malformed model.
#include "adpro/predictor/noise_predictor.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace adpro {
namespace {

namespace fs = std::filesystem;

std::string EnvOr(const char* name, const char* fallback) {
  const char* value = std::getenv(name);
  return value != nullptr ? value : fallback;
}
std::string ModelDir() { return EnvOr("ADPRO_TEST_MODEL_DIR", ADPRO_DEFAULT_MODEL_DIR); }
std::string GoldenPath() { return EnvOr("ADPRO_TEST_GOLDEN", ADPRO_TEST_DATA_DIR "/predictor/golden.safetensors"); }

float MaxAbsDiff(const std::vector<float>& a, const float* b) {
  float worst = 0;
  for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, std::abs(a[i] - b[i]));
  return worst;
}

class PredictorParityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto model = NoisePredictor::Load(ModelDir());
    ASSERT_TRUE(model.ok()) << model.status().ToString();
    model_ = *model;
    auto golden = SafetensorsFile::Read(GoldenPath());
    ASSERT_TRUE(golden.ok()) << golden.status().ToString();
    const auto& info = golden->tensors();
    batch_ = static_cast<int>(info.at("scene").shape[0]);
    const auto scene = *golden->Floats("scene");
    const auto gripper = *golden->Floats("gripper");
    const auto instruction = *golden->Floats("instruction");
    const std::size_t ns = static_cast<std::size_t>(info.at("scene").shape[1]);
    const std::size_t ng = static_cast<std::size_t>(info.at("gripper").shape[1]);
    const std::size_t dim = static_cast<std::size_t>(info.at("instruction").shape[1]);
    for (int r = 0; r < batch_; ++r) {
      const auto cloud = [&](const std::vector<float>& all, std::size_t n) {
        return CloudFromXyz(std::vector<float>(all.begin() + static_cast<std::ptrdiff_t>(r * n * 3),
                                               all.begin() + static_cast<std::ptrdiff_t>((r + 1) * n * 3)));
      };
      scenes_.push_back(cloud(scene, ns));
      grippers_.push_back(cloud(gripper, ng));
      instructions_.emplace_back(instruction.begin() + static_cast<std::ptrdiff_t>(r * dim),
                                 instruction.begin() + static_cast<std::ptrdiff_t>((r + 1) * dim));
    }
    actions_ = *golden->Floats("action");
    timesteps_ = *golden->Integers("timestep");
    tokens_ = *golden->Floats("tokens");
    eps_ = *golden->Floats("eps");
    width_ = *golden->Floats("width");
  }

  // Encodes requests [first, first + count) in one batch and checks them against the golden.
  void CheckBatch(int first, int count) {
    const PredictorConfig& cfg = model_->config();
    std::vector<Observation> batch;
    for (int r = first; r < first + count; ++r) {
      batch.push_back({&scenes_[static_cast<std::size_t>(r)], &grippers_[static_cast<std::size_t>(r)],
                       &instructions_[static_cast<std::size_t>(r)]});
    }
    auto encoded = model_->Encode(batch);
    ASSERT_TRUE(encoded.ok()) << encoded.status().ToString();
    const std::size_t token_values = static_cast<std::size_t>(cfg.ContextTokens() * cfg.dim);
    const std::size_t action_values = static_cast<std::size_t>(cfg.horizon * cfg.action_dim);
    std::vector<StepInput> steps;
    for (int i = 0; i < count; ++i) {
      const auto r = static_cast<std::size_t>(first + i);
      const auto& context = (*encoded)[static_cast<std::size_t>(i)];
      EXPECT_LE(MaxAbsDiff(context.Tokens(), tokens_.data() + r * token_values), 1e-4f) << "request " << r;
      steps.push_back({&context, actions_.data() + r * action_values, static_cast<int>(timesteps_[r])});
    }
    std::vector<StepOutput> outputs;
    ASSERT_TRUE(model_->Step(steps, &outputs).ok());
    for (int i = 0; i < count; ++i) {
      const auto r = static_cast<std::size_t>(first + i);
      EXPECT_LE(MaxAbsDiff(outputs[static_cast<std::size_t>(i)].eps, eps_.data() + r * action_values), 1e-4f)
          << "request " << r;
      EXPECT_LE(MaxAbsDiff(outputs[static_cast<std::size_t>(i)].width, width_.data() + r * static_cast<std::size_t>(cfg.horizon)),
                1e-4f);
    }
  }

  std::shared_ptr<const NoisePredictor> model_;
  int batch_ = 0;
  std::vector<PointCloud> scenes_, grippers_;
  std::vector<std::vector<float>> instructions_;
  std::vector<float> actions_, tokens_, eps_, width_;
  std::vector<std::int64_t> timesteps_;
};

TEST_F(PredictorParityTest, BatchOfEightMatchesPyTorch) {
  ASSERT_EQ(batch_, 8);
  CheckBatch(0, 8);
}

TEST_F(PredictorParityTest, BatchOfOneMatchesPyTorch) {
  for (int r = 0; r < batch_; ++r) CheckBatch(r, 1);
}

TEST_F(PredictorParityTest, RefusesBadObservations) {
  PointCloud tiny;
  tiny.points.resize(3, Eigen::Vector3f::Zero());
  std::vector<float> short_instruction(5, 0.1f);
  auto status = model_->Encode({{&tiny, &grippers_[0], &instructions_[0]}}).status();
  EXPECT_NE(status.message().find("scene has 3 points"), std::string::npos) << status.message();
  status = model_->Encode({{&scenes_[0], &grippers_[0], &short_instruction}}).status();
  EXPECT_NE(status.message().find("instruction has 5 values"), std::string::npos) << status.message();
  PointCloud bad = scenes_[0];
  bad.points[7].x() = std::nanf("");
  EXPECT_FALSE(model_->Encode({{&bad, &grippers_[0], &instructions_[0]}}).ok());
  // Encode works two requests at a time; the error still names the index in the batch.
  std::vector<Observation> batch(6, Observation{&scenes_[0], &grippers_[0], &instructions_[0]});
  batch[5].scene = &tiny;
  status = model_->Encode(batch).status();
  EXPECT_NE(status.message().find("request 5: scene has 3 points"), std::string::npos) << status.message();
  auto encoded = model_->Encode({{&scenes_[0], &grippers_[0], &instructions_[0]}});
  ASSERT_TRUE(encoded.ok());
  std::vector<StepOutput> out;
  EXPECT_FALSE(model_->Step({{&(*encoded)[0], actions_.data(), 100}}, &out).ok());
  EXPECT_FALSE(model_->Step({{&(*encoded)[0], actions_.data(), -1}}, &out).ok());
}

// ---- malformed models ---------------------------------------------------------------------

class MalformedModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("adpro_malformed_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    auto original = SafetensorsFile::Read(ModelDir() + "/model.safetensors");
    ASSERT_TRUE(original.ok()) << original.status().ToString();
    for (const auto& [name, info] : original->tensors()) {
      tensors_.push_back(FloatTensor(name, info.shape, *original->Floats(name)));
    }
    std::ifstream in(ModelDir() + "/config.json");
    std::stringstream text;
    text << in.rdbuf();
    config_ = nlohmann::json::parse(text.str());
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes the (modified) model and returns the load error.
  std::string LoadError() {
    std::ofstream(dir_ / "config.json") << config_.dump(2);
    EXPECT_TRUE(WriteSafetensors((dir_ / "model.safetensors").string(), tensors_).ok());
    auto model = NoisePredictor::Load(dir_.string());
    EXPECT_FALSE(model.ok());
    return model.ok() ? "" : model.status().message();
  }
  TensorToWrite& Tensor(const std::string& name) {
    for (auto& t : tensors_) {
      if (t.name == name) return t;
    }
    throw std::runtime_error("no tensor " + name);
  }

  fs::path dir_;
  std::vector<TensorToWrite> tensors_;
  nlohmann::json config_;
};

TEST_F(MalformedModelTest, TheUnmodifiedCopyLoads) {
  std::ofstream(dir_ / "config.json") << config_.dump(2);
  ASSERT_TRUE(WriteSafetensors((dir_ / "model.safetensors").string(), tensors_).ok());
  EXPECT_TRUE(NoisePredictor::Load(dir_.string()).ok());
}

TEST_F(MalformedModelTest, MissingTensor) {
  tensors_.erase(std::remove_if(tensors_.begin(), tensors_.end(),
                                [](const TensorToWrite& t) { return t.name == "step_layers.1.ffn2.bias"; }),
                 tensors_.end());
  EXPECT_NE(LoadError().find("missing tensor 'step_layers.1.ffn2.bias'"), std::string::npos);
}

TEST_F(MalformedModelTest, ExtraTensor) {
  tensors_.push_back(FloatTensor("stray.weight", {2}, {1, 2}));
  EXPECT_NE(LoadError().find("unexpected tensor 'stray.weight'"), std::string::npos);
}

TEST_F(MalformedModelTest, WrongDtype) {
  TensorToWrite& t = Tensor("eps_head.bias");
  std::vector<unsigned char> wide(t.data.size() * 2, 0);
  t.data = wide;
  t.dtype = DType::kF64;
  EXPECT_NE(LoadError().find("'eps_head.bias' has dtype F64"), std::string::npos);
}

TEST_F(MalformedModelTest, WrongShape) {
  TensorToWrite& t = Tensor("time1.weight");
  t.shape = {t.shape[1], t.shape[0] / 2, 2};
  const std::string error = LoadError();
  EXPECT_NE(error.find("'time1.weight' has shape"), std::string::npos) << error;
}

TEST_F(MalformedModelTest, NonFiniteValue) {
  TensorToWrite& t = Tensor("context_layers.0.attn.q.weight");
  const float nan = std::nanf("");
  std::memcpy(t.data.data() + 40, &nan, 4);
  EXPECT_NE(LoadError().find("'context_layers.0.attn.q.weight' holds a non-finite value at element 10"),
            std::string::npos);
}

TEST_F(MalformedModelTest, ConfigThatDisagreesWithTheTensors) {
  config_["ffn_dim"] = 300;
  const std::string error = LoadError();
  EXPECT_NE(error.find("ffn1"), std::string::npos) << error;
  EXPECT_NE(error.find("config.json implies [300"), std::string::npos) << error;
}

TEST_F(MalformedModelTest, ConfigWithAMissingOrBadField) {
  config_.erase("heads");
  EXPECT_NE(LoadError().find("field 'heads' is missing"), std::string::npos);
  SetUp();
  config_["heads"] = 3;
  EXPECT_NE(LoadError().find("field 'heads' must divide 'dim'"), std::string::npos);
  SetUp();
  config_["schedule"]["beta_schedule"] = "cosine";
  EXPECT_NE(LoadError().find("beta_schedule"), std::string::npos);
  SetUp();
  config_["workspace"]["max"][0] = -5;
  EXPECT_NE(LoadError().find("workspace"), std::string::npos);
}

TEST_F(MalformedModelTest, TruncatedWeights) {
  std::ofstream(dir_ / "config.json") << config_.dump(2);
  ASSERT_TRUE(WriteSafetensors((dir_ / "model.safetensors").string(), tensors_).ok());
  fs::resize_file(dir_ / "model.safetensors", fs::file_size(dir_ / "model.safetensors") / 2);
  auto model = NoisePredictor::Load(dir_.string());
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.status().message().find("truncated"), std::string::npos) << model.status().message();
}

TEST_F(MalformedModelTest, BadHeaderAndMissingFiles) {
  std::ofstream(dir_ / "config.json") << config_.dump(2);
  std::ofstream(dir_ / "model.safetensors") << "\x10\0\0\0\0\0\0\0{\"a\": [1, 2, 3]}";
  auto model = NoisePredictor::Load(dir_.string());
  ASSERT_FALSE(model.ok());
  EXPECT_NE(model.status().message().find("model.safetensors"), std::string::npos) << model.status().message();
  fs::remove(dir_ / "model.safetensors");
  EXPECT_EQ(NoisePredictor::Load(dir_.string()).status().code(), StatusCode::kNotFound);
  std::ofstream(dir_ / "config.json") << "{\"architecture\": ";
  EXPECT_NE(NoisePredictor::Load(dir_.string()).status().message().find("not valid JSON"), std::string::npos);
}

}  // namespace
}  // namespace adpro
