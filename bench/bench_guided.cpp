// bench_guided.cpp — the cost of MultiAct guidance: a 50-step CFG generation
// guided at t̂ = 46 on layer ℓ = 5 (the worst case of ParamGate's candidate
// sets: 3 guided steps × 18 iterations through layers 0…5) against the
// backbone on the same seed, full-size twin (f32, q8_0, bf16), 120 frames, 1
// and 2 threads; and MultiAct end to end with test-time scaling over 4
// candidate tokens (θ fixed at ℓ = 5, t̂ = 46; the T2M evaluator of models/),
// every candidate finished ("multiact-tts", the paper) or decided early on x̂0
// ("multiact-tts-early", k = 0), at 2 threads, on the twin and on the demo
// model (rows with "model": "demo"). Modes alternate within each repetition
// (best of MULTIACT_BENCH_REPS, default 2); MULTIACT_BENCH_ONLY picks models,
// MULTIACT_BENCH_GUIDED_BATCH sets the session's max_guided_batch (default 0);
// MULTIACT_BENCH_MODES=guided,multiact-tts and MULTIACT_BENCH_THREADS=2 narrow a
// run to those modes and that thread count (for a profiler). JSON lines for bench/run.py, which
// prints each mode / backbone per implementation. peak_rss_mb: the largest VmHWM over the mode's calls, each
// measured from a reset just before it (reset_peak_rss), so what earlier calls left resident counts.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <unistd.h>

#include "bench/bench_util.h"
#include "multiact.hpp"

namespace {

const char* const kPrompt = "a person walks forward and then turns around";
const char* const kTtsPrompt = "a person walks backward while waving his right hand";  // 5 action-detail tokens

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct mode_times {
    const char* name;
    std::vector<double> ms;
    double peak_mb = 0;
    uint64_t fnv = 0;  // FNV-1a of the last repetition's features: the same bits across builds and threads
};

uint64_t fnv1a(const std::vector<float>& v) {
    uint64_t h = 1469598103934665603ull;
    const unsigned char* b = reinterpret_cast<const unsigned char*>(v.data());
    for (size_t i = 0; i < v.size() * sizeof(float); i++) h = (h ^ b[i]) * 1099511628211ull;
    return h;
}

void print_row(const char* mode, int threads, const char* typ, const char* model, std::vector<double>& ms, double peak_mb,
               uint64_t fnv, const std::string& note) {
    std::sort(ms.begin(), ms.end());
    std::printf("{\"bench\":\"guided\",\"impl\":\"multiact\",\"mode\":\"%s\",\"frames\":120,\"threads\":%d,\"type\":\"%s\",%s"
                "\"ms\":%.1f,\"ms_max\":%.1f,\"peak_rss_mb\":%.1f,\"fnv\":\"%016llx\",\"note\":\"%s\"}\n",
                mode, threads, typ, model ? (std::string("\"model\":\"") + model + "\",").c_str() : "", ms.front(), ms.back(),
                peak_mb, (unsigned long long)fnv, note.c_str());
    std::fflush(stdout);
}

// A gate with θ fixed at ℓ = 5, t̂ = 46 (one layer, one step), φ = (0.02, 18).
multiact_paramgate* fixed_gate(multiact_model* m, multiact_error* err) {
    multiact_model_info info{};
    multiact_model_get_info(m, &info);
    static int32_t layers[1] = {5}, steps[1] = {46};
    multiact_paramgate_rules r{};
    r.model_hash = info.file_hash;
    r.token_mode = MULTIACT_TOKEN_MODE_TTS;
    r.eta = 0.02f;
    r.iters = 18;
    r.n_layers = 1;
    r.layers = layers;
    r.n_steps = 1;
    r.steps = steps;
    r.dim = info.text_dim;
    return multiact_paramgate_create(&r, err);
}

int fail_with(const multiact_error& err) {
    std::fprintf(stderr, "bench_guided: %s\n", err.message);
    return 1;
}

// Backbone, guided and (with an evaluator) the two TTS modes on one model.
int run_model(const std::string& path, const char* typ, const char* model_key, multiact_evaluator* ev, bool guided_rows,
              const std::vector<int>& thread_counts, int reps) {
    multiact_error err{};
    multiact_model_params mp = multiact_model_default_params();
    mp.verify_checksum = 0;
    multiact_model* m = multiact_model_load(path.c_str(), &mp, &err);
    if (!m) return fail_with(err);
    multiact_paramgate* gate = ev ? fixed_gate(m, &err) : nullptr;
    if (ev && !gate) return fail_with(err);
    for (int threads : thread_counts) {
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = threads;
        sp.max_frames = 120;
        sp.max_batch = 4;
        if (const char* gb = std::getenv("MULTIACT_BENCH_GUIDED_BATCH")) sp.max_guided_batch = std::atoi(gb);
        multiact_session* s = multiact_session_create(m, &sp, &err);
        if (!s) return fail_with(err);
        multiact_generate_params gp = multiact_generate_default_params();
        gp.n_frames = 120;
        std::vector<float> feats((size_t)120 * MULTIACT_N_FEATURES);
        std::vector<mode_times> modes = {{"backbone", {}}, {"guided", {}}, {"multiact-tts", {}}, {"multiact-tts-early", {}}};
        const bool tts = ev && threads == 2;
        const char* modes_env = std::getenv("MULTIACT_BENCH_MODES");
        const std::string picked = modes_env ? std::string(",") + modes_env + "," : "";
        for (int k = 0; k < reps; k++) {
            const uint64_t seed = 10 + (uint64_t)k;
            for (mode_times& mt : modes) {
                const std::string name = mt.name;
                if ((name == "guided" && !guided_rows) || (name.rfind("multiact-tts", 0) == 0 && !tts)) continue;
                if (!picked.empty() && picked.find("," + name + ",") == std::string::npos) continue;
                const bool rss = reset_peak_rss();
                const double t0 = now_ms();
                multiact_status st;
                if (name == "backbone" || name == "guided") {
                    multiact_guidance_params g = multiact_guidance_default_params();
                    if (name == "guided") {
                        g.mode = MULTIACT_MODE_FIXED;
                        g.layer = 5;
                        g.tstop = 46;
                        g.tokens[0] = 3;
                    }
                    st = multiact_generate_guided(s, &kPrompt, &seed, 1, &gp, &g, feats.data(), nullptr, &err);
                } else {
                    multiact_multiact_params mm = multiact_multiact_default_params();
                    mm.token_mode = MULTIACT_TOKEN_MODE_TTS;
                    mm.max_candidates = 4;
                    mm.early_decision = name == "multiact-tts-early" ? 0 : -1;
                    multiact_multiact_report rep{};
                    st = multiact_generate_multiact(s, ev, gate, kTtsPrompt, seed, &gp, &mm, feats.data(), nullptr, &rep, &err);
                    if (st == MULTIACT_OK && rep.n_tried != 4) {
                        std::fprintf(stderr, "bench_guided: %d candidates tried, expected 4\n", (int)rep.n_tried);
                        return 1;
                    }
                }
                if (st != MULTIACT_OK) return fail_with(err);
                mt.ms.push_back(now_ms() - t0);
                mt.fnv = fnv1a(feats);
                if (rss) mt.peak_mb = std::max(mt.peak_mb, peak_rss_mb());
            }
        }
        multiact_memory_report rep{};
        multiact_session_memory(s, &rep);
        char note[160];
        std::snprintf(note, sizeof note, "guide arena + transposed weights %.1f MiB (arena peak %.1f)", rep.guide_bytes / 1048576.0,
                      rep.guide_peak / 1048576.0);
        for (mode_times& mt : modes)
            if (!mt.ms.empty())
                print_row(mt.name, threads, typ, model_key, mt.ms, mt.peak_mb, mt.fnv,
                          std::string(mt.name).rfind("multiact-tts", 0) == 0 ? "4 candidates, theta fixed at layer 5, t 46" : note);
        multiact_session_free(s);
    }
    multiact_paramgate_free(gate);
    multiact_model_free(m);
    return 0;
}

}  // namespace

int main() {
    const char* dir = std::getenv("MULTIACT_FIXTURES");
    const char* r = std::getenv("MULTIACT_BENCH_REPS");
    const int reps = r ? std::max(1, std::atoi(r)) : 2;
    const char* models = std::getenv("MULTIACT_MODELS");
    // MULTIACT_BENCH_ONLY=q8_0,demo (say): only those models (f32, q8_0, bf16, demo).
    const char* only_env = std::getenv("MULTIACT_BENCH_ONLY");
    const std::string only = only_env ? std::string(",") + only_env + "," : "";
    auto wanted = [&](const char* what) { return only.empty() || only.find(std::string(",") + what + ",") != std::string::npos; };
    const std::string mdir = models ? models : "models";
    const char* threads_env = std::getenv("MULTIACT_BENCH_THREADS");
    multiact_error err{};
    // The evaluator scores any motion features; without models/ the TTS rows are skipped.
    multiact_evaluator* ev = multiact_evaluator_load((mdir + "/eval.mact").c_str(), nullptr, &err);
    if (!ev) std::fprintf(stderr, "bench_guided: no evaluator (%s): TTS rows skipped\n", err.message);
    for (const char* typ : {"f32", "q8_0", "bf16"}) {
        if (!wanted(typ)) continue;
        // The fixtures' bf16 twin has no text encoder: bench/run.py writes one with
        // DistilBERT into MULTIACT_BENCH_MODELS (as for bench_generate).
        const char* bm = std::getenv("MULTIACT_BENCH_MODELS");
        std::string path = std::string(bm ? bm : "") + "/full_" + typ + ".mact";
        if (!bm || access(path.c_str(), R_OK) != 0)
            path = std::string(dir ? dir : "build/fixtures") + "/mdm/full_" + typ + ".mact";
        if (run_model(path, typ, nullptr, ev, true, threads_env ? std::vector<int>{std::atoi(threads_env)} : std::vector<int>{1, 2}, reps))
            return 1;
    }
    if (ev && wanted("demo")) {
        multiact_model_params mp = multiact_model_default_params();
        multiact_model* dm = multiact_model_load((mdir + "/demo.mact").c_str(), &mp, &err);
        if (dm) {
            multiact_model_info info{};
            multiact_model_get_info(dm, &info);
            const std::string t = info.weight_type;
            multiact_model_free(dm);
            if (run_model(mdir + "/demo.mact", t.c_str(), "demo", ev, true, {2}, reps)) return 1;
        }
    }
    multiact_evaluator_free(ev);
    return 0;
}
