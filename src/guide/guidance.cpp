// guidance.cpp — the conditional pass of MDM on a tape up to a layer's
// cross-attention, and the two losses that drive x_t: MultiAct's and A&E*'s.
#include "guide/guidance.h"

#include <cmath>
#include <cstring>

#include "core/mathf.h"
#include "cpu/kernels.h"

namespace multiact {

namespace {

// The conditional pass of samples b … b+ns-1 through layers 0…last
// (docs/backbone.md §3.7), their frames stacked as the rows of x (ns blocks
// of x->rows / ns): the matrix products see every sample's rows at once, the
// attentions keep each sample to its own frames and text.
// Layers before `last` run whole, exposing their cross-attention maps in
// probs[l]; layer `last` stops at its cross-attention softmax (probs[last]).
multiact_status build_forward(tape& T, const mdm_model& m, const mdm_text& text, int32_t b, int32_t ns,
                              const guide_step_consts& c, gvar* x, int32_t last, gvar** probs, multiact_error* err) {
    const mdm_hparams& hp = m.hp;
    const int64_t D = hp.latent_dim, N = text.N, hd = D / hp.n_heads, frames = x->rows / ns;
    const float scale = 1.0f / std::sqrt((float)hd);
    const uint8_t* kmask = text.key_mask ? text.key_mask + (int64_t)b * N : nullptr;
    const guide_tweights* tw = c.tw && c.tw->n_layers > last ? c.tw : nullptr;
    // y = x Wᵀ + b on the tape, its backward through the transposed copy when there is one.
    auto lin = [&](gvar* in, const weight& W, const float* bias, const weight* Wt, const void* packed = nullptr) {
        return T.linear(in, W, bias, Wt, packed, tw && tw->dot);
    };

    // T.drop(v) after v's last forward use: values the backward does not read
    // (the residual stream, projections, GELU outputs) give their memory to later ones.
    gvar* x0 = lin(x, m.input, m.input_b, tw ? &tw->input : nullptr);
    gvar* h = T.add_const(x0, m.pe, D, frames);
    T.drop(x0);
    // h' = LN(h + a), the post-norm residual; h and a are spent.
    auto residual = [&](gvar* a, const float* w, const float* bn) {
        gvar* r = T.add(h, a);
        T.drop(a);
        T.drop(h);
        h = T.layer_norm(r, w, bn, hp.ln_eps);
    };
    for (int32_t l = 0; l <= last; l++) {
        const mdm_layer& L = m.layers[l];
        attn_args sa;
        sa.n_heads = hp.n_heads;
        sa.head_dim = (int32_t)hd;
        sa.scale = scale;
        sa.kv = lin(h, L.sa_qkv, L.sa_qkv_b, tw ? &tw->sa_qkv[l] : nullptr, L.pk_sa_qkv);
        sa.q_col = 0;
        sa.k_col = D;
        sa.v_col = 2 * D;
        sa.n_keys = frames;
        sa.n_seq = ns;
        gvar* o = T.attention(sa.kv, sa);
        gvar* a = lin(o, L.sa_out, L.sa_out_b, tw ? &tw->sa_out[l] : nullptr, L.pk_sa_out);
        T.drop(o);
        residual(a, L.n1_w, L.n1_b);

        // Memory K = K_txt + W_k te: the shift is equal for every key and
        // cancels in the softmax; V = V_txt + W_v te (mdm.h).
        attn_args ca;
        ca.n_heads = hp.n_heads;
        ca.head_dim = (int32_t)hd;
        ca.scale = scale;
        ca.k_const = text.kv[l] + (int64_t)b * N * 2 * D;
        ca.v_const = ca.k_const + D;
        ca.ld_const = 2 * D;
        ca.n_keys = N;
        ca.key_mask = kmask;
        ca.n_seq = ns;
        ca.k_seq = N * 2 * D;
        ca.mask_seq = N;
        gvar* q = lin(h, L.ca_q, L.ca_q_b, tw ? &tw->ca_q[l] : nullptr, L.pk_ca_q);
        if (l == last) {
            probs[l] = T.attn_probs(q, ca);
            break;
        }
        o = T.attention(q, ca, &probs[l]);
        gvar* sh = T.add_const(o, c.wv_te + (int64_t)l * D, 0);
        T.drop(o);
        a = lin(sh, L.ca_out, L.ca_out_b, tw ? &tw->ca_out[l] : nullptr, L.pk_ca_out);
        T.drop(sh);
        residual(a, L.n2_w, L.n2_b);
        gvar* g = T.gelu(lin(h, L.lin1, L.lin1_b, tw ? &tw->lin1[l] : nullptr, L.pk_lin1));
        a = lin(g, L.lin2, L.lin2_b, tw ? &tw->lin2[l] : nullptr, L.pk_lin2);
        T.drop(g);
        residual(a, L.n3_w, L.n3_b);
    }
    if (!T.ok()) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for layers 0..%d", (int)last);
    return MULTIACT_OK;
}

multiact_status check_common(const mdm_model& m, const mdm_text& text, int32_t b, int32_t T, int32_t n_tokens,
                       const int32_t* tokens, multiact_error* err) {
    if (b < 0 || b >= text.B) return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance sample %d outside the batch of %d", (int)b, (int)text.B);
    if (!tokens) return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance: no token list");
    if (T < 1 || T > m.hp.pe_rows) return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance frames %d out of range", (int)T);
    if (n_tokens < 1 || n_tokens > GUIDE_MAX_TOKENS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guided token count %d outside 1..%d", (int)n_tokens, GUIDE_MAX_TOKENS);
    for (int32_t i = 0; i < n_tokens; i++) {
        const int32_t tk = tokens[i];
        if (tk < 0 || tk >= text.N || (text.key_mask && text.key_mask[(int64_t)b * text.N + tk]))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guided token index %d is not a token of the prompt (0..%d)", (int)tk,
                        (int)text.N - 1);
    }
    return MULTIACT_OK;
}

// L = Σ_m (1/N) Σ_i (1 − A[i, m])² with A the head average of probs
// [H][T][S]; writes dL/dprobs into g (same layout) and returns L.
float multiact_loss(const float* probs, int32_t H, int32_t T, int32_t S, const guide_params& gp, float* g) {
    std::memset(g, 0, sizeof(float) * (size_t)H * T * S);
    float L = 0.0f;
    for (int32_t k = 0; k < gp.n_tokens; k++) {
        const int32_t m = gp.tokens[k];
        for (int32_t i = 0; i < T; i++) {
            float A = 0.0f;
            for (int32_t h = 0; h < H; h++) A += probs[((int64_t)h * T + i) * S + m];
            A /= (float)H;
            const float r = 1.0f - A;
            L += r * r / (float)T;
            const float dA = -2.0f * r / (float)T;
            for (int32_t h = 0; h < H; h++) g[((int64_t)h * T + i) * S + m] += dA / (float)H;
        }
    }
    return L;
}

}  // namespace

size_t guide_consts_bytes(const mdm_hparams& hp) {
    arena_size s;
    s.add_n<float>((uint64_t)hp.n_layers * hp.latent_dim);
    s.add_n<float>((uint64_t)hp.latent_dim);
    return (size_t)s.bytes;
}

size_t guide_arena_bytes(const mdm_hparams& hp, int32_t max_frames, int32_t max_tokens, int32_t last_layer, int32_t max_seqs,
                         int32_t n_threads) {
    // Everything but the node records scales with the samples on the tape.
    const uint64_t B = (uint64_t)(max_seqs > 1 ? max_seqs : 1);
    const uint64_t T = (uint64_t)max_frames, D = (uint64_t)hp.latent_dim, F = (uint64_t)hp.n_features;
    const uint64_t H = (uint64_t)hp.n_heads, N = (uint64_t)max_tokens, FF = (uint64_t)hp.ff_size;
    const uint64_t layers = (uint64_t)last_layer + 1;
    // Values per layer: qkv 3D, attention D + H·T probs, out_proj D, add D, LN D,
    // ca_q D, cross-attention D + H·N probs, shift D, out_proj D, add D, LN D,
    // lin1 FF, gelu FF, lin2 D, add D, LN D.
    const uint64_t per_layer = B * T * (16 * D + 2 * FF + H * T + H * N);
    const uint64_t values = B * T * (F + 2 * D) + layers * per_layer;
    arena_size s;
    s.add(tape_bytes(64 * layers + 64, (size_t)values));
    s.add_n<float>(B * T * F);                          // the gradient copy
    s.add_n<float>(B * H * T * N * (layers + 1));       // loss gradients and averaged maps
    s.add_n<float>(B * T * ((D > FF ? D : FF) + 3 * D)); // attention scratch (dP, transposes)
    s.add_n<float>(B * H * T * (T > N ? T : N) * 2);
    // Attention backward, per worker: dP and one transpose of one (sample, head).
    const uint64_t jobs = B * H, workers = (uint64_t)(n_threads > 1 ? n_threads : 1);
    s.add_n<float>((workers < jobs ? workers : jobs) * 2 * T * (T > N ? T : N));
    const uint64_t wide = FF > 3 * D ? FF : 3 * D;  // widest input of a backward product
    s.add_n<float>(LINBW_TILE * (FF > D ? FF : D));  // dequantized weight tile (no transposed copy)
    s.add_n<float>(B * T * (FF > D ? FF : D));           // the transposed product before it is added
    weight w;
    w.typ = TYPE_Q8_0;
    w.rows = 1;
    w.cols = (int64_t)align_up(wide, QK8_0);
    s.add(linear_scratch_bytes(w, (int64_t)(B * T)) + 64);
    s.add(linear_bf16_scratch_bytes((int64_t)(B * T), (int64_t)wide) + 64);  // the bf16 dot's gradient rows
    return (size_t)s.bytes;
}

multiact_status guide_prepare_step(const mdm_model& m, pool* p, arena* scratch, int32_t t, guide_step_consts* c,
                             multiact_error* err) {
    const int64_t D = m.hp.latent_dim;
    if (m.vte_row(t, 0)) {  // made at load (mdm.h)
        for (int32_t l = 0; l < m.hp.n_layers; l++)
            std::memcpy(c->wv_te + (int64_t)l * D, m.vte_row(t, l), sizeof(float) * (size_t)D);
        return MULTIACT_OK;
    }
    const size_t mark = scratch->mark();
    float* te = scratch->alloc_n<float>((size_t)D);
    void* ks = nullptr;
    if (te) {
        weight w = m.layers[0].ca_v;
        ks = scratch->alloc(linear_scratch_bytes(w, 1) + 64);
    }
    if (!te || !ks) {
        scratch->rewind(mark);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "scratch arena too small for the guidance step constants");
    }
    multiact_status st = mdm_timestep_embedding(m, p, scratch, t, te, err);
    if (st != MULTIACT_OK) {
        scratch->rewind(mark);
        return st;
    }
    for (int32_t l = 0; l < m.hp.n_layers; l++)
        linear(p, m.layers[l].ca_v, nullptr, te, D, 1, c->wv_te + (int64_t)l * D, D, ks);
    scratch->rewind(mark);
    return MULTIACT_OK;
}

namespace {

// Checks shared by the batched entry points: sample range, layer, every
// sample's tokens, and one layer for the whole tape.
multiact_status check_batch(const mdm_model& m, const mdm_text& text, int32_t b0, int32_t n, int32_t T, const guide_params* gp,
                            multiact_error* err) {
    if (n < 1 || !gp) return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance: %d samples", (int)n);
    if (b0 < 0 || b0 + n > text.B)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance samples %d..%d outside the batch of %d", (int)b0, (int)(b0 + n - 1),
                    (int)text.B);
    for (int32_t i = 0; i < n; i++) {
        multiact_status st = check_common(m, text, b0 + i, T, gp[i].n_tokens, gp[i].tokens, err);
        if (st != MULTIACT_OK) return st;
        if (gp[i].layer != gp[0].layer)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance on one tape needs one layer (sample %d: %d, sample %d: %d)",
                        (int)b0, (int)gp[0].layer, (int)(b0 + i), (int)gp[i].layer);
    }
    if (gp[0].layer < 0 || gp[0].layer >= m.hp.n_layers)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance layer %d outside 0..%d", (int)gp[0].layer, (int)m.hp.n_layers - 1);
    return MULTIACT_OK;
}

// Losses and ∇_x of samples b0 … b0+n-1 (checked), on one tape.
multiact_status batch_grad(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b0, int32_t n,
                           const guide_step_consts& c, const float* x, int32_t T, const guide_params* gp, float* loss,
                           float* grad, multiact_error* err) {
    const int32_t F = m.hp.n_features, H = m.hp.n_heads, S = text.N, layer = gp[0].layer;
    const size_t mark = work->mark();
    tape Tp;
    Tp.reset(work, p);
    gvar* xv = Tp.input(const_cast<float*>(x), (int64_t)n * T, F, F, true);
    gvar* probs[MDM_MAX_LAYERS] = {};
    multiact_status st = xv ? build_forward(Tp, m, text, b0, n, c, xv, layer, probs, err)
                            : fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small");
    if (st == MULTIACT_OK) {
        const int64_t blk = (int64_t)H * T * S;  // one sample's maps, [H][T][S]
        float* g = work->alloc_n<float>((size_t)(n * blk));
        if (!g) {
            st = fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for the loss gradient");
        } else {
            // The samples' losses are independent: the sum's gradient is each one's own.
            for (int32_t i = 0; i < n; i++) {
                const float L = multiact_loss(probs[layer]->val + i * blk, H, T, S, gp[i], g + i * blk);
                if (loss) loss[i] = L;
            }
            Tp.backward(probs[layer], g);
            if (!Tp.ok() || !xv->grad)
                st = fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for the backward pass");
            else
                std::memcpy(grad, xv->grad, sizeof(float) * (size_t)n * T * F);
        }
    }
    work->rewind(mark);
    return st;
}

}  // namespace

multiact_status guide_multiact_grad(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                              const guide_step_consts& c, const float* x, int32_t T, const guide_params& gp,
                              float* loss, float* grad, multiact_error* err) {
    return guide_multiact_grad_batch(m, p, work, text, b, 1, c, x, T, &gp, loss, grad, err);
}

multiact_status guide_multiact_grad_batch(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b0, int32_t n,
                                          const guide_step_consts& c, const float* x, int32_t T, const guide_params* gp,
                                          float* loss, float* grad, multiact_error* err) {
    multiact_status st = check_batch(m, text, b0, n, T, gp, err);
    if (st != MULTIACT_OK) return st;
    return batch_grad(m, p, work, text, b0, n, c, x, T, gp, loss, grad, err);
}

multiact_status guide_multiact(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                         const guide_step_consts& c, float* x, int32_t T, const guide_params& gp, float* losses,
                         multiact_error* err) {
    return guide_multiact_batch(m, p, work, text, b, 1, c, x, T, &gp, losses, err);
}

multiact_status guide_multiact_batch(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b0, int32_t n,
                                     const guide_step_consts& c, float* x, int32_t T, const guide_params* gp, float* losses,
                                     multiact_error* err) {
    multiact_status st = check_batch(m, text, b0, n, T, gp, err);
    if (st != MULTIACT_OK) return st;
    for (int32_t i = 0; i < n; i++) {
        if (gp[i].iters < 0 || !(gp[i].eta >= 0.0f) || !std::isfinite(gp[i].eta))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance iterations %d / step size %g invalid", (int)gp[i].iters,
                        (double)gp[i].eta);
        if (gp[i].step_rule != GUIDE_STEP_RAW && gp[i].step_rule != GUIDE_STEP_NORMALIZED)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance step_rule %d unknown (0 = raw, 1 = normalized)", (int)gp[i].step_rule);
        if (gp[i].iters != gp[0].iters)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance on one tape needs one iteration count (%d and %d)",
                        (int)gp[0].iters, (int)gp[i].iters);
    }
    const int64_t per = (int64_t)T * m.hp.n_features;  // one sample's x
    const size_t mark = work->mark();
    float* grad = work->alloc_n<float>((size_t)(n * per));
    float* L = work->alloc_n<float>((size_t)n);
    if (!grad || !L) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for the gradient");
    for (int32_t it = 0; it < gp[0].iters && st == MULTIACT_OK; it++) {
        st = batch_grad(m, p, work, text, b0, n, c, x, T, gp, L, grad, err);
        if (st != MULTIACT_OK) break;
        for (int32_t i = 0; i < n; i++) {
            if (losses) losses[(int64_t)i * gp[0].iters + it] = L[i];
            float* xi = x + i * per;
            const float* gi = grad + i * per;
            if (gp[i].step_rule == GUIDE_STEP_RAW) {
                for (int64_t k = 0; k < per; k++) xi[k] -= gp[i].eta * gi[k];
                continue;
            }
            // Normalised: both norms at the current iterate, summed in index order in
            // double on this thread (the same bits for any thread count). A zero or
            // non-finite ‖∇L‖ (or ‖x‖) gives no direction: this iteration makes no update.
            double xx = 0.0, gg = 0.0;
            for (int64_t k = 0; k < per; k++) {
                xx += (double)xi[k] * (double)xi[k];
                gg += (double)gi[k] * (double)gi[k];
            }
            const double scale = (double)gp[i].eta * std::sqrt(xx) / std::sqrt(gg);
            if (!(gg > 0.0) || !std::isfinite(gg) || !std::isfinite(scale)) continue;
            const float sc = (float)scale;
            for (int64_t k = 0; k < per; k++) xi[k] -= sc * gi[k];
        }
    }
    work->rewind(mark);
    return st;
}

namespace {

// A&E* (docs/method.md §7.2 mapped to MDM, §7.3) on the head- and layer-averaged
// map avg [T][S]: returns the worst target token's score (max over frames of
// the smoothed re-softmaxed map) and, if dA is non-null and the loss
// max(0, 1 − score) is positive, writes d loss / d avg into dA [T][S].
float aande_score(const float* avg, int32_t T, int32_t S, const uint8_t* kmask, const aande_params& ap, float* soft,
                  float* dA) {
    int32_t last_real = 0;
    for (int32_t j = 0; j < S; j++)
        if (!kmask || !kmask[j]) last_real = j;
    // Kept tokens: not [CLS], not padding, optionally not [SEP].
    auto kept = [&](int32_t j) { return j > 0 && (!kmask || !kmask[j]) && !(ap.drop_sep && j == last_real); };
    for (int32_t i = 0; i < T; i++) {  // re-softmax of 100·A over the kept tokens
        const float* a = avg + (int64_t)i * S;
        float* o = soft + (int64_t)i * S;
        float mx = -INFINITY, sum = 0.0f;
        for (int32_t j = 0; j < S; j++)
            if (kept(j)) mx = std::fmax(mx, 100.0f * a[j]);
        for (int32_t j = 0; j < S; j++) {
            o[j] = kept(j) ? mathf::exp_f(100.0f * a[j] - mx) : 0.0f;
            sum += o[j];
        }
        for (int32_t j = 0; j < S; j++) o[j] /= sum;
    }
    // Gaussian k = 3, weights ∝ exp(−((x − μ)/(2σ))²) with σ = 0.5, normalized; reflect padding.
    const float g1 = 0.36787944117144233f, gs = 1.0f + 2.0f * g1;  // e^-1
    const float wgt[3] = {g1 / gs, 1.0f / gs, g1 / gs};
    auto refl = [T](int32_t i) { return i < 0 ? (T > 1 ? 1 : 0) : (i >= T ? (T > 1 ? T - 2 : 0) : i); };
    float worst = INFINITY;
    int32_t worst_tok = 0, worst_frame = 0;
    for (int32_t k = 0; k < ap.n_tokens; k++) {
        const int32_t m = ap.tokens[k];
        float best = -INFINITY;
        int32_t best_i = 0;
        for (int32_t i = 0; i < T; i++) {
            float sm = 0.0f;
            for (int32_t d = -1; d <= 1; d++) sm += wgt[d + 1] * soft[(int64_t)refl(i + d) * S + m];
            if (sm > best) { best = sm; best_i = i; }
        }
        if (best < worst) { worst = best; worst_tok = m; worst_frame = best_i; }
    }
    if (!dA || 1.0f - worst <= 0.0f) return worst;
    const int64_t TS = (int64_t)T * S;
    std::memset(dA, 0, sizeof(float) * (size_t)TS);
    for (int32_t d = -1; d <= 1; d++) dA[(int64_t)refl(worst_frame + d) * S + worst_tok] -= wgt[d + 1];
    for (int32_t i = 0; i < T; i++) {  // through the re-softmax: 100 · soft ⊙ (d − Σ soft·d)
        float* g = dA + (int64_t)i * S;
        const float* o = soft + (int64_t)i * S;
        float dot = 0.0f;
        for (int32_t j = 0; j < S; j++) dot += o[j] * g[j];
        for (int32_t j = 0; j < S; j++) g[j] = kept(j) ? 100.0f * o[j] * (g[j] - dot) : 0.0f;
    }
    return worst;
}

}  // namespace

multiact_status guide_aande(const mdm_model& m, pool* p, arena* work, const mdm_text& text, int32_t b,
                      const guide_step_consts& c, float* x, int32_t T, int32_t k, int32_t n_steps,
                      const aande_params& ap, float* score_out, multiact_error* err) {
    multiact_status st = check_common(m, text, b, T, ap.n_tokens, ap.tokens, err);
    if (st != MULTIACT_OK) return st;
    if (k < 0 || k >= ap.max_step) return MULTIACT_OK;  // A&E* alters only the first max_step loop steps
    const int32_t L = m.hp.n_layers, H = m.hp.n_heads, S = text.N;
    const int64_t n = (int64_t)T * m.hp.n_features, TS = (int64_t)T * S;
    const float frac = n_steps > 1 ? (float)k / (float)(n_steps - 1) : 0.0f;
    const float alpha = ap.scale_factor * std::sqrt(1.0f - 0.5f * frac);  // · sqrt(linspace(1, 0.5, steps)[k])
    const float thr = k == 0 ? 0.05f : k == 10 ? 0.5f : k == 20 ? 0.8f : -1.0f;
    const uint8_t* kmask = text.key_mask ? text.key_mask + (int64_t)b * S : nullptr;

    const size_t outer = work->mark();
    float* avg = work->alloc_n<float>((size_t)TS);
    float* soft = work->alloc_n<float>((size_t)TS);
    float* dA = work->alloc_n<float>((size_t)TS);
    if (!avg || !soft || !dA) return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for A&E* maps");
    const float inv = 1.0f / (float)(L * H);
    // {forward, score, and if score < apply_below a gradient step}.
    auto iterate = [&](float apply_below, float* score) -> multiact_status {
        const size_t mark = work->mark();
        tape Tp;
        Tp.reset(work, p);
        gvar* xv = Tp.input(x, T, m.hp.n_features, m.hp.n_features, true);
        gvar* probs[MDM_MAX_LAYERS] = {};
        multiact_status s2 = xv ? build_forward(Tp, m, text, b, 1, c, xv, L - 1, probs, err)
                          : fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small");
        if (s2 == MULTIACT_OK) {
            std::memset(avg, 0, sizeof(float) * (size_t)TS);
            for (int32_t l = 0; l < L; l++)
                for (int32_t h = 0; h < H; h++)
                    for (int64_t i = 0; i < TS; i++) avg[i] += probs[l]->val[(int64_t)h * TS + i] * inv;
            *score = aande_score(avg, T, S, kmask, ap, soft, nullptr);
        }
        if (s2 == MULTIACT_OK && *score < apply_below && *score < 1.0f) {
            aande_score(avg, T, S, kmask, ap, soft, dA);
            float* seed = work->alloc_n<float>((size_t)(H * TS));
            if (!seed) s2 = fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for A&E* gradients");
            for (int32_t l = 0; l < L && s2 == MULTIACT_OK; l++) {
                float* g = l == L - 1 ? seed : work->alloc_n<float>((size_t)(H * TS));
                if (!g) { s2 = fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for A&E* gradients"); break; }
                for (int32_t h = 0; h < H; h++)
                    for (int64_t i = 0; i < TS; i++) g[(int64_t)h * TS + i] = dA[i] * inv;
                if (l < L - 1) probs[l]->grad = g;
            }
            if (s2 == MULTIACT_OK) {
                Tp.backward(probs[L - 1], seed);
                if (!Tp.ok() || !xv->grad) s2 = fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for the backward pass");
                else for (int64_t i = 0; i < n; i++) x[i] -= alpha * xv->grad[i];
            }
        }
        work->rewind(mark);
        return s2;
    };
    float score = 0.0f;
    if (thr > 0.0f)  // iterative refinement until the worst token reaches thr
        for (int32_t it = 0; it < ap.max_refine && st == MULTIACT_OK; it++) {
            st = iterate(thr, &score);
            if (score >= thr) break;
        }
    if (st == MULTIACT_OK) st = iterate(INFINITY, &score);  // the regular update of every altered step
    if (score_out) *score_out = score;
    work->rewind(outer);
    return st;
}

}  // namespace multiact
