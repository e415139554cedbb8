// cmd_calibrate.cpp — `multiact calibrate`: builds the dataset D (docs/method.md
// §5) with every seed of a (prompt, θ) in one batch, resumes from the CSV,
// fits and writes the ParamGate blob, and prints the cross-validated ablation
// rows; `--prune` runs the paper's §4.2 pruning analysis (docs/method.md §5.3)
// over a wide Θ_pre instead.
#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

#include "paramgate_fit.h"
#include "../args.h"
#include "calib_data.h"
#include "../commands.h"
#include "../paths.h"

namespace cli {

namespace {

volatile std::sig_atomic_t g_stop = 0;
void on_sigint(int) { g_stop = 1; }
int cancel_cb(int32_t, int32_t, void*) { return g_stop ? 1 : 0; }

bool parse_list(const char* opt, const char* v, long long lo, long long hi, std::vector<int32_t>* out, std::string* why) {
    out->clear();
    std::stringstream ss(v);
    std::string item;
    while (std::getline(ss, item, ',')) {
        long long x;
        if (!to_int(opt, item.c_str(), lo, hi, &x, why)) return false;
        out->push_back((int32_t)x);
    }
    if (out->empty()) {
        *why = std::string(opt) + ": empty list";
        return false;
    }
    return true;
}

struct cal_options {
    std::string model, evaluator, prompts, out;
    std::vector<int32_t> layers{3, 4, 5}, steps{48, 47, 46};
    std::vector<int32_t> prune_layers, prune_steps{48, 47, 46, 44, 40, 30};
    long long seeds = 8, threads = 0, frames = 120, folds = 5, candidates = 4;
    uint64_t  seed = 0;
    double    eta = 0.02, conf = 0.7;
    long long iters = 18;
    int step_rule = 0;  // 0 raw, 1 normalized
    std::string token_mode = "tts";
    bool prune = false;
};

struct unit {  // one (prompt, θ) with all its seeds: one batched generation
    int32_t prompt = 0;
    bool guided = false;
    multiact_action_token tok{};
    int32_t cand = -1, layer = -1, tstop = -1;
};

std::string fmt_time(double s) {
    char b[32];
    if (s < 90) std::snprintf(b, sizeof b, "%.0fs", s);
    else if (s < 5400) std::snprintf(b, sizeof b, "%.1fm", s / 60);
    else std::snprintf(b, sizeof b, "%.1fh", s / 3600);
    return b;
}

}  // namespace

int cmd_calibrate(int argc, char** argv, int first) {
    cal_options o;
    std::vector<option> opts = {
        {"--model", "PATH", "backbone model (.mact); default models/demo.mact",
         [&](const char* v, std::string*) { o.model = v; return true; }},
        {"--evaluator", "PATH", "T2M evaluator (.mact) for the deviation measure (required)",
         [&](const char* v, std::string*) { o.evaluator = v; return true; }},
        {"--prompts", "FILE", "prompts, one per line ('#' comments, blank lines skipped) (required)",
         [&](const char* v, std::string*) { o.prompts = v; return true; }},
        {"--out", "DIR", "output folder: dataset.csv, paramgate.mact (prune: prune.csv, prune_scatter.png) (required)",
         [&](const char* v, std::string*) { o.out = v; return true; }},
        {"--layers", "L,..", "candidate layers S (default 3,4,5)",
         [&](const char* v, std::string* w) { return parse_list("--layers", v, 0, 63, &o.layers, w); }},
        {"--steps", "T,..", "candidate t̂ values T, decreasing (default 48,47,46)",
         [&](const char* v, std::string* w) { return parse_list("--steps", v, -1, 999, &o.steps, w); }},
        {"--candidates", "N", "action-detail tokens per prompt, 1..8 (default 4)",
         [&](const char* v, std::string* w) { return to_int("--candidates", v, 1, MULTIACT_MAX_CANDIDATES, &o.candidates, w); }},
        {"--seeds", "N", "seeds per (prompt, θ), run as one batch, 1..64 (default 8)",
         [&](const char* v, std::string* w) { return to_int("--seeds", v, 1, 64, &o.seeds, w); }},
        {"--seed", "K", "first seed (default 0)", [&](const char* v, std::string* w) { return to_u64("--seed", v, &o.seed, w); }},
        {"--frames", "N", "motion length, 1..196 (default 120)",
         [&](const char* v, std::string* w) { return to_int("--frames", v, 1, MULTIACT_MAX_FRAMES, &o.frames, w); }},
        {"--eta", "E", "φ: guidance step η (default 0.02)",
         [&](const char* v, std::string* w) { return to_float("--eta", v, 0, 1e6, &o.eta, w); }},
        {"--iters", "R", "φ: iterations r (default 18)",
         [&](const char* v, std::string* w) { return to_int("--iters", v, 0, 10000, &o.iters, w); }},
        {"--step-rule", "R", "φ: update rule raw (default, x - η∇L) or normalized (x - η‖x‖∇L/‖∇L‖, η a fraction of ‖x‖), "
                             "stored in the blob",
         [&](const char* v, std::string* w) { return to_step_rule("--step-rule", v, &o.step_rule, w); }},
        {"--token-mode", "M", "token mode stored in the blob: tts (default) or action-detail",
         [&](const char* v, std::string* w) {
             o.token_mode = v;
             if (o.token_mode == "tts" || o.token_mode == "action-detail") return true;
             *w = "--token-mode: '" + o.token_mode + "' is not tts or action-detail";
             return false;
         }},
        {"--folds", "K", "cross-validation folds over prompts, 2..100 (default 5)",
         [&](const char* v, std::string* w) { return to_int("--folds", v, 2, 100, &o.folds, w); }},
        {"--threads", "N", "worker threads, 1..256 (default: all cores)",
         [&](const char* v, std::string* w) { return to_int("--threads", v, 1, 256, &o.threads, w); }},
        {"--prune", nullptr, "pruning analysis (§4.2) over Θ_pre = every word × --prune-layers × --prune-steps",
         [&](const char*, std::string*) { o.prune = true; return true; }},
        {"--prune-layers", "L,..", "Θ_pre layers (default: all of the model's)",
         [&](const char* v, std::string* w) { return parse_list("--prune-layers", v, 0, 63, &o.prune_layers, w); }},
        {"--prune-steps", "T,..", "Θ_pre t̂ values (default 48,47,46,44,40,30)",
         [&](const char* v, std::string* w) { return parse_list("--prune-steps", v, -1, 999, &o.prune_steps, w); }},
        {"--confidence", "C", "pruning: near/far share threshold, 0.5..1 (default 0.7)",
         [&](const char* v, std::string* w) { return to_float("--confidence", v, 0.5, 1.0, &o.conf, w); }},
    };
    parsed a;
    std::string why;
    if (!parse(argc, argv, first, opts, &a, &why)) return complain(2, "calibrate: %s", why.c_str());
    if (a.help) {
        print_help(stdout, "multiact calibrate --evaluator E --prompts FILE --out DIR [options]",
                   "Generates every (prompt, θ) of Θ = candidates × S × T and the backbone, each on the same seeds\n"
                   "batched together, scores them with the dual MM-dist, writes DIR/dataset.csv (resumable) and the\n"
                   "fitted DIR/paramgate.mact, and prints the cross-validated ablation rows.",
                   opts);
        return 0;
    }
    if (!a.positional.empty()) return complain(2, "calibrate: unexpected argument '%s'", a.positional[0].c_str());
    if (o.evaluator.empty() || o.prompts.empty() || o.out.empty())
        return complain(2, "calibrate: --evaluator, --prompts and --out are required (see --help)");
    for (size_t i = 1; i < o.steps.size(); i++)
        if (o.steps[i] >= o.steps[i - 1]) return complain(2, "calibrate: --steps must decrease (e.g. 48,47,46)");

    std::vector<std::string> prompts;
    {
        FILE* f = std::fopen(o.prompts.c_str(), "rb");
        if (!f) return complain(1, "calibrate: cannot open --prompts '%s'", o.prompts.c_str());
        char line[4096];
        while (std::fgets(line, sizeof line, f)) {
            std::string s = line;
            while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
            size_t b = s.find_first_not_of(" \t");
            if (b == std::string::npos || s[b] == '#') continue;
            s = s.substr(b);
            if (s.find('"') != std::string::npos || s.size() > 1000) {
                std::fclose(f);
                return complain(1, "calibrate: prompt \"%s\" has a double quote or is too long", s.c_str());
            }
            if (std::find(prompts.begin(), prompts.end(), s) == prompts.end()) prompts.push_back(s);
        }
        std::fclose(f);
    }
    if (prompts.empty()) return complain(1, "calibrate: no prompts in '%s'", o.prompts.c_str());
    if (!make_dirs(o.out, &why)) return complain(1, "calibrate: %s", why.c_str());

    multiact_model* model = load_model(o.model.c_str());
    if (!model) return 1;
    multiact_error err{};
    multiact_model_info info{};
    multiact_model_get_info(model, &info);
    multiact_evaluator* ev = multiact_evaluator_load(o.evaluator.c_str(), nullptr, &err);
    if (!ev) {
        multiact_model_free(model);
        return complain(1, "calibrate: --evaluator '%s': %s", o.evaluator.c_str(), err.message);
    }
    if (o.prune && o.prune_layers.empty())
        for (int32_t l = 0; l < info.n_layers; l++) o.prune_layers.push_back(l);
    const std::vector<int32_t>& L = o.prune ? o.prune_layers : o.layers;
    const std::vector<int32_t>& TT = o.prune ? o.prune_steps : o.steps;
    int32_t max_layer = 0, max_tok = 0;
    for (int32_t l : L) {
        if (l >= info.n_layers) {
            multiact_evaluator_free(ev);
            multiact_model_free(model);
            return complain(2, "calibrate: layer %d, but the model has layers 0..%d", (int)l, (int)info.n_layers - 1);
        }
        max_layer = std::max(max_layer, l);
    }
    for (int32_t t : TT)
        if (t >= info.diffusion_steps) {
            multiact_evaluator_free(ev);
            multiact_model_free(model);
            return complain(2, "calibrate: t̂ = %d, but the model has steps 0..%d", (int)t, (int)info.diffusion_steps - 1);
        }

    // The units: per prompt the backbone, then every θ (token × layer × step).
    std::vector<unit> units;
    std::vector<std::vector<multiact_action_token>> cand(prompts.size());
    for (size_t p = 0; p < prompts.size(); p++) {
        int32_t n = 0;
        multiact_tokenize(model, prompts[p].c_str(), nullptr, nullptr, 0, &n, nullptr);
        max_tok = std::max(max_tok, n);
        multiact_action_token t[64];
        multiact_status st = o.prune ? multiact_prompt_word_classes(model, prompts[p].c_str(), t, 64, &n, &err)
                               : multiact_action_tokens(model, prompts[p].c_str(), t, 64, &n, &err);
        if (st != MULTIACT_OK) {
            multiact_evaluator_free(ev);
            multiact_model_free(model);
            return complain(1, "calibrate: prompt \"%s\": %s", prompts[p].c_str(), err.message);
        }
        const int32_t keep = o.prune ? std::min(n, 64) : std::min(n, (int32_t)o.candidates);
        for (int32_t i = 0; i < keep; i++)
            if (!o.prune || std::string(t[i].word).find_first_of("abcdefghijklmnopqrstuvwxyz") != std::string::npos)
                cand[p].push_back(t[i]);
        if (cand[p].empty()) std::fprintf(stderr, "calibrate: note: \"%s\" has no candidate tokens\n", prompts[p].c_str());
        unit b;
        b.prompt = (int32_t)p;
        units.push_back(b);
        for (size_t c = 0; c < cand[p].size(); c++)
            for (int32_t l : L)
                for (int32_t t2 : TT) {
                    unit u;
                    u.prompt = (int32_t)p;
                    u.guided = true;
                    u.tok = cand[p][c];
                    u.cand = (int32_t)c;
                    u.layer = l;
                    u.tstop = t2;
                    units.push_back(u);
                }
    }

    const std::string csv = o.out + (o.prune ? "/prune.csv" : "/dataset.csv");
    // The rows belong to one backbone and one evaluator: DIR/<csv>.id records both, and a
    // resumed run with other files (e.g. a retrained model) refuses to mix them.
    {
        uint64_t h = 1469598103934665603ull;  // FNV-1a 64 over the evaluator file
        if (FILE* f = std::fopen(o.evaluator.c_str(), "rb")) {
            int c;
            while ((c = std::fgetc(f)) != EOF) h = (h ^ (uint64_t)c) * 1099511628211ull;
            std::fclose(f);
        }
        char id[160];
        // A raw-rule run keeps the line of datasets computed before the rule existed.
        std::snprintf(id, sizeof id, "model %016llx evaluator %016llx frames %d eta %.9g iters %d%s\n",
                      (unsigned long long)info.file_hash, (unsigned long long)h, (int)o.frames, o.eta, (int)o.iters,
                      o.step_rule == 1 ? " step normalized" : "");
        const std::string idp = csv + ".id";
        std::string old;
        if (FILE* f = std::fopen(idp.c_str(), "rb")) {
            char b[192] = {0};
            old = std::fgets(b, sizeof b, f) ? b : "";
            std::fclose(f);
        }
        if (!old.empty() && old != id) {
            multiact_evaluator_free(ev);
            multiact_model_free(model);
            return complain(1, "calibrate: %s was computed with other files (%s); this run has %s"
                               "use another --out, or delete the dataset to recompute it",
                            csv.c_str(), old.substr(0, old.size() - 1).c_str(), id);
        }
        if (old.empty()) {
            FILE* f = std::fopen(idp.c_str(), "wb");
            if (!f || std::fputs(id, f) < 0) {
                if (f) std::fclose(f);
                multiact_evaluator_free(ev);
                multiact_model_free(model);
                return complain(1, "calibrate: cannot write %s", idp.c_str());
            }
            std::fclose(f);
        }
    }
    std::map<calib_key, calib_row> rows;
    if (!read_dataset(csv, &rows, &why)) {
        multiact_evaluator_free(ev);
        multiact_model_free(model);
        return complain(1, "calibrate: %s", why.c_str());
    }
    const int32_t S = (int32_t)o.seeds, T = (int32_t)o.frames;
    std::vector<uint64_t> seeds;
    for (int32_t i = 0; i < S; i++) seeds.push_back(o.seed + (uint64_t)i);
    auto row_for = [&](const unit& u, int32_t s) {
        calib_row r;
        r.prompt = prompts[(size_t)u.prompt];
        r.kind = u.guided ? "guided" : "backbone";
        r.token = u.guided ? u.tok.index : -1;
        r.word = u.guided ? u.tok.word : "";
        r.cand = u.cand;
        r.cls = u.guided ? multiact_token_class_name(u.tok.cls) : "-";
        r.layer = u.layer;
        r.tstop = u.tstop;
        r.seed = seeds[(size_t)s];
        return r;
    };
    std::vector<size_t> todo;
    for (size_t i = 0; i < units.size(); i++) {
        bool have = true;
        for (int32_t s = 0; s < S && have; s++) have = rows.count(key_of(row_for(units[i], s))) > 0;
        if (!have) todo.push_back(i);
    }
    std::fprintf(stderr, "calibrate: %zu prompts, %zu units of %d seeds (%zu done before, %zu to run)\n", prompts.size(),
                 units.size(), (int)S, units.size() - todo.size(), todo.size());

    int code = 0;
    if (!todo.empty()) {
        int32_t threads = (int32_t)o.threads;
        if (threads <= 0) threads = (int32_t)std::max(1u, std::min(16u, std::thread::hardware_concurrency()));
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = threads;
        sp.max_frames = T;
        sp.max_batch = S;
        sp.max_tokens = std::max(sp.max_tokens, max_tok);
        sp.max_guided_layer = max_layer;
        multiact_session* session = multiact_session_create(model, &sp, &err);
        FILE* f = session ? open_dataset(csv, &why) : nullptr;
        if (!session || !f) {
            if (session) multiact_session_free(session);
            multiact_evaluator_free(ev);
            multiact_model_free(model);
            return complain(1, "calibrate: %s", session ? why.c_str() : err.message);
        }
        g_stop = 0;
        std::signal(SIGINT, on_sigint);
        multiact_generate_params gp = multiact_generate_default_params();
        gp.n_frames = T;
        gp.progress = cancel_cb;
        std::vector<float> feats((size_t)S * T * MULTIACT_N_FEATURES);
        std::vector<multiact_deviation> dev((size_t)S);
        const auto t0 = std::chrono::steady_clock::now();
        const bool tty = isatty(2) != 0;
        for (size_t k = 0; k < todo.size(); k++) {
            const unit& u = units[todo[k]];
            std::vector<const char*> pp((size_t)S, prompts[(size_t)u.prompt].c_str());
            multiact_status st;
            if (u.guided) {
                multiact_guidance_params gd = multiact_guidance_default_params();
                gd.mode = MULTIACT_MODE_FIXED;
                gd.layer = u.layer;
                gd.tstop = u.tstop;
                gd.eta = (float)o.eta;
                gd.iters = (int32_t)o.iters;
                gd.step_rule = o.step_rule == 1 ? MULTIACT_STEP_NORMALIZED : MULTIACT_STEP_RAW;
                gd.n_tokens = 1;
                gd.tokens[0] = u.tok.index;
                st = multiact_generate_guided(session, pp.data(), seeds.data(), S, &gp, &gd, feats.data(), nullptr, &err);
            } else {
                st = multiact_generate(session, pp.data(), seeds.data(), S, &gp, feats.data(), nullptr, &err);
            }
            if (st == MULTIACT_OK) st = multiact_eval_deviation(ev, pp.data(), feats.data(), S, T, dev.data(), &err);
            if (st == MULTIACT_ERR_CANCELLED) {
                code = complain(130, "calibrate: interrupted; %zu of %zu units done — run the same command to resume",
                                units.size() - todo.size() + k, units.size());
                break;
            }
            if (st != MULTIACT_OK) {
                code = complain(1, "calibrate: prompt \"%s\": %s", pp[0], err.message);
                break;
            }
            for (int32_t s = 0; s < S; s++) {
                calib_row r = row_for(u, s);
                r.prefix = dev[(size_t)s].prefix;
                r.suffix = dev[(size_t)s].suffix;
                r.dual = dev[(size_t)s].dual;
                write_row(f, r);
                rows[key_of(r)] = r;
            }
            std::fflush(f);
            const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            const double eta = el / (double)(k + 1) * (double)(todo.size() - k - 1);
            std::fprintf(stderr, "%scalibrate %zu/%zu units  %.2f s/unit  elapsed %s  eta %s%s", tty ? "\r" : "", k + 1,
                         todo.size(), el / (double)(k + 1), fmt_time(el).c_str(), fmt_time(eta).c_str(),
                         tty ? "   " : "\n");
        }
        if (tty) std::fprintf(stderr, "\n");
        std::signal(SIGINT, SIG_DFL);
        std::fclose(f);
        multiact_session_free(session);
    }
    if (code != 0) {
        multiact_evaluator_free(ev);
        multiact_model_free(model);
        return code;
    }

    // The rows of this run's Θ, in unit order.
    std::vector<calib_row> mine;
    for (const auto& u : units)
        for (int32_t s = 0; s < S; s++) mine.push_back(rows[key_of(row_for(u, s))]);
    if (o.prune) {
        print_prune_table(stdout, mine, o.conf);
        const std::string png = o.out + "/prune_scatter.png";
        if (write_scatter_png(png, mine, &err) != MULTIACT_OK) code = complain(1, "calibrate: %s", err.message);
        else std::printf("\nwrote %s, %s\n", csv.c_str(), png.c_str());
        multiact_evaluator_free(ev);
        multiact_model_free(model);
        return code;
    }

    // D per prompt: [CLS], backbone errs, per θ the per-seed errs.
    multiact_session_params sp1 = multiact_session_default_params();
    sp1.max_tokens = std::max(sp1.max_tokens, max_tok);
    sp1.max_guided_layer = -1;
    multiact_session* enc = multiact_session_create(model, &sp1, &err);
    std::vector<cli::calib_prompt> Y;
    for (size_t p = 0; p < prompts.size() && enc; p++) {
        if (cand[p].empty()) continue;
        cli::calib_prompt y;
        y.prompt = prompts[p];
        std::vector<float> hid((size_t)sp1.max_tokens * info.text_dim);
        int32_t n = 0;
        if (multiact_encode_text(enc, prompts[p].c_str(), hid.data(), sp1.max_tokens, &n, &err) != MULTIACT_OK) break;
        y.cls.assign(hid.begin(), hid.begin() + info.text_dim);
        for (const auto& u : units) {
            if (u.prompt != (int32_t)p) continue;
            std::vector<float> e;
            for (int32_t s = 0; s < S; s++) e.push_back(rows[key_of(row_for(u, s))].dual);
            if (!u.guided) {
                y.backbone = e;
                continue;
            }
            cli::theta_result t;
            t.cand = u.cand;
            t.token = u.tok.index;
            t.layer = u.layer;
            t.tstop = u.tstop;
            t.err = e;
            y.thetas.push_back(t);
        }
        Y.push_back(y);
    }
    if (enc) multiact_session_free(enc);
    multiact_evaluator_free(ev);
    cli::gate_fit g;
    multiact_status st = enc ? cli::fit_paramgate(Y, {}, o.layers, o.steps, &g, &err) : MULTIACT_ERR_INVALID_ARG;
    if (st != MULTIACT_OK) {
        multiact_model_free(model);
        return complain(1, "calibrate: fitting: %s", err.message);
    }
    g.model_hash = info.file_hash;
    g.eta = (float)o.eta;
    g.iters = (int32_t)o.iters;
    g.step_rule = o.step_rule == 1 ? MULTIACT_STEP_NORMALIZED : MULTIACT_STEP_RAW;
    g.token_mode = o.token_mode == "tts" ? MULTIACT_TOKEN_MODE_TTS : MULTIACT_TOKEN_MODE_ACTION_DETAIL;
    const std::string blob = o.out + "/paramgate.mact";
    std::vector<const char*> ref_prompts;
    const multiact_paramgate_rules rules = g.view(&ref_prompts);
    if (multiact_paramgate_write(blob.c_str(), &rules, &err) != MULTIACT_OK) {
        multiact_model_free(model);
        return complain(1, "calibrate: %s", err.message);
    }
    multiact_model_free(model);
    std::printf("dataset   %s: %zu prompts, Θ = %d tokens × %zu layers × %zu steps, %d seeds\n", csv.c_str(), Y.size(),
                (int)o.candidates, o.layers.size(), o.steps.size(), (int)S);
    std::printf("paramgate %s: %d references, thresholds", blob.c_str(), (int)g.n_refs());
    for (size_t k = 0; k < g.kappa.size(); k++)
        std::printf(" κ%zu = %.4f (t̂ %d | %d)", k, (double)g.kappa[k], (int)g.steps[k], (int)g.steps[k + 1]);
    std::printf("\n");
    const int32_t folds = (int32_t)std::min<long long>(o.folds, (long long)Y.size());
    cli::ablation ab;
    if (folds < 2 || cli::cross_validate(Y, o.layers, o.steps, folds, &ab, &err) != MULTIACT_OK) {
        std::printf("cross-validation skipped: %s\n", folds < 2 ? "fewer than 2 prompts" : err.message);
        return 0;
    }
    std::printf("\n%d-fold cross-validation over prompts (mean dual err of the held-out prompts, lower is better)\n",
                (int)folds);
    std::printf("  accuracy of ℓ (nearest [CLS])      %5.1f%%\n", 100 * ab.acc_layer);
    std::printf("  accuracy of t̂ (thresholds)         %5.1f%%\n", 100 * ab.acc_step);
    std::printf("  backbone                           %.4f\n", ab.backbone);
    std::printf("  fixed best θ                       %.4f   (on all prompts: candidate %d, ℓ %d, t̂ %d)\n", ab.fixed,
                (int)ab.fixed_cand, (int)ab.fixed_layer, (int)ab.fixed_tstop);
    std::printf("  ParamGate + layer                  %.4f\n", ab.gate_layer);
    std::printf("  ParamGate + layer + step           %.4f\n", ab.gate_step);
    std::printf("  + token (action-detail)            %.4f\n", ab.gate_token);
    std::printf("  test-time scaling                  %.4f\n", ab.tts);
    std::printf("  oracle θ̄                           %.4f\n", ab.oracle);
    return 0;
}

}  // namespace cli
