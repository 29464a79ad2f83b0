// Dense building blocks of the predictor, on row-major float matrices (one row per token),
// matching torch.nn semantics: Linear y = x W^T + b with W stored (out, in) as PyTorch does.
#pragma once
#include <cmath>

#include <Eigen/Core>

#include "dense.h"

namespace adpro::predictor_internal {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowVector = Eigen::Matrix<float, 1, Eigen::Dynamic>;

struct Linear {
  RowMatrix weight;            // (out, in), as PyTorch stores it
  RowVector bias;              // (out)
  RowMatrix weight_transposed; // (in, out): what DenseForward reads; set by Prepare()
  Eigen::Index in() const { return weight.cols(); }
  Eigen::Index out() const { return weight.rows(); }
  void Prepare() { weight_transposed = weight.transpose(); }
};

struct LayerNormWeights {
  RowVector weight;
  RowVector bias;
};

inline constexpr float kLayerNormEps = 1e-5f;

// y = x W^T + b, every row of x (see dense.h for why this is not Eigen's product).
inline void ApplyLinear(const Linear& layer, const RowMatrix& x, RowMatrix* y) {
  y->resize(x.rows(), layer.out());
  DenseForward(x.data(), static_cast<int>(x.rows()), static_cast<int>(layer.in()), layer.weight_transposed.data(),
               layer.bias.data(), static_cast<int>(layer.out()), y->data());
}

// Row-wise LayerNorm without affine parameters (biased variance, as torch).
inline void NormalizeRows(const RowMatrix& x, RowMatrix* y) {
  y->resize(x.rows(), x.cols());
  const float inv_n = 1.0f / static_cast<float>(x.cols());
  for (Eigen::Index r = 0; r < x.rows(); ++r) {
    const float mean = x.row(r).sum() * inv_n;
    const float var = (x.row(r).array() - mean).square().sum() * inv_n;
    const float inv_std = 1.0f / std::sqrt(var + kLayerNormEps);
    y->row(r) = (x.row(r).array() - mean) * inv_std;
  }
}

inline void LayerNorm(const LayerNormWeights& w, const RowMatrix& x, RowMatrix* y) {
  NormalizeRows(x, y);
  for (Eigen::Index r = 0; r < y->rows(); ++r) {
    y->row(r).array() = y->row(r).array() * w.weight.array() + w.bias.array();
  }
}


// Element-wise activations and the softmax run in the dispatched kernels (dense.h): a
// scalar std::erf per element cost more than the step's matrix products at batch 32, and
// Eigen's packets at the baseline target are 4 floats wide.
inline void GeluInPlace(RowMatrix& m) { Gelu(m.data(), static_cast<long>(m.size())); }
inline void SiluInPlace(RowMatrix& m) { Silu(m.data(), static_cast<long>(m.size())); }
inline void ReluInPlace(RowMatrix& m) { m = m.cwiseMax(0.0f); }

// Softmax of v[0, n), in place (max-subtracted).
inline void SoftmaxInPlace(float* v, Eigen::Index n) { Softmax(v, static_cast<int>(n)); }

}  // namespace adpro::predictor_internal
