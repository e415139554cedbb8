// tweights.h — transposed copies of the decoder matrices that the guidance
// tape's backward multiplies by (docs/method.md §2, "Precision"). The input
// gradient of y = x Wᵀ is dx = dy W = dy (Wᵀ)ᵀ: with Wᵀ stored as a weight of
// its own, that product is an ordinary linear layer: bf16 dot products
// (kernels.h linear_bf16) for q8_0 files, f16/bf16 weights against f32
// gradients for those files. f32 files need no copy: their backward
// multiplies by W directly.
#pragma once

#include "core/arena.h"
#include "core/common.h"
#include "model/mdm.h"

namespace multiact {

struct guide_tweights {
    int32_t n_layers = 0;  // layers 0 … n_layers-1 have copies
    bool dot = false;      // the copies are bf16 dot panels (linear_bf16_pack's layout; data is the packed form)
    weight input;          // poseEmbedding ᵀ [F, D]
    weight sa_qkv[MDM_MAX_LAYERS], sa_out[MDM_MAX_LAYERS], ca_q[MDM_MAX_LAYERS];
    weight ca_out[MDM_MAX_LAYERS], lin1[MDM_MAX_LAYERS], lin2[MDM_MAX_LAYERS];
};

// The storage type of the copies for weights stored as t. q8_0 files get bf16
// copies: an int8 backward rounds the gradient rows to Q8_0, and gradients
// are heavy-tailed within a block of 32 (one entry can dwarf the rest), which
// measured 16 % (of the largest entry) on ∇x of the full twin against 0.9 %
// for int8 weights with f32 gradients (test_guidance.cpp). bf16 rounds each
// gradient entry on its own (8 bits of mantissa, the f32 exponent), so the
// bf16 dot keeps it near the int8 forward's own error.
type tweights_type(type t);

// Bytes tweights_build takes for layers 0…last (0 for f32 weights). copy: the
// copies' storage type (TYPE_COUNT: tweights_type of each weight).
size_t tweights_bytes(const mdm_model& m, int32_t last, type copy = TYPE_COUNT);
// Builds the copies for layers 0…last into `a` (f32 weights get none). f16/bf16
// copies of f16/bf16 weights are exact; q8_0 → bf16 rounds each value once
// (copy TYPE_COUNT: into the bf16 dot panels, out->dot; TYPE_BF16: a plain
// bf16 matrix); q8_0 → q8_0 re-quantizes in blocks of 32 along the other axis.
multiact_status tweights_build(const mdm_model& m, int32_t last, arena* a, guide_tweights* out, multiact_error* err,
                               type copy = TYPE_COUNT);

}  // namespace multiact
