// isa.h — internal: the CPU backends behind kernels.h and ops.h, and the one
// decision that picks the backend in use (isa.cpp).
//
// A backend carries both the matrix kernels and the row kernels, so the two
// can never come from different ISAs. Backends: scalar (always; the oracle),
// avx2 (AVX2+FMA+F16C), avx512 (F/BW/VL/DQ), avx512-vnni (int8 GEMM with
// VPDPBUSD), avx512-bf16 (avx512-vnni + the bf16 dot with VDPBF16PS), neon or
// neon-dotprod (aarch64). Compiled by the target flags
// (-march=native), or with MULTIACT_DISPATCH=1 every x86 backend is compiled
// (the Makefile gives isa_avx2.cpp / isa_avx512.cpp their -m flags) and the
// CPU is asked at run time. Both ways the CPU is asked once, and a backend is
// used only if the CPU (and OS) supports it. MULTIACT_KERNELS=<name> picks a
// lower usable backend (for tests); other values are ignored.
//
// Canonical arithmetic of the matrix kernels (the determinism contract; every
// backend follows it exactly, so results are bit-identical across thread
// counts, tile positions and backends):
//   f32/f16/bf16: acc = 0; for k = 0..K-1: acc = fma(x[k], float(w[k]), acc)
//                 linear: y = acc + bias;  gemm_nt: c = alpha * acc;
//                 gemm_nn: c = accumulate ? c + acc : acc
//   q8_0:         acc = 0; for block b in order: isum = sum of int8 products (exact int32),
//                 acc = fma(float(isum), d_x[b] * d_w[b], acc);  y = acc + bias
//   bf16 dot (compute mode bf16, kernels.h linear_bf16): bf(v) = v rounded to bf16 as
//                 VCVTNEPS2BF16 does (f32 denormal -> +-0, NaN -> quiet NaN, else RNE);
//                 x[m][k] and w[n][k] (f16 through its exact f32) are taken as bf(.), and an
//                 odd K gets one zero pair element. acc = 0; for each pair p in order:
//                 acc = st(acc, x[2p+1] w[2p+1]); acc = st(acc, x[2p] w[2p]); y = acc + bias,
//                 where st(a, q) = the exact a + q rounded (RNE) to 24 bits with an unbounded
//                 exponent, then +-0 (sign kept) if its magnitude is below 2^-126 (inputs below
//                 2^-126 count as +-0). This is VDPBF16PS per lane as measured on Zen 5 (odd
//                 element first, exact products, DAZ, FTZ after each add with tininess after
//                 rounding: fma under MXCSR FTZ|DAZ); test_bf16.cpp checks it on the CPU.
// A SIMD kernel vectorizes across output elements, never across k (the bf16
// pair is the one exception: its order above is part of the rule).
//
// Canonical arithmetic of the row kernels (also followed exactly by every
// backend: bit-identical to the scalar oracle, for finite inputs):
//   reductions over a row use ROW_LANES = 16 virtual lanes whatever the vector
//   width: lane j = element j, j + 16, j + 32, ... in order, starting at 0 (sum)
//   or -inf (max); then lane j combined with j + 8, j + 4, j + 2, j + 1 (lower
//   operand first); max(a, b) = a > b ? a : b.
//   softmax: v = mask ? -inf : x * scale; m = max16(v) (all -inf: zeros);
//            e = mathf::exp(v - m); x = e * (1 / sum16(e))
//   layer norm: mean = sum16(x) / n; var = sum16 of fma(d, d, .), d = x - mean,
//            / n; y = fma((x - mean) * (1 / sqrt(var + eps)), gamma or 1, beta or 0)
//   dot_f32: sum16 of fma(x, y, .)
//   gelu, silu: mathf::gelu, mathf::silu (core/mathf.h), per element;
//   gelu_backward: dx + dy * mathf::gelu_grad(x), a rounded product, then a rounded sum
//   layer norm backward: mean and r = 1 / sqrt(var + eps) as the layer norm; g = dy * gamma
//            (or dy); h = (x - mean) * r; m1 = sum16(g) / n; m2 = sum16 of fma(g, h, .) / n;
//            dx = dx + r * ((g - m1) - h * m2)
//   conv_tile: each output lane a = fma(w, x, a) in the order k, then i
//   quantize_row_q8_0: d = max|x| / 127, q = round half away from zero of x * (1 / d)
#pragma once

#include "core/common.h"
#include "core/pool.h"

#if defined(__x86_64__) || defined(__i386__)
#define MULTIACT_X86 1
#if MULTIACT_DISPATCH
#define MULTIACT_BUILD_AVX2 1
#define MULTIACT_BUILD_AVX512 1
#else
#if defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
#define MULTIACT_BUILD_AVX2 1
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__)
#define MULTIACT_BUILD_AVX512 1
#endif
#endif
#endif
#elif defined(__aarch64__) && defined(__ARM_NEON)
#define MULTIACT_BUILD_NEON 1
#endif

namespace multiact {
namespace isa {

// Output channels per conv1d tile and output steps per tile call.
constexpr int CONV_OB = 16;
constexpr int CONV_TB = 4;
// Virtual lanes of every row reduction (canonical arithmetic above).
constexpr int ROW_LANES = 16;

struct backend {
    const char* name;
    // ---- matrix kernels (canonical arithmetic)
    // y[0:M, n0:n1] of a linear layer with f32, f16 or bf16 weights.
    void (*linear_fp)(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                      int64_t ldy, int64_t n0, int64_t n1);
    // Q8_0: activations quantized once into a backend-specific layout.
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
    // ---- row kernels, one row of n each
    void (*softmax_row)(float* x, int64_t n, float scale, const uint8_t* mask);
    void (*layer_norm_row)(const float* x, int64_t n, const float* gamma, const float* beta, float eps, float* y);
    void (*gelu)(float* x, int64_t n);
    void (*silu)(float* x, int64_t n);
    // dx += dy * gelu'(x) per element, gelu' = mathf::gelu_grad (the tape's backward)
    void (*gelu_backward)(const float* x, const float* dy, float* dx, int64_t n);
    // y += x per element
    void (*add_row)(float* y, const float* x, int64_t n);
    // dx += the layer norm's input gradient for output gradient dy (gamma may be null)
    void (*layer_norm_backward_row)(const float* x, const float* dy, int64_t n, const float* gamma, float eps,
                                    float* dx);
    // acc[t][j] = sum_{k < nk} sum_{i < cc} Wp[(k * cc + i) * CONV_OB + j] * xr[t * nk + k][i]
    // for t < nt (1..CONV_TB), j < CONV_OB; each lane sums in the order k, then i.
    void (*conv_tile)(const float* Wp, int64_t nk, int64_t cc, const float* const* xr, int nt, float* acc);
    // ---- optional: Q8_0 weights pre-packed once (at load) into this backend's
    // panel layout; null when the backend reads block_q8_0 rows directly.
    // q8_pack_bytes: 0 = no packed form for this shape. linear_q8_packed takes
    // n0 a multiple of 16 and gives the bits of linear_q8.
    size_t (*q8_pack_bytes)(int64_t rows, int64_t cols);
    void (*q8_pack)(const weight& W, void* dst);
    void (*linear_q8_packed)(const weight& W, const void* packed, const float* bias, const void* xq, int64_t M,
                             float* y, int64_t ldy, int64_t n0, int64_t n1);
    // ---- bf16 dot (canonical arithmetic above) on the shared layouts of kernels.h:
    // activations as bf16 pairs (rows xs words apart), weights as 16-row panels of pairs.
    void (*bf16_prepare)(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, uint32_t* xb, int64_t xs);
    // y[0:M, n0:n1] (n0 a multiple of 16) of a weight with `pairs` k pairs.
    void (*linear_bf16)(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);
};

// What this CPU (and its OS) can run; detected once.
struct features {
    bool avx2;        // AVX2 + FMA + F16C, YMM state saved
    bool avx512;      // AVX-512 F/BW/VL/DQ (+ the above), ZMM state saved
    bool avx512vnni;  // + AVX512-VNNI
    bool avx512bf16;  // + AVX512-BF16 (CPUID.(7,1):EAX bit 5)
    bool neon, dotprod;
};
const features& cpu_features();

// The backend in use (chosen at the first call) and every usable one, scalar
// first, in order of preference; returns the count (<= kMaxBackends).
constexpr int kMaxBackends = 6;
const backend& active();
int usable_backends(const backend* out[kMaxBackends]);
// The choice for a MULTIACT_KERNELS value (null: none): that usable backend, else the best one.
const backend& pick(const char* want);
// Tests only: make b the backend in use (while no other thread runs kernels).
void force_backend(const backend& b);

extern const backend be_scalar;
#if MULTIACT_BUILD_AVX2
extern const backend be_avx2;
#endif
#if MULTIACT_BUILD_AVX512
extern const backend be_avx512;
extern const backend be_avx512_vnni;
extern const backend be_avx512_bf16;
#endif
#if MULTIACT_BUILD_NEON
extern const backend be_neon;  // "neon-dotprod" when compiled with the dot-product extension
#endif

// conv1d (ops.h) driven by a chosen backend's tile; the public conv1d uses active().
void conv1d_with(const backend& b, pool* p, const float* x, int64_t L_in, int64_t C_in, const float* W,
                 const float* bias, int64_t C_out, int64_t K, int64_t stride, int64_t pad, float* y);

// Scalar entries that SIMD backends reuse.
size_t q8_x_bytes_scalar(int64_t M, int64_t K);
void linear_q8_scalar(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                      int64_t n0, int64_t n1);
void bf16_prepare_scalar(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, uint32_t* xb, int64_t xs);
void linear_bf16_scalar(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);

#if MULTIACT_BUILD_AVX2
// AVX2 Q8_0 pieces (block_q8_0 rows + f32 scales), shared with the AVX-512 backend without VNNI.
void quantize_row_q8_0_avx2(const float* x, block_q8_0* y, int64_t n);
size_t q8_x_bytes_avx2(int64_t M, int64_t K);
void q8_prepare_avx2(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t M, void* xq);
float dot_q8_0_avx2(int64_t n, const block_q8_0* x, const block_q8_0* y);
void linear_q8_avx2(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                    int64_t n0, int64_t n1);
#endif
#if MULTIACT_BUILD_AVX2
// isa_bf16_avx2.cpp: the bf16 dot with f32 FMAs under MXCSR FTZ|DAZ (same bits as VDPBF16PS).
void linear_bf16_fma256(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);
#endif
#if MULTIACT_BUILD_AVX512
// isa_bf16_avx512.cpp: the bf16 rounding of activations (AVX-512F) and the VDPBF16PS GEMM.
void bf16_prepare_avx512(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, uint32_t* xb, int64_t xs);
void linear_bf16_dpbf16(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);
// The same bits with f32 FMAs under MXCSR FTZ|DAZ (AVX-512 without AVX512-BF16).
void linear_bf16_fma512(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);
#endif
#if MULTIACT_BUILD_NEON
// isa_bf16_neon.cpp: the bf16 dot with IEEE FMAs where they give the rule's bits, the scalar rule elsewhere.
void linear_bf16_neon(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                      int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1);
#endif

}  // namespace isa
}  // namespace multiact
