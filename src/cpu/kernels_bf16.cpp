// kernels_bf16.cpp — the bf16 dot entry points of kernels.h: packing the
// weights at load, rounding the activations per call, and threads over the
// active backend's kernel (rows of the output split, so the bits never
// depend on the thread count).
#include "cpu/bf16_rule.h"
#include "cpu/isa.h"
#include "cpu/kernels.h"

namespace multiact {

namespace {

constexpr int64_t kPanel = 16;  // weight rows per panel group

int64_t pairs_of(int64_t K) { return (K + 1) / 2; }
// Words per activation row: whole 64-byte lines.
int64_t x_stride(int64_t K) { return (pairs_of(K) + 15) / 16 * 16; }

uint16_t weight_bf16(const weight& W, int64_t r, int64_t k) {
    const uint8_t* row = static_cast<const uint8_t*>(W.data) + r * row_bytes(W.typ, W.cols);
    switch (W.typ) {
        case TYPE_F16: return bf16_round(f16_to_f32(reinterpret_cast<const uint16_t*>(row)[k]));
        case TYPE_BF16: return bf16_round(bf16_to_f32(reinterpret_cast<const uint16_t*>(row)[k]));
        default: return bf16_round(reinterpret_cast<const float*>(row)[k]);
    }
}

bool packable(const weight& W) {
    return W.rows > 0 && W.cols > 0 && (W.typ == TYPE_F32 || W.typ == TYPE_F16 || W.typ == TYPE_BF16);
}

}  // namespace

size_t linear_bf16_pack_bytes(const weight& W) {
    if (!packable(W)) return 0;
    return (size_t)((W.rows + kPanel - 1) / kPanel * pairs_of(W.cols) * kPanel) * sizeof(uint32_t);
}

void linear_bf16_pack(const weight& W, void* dst) {
    if (!packable(W)) return;
    const int64_t pairs = pairs_of(W.cols), groups = (W.rows + kPanel - 1) / kPanel;
    uint32_t* o = static_cast<uint32_t*>(dst);
    for (int64_t g = 0; g < groups; g++)
        for (int64_t i = 0; i < kPanel; i++) {
            const int64_t r = g * kPanel + i;
            for (int64_t p = 0; p < pairs; p++) {
                uint32_t v = 0;
                if (r < W.rows) {
                    v = weight_bf16(W, r, 2 * p);
                    if (2 * p + 1 < W.cols) v |= (uint32_t)weight_bf16(W, r, 2 * p + 1) << 16;
                }
                o[(g * pairs + p) * kPanel + i] = v;
            }
        }
}

size_t linear_bf16_scratch_bytes(int64_t M, int64_t K) {
    if (M <= 0 || K <= 0) return 0;
    return (size_t)(M * x_stride(K)) * sizeof(uint32_t) + 64;
}

void linear_bf16(pool* p, const weight& W, const void* packed, const float* bias, const float* x, int64_t ldx,
                 int64_t M, float* y, int64_t ldy, void* scratch) {
    if (M <= 0 || W.rows <= 0) return;
    const int64_t K = W.cols;
    if (!packed || !scratch || K <= 0) {  // contract violation: make it visible, never crash
        for (int64_t m = 0; m < M; m++)
            for (int64_t n = 0; n < W.rows; n++) y[m * ldy + n] = std::nanf("");
        return;
    }
    const isa::backend& kt = isa::active();
    uint32_t* xb = reinterpret_cast<uint32_t*>((reinterpret_cast<uintptr_t>(scratch) + 63) & ~(uintptr_t)63);
    const int64_t xs = x_stride(K);
    if ((double)M * (double)W.rows * (double)K < (double)(1 << 20)) p = nullptr;  // a hand-off costs more
    auto prep = [&](int64_t b, int64_t e, int) { kt.bf16_prepare(x, ldx, K, b, e, xb, xs); };
    pool_for_chunks(p, M, 16, prep);
    const uint32_t* wp = static_cast<const uint32_t*>(packed);
    // Threads take 4 panel groups at a time (pool_for_chunks).
    auto run = [&](int64_t b, int64_t e, int) { kt.linear_bf16(wp, pairs_of(K), bias, xb, xs, M, y, ldy, b, e); };
    pool_for_chunks(p, W.rows, 4 * kPanel, run);
}

void linear_bf16_ref(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                     int64_t ldy) {
    const int64_t K = W.cols;
    for (int64_t m = 0; m < M; m++)
        for (int64_t n = 0; n < W.rows; n++) {
            float acc = 0.0f;
            for (int64_t k = 0; k < K; k += 2) {
                const bool two = k + 1 < K;
                const float x1 = two ? bf16_value(bf16_round(x[m * ldx + k + 1])) : 0.0f;
                const float w1 = two ? bf16_value(weight_bf16(W, n, k + 1)) : 0.0f;
                acc = bf16_step(acc, x1, w1);
                acc = bf16_step(acc, bf16_value(bf16_round(x[m * ldx + k])), bf16_value(weight_bf16(W, n, k)));
            }
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
}

}  // namespace multiact
