// isa_scalar.cpp — the scalar backend: plain C++ oracles of every kernel,
// always compiled; the SIMD backends equal it bit for bit (the canonical
// arithmetic of isa.h).
#include <cmath>
#include <limits>

#include "core/mathf.h"
#include "cpu/bf16_rule.h"
#include "cpu/isa.h"
#include "cpu/kernels.h"

namespace multiact {

// ================================================================ matrix kernels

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

// 16 lanes, as the row reductions (isa.h).
float dot_f32_scalar(int64_t n, const float* x, const float* y) {
    float a[isa::ROW_LANES] = {};
    for (int64_t i = 0; i < n; i++) a[i % isa::ROW_LANES] = std::fma(x[i], y[i], a[i % isa::ROW_LANES]);
    for (int h = isa::ROW_LANES / 2; h >= 1; h /= 2)
        for (int j = 0; j < h; j++) a[j] = a[j] + a[j + h];
    return a[0];
}

namespace isa {
namespace {

void linear_fp_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                      int64_t ldy, int64_t n0, int64_t n1) {
    const int64_t K = W.cols;
    int64_t m = 0;
    for (; m + 4 <= M; m += 4) {  // four rows share each converted weight: four independent chains
        const float* xm = x + m * ldx;
        for (int64_t n = n0; n < n1; n++) {
            float a0 = 0.0f, a1 = 0.0f, a2 = 0.0f, a3 = 0.0f;
            for (int64_t k = 0; k < K; k++) {
                const float w = weight_at(W, n, k);
                a0 = std::fma(xm[k], w, a0);
                a1 = std::fma(xm[ldx + k], w, a1);
                a2 = std::fma(xm[2 * ldx + k], w, a2);
                a3 = std::fma(xm[3 * ldx + k], w, a3);
            }
            const float b = bias ? bias[n] : 0.0f;
            y[m * ldy + n] = bias ? a0 + b : a0;
            y[(m + 1) * ldy + n] = bias ? a1 + b : a1;
            y[(m + 2) * ldy + n] = bias ? a2 + b : a2;
            y[(m + 3) * ldy + n] = bias ? a3 + b : a3;
        }
    }
    for (; m < M; m++) {
        const float* xm = x + m * ldx;
        for (int64_t n = n0; n < n1; n++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k++) acc = std::fma(xm[k], weight_at(W, n, k), acc);
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
    }
}

void q8_prepare_scalar(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t, void* xq) {
    block_q8_0* q = static_cast<block_q8_0*>(xq);
    for (int64_t m = m0; m < m1; m++) quantize_row_q8_0_ref(x + m * ldx, q + m * (K / QK8_0), K);
}

void gemm_nt_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                         int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
    for (int64_t i = m0; i < m1; i++)
        for (int64_t j = n0; j < n1; j++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k++) acc = std::fma(A[i * lda + k], B[j * ldb + k], acc);
            C[i * ldc + j] = alpha * acc;
        }
}

void gemm_nn_rect_scalar(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                         const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    for (int64_t i = m0; i < m1; i++)
        for (int64_t j = n0; j < n1; j++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k++) acc = std::fma(A[i * lda + k], B[k * ldb + j], acc);
            C[i * ldc + j] = accumulate ? C[i * ldc + j] + acc : acc;
        }
}

// ================================================================ row kernels
// The canonical row arithmetic of isa.h, written out plainly: 16 lanes, element
// k in lane k % 16, folded j + 8, j + 4, j + 2, j + 1.

constexpr int NL = ROW_LANES;

float fold_sum(float* a) {
    for (int h = NL / 2; h >= 1; h /= 2)
        for (int j = 0; j < h; j++) a[j] = a[j] + a[j + h];
    return a[0];
}

float fold_max(float* a) {
    for (int h = NL / 2; h >= 1; h /= 2)
        for (int j = 0; j < h; j++) a[j] = a[j] > a[j + h] ? a[j] : a[j + h];
    return a[0];
}

void softmax_row_scalar(float* x, int64_t n, float scale, const uint8_t* mask) {
    const float ninf = -std::numeric_limits<float>::infinity();
    float m[NL];
    for (float& v : m) v = ninf;
    for (int64_t k = 0; k < n; k++) {
        const float v = (mask && mask[k]) ? ninf : x[k] * scale;
        x[k] = v;
        m[k % NL] = m[k % NL] > v ? m[k % NL] : v;
    }
    const float mx = fold_max(m);
    if (!(mx > ninf)) {  // every key masked (or -inf): zeros, never NaN
        for (int64_t k = 0; k < n; k++) x[k] = 0.0f;
        return;
    }
    float s[NL] = {};
    for (int64_t k = 0; k < n; k++) {
        const float e = mathf::exp_f(x[k] - mx);
        x[k] = e;
        s[k % NL] += e;
    }
    const float inv = 1.0f / fold_sum(s);
    for (int64_t k = 0; k < n; k++) x[k] *= inv;
}

// mean = sum16(x) / n, r = 1 / sqrt(sum16 of fma(d, d, .) / n + eps), d = x - mean.
void layer_norm_stats_scalar(const float* x, int64_t n, float eps, float* mean_out, float* r_out) {
    float s[NL] = {};
    for (int64_t i = 0; i < n; i++) s[i % NL] += x[i];
    const float mean = fold_sum(s) / (float)n;
    float q[NL] = {};
    for (int64_t i = 0; i < n; i++) {
        const float d = x[i] - mean;
        q[i % NL] = std::fma(d, d, q[i % NL]);
    }
    *mean_out = mean;
    *r_out = 1.0f / std::sqrt(fold_sum(q) / (float)n + eps);
}

void layer_norm_row_scalar(const float* x, int64_t n, const float* gamma, const float* beta, float eps, float* y) {
    float mean, rstd;
    layer_norm_stats_scalar(x, n, eps, &mean, &rstd);
    for (int64_t i = 0; i < n; i++)
        y[i] = std::fma((x[i] - mean) * rstd, gamma ? gamma[i] : 1.0f, beta ? beta[i] : 0.0f);
}

void gelu_row_scalar(float* x, int64_t n) {
    for (int64_t i = 0; i < n; i++) x[i] = mathf::gelu_f(x[i]);
}

void silu_row_scalar(float* x, int64_t n) {
    for (int64_t i = 0; i < n; i++) x[i] = mathf::silu_f(x[i]);
}

void gelu_backward_row_scalar(const float* x, const float* dy, float* dx, int64_t n) {
    for (int64_t i = 0; i < n; i++) dx[i] += dy[i] * mathf::gelu_grad_f(x[i]);
}

void add_row_scalar(float* y, const float* x, int64_t n) {
    for (int64_t i = 0; i < n; i++) y[i] += x[i];
}

void layer_norm_backward_row_scalar(const float* x, const float* dy, int64_t n, const float* gamma, float eps,
                                    float* dx) {
    float mean, rstd;
    layer_norm_stats_scalar(x, n, eps, &mean, &rstd);
    float a[NL] = {}, b[NL] = {};
    for (int64_t i = 0; i < n; i++) {
        const float gg = gamma ? dy[i] * gamma[i] : dy[i];
        a[i % NL] += gg;
        b[i % NL] = std::fma(gg, (x[i] - mean) * rstd, b[i % NL]);
    }
    const float m1 = fold_sum(a) / (float)n, m2 = fold_sum(b) / (float)n;
    for (int64_t i = 0; i < n; i++) {
        const float gg = gamma ? dy[i] * gamma[i] : dy[i];
        dx[i] += rstd * ((gg - m1) - (x[i] - mean) * rstd * m2);
    }
}

void conv_tile_scalar(const float* Wp, int64_t nk, int64_t cc, const float* const* xr, int nt, float* acc) {
    for (int t = 0; t < nt; t++) {
        float a[CONV_OB] = {};
        for (int64_t k = 0; k < nk; k++) {
            const float* xv = xr[t * nk + k];
            const float* w = Wp + k * cc * CONV_OB;
            for (int64_t i = 0; i < cc; i++)
                for (int j = 0; j < CONV_OB; j++) a[j] = std::fma(w[i * CONV_OB + j], xv[i], a[j]);
        }
        for (int j = 0; j < CONV_OB; j++) acc[t * CONV_OB + j] = a[j];
    }
}

}  // namespace

size_t q8_x_bytes_scalar(int64_t M, int64_t K) { return (size_t)(M * (K / QK8_0)) * sizeof(block_q8_0); }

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

// bf16 dot: activations as pairs lo = bf(x[2p]), hi = bf(x[2p + 1]) (zero past K).
void bf16_prepare_scalar(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, uint32_t* xb, int64_t xs) {
    const int64_t pairs = (K + 1) / 2;
    for (int64_t m = m0; m < m1; m++) {
        const float* xm = x + m * ldx;
        uint32_t* o = xb + m * xs;
        for (int64_t p = 0; p < pairs; p++) {
            const uint32_t lo = bf16_round(xm[2 * p]);
            const uint32_t hi = 2 * p + 1 < K ? bf16_round(xm[2 * p + 1]) : 0u;
            o[p] = lo | hi << 16;
        }
    }
}

// The bf16 dot rule over the panels of kernels.h: word (g * pairs + p) * 16 + i holds
// the pair p of weight row 16 g + i.
void linear_bf16_scalar(const uint32_t* wp, int64_t pairs, const float* bias, const uint32_t* xb, int64_t xs,
                        int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    for (int64_t m = 0; m < M; m++)
        for (int64_t n = n0; n < n1; n++) {
            const uint32_t* w = wp + (n / 16) * pairs * 16 + n % 16;
            const uint32_t* xm = xb + m * xs;
            float acc = 0.0f;
            for (int64_t p = 0; p < pairs; p++) {
                const uint32_t a = xm[p], b = w[p * 16];
                acc = bf16_step(acc, bf16_value((uint16_t)(a >> 16)), bf16_value((uint16_t)(b >> 16)));
                acc = bf16_step(acc, bf16_value((uint16_t)a), bf16_value((uint16_t)b));
            }
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
}

const backend be_scalar = {
    "scalar",           linear_fp_scalar,      q8_x_bytes_scalar, q8_prepare_scalar, linear_q8_scalar,
    gemm_nt_rect_scalar, gemm_nn_rect_scalar,  dot_f32_scalar,    dot_q8_0_scalar,   quantize_row_q8_0_ref,
    softmax_row_scalar, layer_norm_row_scalar, gelu_row_scalar,   silu_row_scalar,   gelu_backward_row_scalar,
    add_row_scalar, layer_norm_backward_row_scalar, conv_tile_scalar,
    nullptr, nullptr, nullptr, bf16_prepare_scalar, linear_bf16_scalar,
};

}  // namespace isa
}  // namespace multiact
