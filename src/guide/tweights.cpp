// tweights.cpp — the transposed weight copies of the guidance backward (tweights.h).
#include "guide/tweights.h"

#include <cstring>

#include "cpu/bf16_rule.h"
#include "cpu/kernels.h"

namespace multiact {

namespace {

bool needs_copy(const weight& W) { return W.typ != TYPE_F32 && W.data; }

type copy_type(const weight& W, type copy) { return copy == TYPE_COUNT ? tweights_type(W.typ) : copy; }

// q8_0 weights by default: Wᵀ as the bf16 dot's panels (kernels.h linear_bf16_pack).
bool dot_form(const weight& W, type copy) { return copy == TYPE_COUNT && W.typ == TYPE_Q8_0; }

weight transposed_bf16(const weight& W) {
    weight t;
    t.typ = TYPE_BF16;
    t.rows = W.cols;
    t.cols = W.rows;
    return t;
}

uint64_t copy_bytes(const weight& W, type copy) {
    if (!needs_copy(W)) return 0;
    if (dot_form(W, copy)) return linear_bf16_pack_bytes(transposed_bf16(W));
    return (uint64_t)W.cols * (uint64_t)row_bytes(copy_type(W, copy), W.rows);
}

inline uint32_t bf16_pair(float lo, float hi) { return (uint32_t)bf16_round(lo) | (uint32_t)bf16_round(hi) << 16; }

// Wᵀ of a q8_0 W straight into the panels: word (g · pairs + p) · 16 + i holds
// bf(W[2p][16g + i]) low and bf(W[2p + 1][16g + i]) high (kernels.h).
bool transpose_dot(const weight& W, arena* a, weight* out) {
    if (W.rows % QK8_0 != 0) return false;
    const weight t = transposed_bf16(W);
    const int64_t R = W.rows, C = W.cols, rb_in = row_bytes(W.typ, C), pairs = R / 2;
    const size_t bytes = linear_bf16_pack_bytes(t);
    uint32_t* dst = static_cast<uint32_t*>(a->alloc(bytes, 64));
    if (!dst) return false;
    const int64_t groups = (C + 15) / 16;
    if (C % 16) std::memset(dst, 0, bytes);  // the last group's missing lanes stay zero
    const size_t mark = a->mark();
    float* tile = a->alloc_n<float>((size_t)(QK8_0 * C));
    if (!tile) return false;
    const uint8_t* src = static_cast<const uint8_t*>(W.data);
    for (int64_t r0 = 0; r0 < R; r0 += QK8_0) {
        for (int64_t r = 0; r < QK8_0; r++) dequantize_row(W.typ, src + (r0 + r) * rb_in, tile + r * C, C);
        // Each word written once, a pair of rows at a time: 16 words of a group are one line.
        for (int64_t r = 0; r < QK8_0; r += 2) {
            const float* lo = tile + r * C;
            const float* hi = lo + C;
            const int64_t p = (r0 + r) / 2;
            for (int64_t g = 0; g < groups; g++) {
                uint32_t* o = dst + (g * pairs + p) * 16;
                const float* l = lo + 16 * g;
                const float* h = hi + 16 * g;
                if (C - 16 * g >= 16) {
                    for (int i = 0; i < 16; i++) o[i] = bf16_pair(l[i], h[i]);  // vectorizes
                } else {
                    for (int64_t i = 0; i < C - 16 * g; i++) o[i] = bf16_pair(l[i], h[i]);
                }
            }
        }
    }
    a->rewind(mark);
    *out = t;
    out->data = dst;
    return true;
}

// Wᵀ [W.cols, W.rows] of W [W.rows, W.cols], stored as ct.
bool transpose(const weight& W, type ct, arena* a, weight* out) {
    *out = weight{};
    if (!needs_copy(W)) return true;
    if (ct == TYPE_Q8_0 && W.rows % QK8_0 != 0) return false;
    const int64_t R = W.rows, C = W.cols, rb_in = row_bytes(W.typ, C), rb_out = row_bytes(ct, R);
    uint8_t* dst = static_cast<uint8_t*>(a->alloc((size_t)(C * rb_out)));
    if (!dst) return false;
    const uint8_t* src = static_cast<const uint8_t*>(W.data);
    if (ct == W.typ && (W.typ == TYPE_F16 || W.typ == TYPE_BF16)) {  // 16-bit elements: a plain transpose, exact
        for (int64_t r = 0; r < R; r++) {
            uint16_t row[1];
            for (int64_t c = 0; c < C; c++) {
                std::memcpy(row, src + r * rb_in + c * 2, 2);
                std::memcpy(dst + c * rb_out + r * 2, row, 2);
            }
        }
    } else if (ct != TYPE_Q8_0) {  // to f16/bf16: one row at a time, each value rounded once
        const size_t mark = a->mark();
        float* row = a->alloc_n<float>((size_t)C);
        if (!row) return false;
        for (int64_t r = 0; r < R; r++) {
            dequantize_row(W.typ, src + r * rb_in, row, C);
            for (int64_t c = 0; c < C; c++) {
                const uint16_t h = ct == TYPE_BF16 ? f32_to_bf16(row[c]) : f32_to_f16(row[c]);
                std::memcpy(dst + c * rb_out + r * 2, &h, 2);
            }
        }
        a->rewind(mark);
    } else {  // q8_0: dequantize QK8_0 rows, then quantize each column block of them
        const size_t mark = a->mark();
        float* tile = a->alloc_n<float>((size_t)(QK8_0 * C));
        if (!tile) return false;
        float col[QK8_0];
        for (int64_t r0 = 0; r0 < R; r0 += QK8_0) {
            for (int64_t r = 0; r < QK8_0; r++) dequantize_row(W.typ, src + (r0 + r) * rb_in, tile + r * C, C);
            for (int64_t c = 0; c < C; c++) {
                for (int64_t r = 0; r < QK8_0; r++) col[r] = tile[r * C + c];
                quantize_row_q8_0_ref(col, reinterpret_cast<block_q8_0*>(dst + c * rb_out) + r0 / QK8_0, QK8_0);
            }
        }
        a->rewind(mark);
    }
    out->typ = ct;
    out->rows = C;
    out->cols = R;
    out->data = dst;
    return true;
}

template <class Fn> void each_matrix(const mdm_model& m, int32_t last, Fn fn) {
    fn(m.input, -1, 0);
    for (int32_t l = 0; l <= last; l++) {
        const mdm_layer& L = m.layers[l];
        fn(L.sa_qkv, l, 0);
        fn(L.sa_out, l, 1);
        fn(L.ca_q, l, 2);
        if (l < last) {  // layer `last` stops at its cross-attention softmax
            fn(L.ca_out, l, 3);
            fn(L.lin1, l, 4);
            fn(L.lin2, l, 5);
        }
    }
}

}  // namespace

type tweights_type(type t) { return t == TYPE_Q8_0 ? TYPE_BF16 : t; }

size_t tweights_bytes(const mdm_model& m, int32_t last, type copy) {
    arena_size s;
    uint64_t max_tile = 0;
    each_matrix(m, last, [&](const weight& W, int32_t, int) {
        s.add(copy_bytes(W, copy));
        if ((uint64_t)W.cols > max_tile) max_tile = (uint64_t)W.cols;
    });
    s.add_n<float>(QK8_0 * max_tile);  // the build's dequantized tile or row
    return s.overflow ? SIZE_MAX : (size_t)s.bytes;
}

multiact_status tweights_build(const mdm_model& m, int32_t last, arena* a, guide_tweights* out, multiact_error* err,
                               type copy) {
    *out = guide_tweights{};
    if (last < 0) return MULTIACT_OK;
    if (last >= m.hp.n_layers) return fail(err, MULTIACT_ERR_INVALID_ARG, "transposed weights for layer %d of %d", (int)last, (int)m.hp.n_layers);
    bool ok = true;
    each_matrix(m, last, [&](const weight& W, int32_t l, int which) {
        weight* dst = l < 0       ? &out->input
                      : which == 0 ? &out->sa_qkv[l]
                      : which == 1 ? &out->sa_out[l]
                      : which == 2 ? &out->ca_q[l]
                      : which == 3 ? &out->ca_out[l]
                      : which == 4 ? &out->lin1[l]
                                   : &out->lin2[l];
        if (!ok) return;
        if (dot_form(W, copy) && needs_copy(W)) {
            ok = transpose_dot(W, a, dst);
            out->dot = true;
        } else {
            ok = transpose(W, copy_type(W, copy), a, dst);
        }
    });
    if (!ok) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "transposed guidance weights: arena too small or a q8_0 matrix with rows not a multiple of %d", QK8_0);
    out->n_layers = last + 1;
    return MULTIACT_OK;
}

}  // namespace multiact
