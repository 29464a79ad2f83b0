// Parity of the C++ predictor with PyTorch on committed golden data (train/export_golden.py),
// on every dense-kernel variant this CPU runs; the run-time choice of that variant; batch
// independence of each variant; and refusal of every kind of malformed model.
#include "adpro/predictor/noise_predictor.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "adpro/predictor/isa.h"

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
    // The gripper's pose, which golden data of a model that reads it hold: as a position and
    // rotation (a model that reads the gripper cloud in the gripper's frame), else as an action
    // (proprioception).
    if (info.count("gripper_position") != 0) {
      const auto position = *golden->Floats("gripper_position");
      const auto rotation = *golden->Floats("gripper_rotation");  // row-major 3 x 3 per request
      for (int r = 0; r < batch_; ++r) {
        Eigen::Matrix3d m;
        for (int i = 0; i < 9; ++i) m(i / 3, i % 3) = rotation[static_cast<std::size_t>(r * 9 + i)];
        const float* t = position.data() + r * 3;
        poses_.push_back(Pose::FromRotationTranslation(m, Vector3(t[0], t[1], t[2])));
      }
    } else if (info.count("current") != 0) {
      const auto current = *golden->Floats("current");
      for (int r = 0; r < batch_; ++r) {
        auto pose = PoseFromAction(model_->config().workspace, current.data() + r * kActionDim);
        ASSERT_TRUE(pose.ok()) << pose.status().ToString();
        poses_.push_back(*pose);
      }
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
                       &instructions_[static_cast<std::size_t>(r)], PoseOf(r)});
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

  const adpro::Pose* PoseOf(int r) const { return poses_.empty() ? nullptr : &poses_[static_cast<std::size_t>(r)]; }

  std::shared_ptr<const NoisePredictor> model_;
  int batch_ = 0;
  std::vector<adpro::Pose> poses_;
  std::vector<PointCloud> scenes_, grippers_;
  std::vector<std::vector<float>> instructions_;
  std::vector<float> actions_, tokens_, eps_, width_;
  std::vector<std::int64_t> timesteps_;
};

std::vector<PredictorIsa> SupportedIsas() {
  std::vector<PredictorIsa> isas;
  for (const auto isa : {PredictorIsa::kBaseline, PredictorIsa::kAvx2, PredictorIsa::kAvx512}) {
    if (PredictorIsaSupported(isa)) isas.push_back(isa);
  }
  return isas;
}

// Runs the predictor on one kernel variant for its lifetime, then restores the default.
class ScopedIsa {
 public:
  explicit ScopedIsa(PredictorIsa isa) { EXPECT_TRUE(OverridePredictorIsa(isa)) << PredictorIsaName(isa); }
  ~ScopedIsa() { OverridePredictorIsa(BestPredictorIsa()); }
  ScopedIsa(const ScopedIsa&) = delete;
  ScopedIsa& operator=(const ScopedIsa&) = delete;
};

TEST_F(PredictorParityTest, BatchOfEightMatchesPyTorch) {
  ASSERT_EQ(batch_, 8);
  CheckBatch(0, 8);
}

TEST_F(PredictorParityTest, BatchOfOneMatchesPyTorch) {
  for (int r = 0; r < batch_; ++r) CheckBatch(r, 1);
}

// The golden tolerances hold on every variant, not only the one this CPU picks.
TEST_F(PredictorParityTest, EveryKernelVariantMatchesPyTorch) {
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    ScopedIsa scoped(isa);
    ASSERT_EQ(ActivePredictorIsa(), isa);
    CheckBatch(0, 8);
    CheckBatch(3, 1);
  }
}

// Per variant: a request's tokens, eps and width are bit-identical alone, in a batch of 8
// and in a batch of 5 (not a multiple of the kernels' 4-row blocks) at another position.
TEST_F(PredictorParityTest, EveryKernelVariantIsBatchIndependent) {
  ASSERT_EQ(batch_, 8);
  const PredictorConfig& cfg = model_->config();
  const std::size_t action_values = static_cast<std::size_t>(cfg.horizon * cfg.action_dim);
  struct Result {
    std::vector<float> tokens, eps, width;
  };
  // Results of requests [first, first + count), encoded and stepped as one batch.
  const auto run = [&](int first, int count) {
    std::vector<Observation> batch;
    for (int r = first; r < first + count; ++r) {
      batch.push_back({&scenes_[static_cast<std::size_t>(r)], &grippers_[static_cast<std::size_t>(r)],
                       &instructions_[static_cast<std::size_t>(r)], PoseOf(r)});
    }
    auto encoded = model_->Encode(batch);
    EXPECT_TRUE(encoded.ok());
    std::vector<StepInput> steps;
    for (int i = 0; i < count; ++i) {
      const auto r = static_cast<std::size_t>(first + i);
      steps.push_back({&(*encoded)[static_cast<std::size_t>(i)], actions_.data() + r * action_values,
                       static_cast<int>(timesteps_[r])});
    }
    std::vector<StepOutput> outputs;
    EXPECT_TRUE(model_->Step(steps, &outputs).ok());
    std::vector<Result> results;
    for (int i = 0; i < count; ++i) {
      results.push_back({(*encoded)[static_cast<std::size_t>(i)].Tokens(), outputs[static_cast<std::size_t>(i)].eps,
                         outputs[static_cast<std::size_t>(i)].width});
    }
    return results;
  };
  std::map<PredictorIsa, std::vector<Result>> all_eight;
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    ScopedIsa scoped(isa);
    const std::vector<Result> eight = run(0, 8);
    const std::vector<Result> five = run(2, 5);
    for (int r = 0; r < 8; ++r) {
      const std::vector<Result> one = run(r, 1);
      EXPECT_EQ(one[0].tokens, eight[static_cast<std::size_t>(r)].tokens) << "request " << r;
      EXPECT_EQ(one[0].eps, eight[static_cast<std::size_t>(r)].eps) << "request " << r;
      EXPECT_EQ(one[0].width, eight[static_cast<std::size_t>(r)].width) << "request " << r;
      if (r >= 2 && r < 7) {
        EXPECT_EQ(five[static_cast<std::size_t>(r - 2)].tokens, eight[static_cast<std::size_t>(r)].tokens);
        EXPECT_EQ(five[static_cast<std::size_t>(r - 2)].eps, eight[static_cast<std::size_t>(r)].eps);
        EXPECT_EQ(five[static_cast<std::size_t>(r - 2)].width, eight[static_cast<std::size_t>(r)].width);
      }
    }
    all_eight[isa] = eight;
  }
  // AVX2 and AVX-512 both fuse every multiply-add in the same order: the same bits.
  if (all_eight.count(PredictorIsa::kAvx2) != 0 && all_eight.count(PredictorIsa::kAvx512) != 0) {
    for (std::size_t r = 0; r < 8; ++r) {
      EXPECT_EQ(all_eight[PredictorIsa::kAvx2][r].tokens, all_eight[PredictorIsa::kAvx512][r].tokens);
      EXPECT_EQ(all_eight[PredictorIsa::kAvx2][r].eps, all_eight[PredictorIsa::kAvx512][r].eps);
      EXPECT_EQ(all_eight[PredictorIsa::kAvx2][r].width, all_eight[PredictorIsa::kAvx512][r].width);
    }
  }
}

// The encode split over threads (its groups in contiguous ranges on the kept helpers) gives
// the same bits as on one: alone, in a batch of 3 (its groups split inside a request) and
// of 8, on every variant, at 2, 3 and 7 threads.
TEST_F(PredictorParityTest, TheEncodeOverThreadsGivesTheSameBits) {
  ASSERT_EQ(batch_, 8);
  const auto tokens = [&](int first, int count, int threads) {
    std::vector<Observation> batch;
    for (int r = first; r < first + count; ++r) {
      batch.push_back({&scenes_[static_cast<std::size_t>(r)], &grippers_[static_cast<std::size_t>(r)],
                       &instructions_[static_cast<std::size_t>(r)], PoseOf(r)});
    }
    auto encoded = model_->Encode(batch, threads);
    EXPECT_TRUE(encoded.ok());
    std::vector<std::vector<float>> out;
    if (encoded.ok()) {
      for (const auto& e : *encoded) out.push_back(e.Tokens());
    }
    return out;
  };
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    ScopedIsa scoped(isa);
    for (const auto& [first, count] : {std::pair{0, 1}, std::pair{5, 1}, std::pair{1, 3}, std::pair{0, 8}}) {
      const auto one = tokens(first, count, 1);
      ASSERT_EQ(one.size(), static_cast<std::size_t>(count));
      for (int threads : {2, 3, 7}) {
        EXPECT_EQ(tokens(first, count, threads), one) << count << " from " << first << " on " << threads << " threads";
      }
    }
  }
}

// ---- the dense kernels' variants ----------------------------------------------------------

// The variant the predictor uses is the best this CPU runs: a build or dispatch that fell
// back to the baseline on an AVX-512 machine fails here.
TEST(PredictorIsaTest, UsesTheBestVariantTheCpuRuns) {
  PredictorIsa expected = PredictorIsa::kBaseline;
#if defined(__x86_64__)
  __builtin_cpu_init();
  const bool v3 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("bmi2") &&
                  __builtin_cpu_supports("x86-64-v3");
  const bool v4 = v3 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                  __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                  __builtin_cpu_supports("avx512cd");
  expected = v4 ? PredictorIsa::kAvx512 : v3 ? PredictorIsa::kAvx2 : PredictorIsa::kBaseline;
  EXPECT_EQ(PredictorIsaSupported(PredictorIsa::kAvx2), v3);
  EXPECT_EQ(PredictorIsaSupported(PredictorIsa::kAvx512), v4);
#else
  EXPECT_FALSE(PredictorIsaSupported(PredictorIsa::kAvx2));
  EXPECT_FALSE(PredictorIsaSupported(PredictorIsa::kAvx512));
#endif
  EXPECT_TRUE(PredictorIsaSupported(PredictorIsa::kBaseline));
  EXPECT_EQ(BestPredictorIsa(), expected) << PredictorIsaName(BestPredictorIsa()) << " vs " << PredictorIsaName(expected);
  EXPECT_EQ(ActivePredictorIsa(), expected) << PredictorIsaName(ActivePredictorIsa());
  for (const PredictorIsa isa : SupportedIsas()) {
    ASSERT_NE(DenseKernelsFor(isa), nullptr);
    EXPECT_EQ(DenseKernelsFor(isa)->isa, isa);
  }
#if defined(__x86_64__)
  // SSE2 has no fused multiply-add; the x86-64-v3 and v4 variants fuse every one.
  EXPECT_FALSE(DenseKernelsFor(PredictorIsa::kBaseline)->fuses_multiply_add);
  for (const PredictorIsa isa : {PredictorIsa::kAvx2, PredictorIsa::kAvx512}) {
    if (PredictorIsaSupported(isa)) {
      EXPECT_TRUE(DenseKernelsFor(isa)->fuses_multiply_add) << PredictorIsaName(isa);
    }
  }
#endif
}

TEST(PredictorIsaTest, OverrideRefusesAVariantTheCpuLacksAndRestores) {
  for (const auto isa : {PredictorIsa::kBaseline, PredictorIsa::kAvx2, PredictorIsa::kAvx512}) {
    if (PredictorIsaSupported(isa)) continue;
    EXPECT_FALSE(OverridePredictorIsa(isa)) << PredictorIsaName(isa);
    EXPECT_EQ(ActivePredictorIsa(), BestPredictorIsa());
  }
  {
    ScopedIsa scoped(PredictorIsa::kBaseline);
    EXPECT_EQ(ActivePredictorIsa(), PredictorIsa::kBaseline);
  }
  EXPECT_EQ(ActivePredictorIsa(), BestPredictorIsa());
}

// acc + a * b with the product rounded on its own (the compiler may not fuse it here).
float MultiplyThenAdd(float acc, float a, float b) {
  volatile float product = a * b;
  return acc + product;
}
float MultiplyAdd(bool fused, float acc, float a, float b) {
  return fused ? std::fma(a, b, acc) : MultiplyThenAdd(acc, a, b);
}

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

// Every variant computes each element as the documented chain (bias, then one multiply-add
// per k in increasing k: fused or not as the variant says), so its result is the same
// whatever the rows around it; shapes cover full blocks, row tails and column tails of
// every variant's block shape.
TEST(DenseKernelsTest, EveryVariantSumsEachElementInOrderWhateverTheBatch) {
  std::mt19937 rng(7);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  const auto random = [&](std::size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = normal(rng);
    return v;
  };
  const int max_rows = 13;
  for (const auto& [in, out] : std::vector<std::pair<int, int>>{{3, 32}, {37, 153}, {128, 512}, {64, 9}}) {
    const std::vector<float> x = random(static_cast<std::size_t>(max_rows * in));
    const std::vector<float> wt = random(static_cast<std::size_t>(in * out));
    const std::vector<float> bias = random(static_cast<std::size_t>(out));
    for (const PredictorIsa isa : SupportedIsas()) {
      SCOPED_TRACE(std::string(PredictorIsaName(isa)) + " in " + std::to_string(in) + " out " + std::to_string(out));
      const DenseKernels& k = *DenseKernelsFor(isa);
      std::vector<float> expected(static_cast<std::size_t>(max_rows * out));
      for (int r = 0; r < max_rows; ++r) {
        for (int j = 0; j < out; ++j) {
          float acc = bias[static_cast<std::size_t>(j)];
          for (int i = 0; i < in; ++i) {
            acc = MultiplyAdd(k.fuses_multiply_add, acc, x[static_cast<std::size_t>(r * in + i)],
                              wt[static_cast<std::size_t>(i * out + j)]);
          }
          expected[static_cast<std::size_t>(r * out + j)] = acc;
        }
      }
      for (const int rows : {1, 2, 3, 4, 5, 7, 8, 9, 13}) {
        std::vector<float> y(static_cast<std::size_t>(rows * out));
        k.dense_forward(x.data(), rows, in, wt.data(), bias.data(), out, y.data());
        EXPECT_TRUE(SameBits(y, std::vector<float>(expected.begin(), expected.begin() + rows * out)))
            << rows << " rows";
      }
      // Row r alone, read from its place in the batch.
      for (int r = 0; r < max_rows; ++r) {
        std::vector<float> y(static_cast<std::size_t>(out));
        k.dense_forward(x.data() + r * in, 1, in, wt.data(), bias.data(), out, y.data());
        EXPECT_TRUE(SameBits(y, std::vector<float>(expected.begin() + r * out, expected.begin() + (r + 1) * out)))
            << "row " << r;
      }
    }
  }

  // The attention sums: in increasing d (QueryKeys, then scaled) and increasing t.
  const int dims = 32, tokens = 42, stride = 48;
  const std::vector<float> q = random(dims);
  const std::vector<float> kt = random(static_cast<std::size_t>(dims * stride));
  const std::vector<float> w = random(tokens);
  const std::vector<float> v = random(static_cast<std::size_t>(tokens * stride));
  const float scale = 0.17677669f;
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    const DenseKernels& k = *DenseKernelsFor(isa);
    std::vector<float> logits(tokens), expected_logits(tokens);
    k.query_keys(q.data(), dims, kt.data(), tokens, stride, scale, logits.data());
    for (int t = 0; t < tokens; ++t) {
      float acc = 0.0f;
      for (int d = 0; d < dims; ++d) {
        acc = MultiplyAdd(k.fuses_multiply_add, acc, q[static_cast<std::size_t>(d)],
                          kt[static_cast<std::size_t>(d * stride + t)]);
      }
      expected_logits[static_cast<std::size_t>(t)] = acc * scale;
    }
    EXPECT_TRUE(SameBits(logits, expected_logits));
    std::vector<float> sum(dims), expected_sum(dims);
    k.weight_values(w.data(), tokens, v.data(), stride, dims, sum.data());
    for (int d = 0; d < dims; ++d) {
      float acc = 0.0f;
      for (int t = 0; t < tokens; ++t) {
        acc = MultiplyAdd(k.fuses_multiply_add, acc, w[static_cast<std::size_t>(t)],
                          v[static_cast<std::size_t>(t * stride + d)]);
      }
      expected_sum[static_cast<std::size_t>(d)] = acc;
    }
    EXPECT_TRUE(SameBits(sum, expected_sum));
  }
}

// The blocks load and store whole SIMD vectors; Eigen guarantees only 16-byte alignment and
// a row of x, wt or y starts wherever its width puts it. Every offset of every buffer gives
// the same bits as the aligned call.
TEST(DenseKernelsTest, EveryVariantGivesTheSameBitsAtAnyFloatOffset) {
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  const int rows = 7, in = 19, out = 160;  // 4 + 2 + 1 rows; full blocks and a column tail
  const auto random = [&](std::size_t n) {
    std::vector<float> v(n);
    for (float& x : v) x = normal(rng);
    return v;
  };
  const std::vector<float> x = random(rows * in), wt = random(in * out), bias = random(out);
  // `v` copied to start `offset` floats into a fresh buffer.
  const auto shifted = [](const std::vector<float>& v, int offset) {
    std::vector<float> s(v.size() + static_cast<std::size_t>(offset));
    std::copy(v.begin(), v.end(), s.begin() + offset);
    return s;
  };
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    const DenseKernels& k = *DenseKernelsFor(isa);
    std::vector<float> expected(rows * out);
    k.dense_forward(x.data(), rows, in, wt.data(), bias.data(), out, expected.data());
    for (int offset = 1; offset < 16; offset += 5) {
      const std::vector<float> xs = shifted(x, offset), wts = shifted(wt, offset), bs = shifted(bias, offset);
      std::vector<float> ys(rows * out + static_cast<std::size_t>(offset));
      k.dense_forward(xs.data() + offset, rows, in, wts.data() + offset, bs.data() + offset, out, ys.data() + offset);
      EXPECT_TRUE(SameBits(std::vector<float>(ys.begin() + offset, ys.end()), expected)) << "offset " << offset;
    }
  }
}

TEST_F(PredictorParityTest, RefusesBadObservations) {
  PointCloud tiny;
  tiny.points.resize(3, Eigen::Vector3f::Zero());
  std::vector<float> short_instruction(5, 0.1f);
  auto status = model_->Encode({{&tiny, &grippers_[0], &instructions_[0], PoseOf(0)}}).status();
  EXPECT_NE(status.message().find("scene has 3 points"), std::string::npos) << status.message();
  status = model_->Encode({{&scenes_[0], &grippers_[0], &short_instruction, PoseOf(0)}}).status();
  EXPECT_NE(status.message().find("instruction has 5 values"), std::string::npos) << status.message();
  PointCloud bad = scenes_[0];
  bad.points[7].x() = std::nanf("");
  EXPECT_FALSE(model_->Encode({{&bad, &grippers_[0], &instructions_[0], PoseOf(0)}}).ok());
  // Encode works two requests at a time; the error still names the index in the batch.
  std::vector<Observation> batch(6, Observation{&scenes_[0], &grippers_[0], &instructions_[0], PoseOf(0)});
  batch[5].scene = &tiny;
  status = model_->Encode(batch).status();
  EXPECT_NE(status.message().find("request 5: scene has 3 points"), std::string::npos) << status.message();
  auto encoded = model_->Encode({{&scenes_[0], &grippers_[0], &instructions_[0], PoseOf(0)}});
  ASSERT_TRUE(encoded.ok());
  std::vector<StepOutput> out;
  EXPECT_FALSE(model_->Step({{&(*encoded)[0], actions_.data(), 100}}, &out).ok());
  EXPECT_FALSE(model_->Step({{&(*encoded)[0], actions_.data(), -1}}, &out).ok());
}

// GELU, SiLU and softmax: close to the exact functions on every variant, each element the
// same whatever the array around it, and the same bits on AVX2 and AVX-512.
TEST(DenseKernelsTest, ActivationsAndSoftmaxOnEveryVariant) {
  std::vector<float> input;
  for (int i = 0; i <= 400; ++i) input.push_back(-10.0f + 0.05f * static_cast<float>(i) + 1e-3f * static_cast<float>(i % 7));
  input.push_back(-90.0f);
  input.push_back(30.0f);
  const int n = static_cast<int>(input.size());
  std::map<PredictorIsa, std::vector<float>> gelus, silus, softmaxes;
  for (const PredictorIsa isa : SupportedIsas()) {
    SCOPED_TRACE(PredictorIsaName(isa));
    const DenseKernels& k = *DenseKernelsFor(isa);
    std::vector<float> gelu = input, silu = input;
    k.gelu(gelu.data(), n);
    k.silu(silu.data(), n);
    for (int i = 0; i < n; ++i) {
      const double x = input[static_cast<std::size_t>(i)];
      const double exact_gelu = 0.5 * x * (1.0 + std::erf(x / std::sqrt(2.0)));
      const double exact_silu = x / (1.0 + std::exp(-x));
      EXPECT_NEAR(gelu[static_cast<std::size_t>(i)], exact_gelu, 2e-6 * std::max(1.0, std::abs(exact_gelu))) << x;
      EXPECT_NEAR(silu[static_cast<std::size_t>(i)], exact_silu, 2e-6 * std::max(1.0, std::abs(exact_silu))) << x;
      float one = input[static_cast<std::size_t>(i)];
      k.gelu(&one, 1);
      EXPECT_EQ(std::memcmp(&one, &gelu[static_cast<std::size_t>(i)], sizeof(float)), 0) << x;
      one = input[static_cast<std::size_t>(i)];
      k.silu(&one, 1);
      EXPECT_EQ(std::memcmp(&one, &silu[static_cast<std::size_t>(i)], sizeof(float)), 0) << x;
    }
    for (const int size : {1, 7, 16, 42, 57}) {
      std::vector<float> v(input.begin() + 300, input.begin() + 300 + size);
      k.softmax(v.data(), size);
      const double max = *std::max_element(input.begin() + 300, input.begin() + 300 + size);
      double total = 0;
      for (int i = 0; i < size; ++i) total += std::exp(input[static_cast<std::size_t>(300 + i)] - max);
      for (int i = 0; i < size; ++i) {
        EXPECT_NEAR(v[static_cast<std::size_t>(i)], std::exp(input[static_cast<std::size_t>(300 + i)] - max) / total,
                    1e-6) << size;
      }
      if (size == 42) softmaxes[isa] = v;
    }
    gelus[isa] = gelu;
    silus[isa] = silu;
  }
  if (gelus.count(PredictorIsa::kAvx2) != 0 && gelus.count(PredictorIsa::kAvx512) != 0) {
    EXPECT_TRUE(SameBits(gelus[PredictorIsa::kAvx2], gelus[PredictorIsa::kAvx512]));
    EXPECT_TRUE(SameBits(silus[PredictorIsa::kAvx2], silus[PredictorIsa::kAvx512]));
    EXPECT_TRUE(SameBits(softmaxes[PredictorIsa::kAvx2], softmaxes[PredictorIsa::kAvx512]));
  }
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
    tensors_.clear();  // SetUp runs again inside a test to start over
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

// ---- proprioception ------------------------------------------------------------------------

TEST_F(MalformedModelTest, ProprioceptionIsABooleanAndNeedsItsTensors) {
  config_["proprioception"] = "yes";
  EXPECT_NE(LoadError().find("field 'proprioception' must be a boolean"), std::string::npos);
  SetUp();
  config_["proprioception"] = true;
  EXPECT_NE(LoadError().find("missing tensor 'proprio_token."), std::string::npos);
  SetUp();
  tensors_.push_back(FloatTensor("proprio_token.weight", {128, 9}, std::vector<float>(128 * 9, 0.0f)));
  tensors_.push_back(FloatTensor("proprio_token.bias", {128}, std::vector<float>(128, 0.0f)));
  EXPECT_NE(LoadError().find("unexpected tensor 'proprio_token."), std::string::npos) << "without the config's word";
}

// A model with proprioception: the default model's weights plus a proprio_token layer of seeded
// random weights. Its encode must equal the default model's with the instruction token's
// bias moved by that layer's output for the pose, and must read the pose.
class ProprioceptionTest : public MalformedModelTest {
 protected:
  // These models read the gripper cloud as given, whichever frame the default model reads it in.
  void SetUp() override {
    MalformedModelTest::SetUp();
    config_.erase("gripper_frame_origin_m");
  }
  std::shared_ptr<const NoisePredictor> Write(const std::string& name) {
    const fs::path dir = dir_ / name;
    fs::create_directories(dir);
    std::ofstream(dir / "config.json") << config_.dump(2);
    EXPECT_TRUE(WriteSafetensors((dir / "model.safetensors").string(), tensors_).ok());
    auto model = NoisePredictor::Load(dir.string());
    EXPECT_TRUE(model.ok()) << model.status().ToString();
    return model.ok() ? *model : nullptr;
  }
  static PointCloud Box(std::size_t count, float z, std::mt19937& rng) {
    std::uniform_real_distribution<float> u(-0.1f, 0.1f);
    PointCloud cloud;
    for (std::size_t i = 0; i < count; ++i) cloud.points.emplace_back(0.5f + u(rng), u(rng), z + u(rng) * 0.3f);
    return cloud;
  }
};

TEST_F(ProprioceptionTest, ThePoseMovesTheInstructionTokenThroughItsLayer) {
  const int c = config_["dim"].get<int>();
  std::mt19937 rng(11);
  std::normal_distribution<float> normal(0.0f, 0.3f);
  std::vector<float> weight(static_cast<std::size_t>(c * kActionDim)), bias(static_cast<std::size_t>(c));
  for (float& v : weight) v = normal(rng);
  for (float& v : bias) v = normal(rng);
  const std::vector<TensorToWrite> plain = tensors_;
  tensors_.push_back(FloatTensor("proprio_token.weight", {c, kActionDim}, weight));
  tensors_.push_back(FloatTensor("proprio_token.bias", {c}, bias));
  config_["proprioception"] = true;
  const auto proprioceptive = Write("proprioceptive");
  ASSERT_TRUE(proprioceptive);

  Pose pose;
  pose.position = Vector3(0.45, 0.05, 0.22);
  pose.orientation = Quaternion(Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitZ()));
  const auto action = ActionFromPose(proprioceptive->config().workspace, pose);
  tensors_ = plain;
  config_["proprioception"] = false;
  TensorToWrite& instruction_bias = Tensor("instruction_token.bias");
  std::vector<float> moved(static_cast<std::size_t>(c));
  std::memcpy(moved.data(), instruction_bias.data.data(), moved.size() * sizeof(float));
  for (int i = 0; i < c; ++i) {
    double shift = bias[static_cast<std::size_t>(i)];
    for (int k = 0; k < kActionDim; ++k) {
      shift += static_cast<double>(weight[static_cast<std::size_t>(i * kActionDim + k)]) * action[static_cast<std::size_t>(k)];
    }
    moved[static_cast<std::size_t>(i)] += static_cast<float>(shift);
  }
  instruction_bias = FloatTensor("instruction_token.bias", {c}, moved);
  const auto shifted = Write("shifted");
  ASSERT_TRUE(shifted);

  const PointCloud scene = Box(1024, 0.02f, rng), gripper = Box(256, 0.22f, rng);
  const std::vector<float> instruction(static_cast<std::size_t>(config_["instruction_dim"].get<int>()), 0.04f);
  auto a = proprioceptive->Encode({{&scene, &gripper, &instruction, &pose}});
  auto b = shifted->Encode({{&scene, &gripper, &instruction}});
  ASSERT_TRUE(a.ok() && b.ok());
  const std::vector<float> tokens = (*a)[0].Tokens();
  EXPECT_LE(MaxAbsDiff(tokens, (*b)[0].Tokens().data()), 1e-5f);

  Pose turned = pose;
  turned.orientation = Quaternion(Eigen::AngleAxisd(-0.7, Eigen::Vector3d::UnitZ()));
  auto c_turned = proprioceptive->Encode({{&scene, &gripper, &instruction, &turned}});
  ASSERT_TRUE(c_turned.ok());
  EXPECT_GT(MaxAbsDiff(tokens, (*c_turned)[0].Tokens().data()), 1e-2f) << "the pose must be read";

  const Status missing = proprioceptive->Encode({{&scene, &gripper, &instruction}}).status();
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("request 0: gripper_pose is missing"), std::string::npos) << missing.message();
  Pose broken = pose;
  broken.position.x() = std::nan("");
  EXPECT_NE(proprioceptive->Encode({{&scene, &gripper, &instruction, &broken}}).status().message().find(
                "gripper_pose is not finite"),
            std::string::npos);
}

// ---- the gripper cloud in the gripper's frame ------------------------------------------------

// The default model's weights with and without gripper_frame_origin_m. With it, the model must
// read a gripper cloud as the one without it reads that cloud moved into the gripper's frame by
// hand, and so see no difference when the gripper and its pose move together.
class GripperFrameTest : public ProprioceptionTest {
 protected:
  static constexpr double kOrigin[3] = {0.5, 0.0, 0.26};
  std::shared_ptr<const NoisePredictor> WriteFramed(const std::string& name) {
    const nlohmann::json plain = config_;
    config_["gripper_frame_origin_m"] = {kOrigin[0], kOrigin[1], kOrigin[2]};
    auto model = Write(name);
    config_ = plain;
    return model;
  }
  static PointCloud Moved(const PointCloud& cloud, const Pose& motion) {
    PointCloud out;
    for (const auto& p : cloud.points) out.points.push_back(motion.Apply(p.cast<double>()).cast<float>());
    return out;
  }
};

TEST_F(GripperFrameTest, TheGripperCloudIsReadInTheGrippersFrame) {
  const auto world = Write("world");
  const auto framed = WriteFramed("framed");
  ASSERT_TRUE(world && framed);
  ASSERT_TRUE(framed->config().gripper_frame_origin_m.has_value());
  std::mt19937 rng(5);
  const PointCloud scene = Box(1024, 0.02f, rng), gripper = Box(256, 0.25f, rng);
  const std::vector<float> instruction(static_cast<std::size_t>(config_["instruction_dim"].get<int>()), 0.04f);
  Pose pose;
  pose.position = Vector3(0.42, 0.08, 0.27);
  pose.orientation = Quaternion(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.6, 0.8, 0.0)) *
                                Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()));

  // By hand: R^T (p - t) + origin.
  PointCloud by_hand;
  const Eigen::Matrix3d r = pose.orientation.toRotationMatrix();
  for (const auto& p : gripper.points) {
    const Eigen::Vector3d g = r.transpose() * (p.cast<double>() - Eigen::Vector3d(pose.position)) +
                              Eigen::Vector3d(kOrigin[0], kOrigin[1], kOrigin[2]);
    by_hand.points.push_back(g.cast<float>());
  }
  auto read = framed->Encode({{&scene, &gripper, &instruction, &pose}});
  auto expected = world->Encode({{&scene, &by_hand, &instruction}});
  ASSERT_TRUE(read.ok() && expected.ok()) << read.status().ToString();
  const std::vector<float> tokens = (*read)[0].Tokens();
  EXPECT_LE(MaxAbsDiff(tokens, (*expected)[0].Tokens().data()), 1e-4f);

  // The gripper turned and moved with the cloud it holds: the same tokens for the framed
  // model, other tokens for the one that reads the cloud as given.
  Pose motion;
  motion.position = Vector3(0.03, -0.05, 0.01);
  motion.orientation = Quaternion(Eigen::AngleAxisd(2.0, Eigen::Vector3d::UnitZ()));
  const PointCloud moved = Moved(gripper, motion);
  const Pose moved_pose = motion * pose;
  auto framed_moved = framed->Encode({{&scene, &moved, &instruction, &moved_pose}});
  auto world_moved = world->Encode({{&scene, &moved, &instruction}});
  auto world_still = world->Encode({{&scene, &gripper, &instruction}});
  ASSERT_TRUE(framed_moved.ok() && world_moved.ok() && world_still.ok());
  EXPECT_LE(MaxAbsDiff(tokens, (*framed_moved)[0].Tokens().data()), 1e-4f);
  EXPECT_GT(MaxAbsDiff((*world_still)[0].Tokens(), (*world_moved)[0].Tokens().data()), 1e-2f);

  const Status missing = framed->Encode({{&scene, &gripper, &instruction}}).status();
  EXPECT_EQ(missing.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(missing.message().find("request 0: gripper_pose is missing: the model reads the gripper's pose "
                                   "(gripper_frame_origin_m)"),
            std::string::npos)
      << missing.message();
}

TEST_F(GripperFrameTest, TheOriginIsThreeFiniteNumbersOrNull) {
  config_["gripper_frame_origin_m"] = "up";
  EXPECT_NE(LoadError().find("field 'gripper_frame_origin_m' must be an array of 3 numbers"), std::string::npos);
  SetUp();
  config_["gripper_frame_origin_m"] = {0.5, 0.0};
  EXPECT_NE(LoadError().find("field 'gripper_frame_origin_m' must be an array of 3 numbers"), std::string::npos);
  SetUp();
  config_["gripper_frame_origin_m"] = {0.5, 0.0, "high"};
  EXPECT_NE(LoadError().find("field 'gripper_frame_origin_m' must hold 3 finite numbers"), std::string::npos);
  SetUp();
  config_["gripper_frame_origin_m"] = nullptr;  // as absent: the cloud as given, no pose needed
  const auto model = Write("null_origin");
  ASSERT_TRUE(model);
  EXPECT_FALSE(model->config().gripper_frame_origin_m.has_value());
  std::mt19937 rng(6);
  const PointCloud scene = Box(1024, 0.02f, rng), gripper = Box(256, 0.25f, rng);
  const std::vector<float> instruction(static_cast<std::size_t>(config_["instruction_dim"].get<int>()), 0.04f);
  EXPECT_TRUE(model->Encode({{&scene, &gripper, &instruction}}).ok());
}

}  // namespace
}  // namespace adpro
