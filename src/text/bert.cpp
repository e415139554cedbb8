// bert.cpp — DistilBERT encoder forward (../shared/spec/bert.md §2.2), the
// same sequence of operations as HF's modeling_distilbert in eval mode.
#include "text/bert.h"

#include <cmath>
#include <string>

#include "cpu/kernels.h"
#include "cpu/ops.h"

namespace multiact {

// ---------------------------------------------------------------- loading

static multiact_status read_hp(const mact_file& f, const std::string& pre, const char* key, int32_t* v, multiact_error* err) {
    uint32_t u = 0;
    multiact_status st = f.get_u32((pre + key).c_str(), &u, err);
    if (st != MULTIACT_OK) return st;
    if (u == 0 || u > (1u << 24))
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%s%s' = %u is out of range", pre.c_str(), key, u);
    *v = (int32_t)u;
    return MULTIACT_OK;
}

multiact_status bert_load(const mact_file& f, const char* prefix, bert_model* m, multiact_error* err) {
    if (!m) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_load: null model");
    if (!f.is_open()) return fail(err, MULTIACT_ERR_INVALID_ARG, "bert_load: container is not open");
    const std::string pre = prefix ? prefix : "";
    bert_model r;
    bert_hparams& hp = r.hp;
    multiact_status st;
    if ((st = read_hp(f, pre, "dim", &hp.dim, err)) != MULTIACT_OK) return st;
    if ((st = read_hp(f, pre, "n_layers", &hp.n_layers, err)) != MULTIACT_OK) return st;
    if ((st = read_hp(f, pre, "n_heads", &hp.n_heads, err)) != MULTIACT_OK) return st;
    if ((st = read_hp(f, pre, "hidden_dim", &hp.hidden_dim, err)) != MULTIACT_OK) return st;
    if ((st = read_hp(f, pre, "max_positions", &hp.max_positions, err)) != MULTIACT_OK) return st;
    if ((st = read_hp(f, pre, "vocab_size", &hp.vocab_size, err)) != MULTIACT_OK) return st;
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
    const std::string e = pre + "embeddings.";
    if ((st = f.expect_weight((e + "word_embeddings.weight").c_str(), hp.vocab_size, D, &r.word_emb, err)) != MULTIACT_OK)
        return st;
    if ((st = f.expect_f32((e + "position_embeddings.weight").c_str(), {hp.max_positions, D}, &r.pos_emb, err)) !=
        MULTIACT_OK)
        return st;
    if ((st = f.expect_f32((e + "LayerNorm.weight").c_str(), {D}, &r.emb_ln_w, err)) != MULTIACT_OK) return st;
    if ((st = f.expect_f32((e + "LayerNorm.bias").c_str(), {D}, &r.emb_ln_b, err)) != MULTIACT_OK) return st;

    for (int i = 0; i < hp.n_layers; i++) {
        const std::string l = pre + "transformer.layer." + std::to_string(i) + ".";
        bert_layer& L = r.layers[i];
        struct lin { const char* name; weight* w; const float** b; int64_t out, in; };
        const lin lins[] = {
            {"attention.q_lin", &L.q, &L.bq, D, D},     {"attention.k_lin", &L.k, &L.bk, D, D},
            {"attention.v_lin", &L.v, &L.bv, D, D},     {"attention.out_lin", &L.o, &L.bo, D, D},
            {"ffn.lin1", &L.lin1, &L.b1, H, D},         {"ffn.lin2", &L.lin2, &L.b2, D, H},
        };
        for (const lin& x : lins) {
            if ((st = f.expect_weight((l + x.name + ".weight").c_str(), x.out, x.in, x.w, err)) != MULTIACT_OK) return st;
            if ((st = f.expect_f32((l + x.name + ".bias").c_str(), {x.out}, x.b, err)) != MULTIACT_OK) return st;
        }
        struct norm { const char* name; const float** w; const float** b; };
        const norm norms[] = {{"sa_layer_norm", &L.sa_ln_w, &L.sa_ln_b}, {"output_layer_norm", &L.out_ln_w, &L.out_ln_b}};
        for (const norm& x : norms) {
            if ((st = f.expect_f32((l + x.name + ".weight").c_str(), {D}, x.w, err)) != MULTIACT_OK) return st;
            if ((st = f.expect_f32((l + x.name + ".bias").c_str(), {D}, x.b, err)) != MULTIACT_OK) return st;
        }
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

namespace {
struct attn_job {
    const float *q, *k, *v;   // [n, dim] of one sequence, heads in column blocks
    float* ctx;               // [n, dim]
    float* scores;            // [n_heads][n][n]
    const uint8_t* excl;      // [n], 1 = key excluded
    int64_t n, dim, hd, heads;
};
}  // namespace

// Each head is computed whole by one thread with the single-threaded kernels,
// so the result does not depend on how heads are distributed.
static void attn_heads(int ith, int nth, void* c) {
    const attn_job& j = *static_cast<const attn_job*>(c);
    int64_t hb, he;
    split_range(j.heads, ith, nth, &hb, &he);
    for (int64_t h = hb; h < he; h++) {
        float* S = j.scores + h * j.n * j.n;
        const int64_t off = h * j.hd;
        gemm_nt_f32(nullptr, j.n, j.n, j.hd, 1.0f, j.q + off, j.dim, j.k + off, j.dim, S, j.n);
        softmax_rows(nullptr, S, j.n, j.n, 1.0f, j.excl);
        gemm_nn_f32(nullptr, j.n, j.hd, j.n, S, j.n, j.v + off, j.dim, j.ctx + off, j.dim, false);
    }
}

multiact_status bert_forward(const bert_model& m, pool* p, arena* scratch, const int32_t* ids, const uint8_t* mask,
                       int32_t B, int32_t n, float* out, multiact_error* err) {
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
    for (int l = 0; l < hp.n_layers; l++) {
        const bert_layer& L = m.layers[l];
        linear(p, L.q, L.bq, x, D, M, q, D, lin_scratch);
        linear(p, L.k, L.bk, x, D, M, k, D, lin_scratch);
        linear(p, L.v, L.bv, x, D, M, v, D, lin_scratch);
        // HF divides q by sqrt(head_dim) before q·kᵀ; the product by the reciprocal is the
        // same bits when head_dim is a power of 4 (64 in distilbert-base), ~1 ulp otherwise.
        scale_inplace(q, inv_sqrt_hd, M * D);
        for (int32_t b = 0; b < B; b++) {
            const int64_t o = (int64_t)b * n * D;
            attn_job j{q + o, k + o, v + o, ctx + o, scores, excl + (int64_t)b * n, n, D, hd, hp.n_heads};
            pool_run(p, attn_heads, &j);
        }
        linear(p, L.o, L.bo, ctx, D, M, t, D, lin_scratch);
        add_inplace(t, x, M * D);                                   // sa + x
        layer_norm(p, t, M, D, L.sa_ln_w, L.sa_ln_b, hp.ln_eps, t);  // t = sa block output
        linear(p, L.lin1, L.b1, t, D, M, hid, H, lin_scratch);
        gelu(hid, M * H);
        linear(p, L.lin2, L.b2, hid, H, M, x, D, lin_scratch);
        add_inplace(x, t, M * D);                                     // ffn + sa
        layer_norm(p, x, M, D, L.out_ln_w, L.out_ln_b, hp.ln_eps, x);
    }
    scratch->rewind(mark);
    return MULTIACT_OK;
}

}  // namespace multiact
