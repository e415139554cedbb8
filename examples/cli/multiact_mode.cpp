// multiact_mode.cpp — ParamGate generation for `multiact generate` (see multiact_mode.h).
#include "multiact_mode.h"

#include <algorithm>
#include <cstdio>

#include "commands.h"
#include "progress.h"

namespace cli {

void add_multiact_options(std::vector<option>* opts, multiact_options* o) {
    opts->push_back({"--paramgate", "FILE", "ParamGate rules (paramgate.mact from multiact calibrate): θ per prompt",
                     [o](const char* v, std::string*) { o->paramgate = v; return true; }});
    opts->push_back({"--evaluator", "PATH", "T2M evaluator (.mact) scoring the deviation, needed with --paramgate",
                     [o](const char* v, std::string*) { o->evaluator = v; return true; }});
    opts->push_back({"--token-mode", "M", "action-detail (one seeded candidate) or tts (every candidate, lowest err); "
                                          "default: the blob's",
                     [o](const char* v, std::string*) { o->token_mode = v; return true; }});
    opts->push_back({"--keep-backbone", nullptr, "keep the unguided motion when it scores better than every candidate",
                     [o](const char*, std::string*) { o->keep_backbone = true; return true; }});
    opts->push_back({"--candidates", "N", "candidate tokens considered, 1..8 (default 4)",
                     [o](const char* v, std::string* w) { return to_int("--candidates", v, 1, MULTIACT_MAX_CANDIDATES, &o->candidates, w); }});
    opts->push_back({"--early-decision", "K", "tts: score every candidate's predicted x0 K steps after the last guided step "
                                              "and finish only the winner (faster; default: off, every candidate runs 50 steps)",
                     [o](const char* v, std::string* w) { return to_int("--early-decision", v, 0, 49, &o->early, w); }});
}

bool multiact_requested(const multiact_options& o) { return !o.paramgate.empty() || !o.evaluator.empty(); }

bool check_multiact_options(const multiact_options& o, std::string* why) {
    if (o.paramgate.empty() != o.evaluator.empty()) {
        *why = "--paramgate and --evaluator go together (ParamGate reads t̂ from the backbone's err, which the evaluator scores)";
        return false;
    }
    if (!o.token_mode.empty() && o.token_mode != "action-detail" && o.token_mode != "tts") {
        *why = "--token-mode: '" + o.token_mode + "' is not action-detail or tts";
        return false;
    }
    return true;
}

int run_multiact(multiact_model* model, const multiact_options& o, const std::string& prompt,
                 const std::vector<uint64_t>& seeds, int32_t n_frames, float guidance, int32_t threads,
                 std::vector<float>* features, std::vector<float>* joints) {
    multiact_error err{};
    multiact_paramgate* gate = multiact_paramgate_load(o.paramgate.c_str(), model, &err);
    if (!gate) return complain(1, "generate: --paramgate: %s", err.message);
    multiact_evaluator* ev = multiact_evaluator_load(o.evaluator.c_str(), nullptr, &err);
    if (!ev) {
        multiact_paramgate_free(gate);
        return complain(1, "generate: --evaluator '%s': %s", o.evaluator.c_str(), err.message);
    }
    multiact_paramgate_info pi{};
    multiact_paramgate_get_info(gate, &pi);
    int32_t n_tok = 0;
    multiact_tokenize(model, prompt.c_str(), nullptr, nullptr, 0, &n_tok, nullptr);
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = threads;
    sp.max_frames = n_frames;
    sp.max_batch = (int32_t)o.candidates;
    sp.max_guided_batch = o.guided_batch;
    sp.max_tokens = std::max(sp.max_tokens, n_tok);
    sp.max_guided_layer = 0;
    for (int32_t i = 0; i < pi.n_layers; i++) sp.max_guided_layer = std::max(sp.max_guided_layer, pi.layers[i]);
    multiact_session* s = multiact_session_create(model, &sp, &err);
    if (!s) {
        multiact_evaluator_free(ev);
        multiact_paramgate_free(gate);
        return complain(1, "generate: %s", err.message);
    }
    multiact_multiact_params mp = multiact_multiact_default_params();
    mp.token_mode = o.token_mode.empty() ? MULTIACT_TOKEN_MODE_GATE : o.token_mode == "tts" ? MULTIACT_TOKEN_MODE_TTS : MULTIACT_TOKEN_MODE_ACTION_DETAIL;
    mp.keep_backbone = o.keep_backbone ? 1 : 0;
    mp.max_candidates = (int32_t)o.candidates;
    mp.early_decision = (int32_t)o.early;
    mp.step_rule = o.step_rule < 0 ? MULTIACT_STEP_GATE : o.step_rule == 1 ? MULTIACT_STEP_NORMALIZED : MULTIACT_STEP_RAW;
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = n_frames;
    gp.guidance_scale = guidance;
    const size_t nf = (size_t)n_frames * MULTIACT_N_FEATURES, nj = (size_t)n_frames * MULTIACT_N_JOINTS * 3;
    features->assign(seeds.size() * nf, 0.0f);
    joints->assign(seeds.size() * nj, 0.0f);
    int code = 0;
    for (size_t i = 0; i < seeds.size() && code == 0; i++) {
        progress bar;
        gp.progress = progress_step;
        gp.progress_user = &bar;
        progress_begin(&bar, "multiact");
        multiact_multiact_report rep{};
        const multiact_status st = multiact_generate_multiact(s, ev, gate, prompt.c_str(), seeds[i], &gp, &mp, features->data() + i * nf,
                                                  joints->data() + i * nj, &rep, &err);
        progress_end(&bar);
        if (st == MULTIACT_ERR_CANCELLED) code = complain(130, "generate: cancelled; nothing was written");
        else if (st != MULTIACT_OK) code = complain(1, "generate: %s", err.message);
        if (code) break;
        const multiact_paramgate_choice& c = rep.choice;
        std::printf("seed %llu  ParamGate (%s)\n", (unsigned long long)seeds[i],
                    rep.token_mode == MULTIACT_TOKEN_MODE_TTS ? "test-time scaling" : "action-detail");
        std::printf("  layer    %d  nearest reference \"%s\" ([CLS] distance %.4f)\n", (int)c.layer,
                    c.neighbour_prompt ? c.neighbour_prompt : "", (double)c.neighbour_dist);
        std::printf("  steps    t̂ = %d  backbone err %.4f (prefix %.4f, suffix %.4f, split \"%s\"), thresholds", (int)c.tstop,
                    (double)rep.backbone.dual, (double)rep.backbone.prefix, (double)rep.backbone.suffix, rep.backbone.split);
        for (int32_t k = 0; k + 1 < pi.n_steps; k++) std::printf(" %.4f", (double)pi.kappa[k]);
        std::printf("\n  tokens  ");
        for (int32_t k = 0; k < c.n_candidates; k++) std::printf(" %s(%d,%s)", c.candidates[k].word, (int)c.candidates[k].index,
                                                               multiact_token_class_name(c.candidates[k].cls));
        std::printf("\n");
        if (rep.early_step >= 0) std::printf("  early    decided on x0 at step t = %d, only the winner finished\n", (int)rep.early_step);
        for (int32_t k = 0; k < rep.n_tried; k++)
            std::printf("  tried    token %d  err %.4f%s\n", (int)rep.tried_tokens[k], (double)rep.tried[k].dual,
                        k == rep.winner ? "  <- chosen" : "");
        if (rep.winner < 0)
            std::printf("  result   %s: the backbone motion, err %.4f\n",
                        rep.n_tried ? "kept the backbone (better than every candidate)" : "no candidate tokens",
                        (double)rep.err);
        else
            std::printf("  result   θ = (token %d \"%s\", layer %d, t̂ %d), φ = (η %g, r %d%s), err %.4f\n", (int)c.token,
                        c.pick >= 0 ? c.candidates[c.pick].word : "?", (int)c.layer, (int)c.tstop, (double)c.eta,
                        (int)c.iters, c.step_rule == MULTIACT_STEP_NORMALIZED ? ", normalized step" : "", (double)rep.err);
    }
    multiact_session_free(s);
    multiact_evaluator_free(ev);
    multiact_paramgate_free(gate);
    return code;
}

}  // namespace cli
