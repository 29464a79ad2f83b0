// Benchmark B2's compute ceiling: Eigen's float GEMM Y = X W^T, timed. Included by
// gemm_reference.cc (the predictor's baseline target) and by gemm_reference_module.cc,
// which is built once per x86-64 level as a separate shared module so that its Eigen code,
// compiled with AVX2 or AVX-512, cannot replace the predictor's baseline Eigen code at link
// time (FASTDDS.md, "Eigen, PCL and SIMD").
#include <algorithm>
#include <chrono>
#include <vector>

#include <Eigen/Core>

namespace {

double EigenGemmSeconds(int rows, int inner, int cols, int repetitions) {
  using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const RowMatrix x = RowMatrix::Random(rows, inner);
  const RowMatrix w = RowMatrix::Random(cols, inner);
  RowMatrix y(rows, cols);
  // Each timed sample runs enough products to last ~1 ms, so the clock's resolution and
  // the loop overhead do not count.
  const auto run = [&](int count) {
    for (int i = 0; i < count; ++i) y.noalias() = x * w.transpose();
  };
  run(10);
  const double flops = 2.0 * rows * inner * cols;
  const int per_sample = std::max(1, static_cast<int>(1e6 / std::max(flops / 50.0, 1.0)));  // ~1 ms at 50 GFLOP/s
  std::vector<double> samples;
  for (int r = 0; r < repetitions; ++r) {
    const auto start = std::chrono::steady_clock::now();
    run(per_sample);
    samples.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() / per_sample);
  }
  std::nth_element(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(samples.size() / 2), samples.end());
  // Keep the result observable so the products are not optimized away.
  volatile float sink = y(0, 0);
  (void)sink;
  return samples[samples.size() / 2];
}

}  // namespace
