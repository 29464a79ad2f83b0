// The predictor's matrix product: y = x W^T + b for row-major x (rows x in) and the weight
// stored transposed, wt (in x out) row-major.
//
// Written out instead of calling Eigen's GEMM for two reasons:
//  * batch independence: every output element is bias + sum_k x[r][k] * wt[k][j], summed in
//    increasing k with multiply-adds (fused where the ISA has FMA), whatever the number of
//    rows and wherever row r sits in the batch. Eigen switches kernels with the matrix
//    shape (GEMV for one row, different tail kernels), so a request's result would change
//    in the last bits with the batch it shares, and a sampler can amplify that;
//  * no packing of the weights on every call (Eigen repacks the right-hand side each time,
//    which at batch 1-64 costs about as much as the product).
//
// These forward to the variant chosen at run time for this CPU (adpro/predictor/isa.h):
// one variant per process, so the guarantee above holds for every batch shape. The
// kernels themselves are in dense_kernels.inc.
#pragma once

namespace adpro::predictor_internal {

void DenseForward(const float* x, int rows, int in, const float* wt, const float* bias, int out, float* y);

// One query against a head's keys stored transposed: logits[t] = scale * sum_d q[d] kt[d][t]
// for kt (dims x tokens) row-major with row stride `kt_stride`.
void QueryKeys(const float* q, int dims, const float* kt, int tokens, int kt_stride, float scale, float* logits);

// out[d] = sum_t w[t] v[t][d] for v (tokens x dims) with row stride `v_stride`.
void WeightValues(const float* w, int tokens, const float* v, int v_stride, int dims, float* out);

// In place: GELU (erf form) and SiLU of v[0, n), and the softmax of v[0, n).
void Gelu(float* v, long n);
void Silu(float* v, long n);
void Softmax(float* v, int n);

}  // namespace adpro::predictor_internal
