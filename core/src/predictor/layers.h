// Dense building blocks of the predictor, on row-major float matrices (one row per token),
// matching torch.nn semantics: Linear y = x W^T + b with W stored (out, in) as PyTorch does.
#pragma once
#include <cmath>

#include <Eigen/Core>

namespace adpro::predictor_internal {

using RowMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowVector = Eigen::Matrix<float, 1, Eigen::Dynamic>;

struct Linear {
  RowMatrix weight;  // (out, in)
  RowVector bias;    // (out)
  Eigen::Index in() const { return weight.cols(); }
  Eigen::Index out() const { return weight.rows(); }
};

struct LayerNormWeights {
  RowVector weight;
  RowVector bias;
};

inline constexpr float kLayerNormEps = 1e-5f;

// y = x W^T + b, every row of x.
template <typename In>
void ApplyLinear(const Linear& layer, const Eigen::MatrixBase<In>& x, RowMatrix* y) {
  y->resize(x.rows(), layer.out());
  y->noalias() = x * layer.weight.transpose();
  y->rowwise() += layer.bias;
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

inline float Gelu(float x) { return 0.5f * x * (1.0f + std::erf(x * 0.70710678118654752f)); }
inline float Silu(float x) { return x / (1.0f + std::exp(-x)); }

template <typename M>
void GeluInPlace(Eigen::MatrixBase<M>& m) { m.derived() = m.derived().unaryExpr([](float v) { return Gelu(v); }); }
template <typename M>
void SiluInPlace(Eigen::MatrixBase<M>& m) { m.derived() = m.derived().unaryExpr([](float v) { return Silu(v); }); }
template <typename M>
void ReluInPlace(Eigen::MatrixBase<M>& m) { m.derived() = m.derived().cwiseMax(0.0f); }

// Softmax of a vector, in place (max-subtracted).
template <typename V>
void SoftmaxInPlace(Eigen::MatrixBase<V>& v) {
  const float max = v.maxCoeff();
  v.derived() = (v.derived().array() - max).exp().matrix();
  v.derived() /= v.sum();
}

}  // namespace adpro::predictor_internal
