// kernels_impl.h — internal: the per-ISA kernel table behind kernels.h.
//
// Canonical arithmetic (the determinism contract; every ISA and the scalar
// oracle follow it exactly, so results are bit-identical across thread
// counts, tile positions and even across ISAs):
//   f32/f16/bf16: acc = 0; for k = 0..K-1: acc = fma(x[k], float(w[k]), acc)
//                 linear: y = acc + bias;  gemm_nt: c = alpha * acc;
//                 gemm_nn: c = accumulate ? c + acc : acc
//   q8_0:         acc = 0; for block b in order: isum = sum of int8 products (exact int32),
//                 acc = fma(float(isum), d_x[b] * d_w[b], acc);  y = acc + bias
// A SIMD kernel vectorizes across output elements, never across k.
#pragma once

#include "cpu/kernels.h"

namespace multiact {
namespace kimpl {

struct ktable {
    const char* name;
    // y[0:M, n0:n1] of a linear layer with f32, f16 or bf16 weights.
    void (*linear_fp)(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                      int64_t ldy, int64_t n0, int64_t n1);
    // Q8_0: activations quantized once into an ISA-specific layout.
    size_t (*q8_x_bytes)(int64_t M, int64_t K);
    void (*q8_prepare)(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t M, void* xq);
    void (*linear_q8)(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                      int64_t n0, int64_t n1);
    // Rectangles [m0, m1) x [n0, n1) of the attention products.
    void (*gemm_nt)(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                    int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc);
    void (*gemm_nn)(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                    const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate);
    float (*dot_f32)(int64_t n, const float* x, const float* y);
    float (*dot_q8_0)(int64_t n, const block_q8_0* x, const block_q8_0* y);
    void (*quantize_row_q8_0)(const float* x, block_q8_0* y, int64_t n);
};

extern const ktable kt_scalar;
#if defined(__x86_64__) || defined(__i386__)
extern const ktable kt_avx2;         // defined when kernels_avx2.cpp sees AVX2+FMA+F16C
extern const ktable kt_avx512;       // defined when kernels_avx512.cpp sees AVX-512 F/BW/VL/DQ
extern const ktable kt_avx512_vnni;  // same file; int8 kernels use VPDPBUSD
#endif
#if defined(__aarch64__) && defined(__ARM_NEON)
extern const ktable kt_neon;
#endif

// The table in use (compile-time choice, or chosen at first call with MULTIACT_DISPATCH=1).
const ktable& active();
// Every compiled table this CPU can run, scalar first (for tests); returns the count (<= 8).
int usable_tables(const ktable* out[8]);

#if defined(__x86_64__) || defined(__i386__)
// AVX2 Q8_0 pieces (block_q8_0 rows + f32 scales), shared with the AVX-512 table without VNNI.
void quantize_row_q8_0_avx2(const float* x, block_q8_0* y, int64_t n);
size_t q8_x_bytes_avx2(int64_t M, int64_t K);
void q8_prepare_avx2(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t M, void* xq);
float dot_q8_0_avx2(int64_t n, const block_q8_0* x, const block_q8_0* y);
void linear_q8_avx2(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                    int64_t n0, int64_t n1);
#endif

// The scalar table's entries, which SIMD tables may reuse.
void linear_fp_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                      int64_t ldy, int64_t n0, int64_t n1);
size_t q8_x_bytes_scalar(int64_t M, int64_t K);
void q8_prepare_scalar(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t M, void* xq);
void linear_q8_scalar(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                      int64_t n0, int64_t n1);
void gemm_nt_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                         int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc);
void gemm_nn_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                         const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate);

// Q8_0 activations as unsigned bytes q + 128 with f32 scales, the layout the
// VPDPBUSD (u8 x s8) kernels read: per row, nb scales then K bytes, rows 64-byte aligned.
struct q8u_layout {
    int64_t nb, row_stride;  // bytes per row
    explicit q8u_layout(int64_t K) : nb(K / QK8_0), row_stride((int64_t)align_up((uint64_t)(nb * 4 + K), 64)) {}
    float* d(void* base, int64_t m) const { return (float*)((uint8_t*)base + m * row_stride); }
    uint8_t* q(void* base, int64_t m) const { return (uint8_t*)base + m * row_stride + nb * 4; }
    const float* d(const void* base, int64_t m) const { return (const float*)((const uint8_t*)base + m * row_stride); }
    const uint8_t* q(const void* base, int64_t m) const { return (const uint8_t*)base + m * row_stride + nb * 4; }
};

}  // namespace kimpl
}  // namespace multiact
