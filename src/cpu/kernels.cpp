// kernels.cpp — scalar oracles, the public entry points (threading) and the
// choice of kernel table, at compile time or (MULTIACT_DISPATCH=1) at run time.
#include <cmath>

#include "cpu/kernels_impl.h"

#if MULTIACT_DISPATCH && (defined(__x86_64__) || defined(__i386__))
#include <cpuid.h>
#define MULTIACT_RUNTIME_DISPATCH 1
#endif

namespace multiact {

// ================================================================ scalar oracles

static inline float weight_at(const weight& W, int64_t r, int64_t k) {
    switch (W.typ) {
        case TYPE_F16: return f16_to_f32(static_cast<const uint16_t*>(W.data)[r * W.cols + k]);
        case TYPE_BF16: return bf16_to_f32(static_cast<const uint16_t*>(W.data)[r * W.cols + k]);
        default: return static_cast<const float*>(W.data)[r * W.cols + k];
    }
}

static inline int32_t isum_q8(const int8_t* a, const int8_t* b) {
    int32_t s = 0;
    for (int i = 0; i < QK8_0; i++) s += (int32_t)a[i] * (int32_t)b[i];
    return s;
}

float dot_q8_0_scalar(int64_t n, const block_q8_0* x, const block_q8_0* y) {
    float acc = 0.0f;
    for (int64_t b = 0; b < n / QK8_0; b++) {
        const float s = f16_to_f32(x[b].d) * f16_to_f32(y[b].d);
        acc = std::fma((float)isum_q8(x[b].qs, y[b].qs), s, acc);
    }
    return acc;
}

float dot_f32_scalar(int64_t n, const float* x, const float* y) {
    float acc = 0.0f;
    for (int64_t i = 0; i < n; i++) acc = std::fma(x[i], y[i], acc);
    return acc;
}

namespace kimpl {

void linear_fp_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                             int64_t ldy, int64_t n0, int64_t n1) {
    const int64_t K = W.cols;
    for (int64_t m = 0; m < M; m++) {
        const float* xm = x + m * ldx;
        for (int64_t n = n0; n < n1; n++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k++) acc = std::fma(xm[k], weight_at(W, n, k), acc);
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
    }
}

size_t q8_x_bytes_scalar(int64_t M, int64_t K) { return (size_t)(M * (K / QK8_0)) * sizeof(block_q8_0); }

void q8_prepare_scalar(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t, void* xq) {
    block_q8_0* q = static_cast<block_q8_0*>(xq);
    for (int64_t m = m0; m < m1; m++) quantize_row_q8_0_ref(x + m * ldx, q + m * (K / QK8_0), K);
}

void linear_q8_scalar(const weight& W, const float* bias, const void* xq, int64_t M, float* y, int64_t ldy,
                             int64_t n0, int64_t n1) {
    const int64_t nb = W.cols / QK8_0;
    const block_q8_0* xb = static_cast<const block_q8_0*>(xq);
    const block_q8_0* wb = static_cast<const block_q8_0*>(W.data);
    for (int64_t m = 0; m < M; m++) {
        for (int64_t n = n0; n < n1; n++) {
            const float acc = dot_q8_0_scalar(W.cols, xb + m * nb, wb + n * nb);
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
    }
}

void gemm_nt_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha,
                                const float* A, int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
    for (int64_t i = m0; i < m1; i++)
        for (int64_t j = n0; j < n1; j++) C[i * ldc + j] = alpha * dot_f32_scalar(K, A + i * lda, B + j * ldb);
}

void gemm_nn_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A,
                                int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    for (int64_t i = m0; i < m1; i++)
        for (int64_t j = n0; j < n1; j++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k++) acc = std::fma(A[i * lda + k], B[k * ldb + j], acc);
            C[i * ldc + j] = accumulate ? C[i * ldc + j] + acc : acc;
        }
}

const ktable kt_scalar = {
    "scalar",        linear_fp_scalar,   q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar, dot_f32_scalar,   dot_q8_0_scalar,   quantize_row_q8_0_ref,
};

// ================================================================ table choice

#if MULTIACT_RUNTIME_DISPATCH
static bool os_saves(uint64_t mask) {
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return false;  // OSXSAVE
    uint32_t lo, hi;
    __asm__ __volatile__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return ((((uint64_t)hi << 32) | lo) & mask) == mask;
}

static const ktable* choose_table() {
    __builtin_cpu_init();
    const bool avx = os_saves(0x6);        // XMM | YMM state
    const bool avx512 = os_saves(0xe6);    // + opmask, ZMM_Hi256, Hi16_ZMM
    if (avx512 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq") &&
        __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c"))
        return __builtin_cpu_supports("avx512vnni") ? &kt_avx512_vnni : &kt_avx512;
    if (avx && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && __builtin_cpu_supports("f16c"))
        return &kt_avx2;
    return &kt_scalar;
}

const ktable& active() {
    static const ktable* t = choose_table();
    return *t;
}
#else
const ktable& active() {
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__) && \
    defined(__FMA__) && defined(__F16C__)
#if defined(__AVX512VNNI__)
    return kt_avx512_vnni;
#else
    return kt_avx512;
#endif
#elif defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    return kt_avx2;
#elif defined(__aarch64__) && defined(__ARM_NEON)
    return kt_neon;
#else
    return kt_scalar;
#endif
}
#endif

#if !MULTIACT_RUNTIME_DISPATCH && defined(__AVX512F__)
static bool cpu_has_avx512_vnni() {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512vnni");
}
#endif

int usable_tables(const ktable* out[8]) {
    int n = 0;
    out[n++] = &kt_scalar;
#if MULTIACT_RUNTIME_DISPATCH
    const ktable* best = &active();
    if (best != &kt_scalar) out[n++] = &kt_avx2;
    if (best == &kt_avx512 || best == &kt_avx512_vnni) out[n++] = &kt_avx512;
    if (best == &kt_avx512_vnni) out[n++] = &kt_avx512_vnni;
#else
#if defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    out[n++] = &kt_avx2;
#endif
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__) && \
    defined(__FMA__) && defined(__F16C__)
    out[n++] = &kt_avx512;
    if (cpu_has_avx512_vnni()) out[n++] = &kt_avx512_vnni;
#endif
#if defined(__aarch64__) && defined(__ARM_NEON)
    out[n++] = &kt_neon;
#endif
#endif
    return n;
}

}  // namespace kimpl

// ================================================================ entry points

using kimpl::active;

size_t linear_scratch_bytes(const weight& W, int64_t M) {
    if (W.typ != TYPE_Q8_0 || M <= 0) return 0;
    const size_t a = kimpl::q8_x_bytes_scalar(M, W.cols), b = active().q8_x_bytes(M, W.cols);
    return (a > b ? a : b) + 64;
}

static void* align64(void* p) {
    return reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(p) + 63) & ~static_cast<uintptr_t>(63));
}

// Output columns per thread are multiples of this (whole SIMD vectors).
constexpr int64_t kColAlign = 16;
// Products smaller than this (multiply-adds) run on the calling thread: a
// hand-off costs more than the work. Results are the same either way.
constexpr double kMinParallelMacs = 1 << 20;

static pool* worth_threads(pool* p, int64_t M, int64_t N, int64_t K) {
    return (double)M * (double)N * (double)(K > 0 ? K : 1) < kMinParallelMacs ? nullptr : p;
}

void linear(pool* p, const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
            int64_t ldy, void* scratch) {
    if (M <= 0 || W.rows <= 0) return;
    const kimpl::ktable& kt = active();
    p = worth_threads(p, M, W.rows, W.cols);
    if (W.typ == TYPE_Q8_0) {
        if (!scratch) {  // contract violation: make it visible, never crash
            for (int64_t m = 0; m < M; m++)
                for (int64_t n = 0; n < W.rows; n++) y[m * ldy + n] = std::nanf("");
            return;
        }
        void* xq = align64(scratch);
        auto prep = [&](int ith, int nth) {
            int64_t b, e;
            split_range(M, ith, nth, &b, &e);
            if (b < e) kt.q8_prepare(x, ldx, W.cols, b, e, M, xq);
        };
        pool_for(p, prep);
        auto run = [&](int ith, int nth) {
            int64_t b, e;
            split_range(W.rows, ith, nth, &b, &e, kColAlign);
            if (b < e) kt.linear_q8(W, bias, xq, M, y, ldy, b, e);
        };
        pool_for(p, run);
        return;
    }
    auto run = [&](int ith, int nth) {
        int64_t b, e;
        split_range(W.rows, ith, nth, &b, &e, kColAlign);
        if (b < e) kt.linear_fp(W, bias, x, ldx, M, y, ldy, b, e);
    };
    pool_for(p, run);
}

void linear_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                   int64_t ldy, void* scratch) {
    if (M <= 0 || W.rows <= 0) return;
    if (W.typ == TYPE_Q8_0) {
        if (!scratch) {
            for (int64_t m = 0; m < M; m++)
                for (int64_t n = 0; n < W.rows; n++) y[m * ldy + n] = std::nanf("");
            return;
        }
        void* xq = align64(scratch);
        kimpl::q8_prepare_scalar(x, ldx, W.cols, 0, M, M, xq);
        kimpl::kt_scalar.linear_q8(W, bias, xq, M, y, ldy, 0, W.rows);
        return;
    }
    kimpl::kt_scalar.linear_fp(W, bias, x, ldx, M, y, ldy, 0, W.rows);
}

// Threads split the longer output side; every element's arithmetic is fixed
// by the canonical rule, so the split never changes results.
template <class Rect> static void split_rect(pool* p, int64_t M, int64_t N, int64_t K, Rect& rect) {
    p = worth_threads(p, M, N, K);
    auto run = [&](int ith, int nth) {
        int64_t b, e;
        if (N >= M || N >= 64 * nth) {
            split_range(N, ith, nth, &b, &e, kColAlign);
            if (b < e) rect(0, M, b, e);
        } else {
            split_range(M, ith, nth, &b, &e);
            if (b < e) rect(b, e, 0, N);
        }
    };
    pool_for(p, run);
}

void gemm_nt_f32(pool* p, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                 const float* B, int64_t ldb, float* C, int64_t ldc) {
    if (M <= 0 || N <= 0) return;
    const kimpl::ktable& kt = active();
    auto rect = [&](int64_t m0, int64_t m1, int64_t n0, int64_t n1) {
        kt.gemm_nt(m0, m1, n0, n1, K, alpha, A, lda, B, ldb, C, ldc);
    };
    split_rect(p, M, N, K, rect);
}

void gemm_nn_f32(pool* p, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                 int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    if (M <= 0 || N <= 0) return;
    const kimpl::ktable& kt = active();
    auto rect = [&](int64_t m0, int64_t m1, int64_t n0, int64_t n1) {
        kt.gemm_nn(m0, m1, n0, n1, K, A, lda, B, ldb, C, ldc, accumulate);
    };
    split_rect(p, M, N, K, rect);
}

void gemm_nt_f32_scalar(int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                        const float* B, int64_t ldb, float* C, int64_t ldc) {
    if (M > 0 && N > 0) kimpl::kt_scalar.gemm_nt(0, M, 0, N, K, alpha, A, lda, B, ldb, C, ldc);
}

void gemm_nn_f32_scalar(int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                        int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    if (M > 0 && N > 0) kimpl::kt_scalar.gemm_nn(0, M, 0, N, K, A, lda, B, ldb, C, ldc, accumulate);
}

float dot_f32(int64_t n, const float* x, const float* y) { return active().dot_f32(n, x, y); }
float dot_q8_0(int64_t n, const block_q8_0* x, const block_q8_0* y) { return active().dot_q8_0(n, x, y); }
void quantize_row_q8_0(const float* x, block_q8_0* y, int64_t n) { active().quantize_row_q8_0(x, y, n); }

}  // namespace multiact

extern "C" const char* multiact_kernel_name(void) { return multiact::kimpl::active().name; }
