// cmd_generate.cpp — `multiact generate`: options, one batched ma_generate
// call with a progress bar, the output files and a short summary.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "args.h"
#include "commands.h"
#include "outputs.h"
#include "paths.h"
#include "progress.h"

namespace cli {

namespace {

struct gen_options {
    std::string model, prompt, out = "multiact_out";
    long long   frames = -1, samples = 1, threads = 0;
    double      seconds = -1, guidance = 2.5;
    uint64_t    seed = 10;
    bool        render = true;
};

const char* const USAGE = "multiact generate [options] [--prompt] \"text\"";
const char* const ABOUT =
    "Generates motions for one prompt (one per sample, seeds K, K+1, ...) and writes into DIR:\n"
    "  results.npy, results.txt, results_len.txt   MDM's sample/generate.py layout\n"
    "  features.npy    [samples, frames, 263] HumanML3D features\n"
    "  joints.json     joint positions in metres, Y up, 20 fps\n"
    "  filmstrip.png   key frames side by side, one row per sample\n"
    "  sampleNN.gif    the animation of each sample";

}  // namespace

int cmd_generate(int argc, char** argv, int first) {
    gen_options o;
    const std::vector<option> opts = {
        {"--model", "PATH", "model file (.mact); default models/demo.mact",
         [&](const char* v, std::string*) { o.model = v; return true; }},
        {"--prompt", "TEXT", "the prompt (or give it as the last argument)",
         [&](const char* v, std::string*) { o.prompt = v; return true; }},
        {"--frames", "N", "motion length in frames, 1..196 at 20 fps (default 120)",
         [&](const char* v, std::string* w) { return to_int("--frames", v, 1, MA_MAX_FRAMES, &o.frames, w); }},
        {"--seconds", "S", "motion length in seconds, 0.05..9.8 (instead of --frames)",
         [&](const char* v, std::string* w) { return to_float("--seconds", v, 0.05, 9.8, &o.seconds, w); }},
        {"--seed", "K", "seed of the first sample (default 10)",
         [&](const char* v, std::string* w) { return to_u64("--seed", v, &o.seed, w); }},
        {"--samples", "N", "number of motions, 1..32 (default 1)",
         [&](const char* v, std::string* w) { return to_int("--samples", v, 1, 32, &o.samples, w); }},
        {"--guidance", "S", "classifier-free guidance scale, 0..20 (default 2.5)",
         [&](const char* v, std::string* w) { return to_float("--guidance", v, 0.0, 20.0, &o.guidance, w); }},
        {"--threads", "N", "worker threads, 1..256 (default: all cores)",
         [&](const char* v, std::string* w) { return to_int("--threads", v, 1, 256, &o.threads, w); }},
        {"--out", "DIR", "output folder, created if missing (default multiact_out)",
         [&](const char* v, std::string* w) {
             if (!*v) { *w = "--out: the folder name is empty"; return false; }
             o.out = v;
             return true;
         }},
        {"--no-render", nullptr, "skip filmstrip.png and the GIFs",
         [&](const char*, std::string*) { o.render = false; return true; }},
    };
    parsed a;
    std::string why;
    if (!parse(argc, argv, first, opts, &a, &why)) return complain(2, "generate: %s", why.c_str());
    if (a.help) {
        print_help(stdout, USAGE, ABOUT, opts);
        return 0;
    }
    if (!a.positional.empty()) {
        if (!o.prompt.empty()) return complain(2, "generate: give the prompt either with --prompt or as an argument, not both");
        for (const auto& s : a.positional) o.prompt += (o.prompt.empty() ? "" : " ") + s;
    }
    if (o.prompt.empty()) return complain(2, "generate: no prompt; e.g. multiact generate \"a person walks forward\"");
    if (o.frames > 0 && o.seconds > 0) return complain(2, "generate: give --frames or --seconds, not both");
    int32_t T = 120;
    if (o.frames > 0) T = (int32_t)o.frames;
    if (o.seconds > 0) T = (int32_t)std::lround(o.seconds * MA_FPS);
    if (T < 1 || T > MA_MAX_FRAMES) return complain(2, "generate: %d frames is outside 1..%d", (int)T, MA_MAX_FRAMES);
    const int32_t n = (int32_t)o.samples;
    int32_t threads = (int32_t)o.threads;
    if (threads <= 0) threads = (int32_t)std::max(1u, std::min(16u, std::thread::hardware_concurrency()));

    if (!dirs_creatable(o.out, &why)) return complain(1, "generate: --out: %s", why.c_str());
    ma_model* model = load_model(o.model.c_str());
    if (!model) return 1;
    ma_error err{};
    int32_t n_tok = 0;
    ma_tokenize(model, o.prompt.c_str(), nullptr, nullptr, 0, &n_tok, &err);
    if (n_tok <= 0) {
        ma_model_free(model);
        return complain(1, "generate: prompt: %s", err.message);
    }
    ma_session_params sp = ma_session_default_params();
    sp.n_threads = threads;
    sp.max_frames = T;
    sp.max_batch = n;
    sp.max_tokens = std::max(sp.max_tokens, n_tok);
    ma_session* session = ma_session_create(model, sp, &err);
    if (!session) {
        ma_model_free(model);
        return complain(1, "generate: %s", err.message);
    }

    generation g;
    g.prompt = o.prompt;
    g.n_frames = T;
    for (int32_t i = 0; i < n; i++) g.seeds.push_back(o.seed + (uint64_t)i);
    g.features.resize((size_t)n * T * MA_N_FEATURES);
    g.joints.resize((size_t)n * T * MA_N_JOINTS * 3);
    std::vector<const char*> prompts((size_t)n, g.prompt.c_str());

    ma_generate_params gp = ma_generate_default_params();
    gp.n_frames = T;
    gp.guidance_scale = (float)o.guidance;
    progress bar;
    gp.progress = progress_step;
    gp.progress_user = &bar;
    progress_begin(&bar, "denoising");
    const ma_status st = ma_generate(session, prompts.data(), g.seeds.data(), n, &gp, g.features.data(), g.joints.data(), &err);
    const double secs = progress_end(&bar);
    ma_memory_report mem{};
    ma_session_memory(session, &mem);
    ma_session_free(session);
    ma_model_free(model);
    if (st == MA_ERR_CANCELLED) return complain(130, "generate: cancelled; nothing was written");
    if (st != MA_OK) return complain(1, "generate: %s", err.message);

    if (!make_dirs(o.out, &why)) return complain(1, "generate: %s", why.c_str());
    std::vector<std::string> written;
    if (write_outputs(o.out, g, o.render, &written, &err) != MA_OK) return complain(1, "generate: %s", err.message);

    std::printf("prompt   \"%s\"\n", g.prompt.c_str());
    std::printf("motion   %d frames (%.2f s at %d fps), %d sample%s, seed%s %llu%s, guidance %.2f\n", (int)T,
                (double)T / MA_FPS, MA_FPS, (int)n, n > 1 ? "s" : "", n > 1 ? "s" : "", (unsigned long long)o.seed,
                n > 1 ? (std::string("..") + std::to_string(o.seed + n - 1)).c_str() : "", o.guidance);
    std::printf("time     %.2f s on %d thread%s (%.2f s per sample); memory %.1f MiB weights + %.1f MiB session\n", secs,
                (int)threads, threads > 1 ? "s" : "", secs / n, mem.weights_bytes / 1048576.0,
                (mem.session_bytes + mem.scratch_bytes) / 1048576.0);
    for (int32_t s = 0; s < n; s++) {
        const float* J = g.joints.data() + (size_t)s * T * MA_N_JOINTS * 3;
        const float* L = J + (size_t)(T - 1) * MA_N_JOINTS * 3;
        const double dx = L[0] - J[0], dz = L[2] - J[2];
        float lo = J[1], hi = J[1];
        for (int32_t t = 1; t < T; t++) {
            lo = std::min(lo, J[(size_t)t * MA_N_JOINTS * 3 + 1]);
            hi = std::max(hi, J[(size_t)t * MA_N_JOINTS * 3 + 1]);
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
