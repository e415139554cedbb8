// ops.cpp — the public entry points of the non-GEMM operators: rows handed
// to the active backend (isa.h), the conv1d tiling, and the plain loops.
#include <cmath>
#include <cstring>

#include "core/mathf.h"
#include "cpu/isa.h"
#include "cpu/ops.h"

namespace multiact {

using isa::CONV_OB;
using isa::CONV_TB;

// ---------------------------------------------------------------- layer norm / softmax
void layer_norm_scalar(const float* x, int64_t rows, int64_t n, const float* gamma, const float* beta, float eps,
                       float* y) {
    if (n <= 0) return;
    for (int64_t r = 0; r < rows; r++) isa::be_scalar.layer_norm_row(x + r * n, n, gamma, beta, eps, y + r * n);
}

void layer_norm(pool* p, const float* x, int64_t rows, int64_t n, const float* gamma, const float* beta, float eps,
                float* y) {
    if (n <= 0 || rows <= 0) return;
    const isa::backend& be = isa::active();
    auto body = [&](int64_t b, int64_t e, int) {
        for (int64_t r = b; r < e; r++) be.layer_norm_row(x + r * n, n, gamma, beta, eps, y + r * n);
    };
    pool_for_chunks(p, rows, 16, body);
}

void softmax_rows_scalar(float* x, int64_t rows, int64_t n, float scale, const uint8_t* mask) {
    if (n <= 0) return;
    for (int64_t r = 0; r < rows; r++) isa::be_scalar.softmax_row(x + r * n, n, scale, mask);
}

void softmax_rows(pool* p, float* x, int64_t rows, int64_t n, float scale, const uint8_t* mask) {
    if (n <= 0 || rows <= 0) return;
    const isa::backend& be = isa::active();
    auto body = [&](int64_t b, int64_t e, int) {
        for (int64_t r = b; r < e; r++) be.softmax_row(x + r * n, n, scale, mask);
    };
    pool_for_chunks(p, rows, 16, body);
}

// ---------------------------------------------------------------- elementwise
void gelu(float* x, int64_t n) {
    if (n > 0) isa::active().gelu(x, n);
}
void gelu_backward(const float* x, const float* dy, float* dx, int64_t n) {
    if (n > 0) isa::active().gelu_backward(x, dy, dx, n);
}
void gelu_backward_scalar(const float* x, const float* dy, float* dx, int64_t n) {
    if (n > 0) isa::be_scalar.gelu_backward(x, dy, dx, n);
}
void gelu_scalar(float* x, int64_t n) {
    if (n > 0) isa::be_scalar.gelu(x, n);
}
void silu(float* x, int64_t n) {
    if (n > 0) isa::active().silu(x, n);
}
void leaky_relu(float* x, int64_t n, float slope) {
    for (int64_t i = 0; i < n; i++) x[i] = x[i] >= 0.0f ? x[i] : x[i] * slope;
}
void add_inplace(float* y, const float* x, int64_t n) {
    if (n > 0) isa::active().add_row(y, x, n);
}
void layer_norm_backward(const float* x, const float* dy, int64_t n, const float* gamma, float eps, float* dx) {
    if (n > 0) isa::active().layer_norm_backward_row(x, dy, n, gamma, eps, dx);
}
void layer_norm_backward_scalar(const float* x, const float* dy, int64_t n, const float* gamma, float eps,
                                float* dx) {
    if (n > 0) isa::be_scalar.layer_norm_backward_row(x, dy, n, gamma, eps, dx);
}
void mul_inplace(float* y, const float* x, int64_t n) {
    for (int64_t i = 0; i < n; i++) y[i] *= x[i];
}
void scale_inplace(float* y, float s, int64_t n) {
    for (int64_t i = 0; i < n; i++) y[i] *= s;
}
void add_row_broadcast(float* y, int64_t rows, int64_t n, const float* row) {
    for (int64_t r = 0; r < rows; r++) add_inplace(y + r * n, row, n);
}

bool embedding_gather(const float* table, int64_t vocab, int64_t n, const int32_t* ids, int64_t count, float* out) {
    for (int64_t i = 0; i < count; i++)
        if (ids[i] < 0 || ids[i] >= vocab) return false;
    for (int64_t i = 0; i < count; i++) std::memcpy(out + i * n, table + (int64_t)ids[i] * n, sizeof(float) * n);
    return true;
}

// ---------------------------------------------------------------- conv1d
int64_t conv1d_out_len(int64_t L_in, int64_t K, int64_t stride, int64_t pad) {
    if (L_in <= 0 || K <= 0 || stride <= 0 || pad < 0) return 0;
    const int64_t span = L_in + 2 * pad - K;
    return span < 0 ? 0 : span / stride + 1;
}

// Tiles of CONV_OB output channels x CONV_TB output steps. The weights of one
// channel block and one (tap, input channel) chunk are repacked on the stack as
// Wp[k][i][j]; padded input rows point at a zero row. Each output is
// bias + the chunk partial sums in a fixed order, whatever the thread count.
constexpr int64_t CONV_CHUNK = 512;  // taps x input channels per packed chunk

void isa::conv1d_with(const backend& be, pool* p, const float* x, int64_t L_in, int64_t C_in, const float* W,
                 const float* bias, int64_t C_out, int64_t K, int64_t stride, int64_t pad, float* y) {
    const int64_t L_out = conv1d_out_len(L_in, K, stride, pad);
    if (L_out <= 0 || C_in <= 0 || C_out <= 0) return;
    const int64_t nkc = K < CONV_CHUNK ? K : CONV_CHUNK;  // taps per chunk
    const int64_t ncc = C_in < CONV_CHUNK / nkc ? C_in : CONV_CHUNK / nkc;  // input channels per chunk
    const int64_t n_ob = (C_out + CONV_OB - 1) / CONV_OB;
    auto body = [&](int ith, int nth) {
        alignas(64) float Wp[CONV_CHUNK * CONV_OB];
        alignas(64) float zero[CONV_CHUNK] = {};
        alignas(64) float acc[CONV_TB * CONV_OB];
        const float* xr[CONV_TB * CONV_CHUNK];
        int64_t b, e;
        split_range(n_ob, ith, nth, &b, &e);
        for (int64_t ob = b; ob < e; ob++) {
            const int64_t o0 = ob * CONV_OB;
            const int64_t no = C_out - o0 < CONV_OB ? C_out - o0 : CONV_OB;
            for (int64_t t = 0; t < L_out; t++)
                for (int64_t j = 0; j < no; j++) y[t * C_out + o0 + j] = bias ? bias[o0 + j] : 0.0f;
            for (int64_t k0 = 0; k0 < K; k0 += nkc) {
                const int64_t nk = K - k0 < nkc ? K - k0 : nkc;
                for (int64_t i0 = 0; i0 < C_in; i0 += ncc) {
                    const int64_t cc = C_in - i0 < ncc ? C_in - i0 : ncc;
                    for (int64_t j = 0; j < CONV_OB; j++) {  // reads W in memory order
                        const float* wo = j < no ? W + ((o0 + j) * C_in + i0) * K + k0 : nullptr;
                        for (int64_t i = 0; i < cc; i++)
                            for (int64_t k = 0; k < nk; k++)
                                Wp[(k * cc + i) * CONV_OB + j] = wo ? wo[i * K + k] : 0.0f;
                    }
                    for (int64_t t0 = 0; t0 < L_out; t0 += CONV_TB) {
                        const int nt = (int)(L_out - t0 < CONV_TB ? L_out - t0 : CONV_TB);
                        for (int t = 0; t < nt; t++)
                            for (int64_t k = 0; k < nk; k++) {
                                const int64_t row = (t0 + t) * stride + k0 + k - pad;
                                xr[t * nk + k] = (row >= 0 && row < L_in) ? x + row * C_in + i0 : zero;
                            }
                        be.conv_tile(Wp, nk, cc, xr, nt, acc);
                        for (int t = 0; t < nt; t++)
                            for (int64_t j = 0; j < no; j++) y[(t0 + t) * C_out + o0 + j] += acc[t * CONV_OB + j];
                    }
                }
            }
        }
    };
    pool_for(p, body);
}

void conv1d(pool* p, const float* x, int64_t L_in, int64_t C_in, const float* W, const float* bias, int64_t C_out,
            int64_t K, int64_t stride, int64_t pad, float* y) {
    isa::conv1d_with(isa::active(), p, x, L_in, C_in, W, bias, C_out, K, stride, pad, y);
}

// ---------------------------------------------------------------- GRU
void gru_combine(const float* gi, const float* gh, const float* h, int64_t H, float* h_out) {
    for (int64_t j = 0; j < H; j++) {
        const float r = mathf::sigmoid_f(gi[j] + gh[j]);
        const float z = mathf::sigmoid_f(gi[H + j] + gh[H + j]);
        const float nn = mathf::tanh_f(gi[2 * H + j] + r * gh[2 * H + j]);
        h_out[j] = (1.0f - z) * nn + z * h[j];
    }
}

}  // namespace multiact
