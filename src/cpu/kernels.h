// kernels.h — the matrix kernels every model runs on. Each has a _scalar
// version, always compiled, which is the test oracle for the SIMD versions
// (AVX2+FMA, AVX-512, NEON) of the backend that cpu/isa.h picks. Determinism
// rule: the value of every output element is computed by one fixed sequence
// of operations that does not depend on which thread or tile produced it, so
// any thread count gives identical bits.
#pragma once

#include "core/common.h"
#include "core/pool.h"

namespace multiact {

// ---- linear layers: y[m, r] = bias[r] + sum_k x[m, k] * W[r, k]
// W is [rows = out, cols = in] of any storage type; x is f32 [M, cols] with
// row stride ldx; y is f32 [M, rows] with row stride ldy; bias may be null.
// For Q8_0 weights, x is quantized to Q8_0 once per call into scratch.
size_t linear_scratch_bytes(const weight& W, int64_t M);
void   linear(pool* p, const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
              int64_t ldy, void* scratch);
// Weights pre-packed once (at load) into the active backend's layout (Q8_0 on
// avx512-vnni; other types and backends have no packed form: bytes = 0).
// linear_packed gives the bits of linear; with packed == null, or data packed
// by a backend that is no longer the active one, it is linear.
size_t linear_pack_bytes(const weight& W);
void   linear_pack(const weight& W, void* dst);  // dst: linear_pack_bytes(W) bytes, 64-byte aligned
void   linear_packed(pool* p, const weight& W, const void* packed, const float* bias, const float* x, int64_t ldx,
                     int64_t M, float* y, int64_t ldy, void* scratch);
// Same, no threads, scalar oracle.
void   linear_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                     int64_t ldy, void* scratch);

// ---- bf16 dot (compute mode bf16; canonical arithmetic in cpu/isa.h)
// Weights (f32, f16 or bf16; not Q8_0: bytes = 0) packed once into 16-row
// panels: word (g * pairs + p) * 16 + i holds bf(W[16 g + i][2p]) in its low
// half and bf(W[16 g + i][2p + 1]) in its high half (zero past rows or cols),
// pairs = ceil(cols / 2). The layout is the same for every backend.
size_t linear_bf16_pack_bytes(const weight& W);
void   linear_bf16_pack(const weight& W, void* dst);  // dst 64-byte aligned
// Scratch of linear_bf16: the M activation rows as bf16 pairs.
size_t linear_bf16_scratch_bytes(int64_t M, int64_t K);
void   linear_bf16(pool* p, const weight& W, const void* packed, const float* bias, const float* x, int64_t ldx,
                   int64_t M, float* y, int64_t ldy, void* scratch);
// The rule written out from W itself (no packing, no threads): the tests' oracle.
void   linear_bf16_ref(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                       int64_t ldy);

// ---- dense f32 products used by attention
// C[i, j] = alpha * sum_k A[i, k] * B[j, k]           (A·Bᵀ)  i < M, j < N
void gemm_nt_f32(pool* p, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                 const float* B, int64_t ldb, float* C, int64_t ldc);
// C[i, j] = (accumulate ? C[i, j] : 0) + sum_k A[i, k] * B[k, j]   (A·B)
void gemm_nn_f32(pool* p, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                 int64_t ldb, float* C, int64_t ldc, bool accumulate);
void gemm_nt_f32_scalar(int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                        const float* B, int64_t ldb, float* C, int64_t ldc);
void gemm_nn_f32_scalar(int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                        int64_t ldb, float* C, int64_t ldc, bool accumulate);

// ---- vector primitives
// sum_i x[i] y[i] with 16 lane sums (the row reductions' canonical order, cpu/isa.h).
float dot_f32(int64_t n, const float* x, const float* y);
float dot_f32_scalar(int64_t n, const float* x, const float* y);
// Q8_0 · Q8_0 over n elements (n % 32 == 0): int32 per block, scaled by d_x*d_y, summed in f32.
float dot_q8_0(int64_t n, const block_q8_0* x, const block_q8_0* y);
float dot_q8_0_scalar(int64_t n, const block_q8_0* x, const block_q8_0* y);
void  quantize_row_q8_0(const float* x, block_q8_0* y, int64_t n);  // SIMD twin of the _ref version

}  // namespace multiact
