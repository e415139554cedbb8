// bert.cpp — DistilBERT encoder forward (docs/backbone.md §5.2), the
// same sequence of operations as HF's modeling_distilbert in eval mode.
#include "text/bert.h"

#include <cmath>
#include <string>

#include "cpu/kernels.h"
#include "cpu/ops.h"
#include "io/tensor_table.h"
#include "model/attention.h"

namespace multiact {

// ---------------------------------------------------------------- loading

multiact_status bert_load(const mact_file& f, const char* prefix, bert_model* m, multiact_error* err) {
    if (!m) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_load: null model");
    if (!f.is_open()) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_load: container is not open");
    const std::string pre = prefix ? prefix : "";
    bert_model r;
    bert_hparams& hp = r.hp;
    const meta_entry meta[] = {
        {"dim", 1, 1u << 24, &hp.dim, nullptr},           {"n_layers", 1, 1u << 24, &hp.n_layers, nullptr},
        {"n_heads", 1, 1u << 24, &hp.n_heads, nullptr},   {"hidden_dim", 1, 1u << 24, &hp.hidden_dim, nullptr},
        {"max_positions", 1, 1u << 24, &hp.max_positions, nullptr},
        {"vocab_size", 1, 1u << 24, &hp.vocab_size, nullptr},
    };
    multiact_status st = load_meta(f, pre, meta, err);
    if (st != MULTIACT_OK) return st;
    if ((st = f.get_f32((pre + "ln_eps").c_str(), &hp.ln_eps, err)) != MULTIACT_OK) return st;
    if (!(hp.ln_eps > 0.0f && hp.ln_eps < 1.0f))
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%sln_eps' = %g is out of range", pre.c_str(), (double)hp.ln_eps);
    if (hp.n_layers > (int32_t)(sizeof(r.layers) / sizeof(r.layers[0])))
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%sn_layers' = %d exceeds the supported %d", pre.c_str(),
                    hp.n_layers, (int)(sizeof(r.layers) / sizeof(r.layers[0])));
    if (hp.dim % hp.n_heads != 0)
        return fail(err, MULTIACT_ERR_MODEL, "'%sdim' = %d is not a multiple of '%sn_heads' = %d", pre.c_str(), hp.dim,
                    pre.c_str(), hp.n_heads);

    const int64_t D = hp.dim, H = hp.hidden_dim;
    const tensor_entry emb[] = {
        tensor_weight("embeddings.word_embeddings.weight", hp.vocab_size, D, &r.word_emb),
        tensor_f32("embeddings.position_embeddings.weight", {hp.max_positions, D}, &r.pos_emb),
        tensor_f32("embeddings.LayerNorm.weight", {D}, &r.emb_ln_w),
        tensor_f32("embeddings.LayerNorm.bias", {D}, &r.emb_ln_b),
    };
    if ((st = load_tensors(f, pre, emb, err)) != MULTIACT_OK) return st;
    for (int i = 0; i < hp.n_layers; i++) {
        bert_layer& L = r.layers[i];
        const tensor_entry layer[] = {
            tensor_weight("attention.q_lin.weight", D, D, &L.q),     tensor_f32("attention.q_lin.bias", {D}, &L.bq),
            tensor_weight("attention.k_lin.weight", D, D, &L.k),     tensor_f32("attention.k_lin.bias", {D}, &L.bk),
            tensor_weight("attention.v_lin.weight", D, D, &L.v),     tensor_f32("attention.v_lin.bias", {D}, &L.bv),
            tensor_weight("attention.out_lin.weight", D, D, &L.o),   tensor_f32("attention.out_lin.bias", {D}, &L.bo),
            tensor_weight("ffn.lin1.weight", H, D, &L.lin1),         tensor_f32("ffn.lin1.bias", {H}, &L.b1),
            tensor_weight("ffn.lin2.weight", D, H, &L.lin2),         tensor_f32("ffn.lin2.bias", {D}, &L.b2),
            tensor_f32("sa_layer_norm.weight", {D}, &L.sa_ln_w),     tensor_f32("sa_layer_norm.bias", {D}, &L.sa_ln_b),
            tensor_f32("output_layer_norm.weight", {D}, &L.out_ln_w), tensor_f32("output_layer_norm.bias", {D}, &L.out_ln_b),
        };
        if ((st = load_tensors(f, pre + "transformer.layer." + std::to_string(i) + ".", layer, err)) != MULTIACT_OK)
            return st;
    }
    *m = r;
    return MULTIACT_OK;
}

// ---------------------------------------------------------------- scratch

// Largest linear scratch over every storage type the file may use, for M rows.
static uint64_t max_linear_scratch(const bert_hparams& hp, int64_t M) {
    uint64_t best = 0;
    const int64_t shapes[3][2] = {{hp.dim, hp.dim}, {hp.hidden_dim, hp.dim}, {hp.dim, hp.hidden_dim}};
    for (uint32_t t = 0; t < TYPE_COUNT; t++)
        for (const auto& s : shapes) {
            weight w;
            w.typ = (type)t;
            w.rows = s[0];
            w.cols = s[1];
            const uint64_t b = linear_scratch_bytes(w, M);
            if (b > best) best = b;
        }
    return best;
}

// The blocks bert_forward takes, in order; the hidden state lives in `out`.
static arena_size forward_plan(const bert_hparams& hp, int64_t n, int64_t B) {
    arena_size s;
    uint64_t M;
    if (!mul_ok((uint64_t)n, (uint64_t)B, &M)) { s.overflow = true; return s; }
    uint64_t md, mh, nn;
    if (!mul_ok(M, (uint64_t)hp.dim, &md) || !mul_ok(M, (uint64_t)hp.hidden_dim, &mh) ||
        !mul_ok((uint64_t)n * (uint64_t)n, (uint64_t)hp.n_heads, &nn)) {
        s.overflow = true;
        return s;
    }
    s.add(M);                           // key exclusion mask
    for (int i = 0; i < 5; i++) s.add_n<float>(md);  // q, k, v, ctx, sublayer output
    s.add_n<float>(mh);                 // FFN hidden
    s.add_n<float>(nn);                 // attention scores of every head of one sequence
    s.add(max_linear_scratch(hp, (int64_t)M));
    return s;
}

size_t bert_scratch_bytes(const bert_hparams& hp, int32_t max_tokens, int32_t max_batch) {
    if (max_tokens <= 0 || max_batch <= 0) return 0;
    arena_size s = forward_plan(hp, max_tokens, max_batch);
    if (s.overflow || s.bytes > (uint64_t)SIZE_MAX - 64) return SIZE_MAX;
    return (size_t)s.bytes + 64;  // slack for a caller arena whose base is not 64-aligned
}

// ---------------------------------------------------------------- forward

// out[i, :] = table[ids[i], :] for any storage type (rows dequantized).
static void gather_rows(const weight& table, const int32_t* ids, int64_t count, float* out) {
    const int64_t D = table.cols;
    const uint8_t* base = static_cast<const uint8_t*>(table.data);
    const int64_t rb = row_bytes(table.typ, D);
    for (int64_t i = 0; i < count; i++) dequantize_row(table.typ, base + (int64_t)ids[i] * rb, out + i * D, D);
}

multiact_status bert_forward(const bert_model& m, pool* p, arena* scratch, const int32_t* ids, const uint8_t* mask,
                       int32_t B, int32_t n, float* out, multiact_error* err, const mact_file* pages) {
    const bert_hparams& hp = m.hp;
    if (!scratch || !ids || !mask || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: null argument");
    if (!m.word_emb.data || !m.pos_emb) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: model is not loaded");
    if (B <= 0 || n <= 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: batch %d x %d tokens is empty", B, n);
    if (n > hp.max_positions)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: %d tokens exceed the model's %d positions", n,
                    hp.max_positions);
    const int64_t M = (int64_t)B * n, D = hp.dim, H = hp.hidden_dim;
    for (int32_t b = 0; b < B; b++) {
        bool any = false;
        for (int32_t t = 0; t < n; t++) {
            const int64_t i = (int64_t)b * n + t;
            if (ids[i] < 0 || ids[i] >= hp.vocab_size)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: token id %d at [%d][%d] is outside the vocabulary of %d",
                            ids[i], b, t, hp.vocab_size);
            if (mask[i] > 1)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: attention mask [%d][%d] = %u is not 0 or 1", b, t,
                            mask[i]);
            any = any || mask[i] == 1;
        }
        if (!any) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_forward: sequence %d has no unmasked token", b);
    }

    const size_t mark = scratch->mark();
    uint8_t* excl = scratch->alloc_n<uint8_t>((size_t)M);
    float* q = scratch->alloc_n<float>((size_t)(M * D));
    float* k = scratch->alloc_n<float>((size_t)(M * D));
    float* v = scratch->alloc_n<float>((size_t)(M * D));
    float* ctx = scratch->alloc_n<float>((size_t)(M * D));
    float* t = scratch->alloc_n<float>((size_t)(M * D));
    float* hid = scratch->alloc_n<float>((size_t)(M * H));
    float* scores = scratch->alloc_n<float>((size_t)(hp.n_heads * (int64_t)n * n));
    void* lin_scratch = scratch->alloc((size_t)max_linear_scratch(hp, M));
    if (!excl || !q || !k || !v || !ctx || !t || !hid || !scores || !lin_scratch) {
        const size_t need = bert_scratch_bytes(hp, n, B);
        scratch->rewind(mark);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "bert_forward: scratch arena of %zu bytes is too small (needs %zu)",
                    scratch->cap, need);
    }
    for (int64_t i = 0; i < M; i++) excl[i] = mask[i] == 0;

    // Embeddings: word rows + learned positions, LayerNorm (dropout is the identity).
    float* x = out;
    gather_rows(m.word_emb, ids, M, x);
    for (int64_t r = 0; r < M; r++) add_inplace(x + r * D, m.pos_emb + (r % n) * D, D);
    layer_norm(p, x, M, D, m.emb_ln_w, m.emb_ln_b, hp.ln_eps, x);

    const int64_t hd = D / hp.n_heads;
    const float inv_sqrt_hd = (float)(1.0 / std::sqrt((double)hd));
    attention_args at;  // q is scaled before the product, as HF does (below)
    at.n_seq = B; at.heads = hp.n_heads; at.head_dim = hd; at.Tq = n; at.Tk = n;
    at.q = q; at.ldq = D; at.q_seq = n * D;
    at.k = k; at.ldk = D; at.k_seq = n * D;
    at.v = v; at.ldv = D; at.v_seq = n * D;
    at.o = ctx; at.ldo = D; at.o_seq = n * D;
    at.mask = excl; at.mask_seq = n;
    at.scores = scores; at.n_slots = hp.n_heads;  // one [n][n] buffer per head, as planned
    // Each matrix's mapped pages are handed back right after its product, so a
    // forward holds at most one matrix of the file resident (docs/memory.md §1).
    auto lin = [&](const weight& W, const float* b, const float* in, int64_t ldin, float* o, int64_t ldo) {
        linear(p, W, b, in, ldin, M, o, ldo, lin_scratch);
        if (pages) pages->release_pages(W.data, (size_t)(W.rows * row_bytes(W.typ, W.cols)));
    };
    for (int l = 0; l < hp.n_layers; l++) {
        const bert_layer& L = m.layers[l];
        lin(L.q, L.bq, x, D, q, D);
        lin(L.k, L.bk, x, D, k, D);
        lin(L.v, L.bv, x, D, v, D);
        // HF divides q by sqrt(head_dim) before q·kᵀ; the product by the reciprocal is the
        // same bits when head_dim is a power of 4 (64 in distilbert-base), ~1 ulp otherwise.
        scale_inplace(q, inv_sqrt_hd, M * D);
        attention(p, at);
        lin(L.o, L.bo, ctx, D, t, D);
        add_inplace(t, x, M * D);                                   // sa + x
        layer_norm(p, t, M, D, L.sa_ln_w, L.sa_ln_b, hp.ln_eps, t);  // t = sa block output
        lin(L.lin1, L.b1, t, D, hid, H);
        gelu(hid, M * H);
        lin(L.lin2, L.b2, hid, H, x, D);
        add_inplace(x, t, M * D);                                     // ffn + sa
        layer_norm(p, x, M, D, L.out_ln_w, L.out_ln_b, hp.ln_eps, x);
    }
    scratch->rewind(mark);
    return MULTIACT_OK;
}

}  // namespace multiact
