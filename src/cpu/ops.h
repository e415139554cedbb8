// ops.h — the non-GEMM operators of DistilBERT, the MDM decoder and the T2M
// evaluator, on contiguous f32 rows. Each op has a _scalar version, always
// compiled, as the oracle for its SIMD twin. Row-parallel ops take a pool and
// split rows, so results do not depend on the thread count. In-place is
// allowed where y == x.
#pragma once

#include "core/common.h"
#include "core/pool.h"

namespace multiact {

// y = (x - mean) / sqrt(var + eps) * gamma + beta per row of n (biased variance).
void layer_norm(pool* p, const float* x, int64_t rows, int64_t n, const float* gamma, const float* beta,
                float eps, float* y);
void layer_norm_scalar(const float* x, int64_t rows, int64_t n, const float* gamma, const float* beta,
                       float eps, float* y);

// In place, per row of n: x = softmax(scale * x) with keys where mask[k] != 0
// excluded (probability exactly 0). mask may be null. A row with every key
// masked becomes all zeros (never NaN).
void softmax_rows(pool* p, float* x, int64_t rows, int64_t n, float scale, const uint8_t* mask);
void softmax_rows_scalar(float* x, int64_t rows, int64_t n, float scale, const uint8_t* mask);

// Elementwise, in place on n values.
void gelu(float* x, int64_t n);         // exact: 0.5 x (1 + erf(x / sqrt 2))
void gelu_scalar(float* x, int64_t n);
// dx += dy * gelu'(x), the exact derivative Phi(x) + x phi(x) (mathf::gelu_grad)
void gelu_backward(const float* x, const float* dy, float* dx, int64_t n);
void gelu_backward_scalar(const float* x, const float* dy, float* dx, int64_t n);
// dx += the gradient of layer_norm's input for its output gradient dy, one row of n
// (gamma may be null; the layer norm's mean and variance are recomputed from x)
void layer_norm_backward(const float* x, const float* dy, int64_t n, const float* gamma, float eps, float* dx);
void layer_norm_backward_scalar(const float* x, const float* dy, int64_t n, const float* gamma, float eps,
                                float* dx);
void silu(float* x, int64_t n);         // x * sigmoid(x)
void leaky_relu(float* x, int64_t n, float slope);
void add_inplace(float* y, const float* x, int64_t n);      // y += x
void mul_inplace(float* y, const float* x, int64_t n);      // y *= x
void scale_inplace(float* y, float s, int64_t n);           // y *= s
void add_row_broadcast(float* y, int64_t rows, int64_t n, const float* row);  // y[r, :] += row

// out[i, :] = table[ids[i], :], table [vocab, n] f32; returns false if an id is out of range.
bool embedding_gather(const float* table, int64_t vocab, int64_t n, const int32_t* ids, int64_t count,
                      float* out);

// 1-D convolution, channels-last: x [L_in][C_in], W [C_out][C_in][K] (PyTorch
// Conv1d layout), bias [C_out], y [L_out][C_out], L_out = (L_in + 2 pad - K) / stride + 1.
int64_t conv1d_out_len(int64_t L_in, int64_t K, int64_t stride, int64_t pad);
void conv1d(pool* p, const float* x, int64_t L_in, int64_t C_in, const float* W, const float* bias, int64_t C_out,
            int64_t K, int64_t stride, int64_t pad, float* y);

// One step of a PyTorch nn.GRU cell (gate order r, z, n):
//   gi = W_ih x + b_ih, gh = W_hh h + b_hh   (each [3H], precomputed by the caller)
//   r = σ(gi_r + gh_r), z = σ(gi_z + gh_z), n = tanh(gi_n + r ⊙ gh_n), h' = (1 - z) ⊙ n + z ⊙ h
void gru_combine(const float* gi, const float* gh, const float* h, int64_t H, float* h_out);

}  // namespace multiact
