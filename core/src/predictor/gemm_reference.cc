#include "adpro/predictor/gemm_reference.h"

#include <algorithm>
#include <chrono>
#include <vector>

#include "layers.h"

namespace adpro {

double ReferenceGemmSeconds(int rows, int inner, int cols, int repetitions) {
  using predictor_internal::RowMatrix;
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

}  // namespace adpro
