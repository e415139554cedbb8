// attention.h — the one multi-head scaled dot-product attention of the
// library (DistilBERT self-attention, MDM self-/cross-attention, the guidance
// tape's forward): per (sequence, head)
//     P = softmax(scale · Q Kᵀ, key mask),   O = P V,
// heads in column blocks of head_dim. The Q/K/V projections are the caller's
// (`linear`). Each (sequence, head) job runs whole on one thread with the
// single-threaded kernels, so the bits never depend on the thread count.
#pragma once

#include "core/common.h"
#include "core/pool.h"

namespace multiact {

struct attention_args {
    int64_t n_seq = 1, heads = 0, head_dim = 0, Tq = 0, Tk = 0;
    // Head h of sequence s starts at x + s * x_seq + h * head_dim; rows ld apart.
    const float* q = nullptr; int64_t ldq = 0, q_seq = 0;
    const float* k = nullptr; int64_t ldk = 0, k_seq = 0;
    const float* v = nullptr; int64_t ldv = 0, v_seq = 0;  // null: probabilities only, o unused
    float*       o = nullptr; int64_t ldo = 0, o_seq = 0;
    const uint8_t* mask = nullptr; int64_t mask_seq = 0;    // [Tk] per sequence, non-zero = excluded key
    float scale = 1.0f;                                     // alpha of the Q·Kᵀ product
    // Score buffers. keep = false: n_slots work buffers of slot_floats (>= Tq*Tk)
    // floats, one per worker (at most n_slots threads take part). keep = true:
    // `scores` receives every map, [n_seq][heads][Tq][Tk], as probabilities.
    float*  scores = nullptr;
    int64_t n_slots = 0, slot_floats = 0;
    bool    keep = false;
    // Optional head average of the probabilities, [n_seq][Tq][Tk], summed in head order.
    float* avg = nullptr;
};

void attention(pool* p, const attention_args& a);

}  // namespace multiact
