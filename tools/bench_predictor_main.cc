// adpro-bench-predictor: benchmark B2 (../shared/BENCHMARKS.md). For batch sizes 1..64:
// time per denoising step, encode time per request, GFLOP/s, requests per second through
// the step, and the ratio to a plain Eigen GEMM of the largest layer's shape measured in the
// same run (for the best instruction set this CPU runs, as the predictor's dense kernels
// choose theirs). `--isa` runs the predictor on another of its kernel variants
// (adpro/predictor/isa.h). Inputs are real place-twin episodes.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "adpro/cloud/subsample.h"
#include "adpro/diffusion/noise_schedule.h"
#include "adpro/predictor/gemm_reference.h"
#include "adpro/predictor/isa.h"
#include "adpro/predictor/noise_predictor.h"
#include "adpro/task/place_twin.h"

namespace {

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Benchmark B2: the noise predictor's forward pass against a plain Eigen GEMM"};
  std::string model_dir = ADPRO_DEFAULT_MODEL_DIR;
  std::vector<int> batches = {1, 2, 4, 8, 16, 32, 64};
  int repetitions = 30;
  int encode_repetitions = 5;
  std::string json_path;
  std::string isa_name = "auto";
  app.add_option("--model", model_dir, "model version folder (config.json + model.safetensors)")->capture_default_str();
  app.add_option("--batches", batches, "batch sizes")->capture_default_str();
  app.add_option("--repetitions", repetitions, "timed repetitions per measurement (median)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--encode-repetitions", encode_repetitions, "timed encodes per batch size (median)")
      ->capture_default_str()->check(CLI::PositiveNumber);
  app.add_option("--json", json_path, "also write the results as JSON to this file");
  app.add_option("--isa", isa_name, "predictor kernel variant: auto (the best this CPU runs), baseline, avx2, avx512")
      ->capture_default_str()->check(CLI::IsMember({"auto", "baseline", "avx2", "avx512"}));
  CLI11_PARSE(app, argc, argv);
  if (isa_name != "auto") {
    bool set = false;
    for (const auto isa : {adpro::PredictorIsa::kBaseline, adpro::PredictorIsa::kAvx2, adpro::PredictorIsa::kAvx512}) {
      if (isa_name == adpro::PredictorIsaName(isa)) set = adpro::OverridePredictorIsa(isa);
    }
    if (!set) {
      std::fprintf(stderr, "adpro-bench-predictor: this CPU (or build) has no %s variant\n", isa_name.c_str());
      return 1;
    }
  }

  auto loaded = adpro::NoisePredictor::Load(model_dir);
  if (!loaded.ok()) {
    std::fprintf(stderr, "adpro-bench-predictor: %s\n", loaded.status().ToString().c_str());
    return 1;
  }
  const auto& model = **loaded;
  const adpro::PredictorConfig& cfg = model.config();
  const int max_batch = *std::max_element(batches.begin(), batches.end());

  // Real observations: validation-split episodes, subsampled as the server does.
  std::vector<adpro::PointCloud> scenes, grippers;
  std::vector<std::vector<float>> instructions;
  std::vector<adpro::Pose> gripper_poses;
  for (int i = 0; i < max_batch; ++i) {
    auto e = adpro::task::GeneratePlaceTwin({}, adpro::task::SplitSeeds(adpro::task::Split::kValidation).begin + static_cast<std::uint64_t>(i));
    if (!e.ok()) return 1;
    scenes.push_back(adpro::RandomSubsample(e->scene, static_cast<std::size_t>(cfg.scene_points), e->seed));
    grippers.push_back(adpro::RandomSubsample(e->gripper, static_cast<std::size_t>(cfg.gripper_points), e->seed + 1));
    instructions.push_back(e->instruction);
    gripper_poses.push_back(e->world_T_gripper_current);
  }
  std::mt19937_64 rng(1);
  const auto actions = adpro::GaussianNoise(static_cast<std::size_t>(max_batch * cfg.horizon * cfg.action_dim), rng);

  // The largest layer of the step: the AdaLN modulation, dim -> 4 dim (or the FFN if wider).
  const int inner = cfg.dim;
  const int cols = std::max(4 * cfg.dim, cfg.ffn_dim);
  const double step_flops = 2.0 * model.StepMacsPerRequest();
  const double encode_flops = 2.0 * model.EncodeMacsPerRequest();
  std::printf("model %s: %lld parameters; step %.2f MFLOP/request, encode %.1f MFLOP/request; "
              "reference GEMM (B x %d) * (%d x %d)\n",
              model_dir.c_str(), static_cast<long long>(model.ParameterCount()), step_flops / 1e6, encode_flops / 1e6,
              inner, inner, cols);
  const char* predictor_isa = adpro::PredictorIsaName(adpro::ActivePredictorIsa());
  const char* reference_isa = adpro::PredictorIsaName(adpro::ReferenceGemmIsa());
  std::printf("predictor kernels: %s (best on this CPU: %s); reference GEMM: Eigen, %s\n", predictor_isa,
              adpro::PredictorIsaName(adpro::BestPredictorIsa()), reference_isa);
  std::printf("%6s %12s %14s %12s %12s %12s %10s %12s\n", "batch", "step_ms", "step_req/s", "step_GF/s",
              "gemm_GF/s", "ratio", "x_batch1", "encode_ms/rq");
  nlohmann::json rows = nlohmann::json::array();
  double batch1_rps = 0;
  for (const int b : batches) {
    std::vector<adpro::Observation> observations;
    for (int i = 0; i < b; ++i) {
      observations.push_back({&scenes[static_cast<std::size_t>(i)], &grippers[static_cast<std::size_t>(i)],
                              &instructions[static_cast<std::size_t>(i)], &gripper_poses[static_cast<std::size_t>(i)]});
    }
    std::vector<double> encode_samples;
    std::vector<adpro::EncodedObservation> contexts;
    for (int r = 0; r < encode_repetitions; ++r) {
      const auto start = std::chrono::steady_clock::now();
      auto encoded = model.Encode(observations);
      encode_samples.push_back(Seconds(start));
      if (!encoded.ok()) return 1;
      contexts = std::move(*encoded);
    }
    std::vector<adpro::StepInput> inputs;
    for (int i = 0; i < b; ++i) {
      inputs.push_back({&contexts[static_cast<std::size_t>(i)],
                        actions.data() + static_cast<std::ptrdiff_t>(i * cfg.horizon * cfg.action_dim), 50});
    }
    std::vector<adpro::StepOutput> outputs;
    for (int w = 0; w < 5; ++w) (void)model.Step(inputs, &outputs);
    std::vector<double> step_samples;
    const int per_sample = std::max(1, 64 / b);
    for (int r = 0; r < repetitions; ++r) {
      const auto start = std::chrono::steady_clock::now();
      for (int k = 0; k < per_sample; ++k) (void)model.Step(inputs, &outputs);
      step_samples.push_back(Seconds(start) / per_sample);
    }
    const double step_s = Median(step_samples);
    const double gemm_s = adpro::ReferenceGemmSeconds(b, inner, cols, repetitions);
    const double step_gflops = step_flops * b / step_s / 1e9;
    const double gemm_gflops = 2.0 * b * inner * cols / gemm_s / 1e9;
    const double rps = b / step_s;
    if (b == 1) batch1_rps = rps;
    const double encode_ms = Median(encode_samples) / b * 1e3;
    std::printf("%6d %12.4f %14.0f %12.2f %12.2f %12.2f %10.2f %12.3f\n", b, step_s * 1e3, rps, step_gflops,
                gemm_gflops, step_gflops / gemm_gflops, batch1_rps > 0 ? rps / batch1_rps : 0.0, encode_ms);
    rows.push_back({{"batch", b}, {"step_ms", step_s * 1e3}, {"step_requests_per_s", rps},
                    {"step_gflops", step_gflops}, {"gemm_gflops", gemm_gflops},
                    {"ratio_to_gemm", step_gflops / gemm_gflops},
                    {"throughput_vs_batch1", batch1_rps > 0 ? rps / batch1_rps : 0.0},
                    {"encode_ms_per_request", encode_ms}});
  }
  if (!json_path.empty()) {
    std::ofstream(json_path) << nlohmann::json{{"model", model_dir}, {"parameters", model.ParameterCount()},
                                               {"step_mflop_per_request", step_flops / 1e6},
                                               {"encode_mflop_per_request", encode_flops / 1e6},
                                               {"gemm_shape", {"batch", inner, cols}},
                                               {"predictor_isa", predictor_isa}, {"reference_isa", reference_isa},
                                               {"rows", rows}}
                                     .dump(2)
                             << "\n";
  }
  return 0;
}
