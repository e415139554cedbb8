// generate_guided.cpp — generation with x_t edited before the model evaluation
// of the guided steps (MultiAct with a fixed θ, or Attend-and-Excite*), and the
// export of cross-attention maps (guided or not). The C API is in src/api/.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "guide/generate_guided.h"
#include "guide/guidance.h"
#include "model/model.h"

using namespace multiact;

namespace {

struct guided_ctx {
    const multiact_guidance_params* gd = nullptr;
    const multiact_generate_params* gp = nullptr;  // its attention observer
    const int32_t* tokens = nullptr;  // [B][n_tokens] resolved WordPiece indices
    guide_step_consts c;
    float* attn = nullptr;            // [B][T][N] maps of the capture pass
    float* map = nullptr;             // [T][n_b] one sample's map without padding, for the callback
    float* x0 = nullptr;              // [B][T][F] throw-away output of the capture pass
    // Stop before the model evaluation of step stop_t (-1: never), keeping x_t
    // and its CFG x̂0 (generate_guided_until).
    int32_t stop_t = -1;
    float* stop_x = nullptr;
    float* stop_x0 = nullptr;
    bool stopped = false;
};

multiact_status pre_step(void* user, const generate_state& g, int32_t t, float* x_t, multiact_error* err) {
    guided_ctx& c = *static_cast<guided_ctx*>(user);
    multiact_session* s = g.session;
    const multiact_model* m = s->model;
    const multiact_guidance_params& gd = *c.gd;
    const int32_t steps = m->sched.steps, k = steps - 1 - t, F = MULTIACT_N_FEATURES;
    const bool multiact = gd.mode == MULTIACT_MODE_FIXED && t > gd.tstop;
    const bool aande = gd.mode == MULTIACT_MODE_AANDE && k < gd.aande_steps;
    multiact_status st = MULTIACT_OK;
    if (t == c.stop_t) {  // no guidance here: the caller stops at or after t̂
        s->scratch.reset();
        mdm_step ms;
        ms.B = g.B;
        ms.T = g.T;
        ms.t = t;
        ms.branches = MDM_CFG;
        ms.guidance = g.guidance;
        ms.x_t = x_t;
        ms.x0 = c.stop_x0;
        ms.text = g.text;
        if ((st = mdm_denoise(m->mdm, s->pool, &s->scratch, ms, err)) != MULTIACT_OK) return st;
        std::memcpy(c.stop_x, x_t, sizeof(float) * (size_t)g.B * g.T * F);
        c.stopped = true;
        return MULTIACT_ERR_CANCELLED;  // ends the loop; generate_guided_until turns it into OK
    }
    if (multiact || aande) {
        st = guide_prepare_step(m->mdm, s->pool, &s->scratch, t, &c.c, err);
        // The samples on tapes of up to the session's max_guided_batch (guidance.h).
        const int32_t per_tape = session_guide_seqs(s->params);
        for (int32_t b0 = 0; multiact && b0 < g.B && st == MULTIACT_OK; b0 += per_tape) {
            const int32_t nb = g.B - b0 < per_tape ? g.B - b0 : per_tape;
            guide_params gps[GUIDE_MAX_SEQS];
            for (int32_t b = b0; b < b0 + nb; b++) {
                guide_params& gp = gps[b - b0];
                gp.layer = gd.layer;
                gp.n_tokens = gd.n_tokens;
                for (int32_t i = 0; i < gd.n_tokens; i++) gp.tokens[i] = c.tokens[b * gd.n_tokens + i];
                gp.eta = gd.eta;
                gp.iters = gd.iters;
                gp.step_rule = (int32_t)gd.step_rule;  // checked in check_params
            }
            st = guide_multiact_batch(m->mdm, s->pool, &s->guide, *g.text, b0, nb, c.c, x_t + (size_t)b0 * g.T * F, g.T, gps,
                                      nullptr, err);
        }
        // A&E* refines each sample until its own score is reached: one tape each.
        for (int32_t b = 0; aande && b < g.B && st == MULTIACT_OK; b++) {
            aande_params ap;
            ap.n_tokens = gd.n_tokens;
            for (int32_t i = 0; i < gd.n_tokens; i++) ap.tokens[i] = c.tokens[b * gd.n_tokens + i];
            ap.scale_factor = gd.aande_scale;
            ap.max_step = gd.aande_steps;
            ap.max_refine = gd.aande_refine;
            st = guide_aande(m->mdm, s->pool, &s->guide, *g.text, b, c.c, x_t + (size_t)b * g.T * F, g.T, k, steps, ap, nullptr,
                             err);
        }
    }
    const multiact_generate_params& gp = *c.gp;
    if (st == MULTIACT_OK && gp.attention) {
        // The map of the x_t this step's x̂0 is predicted from (after any guidance).
        s->scratch.reset();
        mdm_step ms;
        ms.B = g.B;
        ms.T = g.T;
        ms.t = t;
        ms.branches = MDM_COND_ONLY;
        ms.x_t = x_t;
        ms.x0 = c.x0;
        ms.text = g.text;
        ms.attn = c.attn;
        ms.attn_layer = gp.attention_layer;
        st = mdm_denoise(m->mdm, s->pool, &s->scratch, ms, err);
        for (int32_t b = 0; b < g.B && st == MULTIACT_OK; b++) {
            const int32_t nb = g.n_ids[b];  // real tokens of this prompt: drop the padded columns
            for (int32_t i = 0; i < g.T; i++)
                std::memmove(c.map + (size_t)i * nb, c.attn + ((size_t)b * g.T + i) * g.N, sizeof(float) * (size_t)nb);
            gp.attention(gp.attention_user, t, b, c.map, g.T, nb);
        }
    }
    return st;
}

multiact_status check_params(const multiact_session* s, const multiact_generate_params* gp, const multiact_guidance_params* gd,
                             multiact_error* err) {
    const mdm_hparams& hp = s->model->mdm.hp;
    int32_t mode = 0;  // read as an integer: a C caller may pass any value
    static_assert(sizeof(mode) == sizeof(gd->mode), "multiact_mode is 32-bit");
    std::memcpy(&mode, &gd->mode, sizeof mode);
    if (mode < MULTIACT_MODE_BACKBONE || mode >= MULTIACT_MODE_COUNT)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance mode %d unknown", (int)mode);
    if (gp->attention && (gp->attention_layer < 0 || gp->attention_layer >= hp.n_layers))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "attention_layer %d outside 0..%d", (int)gp->attention_layer,
                    (int)hp.n_layers - 1);
    if (gp->attention && s->params.max_guided_layer < 0)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "attention export needs a session created with max_guided_layer >= 0 (its maps live in the guidance arena)");
    if (gd->mode == MULTIACT_MODE_BACKBONE) return MULTIACT_OK;
    const int32_t need = gd->mode == MULTIACT_MODE_AANDE ? hp.n_layers - 1 : gd->mode == MULTIACT_MODE_FIXED ? gd->layer : -1;
    if (gd->mode == MULTIACT_MODE_FIXED && (gd->layer < 0 || gd->layer >= hp.n_layers))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance layer %d outside 0..%d", (int)gd->layer, (int)hp.n_layers - 1);
    if (need > s->params.max_guided_layer)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "%s needs layers 0..%d but the session was created with max_guided_layer = %d",
                    gd->mode == MULTIACT_MODE_AANDE ? "Attend-and-Excite*" : "guidance", (int)need,
                    (int)s->params.max_guided_layer);
    if (gd->mode == MULTIACT_MODE_FIXED) {
        if (gd->tstop < -1 || gd->tstop >= hp.diffusion_steps)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance tstop %d outside -1..%d", (int)gd->tstop,
                        (int)hp.diffusion_steps - 1);
        if (gd->iters < 0 || gd->iters > 10000 || !std::isfinite(gd->eta) || gd->eta < 0)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance eta %g / iters %d invalid", (double)gd->eta, (int)gd->iters);
        int32_t rule = 0;  // as the mode: read as an integer
        std::memcpy(&rule, &gd->step_rule, sizeof rule);
        if (rule != MULTIACT_STEP_RAW && rule != MULTIACT_STEP_NORMALIZED)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "guidance step_rule %d unknown (0 = raw, 1 = normalized)", (int)rule);
    }
    if (gd->mode == MULTIACT_MODE_AANDE &&
        (!std::isfinite(gd->aande_scale) || gd->aande_steps < 0 || gd->aande_refine < 0 || gd->aande_refine > 1000))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "A&E* scale %g / steps %d / refine %d invalid", (double)gd->aande_scale,
                    (int)gd->aande_steps, (int)gd->aande_refine);
    if (gd->mode != MULTIACT_MODE_BACKBONE && !gd->word && (gd->n_tokens < 1 || gd->n_tokens > MULTIACT_MAX_GUIDED_TOKENS))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guided token count %d outside 1..%d", (int)gd->n_tokens,
                    MULTIACT_MAX_GUIDED_TOKENS);
    return MULTIACT_OK;
}

}  // namespace

namespace multiact {

namespace {

multiact_status guided_impl(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                            const multiact_generate_params* params, const multiact_guidance_params* guidance,
                            float* features, float* joints, guided_ctx& c, multiact_error* err) {
    if (!session || !prompts || !params || !guidance)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_guided: null session, prompts, params or guidance");
    multiact_status st = check_params(session, params, guidance, err);
    if (st != MULTIACT_OK) return st;
    if (guidance->mode == MULTIACT_MODE_BACKBONE && !params->attention)
        return generate_run(session, prompts, seeds, n, params, nullptr, features, joints, err);
    if (n < 1 || n > session->params.max_batch)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_guided: batch n = %d outside 1..%d", (int)n,
                    (int)session->params.max_batch);
    if (params->n_frames < 1 || params->n_frames > session->params.max_frames)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_guided: n_frames = %d outside 1..%d", (int)params->n_frames,
                    (int)session->params.max_frames);

    // Resolve the guided tokens of every prompt (by index or by word), before any step.
    const multiact_model* m = session->model;
    const int32_t nt = guidance->mode == MULTIACT_MODE_BACKBONE              ? 0
                       : (guidance->word && !guidance->sample_tokens) ? 1
                                                                      : guidance->n_tokens;
    if ((st = session_guidance_weights(session, err)) != MULTIACT_OK) return st;
    arena& ga = session->guide;
    ga.reset();
    c.gd = guidance;
    c.gp = params;
    int32_t* toks = ga.alloc_n<int32_t>((size_t)n * (nt > 0 ? nt : 1));
    c.c.wv_te = ga.alloc_n<float>((size_t)m->mdm.hp.n_layers * m->mdm.hp.latent_dim);
    c.c.tw = session->tw;
    if (params->attention) {
        c.attn = ga.alloc_n<float>((size_t)n * params->n_frames * session->params.max_tokens);
        c.x0 = ga.alloc_n<float>((size_t)n * params->n_frames * MULTIACT_N_FEATURES);
        c.map = ga.alloc_n<float>((size_t)params->n_frames * session->params.max_tokens);
    }
    if (!toks || !c.c.wv_te || (params->attention && (!c.attn || !c.x0 || !c.map)))
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "guidance arena too small for %d samples", (int)n);
    for (int32_t b = 0; b < n && nt > 0; b++) {
        if (!prompts[b]) return fail(err, MULTIACT_ERR_INVALID_ARG, "prompt %d is null", (int)b);
        std::vector<int32_t> ids, widx;
        if ((st = m->tok.encode(std::string(prompts[b]), true, &ids, &widx, err)) != MULTIACT_OK) return st;
        const int32_t n_ids = (int32_t)ids.size();
        for (int32_t i = 0; i < nt; i++) {
            int32_t tk = guidance->sample_tokens ? guidance->sample_tokens[b * nt + i] : guidance->tokens[i];
            if (guidance->word && !guidance->sample_tokens) {
                if ((st = find_word(m, prompts[b], guidance->word, &tk, err)) != MULTIACT_OK) return st;
                if (tk < 0)
                    return fail(err, MULTIACT_ERR_INVALID_ARG, "guided word '%s' is not a word of prompt %d (\"%s\")",
                                guidance->word, (int)b, prompts[b]);
            }
            if (tk < 0 || tk >= n_ids)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "guided token index %d outside 0..%d of prompt %d", (int)tk,
                            (int)n_ids - 1, (int)b);
            toks[b * nt + i] = tk;
        }
    }
    c.tokens = toks;
    multiact_guidance_params resolved = *guidance;
    resolved.n_tokens = nt > 0 ? nt : 1;
    c.gd = &resolved;
    generate_hook hook;
    hook.pre_step = pre_step;
    hook.user = &c;
    // The step's scratch borrows the guidance arena's free tail: a tape lives only inside
    // one guide_multiact_batch / guide_aande call, and scratch is reset before every step
    // and every hook, so the two never hold data at once and share their pages (docs/memory.md).
    arena_borrow share(&session->scratch, &ga);
    return generate_run(session, prompts, seeds, n, params, &hook, features, joints, err);
}

}  // namespace

multiact_status generate_guided(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                                const multiact_generate_params* params, const multiact_guidance_params* guidance,
                                float* features, float* joints, multiact_error* err) {
    guided_ctx c;
    return guided_impl(session, prompts, seeds, n, params, guidance, features, joints, c, err);
}

multiact_status generate_guided_until(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                                      const multiact_generate_params* params, const multiact_guidance_params* guidance,
                                      int32_t t_stop, float* x_t, float* x0, multiact_error* err) {
    if (!guidance || guidance->mode != MULTIACT_MODE_FIXED || !x_t || !x0 || t_stop < 0 || t_stop > guidance->tstop)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "guided run until step %d: needs fixed-θ guidance with t̂ >= that step", (int)t_stop);
    guided_ctx c;
    c.stop_t = t_stop;
    c.stop_x = x_t;
    c.stop_x0 = x0;
    multiact_status st = guided_impl(session, prompts, seeds, n, params, guidance, nullptr, nullptr, c, err);
    if (st == MULTIACT_ERR_CANCELLED && c.stopped) {
        if (err) *err = multiact_error{};
        return MULTIACT_OK;
    }
    if (st == MULTIACT_OK) return fail(err, MULTIACT_ERR_INVALID_ARG, "guided run ended before step %d", (int)t_stop);
    return st;
}

}  // namespace multiact
