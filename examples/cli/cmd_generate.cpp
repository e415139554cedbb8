// cmd_generate.cpp — `multiact generate`: options, one batched
// multiact_generate_guided call (backbone, MultiAct with a fixed θ, or A&E*) with a
// progress bar, the output files, the attention export and a short summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "args.h"
#include "multiact_mode.h"
#include "attention_out.h"
#include "commands.h"
#include "outputs.h"
#include "paths.h"
#include "progress.h"
#include "timeline_mode.h"

namespace cli {

namespace {

struct gen_options {
    std::string model, prompt, out = "multiact_out";
    long long   frames = -1, samples = 1, threads = 0, guided_batch = 0;
    double      seconds = -1, guidance = 2.5;
    uint64_t    seed = 10;
    bool        render = true;
    multiact_bvh_params bvh = multiact_bvh_default_params();
    // Guidance (see multiact_guidance_params); the *_set flags catch options the mode ignores.
    std::string mode = "backbone", word, attention_out;
    std::vector<long long> tokens, attention_steps;
    long long   layer = 5, tstop = 47, iters = 18, attention_layer = 5;
    double      eta = 0.02, aande_scale = 20;
    int         step_rule = -1;
    int         compute = MULTIACT_COMPUTE_STORAGE;  // --compute  // --step-rule: -1 unset (raw; with multiact the blob's), 0 raw, 1 normalized
    bool        layer_set = false, tstop_set = false, eta_set = false, iters_set = false, scale_set = false;
    bool        attention_layer_set = false;
};

const char* const USAGE = "multiact generate [options] [--prompt] \"text\"";
const char* const ABOUT =
    "Generates motions for one prompt (one per sample, seeds K, K+1, ...) and writes into DIR:\n"
    "  results.npy, results.txt, results_len.txt   MDM's sample/generate.py layout\n"
    "  features.npy    [samples, frames, 263] HumanML3D features\n"
    "  joints.json     joint positions in metres, Y up, 20 fps\n"
    "  filmstrip.png   key frames side by side, one row per sample\n"
    "  sampleNN.gif    the animation of each sample\n"
    "  sampleNN.bvh    each sample for animation tools (Blender, three.js, ...): the 22\n"
    "                  HumanML3D/SMPL joints (pelvis, left_hip, ..., right_wrist), Y up,\n"
    "                  facing +Z, 20 fps, metres (--bvh-units cm: centimetres); local\n"
    "                  rotations by IK from the positions, Euler ZXY in degrees, rest\n"
    "                  pose a T-pose with the motion's average bone lengths\n"
    "                  (--bvh-skeleton standard: a fixed adult; --bvh-stretch: exact\n"
    "                  positions through per-joint offsets; docs/motion_export.md)\n"
    "With --attention-out ADIR, the head-averaged cross-attention of one decoder layer\n"
    "(conditional pass) at the chosen steps, into ADIR:\n"
    "  attention_sNN.npy   [steps, frames, tokens] float32, steps as in steps.txt\n"
    "  attention_sNN.png   heatmaps, one panel per step; tokens.txt: the token strings\n"
    "Modes: backbone (MDM + CFG), fixed (MultiAct, one θ = token/layer/tstop for the\n"
    "prompt: --token or --word, --layer, --tstop, --eta, --iters, --step-rule), aande\n"
    "(Attend-and-Excite*: --token or --word, --aande-scale). `multiact tokens` shows\n"
    "the token indices, `multiact info` the model's layers.\n"
    "--step-rule normalized (fixed, multiact) replaces the paper's x <- x - eta grad by\n"
    "x <- x - eta |x| grad / |grad| (norms over the sample's frames x 263 features): eta is\n"
    "then the fraction of |x_t| moved per iteration, e.g. 0.001..0.02 (docs/method.md).\n"
    "Timelines (STMC, docs/timeline.md): --mode stmc, onetext or singletrack with\n"
    "--at \"0:4 a person walks forward\" --at \"3:8 a person waves his right hand\" or\n"
    "--timeline FILE (lines 'text # start # end # body parts'); no prompt or --frames.";

// Checks of the guidance options that need no model.
bool check_mode_options(const gen_options& o, std::string* why) {
    const bool fixed = o.mode == "fixed", aande = o.mode == "aande";
    if (o.mode == "multiact") {  // ParamGate chooses θ: none of it may be given
        if (!o.tokens.empty() || !o.word.empty() || o.layer_set || o.tstop_set || o.eta_set || o.iters_set ||
            o.scale_set) {
            *why = "--mode multiact chooses token, layer and tstop with ParamGate (phi comes from the blob; "
                   "only --step-rule may override its rule): drop --token/--word/--layer/--tstop/--eta/--iters/--aande-scale";
            return false;
        }
        if (!o.attention_out.empty()) {
            *why = "--attention-out is not available with --mode multiact";
            return false;
        }
        return true;
    }
    if (!fixed && !aande && o.mode != "backbone") {
        *why = "--mode: '" + o.mode + "' is not one of backbone, fixed, aande, multiact";
        return false;
    }
    if (!o.tokens.empty() && !o.word.empty()) {
        *why = "give --token or --word, not both";
        return false;
    }
    if ((fixed || aande) && o.tokens.empty() && o.word.empty()) {
        *why = "--mode " + o.mode + " needs the token to guide: --token N or --word W (`multiact tokens` lists them)";
        return false;
    }
    if (!fixed && !aande && (!o.tokens.empty() || !o.word.empty())) {
        *why = "--token/--word need --mode fixed or --mode aande";
        return false;
    }
    if (o.tokens.size() > MULTIACT_MAX_GUIDED_TOKENS) {
        *why = "--token: " + std::to_string(o.tokens.size()) + " tokens; at most " +
               std::to_string(MULTIACT_MAX_GUIDED_TOKENS);
        return false;
    }
    for (size_t i = 0; i < o.tokens.size(); i++)
        for (size_t j = 0; j < i; j++)
            if (o.tokens[i] == o.tokens[j]) {
                *why = "--token: " + std::to_string(o.tokens[i]) + " given twice";
                return false;
            }
    if (!fixed && (o.layer_set || o.tstop_set || o.eta_set || o.iters_set)) {
        *why = "--layer, --tstop, --eta and --iters set MultiAct's θ and φ: they need --mode fixed";
        return false;
    }
    if (!fixed && o.step_rule >= 0) {
        *why = "--step-rule sets MultiAct's update: it needs --mode fixed or --mode multiact";
        return false;
    }
    if (!aande && o.scale_set) {
        *why = "--aande-scale needs --mode aande";
        return false;
    }
    if (o.attention_out.empty() && (o.attention_layer_set || !o.attention_steps.empty())) {
        *why = "--attention-layer and --attention-steps need --attention-out DIR";
        return false;
    }
    for (size_t i = 0; i < o.attention_steps.size(); i++)
        for (size_t j = 0; j < i; j++)
            if (o.attention_steps[i] == o.attention_steps[j]) {
                *why = "--attention-steps: step " + std::to_string(o.attention_steps[i]) + " given twice";
                return false;
            }
    return true;
}

std::string quoted_tokens(const multiact_model* m, const std::vector<int32_t>& ids, const int32_t* idx, int32_t n) {
    std::string s;
    for (int32_t i = 0; i < n; i++) {
        const char* t = multiact_token_text(m, ids[(size_t)idx[i]]);
        s += (i ? ", " : "") + std::to_string(idx[i]) + " '" + (t ? t : "?") + "'";
    }
    return s;
}

}  // namespace

int cmd_generate(int argc, char** argv, int first) {
    gen_options o;
    multiact_options mo;
    timeline_options to;
    std::vector<option> opts = {
        {"--model", "PATH", "model file (.mact); default models/demo.mact",
         [&](const char* v, std::string*) { o.model = v; return true; }},
        {"--prompt", "TEXT", "the prompt (or give it as the last argument)",
         [&](const char* v, std::string*) { o.prompt = v; return true; }},
        {"--frames", "N", "motion length in frames, 1..196 at 20 fps (default 120)",
         [&](const char* v, std::string* w) { return to_int("--frames", v, 1, MULTIACT_MAX_FRAMES, &o.frames, w); }},
        {"--seconds", "S", "motion length in seconds, 0.05..9.8 (instead of --frames)",
         [&](const char* v, std::string* w) { return to_float("--seconds", v, 0.05, 9.8, &o.seconds, w); }},
        {"--seed", "K", "seed of the first sample (default 10)",
         [&](const char* v, std::string* w) { return to_u64("--seed", v, &o.seed, w); }},
        {"--samples", "N", "number of motions, 1..32 (default 1)",
         [&](const char* v, std::string* w) { return to_int("--samples", v, 1, 32, &o.samples, w); }},
        {"--guidance", "S", "classifier-free guidance scale, 0..20 (default 2.5)",
         [&](const char* v, std::string* w) { return to_float("--guidance", v, 0.0, 20.0, &o.guidance, w); }},
        {"--compute", "MODE", CLI_COMPUTE_HELP,
         [&](const char* v, std::string* w) { return to_compute("--compute", v, &o.compute, w); }},
        {"--threads", "N", "worker threads, 1..256 (default: all cores)",
         [&](const char* v, std::string* w) { return to_int("--threads", v, 1, 256, &o.threads, w); }},
        {"--guided-batch", "N", "samples (or tts candidates) guided on one tape, 1..4: the same motions, 1 takes the "
                                "least memory (default: up to 2)",
         [&](const char* v, std::string* w) { return to_int("--guided-batch", v, 1, 4, &o.guided_batch, w); }},
        {"--out", "DIR", "output folder, created if missing (default multiact_out)",
         [&](const char* v, std::string* w) {
             if (!*v) { *w = "--out: the folder name is empty"; return false; }
             o.out = v;
             return true;
         }},
        {"--bvh-units", "U", "units of sampleNN.bvh: m (default) or cm",
         [&](const char* v, std::string* w) {
             if (std::string(v) == "m") o.bvh.units = MULTIACT_UNITS_METRES;
             else if (std::string(v) == "cm") o.bvh.units = MULTIACT_UNITS_CENTIMETRES;
             else { *w = std::string("--bvh-units: '") + v + "' is not m or cm"; return false; }
             return true;
         }},
        {"--bvh-skeleton", "S", "rest pose of sampleNN.bvh: motion (default: its average bone lengths) or standard (a fixed 1.7 m adult)",
         [&](const char* v, std::string* w) {
             if (std::string(v) == "motion") o.bvh.skeleton = MULTIACT_SKELETON_MOTION;
             else if (std::string(v) == "standard") o.bvh.skeleton = MULTIACT_SKELETON_STANDARD;
             else { *w = std::string("--bvh-skeleton: '") + v + "' is not motion or standard"; return false; }
             return true;
         }},
        {"--bvh-stretch", nullptr, "sampleNN.bvh also carries each joint's offset per frame (exact positions; bones stretch)",
         [&](const char*, std::string*) { o.bvh.stretch = 1; return true; }},
        {"--no-render", nullptr, "skip filmstrip.png, the GIFs and the heatmap PNGs",
         [&](const char*, std::string*) { o.render = false; return true; }},
        {"--mode", "M", "backbone (default), fixed (MultiAct, one θ), aande (Attend-and-Excite*) or multiact (θ from ParamGate: --paramgate, --evaluator)",
         [&](const char* v, std::string*) { o.mode = v; return true; }},
        {"--token", "N", "guided WordPiece index ([CLS] = 0); repeat or N,M,... to sum several losses",
         [&](const char* v, std::string* w) { return to_int_list("--token", v, 0, 511, &o.tokens, w); }},
        {"--word", "W", "guide this word of the prompt, at its first WordPiece",
         [&](const char* v, std::string* w) {
             if (!*v) { *w = "--word: the word is empty"; return false; }
             o.word = v;
             return true;
         }},
        {"--layer", "L", "θ: decoder layer ℓ whose attention is guided (default 5)",
         [&](const char* v, std::string* w) { o.layer_set = true; return to_int("--layer", v, 0, 63, &o.layer, w); }},
        {"--tstop", "T", "θ: guide the steps t > T, -1..49 (default 47: t = 49, 48)",
         [&](const char* v, std::string* w) { o.tstop_set = true; return to_int("--tstop", v, -1, 999, &o.tstop, w); }},
        {"--eta", "E", "φ: step size η, 0..1000 (default 0.02)",
         [&](const char* v, std::string* w) { o.eta_set = true; return to_float("--eta", v, 0.0, 1000.0, &o.eta, w); }},
        {"--iters", "R", "φ: gradient steps r per guided step, 0..1000 (default 18)",
         [&](const char* v, std::string* w) { o.iters_set = true; return to_int("--iters", v, 0, 1000, &o.iters, w); }},
        {"--step-rule", "R", "φ: update rule, raw (default, the paper: x - η∇L) or normalized (x - η‖x‖∇L/‖∇L‖, η a "
                             "fraction of ‖x‖); with --mode multiact it overrides the blob's rule (its η is kept)",
         [&](const char* v, std::string* w) { return to_step_rule("--step-rule", v, &o.step_rule, w); }},
        {"--aande-scale", "S", "A&E* step size factor, 0..1000 (default 20)",
         [&](const char* v, std::string* w) {
             o.scale_set = true;
             return to_float("--aande-scale", v, 0.0, 1000.0, &o.aande_scale, w);
         }},
        {"--attention-out", "DIR", "export cross-attention maps (.npy and heatmap .png) into DIR",
         [&](const char* v, std::string* w) {
             if (!*v) { *w = "--attention-out: the folder name is empty"; return false; }
             o.attention_out = v;
             return true;
         }},
        {"--attention-layer", "L", "decoder layer of the exported maps (default 5)",
         [&](const char* v, std::string* w) {
             o.attention_layer_set = true;
             return to_int("--attention-layer", v, 0, 63, &o.attention_layer, w);
         }},
        {"--attention-steps", "T,...", "steps to export, e.g. 49,48,10 (default: every step)",
         [&](const char* v, std::string* w) { return to_int_list("--attention-steps", v, 0, 999, &o.attention_steps, w); }},
    };
    add_multiact_options(&opts, &mo);
    add_timeline_options(&opts, &to);
    parsed a;
    std::string why;
    if (!parse(argc, argv, first, opts, &a, &why)) return complain(2, "generate: %s", why.c_str());
    if (a.help) {
        print_help(stdout, USAGE, ABOUT, opts);
        return 0;
    }
    if (timeline_requested(o.mode, to)) {  // STMC timelines: examples/cli/timeline_mode.cpp
        timeline_common tc;
        tc.model = o.model, tc.compute = o.compute, tc.out = o.out, tc.mode = o.mode, tc.seed = o.seed, tc.samples = (int32_t)o.samples;
        tc.threads = (int32_t)o.threads, tc.guidance = o.guidance, tc.render = o.render, tc.bvh = o.bvh;
        if (o.frames > 0 || o.seconds > 0) tc.conflict = "--frames/--seconds";
        if (!o.prompt.empty() || !a.positional.empty()) tc.conflict = "a prompt";
        if (!o.tokens.empty() || !o.word.empty() || o.layer_set || o.tstop_set || o.eta_set || o.iters_set || o.scale_set ||
            o.step_rule >= 0 || !o.attention_out.empty() || multiact_requested(mo))
            tc.conflict = "a guidance or attention option";
        return run_timeline(tc, to);
    }
    if (!check_mode_options(o, &why)) return complain(2, "generate: %s", why.c_str());
    const bool use_gate = o.mode == "multiact";
    if (use_gate && !multiact_requested(mo))
        return complain(2, "generate: --mode multiact needs --paramgate FILE and --evaluator E");
    if (!use_gate && multiact_requested(mo))
        return complain(2, "generate: --paramgate/--evaluator/--token-mode need --mode multiact");
    if (use_gate && !check_multiact_options(mo, &why)) return complain(2, "generate: %s", why.c_str());
    if (!a.positional.empty()) {
        if (!o.prompt.empty()) return complain(2, "generate: give the prompt either with --prompt or as an argument, not both");
        for (const auto& s : a.positional) o.prompt += (o.prompt.empty() ? "" : " ") + s;
    }
    if (o.prompt.empty()) return complain(2, "generate: no prompt; e.g. multiact generate \"a person walks forward\"");
    if (o.frames > 0 && o.seconds > 0) return complain(2, "generate: give --frames or --seconds, not both");
    int32_t T = 120;
    if (o.frames > 0) T = (int32_t)o.frames;
    if (o.seconds > 0) T = (int32_t)std::lround(o.seconds * MULTIACT_FPS);
    if (T < 1 || T > MULTIACT_MAX_FRAMES) return complain(2, "generate: %d frames is outside 1..%d", (int)T, MULTIACT_MAX_FRAMES);
    const int32_t n = (int32_t)o.samples;
    int32_t threads = (int32_t)o.threads;
    if (threads <= 0) threads = (int32_t)std::max(1u, std::min(16u, std::thread::hardware_concurrency()));

    if (!dirs_creatable(o.out, &why)) return complain(1, "generate: --out: %s", why.c_str());
    if (!o.attention_out.empty() && !dirs_creatable(o.attention_out, &why))
        return complain(1, "generate: --attention-out: %s", why.c_str());
    multiact_model* model = load_model(o.model.c_str(), o.compute);
    if (!model) return 1;
    multiact_error err{};
    int32_t n_tok = 0;
    multiact_tokenize(model, o.prompt.c_str(), nullptr, nullptr, 0, &n_tok, &err);
    std::vector<int32_t> ids((size_t)std::max(n_tok, 1)), widx((size_t)std::max(n_tok, 1));
    if (n_tok <= 0 || multiact_tokenize(model, o.prompt.c_str(), ids.data(), widx.data(), n_tok, &n_tok, &err) != MULTIACT_OK) {
        multiact_model_free(model);
        return complain(1, "generate: prompt: %s", err.message);
    }

    // Guidance parameters checked against this model and prompt (bad values are command-line errors).
    multiact_model_info info{};
    multiact_model_get_info(model, &info);
    const int32_t n_layers = info.n_layers, n_steps = info.diffusion_steps;
    multiact_guidance_params gd = multiact_guidance_default_params();
    gd.mode = o.mode == "fixed" ? MULTIACT_MODE_FIXED : o.mode == "aande" ? MULTIACT_MODE_AANDE : MULTIACT_MODE_BACKBONE;
    auto bad = [&](const std::string& msg) {
        multiact_model_free(model);
        return complain(2, "generate: %s", msg.c_str());
    };
    const std::string layers = "0.." + std::to_string(n_layers - 1) + " (this model has " +
                               std::to_string(n_layers) + " decoder layers; see `multiact info`)";
    if (o.layer >= n_layers) return bad("--layer " + std::to_string(o.layer) + " is outside " + layers);
    if (o.attention_layer >= n_layers)
        return bad("--attention-layer " + std::to_string(o.attention_layer) + " is outside " + layers);
    if (o.tstop >= n_steps)
        return bad("--tstop " + std::to_string(o.tstop) + " is outside -1.." + std::to_string(n_steps - 1));
    for (long long t : o.attention_steps)
        if (t >= n_steps)
            return bad("--attention-steps: step " + std::to_string(t) + " is outside 0.." + std::to_string(n_steps - 1));
    if (!o.word.empty()) {
        int32_t at = -1;
        if (multiact_find_word(model, o.prompt.c_str(), o.word.c_str(), &at, &err) != MULTIACT_OK || at < 0)
            return bad("--word '" + o.word + "' is not a word of the prompt (one word; `multiact tokens` lists them)");
        gd.tokens[0] = at;
        gd.n_tokens = 1;
    } else if (!o.tokens.empty()) {
        gd.n_tokens = (int32_t)o.tokens.size();
        for (size_t i = 0; i < o.tokens.size(); i++) {
            if (o.tokens[i] >= n_tok)
                return bad("--token " + std::to_string(o.tokens[i]) + " is outside 0.." + std::to_string(n_tok - 1) +
                           " (the prompt's [CLS] ... [SEP]; see `multiact tokens`)");
            gd.tokens[i] = (int32_t)o.tokens[i];
        }
    }
    gd.layer = (int32_t)o.layer;
    gd.tstop = (int32_t)o.tstop;
    gd.eta = (float)o.eta;
    gd.iters = (int32_t)o.iters;
    gd.step_rule = o.step_rule == 1 ? MULTIACT_STEP_NORMALIZED : MULTIACT_STEP_RAW;
    gd.aande_scale = (float)o.aande_scale;
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = T;
    gp.guidance_scale = (float)o.guidance;
    attention_capture cap;
    if (!o.attention_out.empty()) {
        std::vector<int32_t> st;
        for (long long t : o.attention_steps) st.push_back((int32_t)t);
        if (st.empty())
            for (int32_t t = n_steps - 1; t >= 0; t--) st.push_back(t);
        attention_capture_init(&cap, n, T, n_tok, st, n_steps);
        gp.attention_layer = (int32_t)o.attention_layer;
        gp.attention = attention_collect;
        gp.attention_user = &cap;
    }

    if (use_gate) {  // ParamGate: its own session and batch of candidates, per seed
        generation g;
        g.prompt = o.prompt;
        g.n_frames = T;
        g.bvh = o.bvh;
        for (int32_t i = 0; i < n; i++) g.seeds.push_back(o.seed + (uint64_t)i);
        mo.step_rule = o.step_rule;
        mo.guided_batch = (int32_t)o.guided_batch;
        const int rc = run_multiact(model, mo, o.prompt, g.seeds, T, (float)o.guidance, threads, &g.features, &g.joints);
        multiact_model_free(model);
        if (rc != 0) return rc == 130 ? complain(130, "generate: cancelled; nothing was written") : rc;
        if (!make_dirs(o.out, &why)) return complain(1, "generate: %s", why.c_str());
        std::vector<std::string> written;
        if (write_outputs(o.out, g, o.render, &written, &err) != MULTIACT_OK) return complain(1, "generate: %s", err.message);
        std::printf("wrote   ");
        for (const auto& w : written) std::printf(" %s", w.c_str());
        std::printf("\n");
        return 0;
    }

    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = threads;
    sp.max_frames = T;
    sp.max_batch = n;
    sp.max_guided_batch = (int32_t)o.guided_batch;
    sp.max_tokens = std::max(sp.max_tokens, n_tok);
    // Guidance buffers for the layers the mode differentiates through (A&E*: all of them);
    // the attention export alone needs only the arena's map buffers.
    sp.max_guided_layer = gd.mode == MULTIACT_MODE_FIXED   ? gd.layer
                          : gd.mode == MULTIACT_MODE_AANDE ? n_layers - 1
                          : gp.attention                   ? 0
                                                           : -1;
    multiact_session* session = multiact_session_create(model, &sp, &err);
    if (!session) {
        multiact_model_free(model);
        return complain(1, "generate: %s", err.message);
    }

    generation g;
    g.prompt = o.prompt;
    g.n_frames = T;
    g.bvh = o.bvh;
    for (int32_t i = 0; i < n; i++) g.seeds.push_back(o.seed + (uint64_t)i);
    g.features.resize((size_t)n * T * MULTIACT_N_FEATURES);
    g.joints.resize((size_t)n * T * MULTIACT_N_JOINTS * 3);
    std::vector<const char*> prompts((size_t)n, g.prompt.c_str());

    progress bar;
    gp.progress = progress_step;
    gp.progress_user = &bar;
    progress_begin(&bar, "denoising");
    const multiact_status st = multiact_generate_guided(session, prompts.data(), g.seeds.data(), n, &gp, &gd, g.features.data(),
                                            g.joints.data(), &err);
    const double secs = progress_end(&bar);
    multiact_memory_report mem{};
    multiact_session_memory(session, &mem);
    multiact_session_free(session);
    std::string theta;
    char buf[256];
    if (gd.mode == MULTIACT_MODE_FIXED) {
        char span[48] = "no step";
        if (gd.tstop < n_steps - 1) std::snprintf(span, sizeof span, "t = %d..%d", (int)n_steps - 1, (int)gd.tstop + 1);
        std::snprintf(buf, sizeof buf, ", layer %d, tstop %d), guiding %s; phi = (eta %g, iters %d%s)", (int)gd.layer,
                      (int)gd.tstop, span, (double)gd.eta, (int)gd.iters,
                      gd.step_rule == MULTIACT_STEP_NORMALIZED ? ", step normalized: eta x |x_t| per iteration" : "");
        theta = "fixed, theta = (token" + std::string(gd.n_tokens > 1 ? "s " : " ") +
                quoted_tokens(model, ids, gd.tokens, gd.n_tokens) + buf;
    } else if (gd.mode == MULTIACT_MODE_AANDE) {
        std::snprintf(buf, sizeof buf, "; all %d layers, steps t = %d..%d, scale %g, refine <= %d", (int)n_layers,
                      (int)n_steps - 1, (int)(n_steps - gd.aande_steps), (double)gd.aande_scale, (int)gd.aande_refine);
        theta = "aande (Attend-and-Excite*), token" + std::string(gd.n_tokens > 1 ? "s " : " ") +
                quoted_tokens(model, ids, gd.tokens, gd.n_tokens) + buf;
    } else {
        theta = "backbone (no guidance)";
    }
    std::vector<std::string> token_text;
    for (int32_t i = 0; i < n_tok; i++) {
        const char* t = multiact_token_text(model, ids[(size_t)i]);
        token_text.push_back(t ? t : "?");
    }
    multiact_model_free(model);
    if (st == MULTIACT_ERR_CANCELLED) return complain(130, "generate: cancelled; nothing was written");
    if (st != MULTIACT_OK) return complain(1, "generate: %s", err.message);

    if (!make_dirs(o.out, &why)) return complain(1, "generate: %s", why.c_str());
    std::vector<std::string> written;
    if (write_outputs(o.out, g, o.render, &written, &err) != MULTIACT_OK) return complain(1, "generate: %s", err.message);
    if (!o.attention_out.empty()) {
        if (!make_dirs(o.attention_out, &why)) return complain(1, "generate: %s", why.c_str());
        if (write_attention(o.attention_out, cap, token_text, o.render, &written, &err) != MULTIACT_OK)
            return complain(1, "generate: %s", err.message);
    }

    std::printf("prompt   \"%s\"\n", g.prompt.c_str());
    std::printf("motion   %d frames (%.2f s at %d fps), %d sample%s, seed%s %llu%s, guidance %.2f\n", (int)T,
                (double)T / MULTIACT_FPS, MULTIACT_FPS, (int)n, n > 1 ? "s" : "", n > 1 ? "s" : "", (unsigned long long)o.seed,
                n > 1 ? (std::string("..") + std::to_string(o.seed + n - 1)).c_str() : "", o.guidance);
    std::printf("mode     %s\n", theta.c_str());
    if (!o.attention_out.empty()) {
        const std::string span = cap.steps.size() > 1 ? std::to_string(cap.steps.front()) + ".." +
                                                            std::to_string(cap.steps.back())
                                                      : std::to_string(cap.steps.front());
        std::printf("attention layer %d, %d step%s (t = %s) -> %s\n", (int)gp.attention_layer, (int)cap.steps.size(),
                    cap.steps.size() > 1 ? "s" : "", span.c_str(), o.attention_out.c_str());
    }
    std::printf("time     %.2f s on %d thread%s (%.2f s per sample); memory %.1f MiB weights + %.1f MiB session\n", secs,
                (int)threads, threads > 1 ? "s" : "", secs / n, mem.weights_bytes / 1048576.0,
                (mem.session_bytes + mem.scratch_bytes + mem.guide_bytes) / 1048576.0);
    for (int32_t s = 0; s < n; s++) {
        const float* J = g.joints.data() + (size_t)s * T * MULTIACT_N_JOINTS * 3;
        const float* L = J + (size_t)(T - 1) * MULTIACT_N_JOINTS * 3;
        const double dx = L[0] - J[0], dz = L[2] - J[2];
        float lo = J[1], hi = J[1];
        for (int32_t t = 1; t < T; t++) {
            lo = std::min(lo, J[(size_t)t * MULTIACT_N_JOINTS * 3 + 1]);
            hi = std::max(hi, J[(size_t)t * MULTIACT_N_JOINTS * 3 + 1]);
        }
        std::printf("sample %d: root moved %.2f m (x %+.2f, z %+.2f), pelvis height %.2f..%.2f m\n", (int)s,
                    std::sqrt(dx * dx + dz * dz), dx, dz, (double)lo, (double)hi);
    }
    std::printf("wrote   ");
    for (const auto& w : written) std::printf(" %s", w.c_str());
    std::printf("\n");
    return 0;
}

}  // namespace cli
