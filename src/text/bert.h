// bert.h — DistilBERT encoder (docs/backbone.md §5): embeddings +
// LayerNorm, n post-norm blocks, exact GELU, padding mask; last_hidden_state.
#pragma once

#include "core/arena.h"
#include "core/common.h"
#include "io/mact.h"
#include "core/pool.h"

namespace multiact {

struct bert_hparams {
    int32_t dim = 768, n_layers = 6, n_heads = 12, hidden_dim = 3072, max_positions = 512, vocab_size = 30522;
    float   ln_eps = 1e-12f;
};

struct bert_layer {
    weight q, k, v, o, lin1, lin2;
    const float *bq, *bk, *bv, *bo, *b1, *b2;
    const float *sa_ln_w, *sa_ln_b, *out_ln_w, *out_ln_b;
};

struct bert_model {
    bert_hparams hp;
    weight       word_emb;            // [vocab, dim], any storage type; rows dequantized on gather
    const float* pos_emb = nullptr;   // [max_positions, dim] f32
    const float *emb_ln_w = nullptr, *emb_ln_b = nullptr;
    bert_layer layers[16];
};

// Reads hyper-parameters (keys "<prefix>dim", "<prefix>n_layers", ...) and every
// tensor "<prefix>embeddings.word_embeddings.weight", "<prefix>transformer.layer.i. ..."
// from f, checking each name/shape/type.
multiact_status bert_load(const mact_file& f, const char* prefix, bert_model* m, multiact_error* err);

// Scratch bytes one forward of up to max_batch prompts of max_tokens needs.
size_t bert_scratch_bytes(const bert_hparams& hp, int32_t max_tokens, int32_t max_batch);

// last_hidden_state for a batch of B sequences padded to n tokens:
// ids [B][n], mask [B][n] (1 = real token), out [B][n][dim]. Pad rows are computed
// (as PyTorch does). Uses only `scratch` (rewound before returning).
// With `pages` (the mapped file the weights live in), each layer's matrices are
// handed back to the kernel after the layer ran (mact_file::release_pages): the
// encoder's weights are then resident one layer at a time (docs/memory.md).
multiact_status bert_forward(const bert_model& m, pool* p, arena* scratch, const int32_t* ids, const uint8_t* mask,
                       int32_t B, int32_t n, float* out, multiact_error* err, const mact_file* pages = nullptr);

}  // namespace multiact
