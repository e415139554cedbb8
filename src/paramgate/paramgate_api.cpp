// paramgate_api.cpp — ParamGate behind the public handle: action-detail tokens,
// loading a blob for a model, rules from a caller's description, choosing θ,
// and MultiAct generation driven by a deviation scorer. The C API over these is
// src/api/api_paramgate.cpp (and api_multiact.cpp with the evaluator).
#include <cmath>
#include <memory>
#include <vector>

#include "core/arena.h"
#include "guide/generate_guided.h"
#include "paramgate/action_detail.h"
#include "model/model.h"
#include "paramgate/paramgate.h"
#include "api/guard.h"
#include "api/internal.h"

using namespace multiact;

namespace {

void fill_token(const action_token& a, multiact_action_token* o) {
    std::snprintf(o->word, sizeof o->word, "%s", a.word.c_str());
    o->index = a.index;
    o->word_index = a.word_index;
    o->cls = (multiact_token_class)a.cls;
}

multiact_status copy_tokens(const std::vector<action_token>& v, multiact_action_token* out, int32_t max_out, int32_t* n_out,
                      multiact_error* err) {
    if (max_out > 0 && !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "action tokens: null output with max_out %d", (int)max_out);
    *n_out = (int32_t)v.size();
    for (int32_t i = 0; i < max_out && i < (int32_t)v.size(); i++) fill_token(v[(size_t)i], &out[i]);
    return MULTIACT_OK;
}

// The internal rules of a public description (checked by the callers).
multiact_status rules_of(const multiact_paramgate_rules& in, paramgate_rules* out, multiact_error* err) {
    const char* fn = "paramgate rules";
    if (in.n_layers < 0 || in.n_steps < 0 || in.n_refs < 0 || in.dim < 0 || in.n_layers > 4096 || in.n_steps > 4096 ||
        in.dim > 1 << 20)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: negative or huge counts (layers %d, steps %d, refs %d, dim %d)", fn,
                    (int)in.n_layers, (int)in.n_steps, (int)in.n_refs, (int)in.dim);
    if ((in.n_layers > 0 && !in.layers) || (in.n_steps > 0 && !in.steps) || (in.n_steps > 1 && !in.kappa) ||
        (in.n_refs > 0 && (!in.ref_prompts || !in.ref_layers || !in.ref_emb)))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: a non-empty list is null", fn);
    const int32_t mode = enum_value(in.token_mode);
    if (mode != MULTIACT_TOKEN_MODE_ACTION_DETAIL && mode != MULTIACT_TOKEN_MODE_TTS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: token mode %d unknown", fn, (int)mode);
    const int32_t rule = enum_value(in.step_rule);
    if (rule != MULTIACT_STEP_RAW && rule != MULTIACT_STEP_NORMALIZED)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: step_rule %d unknown (0 = raw, 1 = normalized)", fn, (int)rule);
    paramgate_rules g;
    g.model_hash = in.model_hash;
    g.token_mode = (uint32_t)mode;
    g.keep_backbone = in.keep_backbone != 0;
    g.eta = in.eta;
    g.iters = in.iters;
    g.step_rule = (uint32_t)rule;
    g.layers.assign(in.layers, in.layers + in.n_layers);
    g.steps.assign(in.steps, in.steps + in.n_steps);
    if (in.n_steps > 1) g.kappa.assign(in.kappa, in.kappa + (in.n_steps - 1));
    g.dim = in.dim;
    for (int32_t r = 0; r < in.n_refs; r++) {
        if (!in.ref_prompts[r]) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: reference prompt %d is null", fn, (int)r);
        g.add_reference(in.ref_prompts[r], in.ref_layers[r], in.ref_emb + (size_t)r * (size_t)in.dim);
    }
    *out = std::move(g);
    return MULTIACT_OK;
}

}  // namespace

namespace multiact {
namespace impl {

const char* token_class_name(multiact_token_class cls) { return multiact::token_class_name(enum_value(cls)); }

multiact_status paramgate_write(const char* path, const multiact_paramgate_rules* rules, multiact_error* err) {
    if (!path || !rules) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_write: null path or rules");
    paramgate_rules g;
    const multiact_status st = rules_of(*rules, &g, err);
    if (st != MULTIACT_OK) return st;
    return paramgate_write_file(path, g, err);
}

multiact_status paramgate_create(const multiact_paramgate_rules* rules, multiact_paramgate** out, multiact_error* err) {
    if (!rules) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_create: rules is null");
    std::unique_ptr<multiact_paramgate> g(new multiact_paramgate);
    multiact_status st = rules_of(*rules, &g->rules, err);
    if (st == MULTIACT_OK) st = paramgate_validate(g->rules, err);
    if (st != MULTIACT_OK) return st;
    *out = g.release();
    return MULTIACT_OK;
}

int32_t paramgate_step(const multiact_paramgate* gate, float backbone_err) {
    return gate ? multiact::paramgate_step(gate->rules, backbone_err) : -1;
}

int32_t paramgate_nearest(const multiact_paramgate* gate, const float* cls, int32_t* layer, float* dist) {
    if (!gate || !cls) return -1;
    float d = 0;
    const int32_t r = multiact::paramgate_nearest(gate->rules, cls, &d);
    if (layer) *layer = r >= 0 ? gate->rules.ref_layer[(size_t)r] : -1;
    if (dist) *dist = d;
    return r;
}

multiact_status action_tokens(const multiact_model* model, const char* prompt, multiact_action_token* out, int32_t max_out,
                                      int32_t* n_out, multiact_error* err) {
    if (!model || !prompt || !n_out) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_action_tokens: null model, prompt or n_out");
    std::vector<action_token> v;
    multiact_status st = multiact::action_tokens(model->tok, prompt, &v, err);
    if (st != MULTIACT_OK) return st;
    return copy_tokens(v, out, max_out, n_out, err);
}

multiact_status prompt_word_classes(const multiact_model* model, const char* prompt, multiact_action_token* out,
                                            int32_t max_out, int32_t* n_out, multiact_error* err) {
    if (!model || !prompt || !n_out)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_prompt_word_classes: null model, prompt or n_out");
    std::vector<action_token> v;
    multiact_status st = prompt_words(model->tok, prompt, &v, err);
    if (st != MULTIACT_OK) return st;
    return copy_tokens(v, out, max_out, n_out, err);
}

multiact_status paramgate_load(const char* path, const multiact_model* model, multiact_paramgate** out, multiact_error* err) {
    if (!path || !model) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_load: null path or model");
    std::unique_ptr<multiact_paramgate> g(new multiact_paramgate);
    multiact_status st = paramgate_read_file(path, &g->rules, err);
    if (st == MULTIACT_OK && g->rules.model_hash != model->file_hash)
        st = fail(err, MULTIACT_ERR_MODEL,
                  "paramgate '%s' was calibrated for the model with hash %016llx, but this model's hash is %016llx "
                  "(run multiact calibrate for this model)",
                  path, (unsigned long long)g->rules.model_hash, (unsigned long long)model->file_hash);
    if (st == MULTIACT_OK && g->rules.dim != model->bert.hp.dim)
        st = fail(err, MULTIACT_ERR_MODEL, "paramgate '%s' holds [CLS] embeddings of width %d, the model's text encoder has %d",
                  path, (int)g->rules.dim, (int)model->bert.hp.dim);
    if (st == MULTIACT_OK && !g->rules.layers.empty()) {
        for (int32_t l : g->rules.layers)
            if (l >= model->mdm.hp.n_layers)
                st = fail(err, MULTIACT_ERR_MODEL, "paramgate '%s' uses layer %d; the model has %d decoder layers", path,
                          (int)l, (int)model->mdm.hp.n_layers);
    }
    if (st != MULTIACT_OK) return st;
    *out = g.release();
    return MULTIACT_OK;
}

multiact_status paramgate_get_info(const multiact_paramgate* gate, multiact_paramgate_info* info) {
    if (!gate || !info) return MULTIACT_ERR_INVALID_ARG;
    const paramgate_rules& r = gate->rules;
    *info = multiact_paramgate_info{};
    info->model_hash = r.model_hash;
    info->token_mode = (multiact_token_mode)r.token_mode;
    info->keep_backbone = r.keep_backbone ? 1 : 0;
    info->eta = r.eta;
    info->iters = r.iters;
    info->n_layers = (int32_t)r.layers.size();
    info->n_steps = (int32_t)r.steps.size();
    for (size_t i = 0; i < r.layers.size() && i < MULTIACT_PARAMGATE_MAX_SET; i++) info->layers[i] = r.layers[i];
    for (size_t i = 0; i < r.steps.size() && i < MULTIACT_PARAMGATE_MAX_SET; i++) info->steps[i] = r.steps[i];
    for (size_t i = 0; i < r.kappa.size() && i < MULTIACT_PARAMGATE_MAX_SET; i++) info->kappa[i] = r.kappa[i];
    info->n_refs = r.n_refs();
    info->dim = r.dim;
    info->step_rule = (multiact_step_rule)r.step_rule;
    return MULTIACT_OK;
}

multiact_status paramgate_choose(multiact_session* session, const multiact_paramgate* gate, const char* prompt,
                                         float backbone_err, uint64_t seed, int32_t max_candidates,
                                         multiact_paramgate_choice* out, multiact_error* err) {
    if (!session || !gate || !prompt || !out)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_choose: null session, gate, prompt or output");
    if (!std::isfinite(backbone_err))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_choose: backbone err %g is not finite", (double)backbone_err);
    if (max_candidates < 1 || max_candidates > MULTIACT_MAX_CANDIDATES)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_paramgate_choose: max_candidates %d outside 1..%d", (int)max_candidates,
                    MULTIACT_MAX_CANDIDATES);
    const multiact_model* m = session->model;
    const paramgate_rules& r = gate->rules;
    if (r.dim != m->bert.hp.dim)
        return fail(err, MULTIACT_ERR_MODEL, "paramgate [CLS] width %d differs from the model's %d", (int)r.dim,
                    (int)m->bert.hp.dim);
    *out = multiact_paramgate_choice{};
    // ℓ: the best layer of the nearest reference prompt by [CLS] distance.
    int32_t n_tok = 0;
    multiact::tokenize(m, prompt, nullptr, nullptr, 0, &n_tok, nullptr);
    if (n_tok < 1) return fail(err, MULTIACT_ERR_TEXT, "multiact_paramgate_choose: prompt has no tokens");
    std::vector<float> hidden((size_t)n_tok * (size_t)r.dim);
    multiact_status st = multiact::encode_text(session, prompt, hidden.data(), n_tok, &n_tok, err);
    if (st != MULTIACT_OK) return st;
    out->neighbour = multiact::paramgate_nearest(r, hidden.data(), &out->neighbour_dist);
    out->layer = out->neighbour >= 0 ? r.ref_layer[(size_t)out->neighbour] : r.layers[0];
    out->neighbour_prompt = out->neighbour >= 0 ? r.ref_prompts[(size_t)out->neighbour].c_str() : "";
    // t̂: the backbone error through the thresholds.
    out->backbone_err = backbone_err;
    out->tstop = multiact::paramgate_step(r, backbone_err);
    out->eta = r.eta;
    out->iters = r.iters;
    out->step_rule = (multiact_step_rule)r.step_rule;
    // m: the action-detail pick.
    std::vector<action_token> cands;
    if ((st = multiact::action_tokens(m->tok, prompt, &cands, err)) != MULTIACT_OK) return st;
    out->n_candidates = (int32_t)std::min(cands.size(), (size_t)MULTIACT_MAX_CANDIDATES);
    for (int32_t i = 0; i < out->n_candidates; i++) fill_token(cands[(size_t)i], &out->candidates[i]);
    out->pick = out->n_candidates > 0 ? action_detail_pick(seed, std::min(out->n_candidates, max_candidates)) : -1;
    out->token = out->pick >= 0 ? out->candidates[out->pick].index : -1;
    return MULTIACT_OK;
}

}  // namespace impl

namespace {

// Finishes the early-decision winner alone: the batch-1 run starts at step
// t_start from the winner's x_t (noise draws depend only on the seed and the
// step, so the rest of the trajectory is the winner's own).
struct resume_ctx {
    int32_t t_start = 0;
    const float* x = nullptr;  // [T][F]
};

multiact_status resume_pre_step(void* user, const generate_state& g, int32_t t, float* x_t, multiact_error*) {
    const resume_ctx& c = *static_cast<const resume_ctx*>(user);
    if (t == c.t_start) std::memcpy(x_t, c.x, sizeof(float) * (size_t)g.T * MULTIACT_N_FEATURES);
    return MULTIACT_OK;
}

// The plain runs of this mode (the backbone and the early winner's finish) work in
// the guidance arena's tail: nothing lives there between guided runs, so the
// session's own scratch pages are never touched by this call (docs/memory.md).
multiact_status plain_run(multiact_session* s, const char* prompt, uint64_t seed, const multiact_generate_params* params,
                          const generate_hook* hook, float* features, float* joints, multiact_error* err) {
    s->guide.reset();
    arena_borrow share(&s->scratch, &s->guide);
    return generate_run(s, &prompt, &seed, 1, params, hook, features, joints, err);
}

}  // namespace

multiact_status generate_multiact(multiact_session* session, const deviation_scorer& scorer, const multiact_paramgate* gate,
                            const char* prompt, uint64_t seed, const multiact_generate_params* params,
                            const multiact_multiact_params* mp_in, float* features, float* joints, multiact_multiact_report* report,
                            multiact_error* err) {
    if (!session || !scorer.fn || !gate || !prompt || !params)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: null session, evaluator, gate, prompt or params");
    const multiact_multiact_params mp = mp_in ? *mp_in : multiact_multiact_default_params();
    const int32_t mode_in = enum_value(mp.token_mode);
    const int32_t mode = mode_in == MULTIACT_TOKEN_MODE_GATE ? (int32_t)gate->rules.token_mode : mode_in;
    if (mode != MULTIACT_TOKEN_MODE_ACTION_DETAIL && mode != MULTIACT_TOKEN_MODE_TTS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: token mode %d unknown", (int)mode);
    if (mp.max_candidates < 1 || mp.max_candidates > MULTIACT_MAX_CANDIDATES)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: max_candidates %d outside 1..%d",
                    (int)mp.max_candidates, MULTIACT_MAX_CANDIDATES);
    if (mp.early_decision < -1 || mp.early_decision > 1000)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: early_decision %d outside -1..1000",
                    (int)mp.early_decision);
    const int32_t rule_in = enum_value(mp.step_rule);
    if (rule_in != MULTIACT_STEP_GATE && rule_in != MULTIACT_STEP_RAW && rule_in != MULTIACT_STEP_NORMALIZED)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "multiact_generate_multiact: step_rule %d unknown (-1 = the blob's, 0 = raw, 1 = normalized)", (int)rule_in);
    const int32_t T = params->n_frames, F = MULTIACT_N_FEATURES, J = MULTIACT_N_JOINTS * 3;
    if (T < 1 || T > session->params.max_frames)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_multiact: n_frames %d outside 1..%d", (int)T,
                    (int)session->params.max_frames);
    multiact_generate_params gp_run = *params;  // no attention export in this mode
    gp_run.attention = nullptr;
    params = &gp_run;
    multiact_multiact_report rep{};
    rep.token_mode = (multiact_token_mode)mode;
    rep.early_step = -1;
    // 1. The backbone motion and its err (→ t̂, and a candidate when kept).
    std::vector<float> bf((size_t)T * F), bj((size_t)T * J);
    multiact_status st = plain_run(session, prompt, seed, params, nullptr, bf.data(), bj.data(), err);
    if (st != MULTIACT_OK) return st;
    if ((st = scorer.fn(scorer.user, &prompt, bf.data(), 1, T, &rep.backbone, err)) != MULTIACT_OK) return st;
    // 2. θ.
    if ((st = impl::paramgate_choose(session, gate, prompt, rep.backbone.dual, seed, mp.max_candidates, &rep.choice, err)) !=
        MULTIACT_OK)
        return st;
    if (rule_in != MULTIACT_STEP_GATE) rep.choice.step_rule = (multiact_step_rule)rule_in;  // φ as used
    const multiact_paramgate_choice& ch = rep.choice;
    std::vector<int32_t> toks;
    if (mode == MULTIACT_TOKEN_MODE_TTS)
        for (int32_t i = 0; i < ch.n_candidates && i < mp.max_candidates; i++) toks.push_back(ch.candidates[i].index);
    else if (ch.pick >= 0)
        toks.push_back(ch.token);
    const int32_t n = (int32_t)toks.size();
    rep.winner = -1;
    rep.err = rep.backbone.dual;
    const float* out_f = bf.data();
    const float* out_j = bj.data();
    std::vector<float> gf, gj;
    if (n > 0) {
        if (n > session->params.max_batch)
            return fail(err, MULTIACT_ERR_INVALID_ARG,
                        "multiact_generate_multiact: %d candidate tokens run as one batch but the session has max_batch %d",
                        (int)n, (int)session->params.max_batch);
        if (ch.layer > session->params.max_guided_layer)
            return fail(err, MULTIACT_ERR_INVALID_ARG,
                        "multiact_generate_multiact: ParamGate chose layer %d; the session has max_guided_layer %d",
                        (int)ch.layer, (int)session->params.max_guided_layer);
        // 3. One guided generation per candidate token, same seed, one batch.
        multiact_guidance_params gd = multiact_guidance_default_params();
        gd.mode = MULTIACT_MODE_FIXED;
        gd.layer = ch.layer;
        gd.tstop = ch.tstop;
        gd.eta = ch.eta;
        gd.iters = ch.iters;
        gd.step_rule = ch.step_rule;
        gd.n_tokens = 1;
        gd.sample_tokens = toks.data();
        std::vector<const char*> prompts((size_t)n, prompt);
        std::vector<uint64_t> seeds((size_t)n, seed);
        gf.resize((size_t)n * T * F);
        gj.resize((size_t)n * T * J);
        // Early decision (an extension): score x̂0 at t = t̂ - k, finish the winner alone.
        const bool early = mode == MULTIACT_TOKEN_MODE_TTS && mp.early_decision >= 0 && n > 1 && ch.tstop >= 0;
        float final_err = 0.0f;
        int32_t w = 0;
        if (early) {
            rep.early_step = std::max(0, ch.tstop - mp.early_decision);
            std::vector<float> xs((size_t)n * T * F);
            st = generate_guided_until(session, prompts.data(), seeds.data(), n, params, &gd, rep.early_step, xs.data(),
                                       gf.data(), err);
            if (st != MULTIACT_OK) return st;
            const multiact_model* md = session->model;
            for (size_t r = 0; r < (size_t)n * T; r++)  // un-normalized, as generate returns features
                for (int32_t j = 0; j < F; j++) gf[r * F + j] = gf[r * F + j] * md->std[j] + md->mean[j];
            if ((st = scorer.fn(scorer.user, prompts.data(), gf.data(), n, T, rep.tried, err)) != MULTIACT_OK) return st;
            for (int32_t i = 1; i < n; i++)
                if (rep.tried[i].dual < rep.tried[w].dual) w = i;  // first on ties
            resume_ctx rc;
            rc.t_start = rep.early_step;
            rc.x = xs.data() + (size_t)w * T * F;
            generate_hook hook;
            hook.pre_step = resume_pre_step;
            hook.user = &rc;
            hook.t_start = rc.t_start;
            if ((st = plain_run(session, prompt, seed, params, &hook, gf.data(), gj.data(), err)) != MULTIACT_OK) return st;
            multiact_deviation fin{};
            if ((st = scorer.fn(scorer.user, &prompt, gf.data(), 1, T, &fin, err)) != MULTIACT_OK) return st;
            final_err = fin.dual;
        } else {
            st = generate_guided(session, prompts.data(), seeds.data(), n, params, &gd, gf.data(), gj.data(), err);
            if (st != MULTIACT_OK) return st;
            if ((st = scorer.fn(scorer.user, prompts.data(), gf.data(), n, T, rep.tried, err)) != MULTIACT_OK) return st;
            for (int32_t i = 1; i < n; i++)
                if (rep.tried[i].dual < rep.tried[w].dual) w = i;  // first on ties
            final_err = rep.tried[w].dual;
        }
        rep.n_tried = n;
        for (int32_t i = 0; i < n; i++) rep.tried_tokens[i] = toks[(size_t)i];
        if (!(mp.keep_backbone && rep.backbone.dual < final_err)) {
            rep.winner = w;
            rep.err = final_err;
            const size_t slot = early ? 0 : (size_t)w;  // the early path finished the winner in slot 0
            out_f = gf.data() + slot * T * F;
            out_j = gj.data() + slot * T * J;
            rep.choice.token = toks[(size_t)w];
            for (int32_t i = 0; i < ch.n_candidates; i++)
                if (ch.candidates[i].index == toks[(size_t)w]) rep.choice.pick = i;
        }
    }
    if (features) std::memcpy(features, out_f, sizeof(float) * (size_t)T * F);
    if (joints) std::memcpy(joints, out_j, sizeof(float) * (size_t)T * J);
    if (report) *report = rep;
    return MULTIACT_OK;
}

}  // namespace multiact
