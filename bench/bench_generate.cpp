// bench_generate.cpp — one 50-step CFG generation (tokenize, DistilBERT,
// 100 denoiser passes as 50 batched pairs, un-normalize, joints) on the
// full-size twin (build/fixtures/mdm/full_<type>.mact: f32, bf16, f16, q8_0),
// 120 and 196 frames, 1 and 2 threads (best of MULTIACT_BENCH_REPS, default 2;
// MULTIACT_BENCH_FRAMES=120 / MULTIACT_BENCH_THREADS=2 narrow the lists).
// Each storage type runs in its own child process so that its peak RSS (VmHWM)
// is its own. JSON lines for bench/run.py (text_tokens: for its MAC count).
// MULTIACT_BENCH_COMPUTE=bf16 loads with MULTIACT_COMPUTE_BF16 (rows get "compute":"bf16"; no q8_0).
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "multiact.hpp"

// A comma-separated list of positive integers from the environment, or `def`.
static std::vector<int> int_list(const char* name, std::vector<int> def) {
    const char* v = std::getenv(name);
    if (!v || !*v) return def;
    std::vector<int> out;
    for (const char* p = v; *p;) {
        char* end = nullptr;
        const long x = std::strtol(p, &end, 10);
        if (end == p || x <= 0) return def;
        out.push_back((int)x);
        p = *end == ',' ? end + 1 : end;
        if (*end && *end != ',') return def;
    }
    return out.empty() ? def : out;
}

static int run_type(const char* typ) {
    const char* dir = std::getenv("MULTIACT_FIXTURES");
    // The fixtures' bf16/f16 MDM twins have no text encoder: bench/run.py writes
    // ones with DistilBERT into MULTIACT_BENCH_MODELS.
    const char* models = std::getenv("MULTIACT_BENCH_MODELS");
    std::string path = std::string(models ? models : "") + "/full_" + typ + ".mact";
    if (!models || access(path.c_str(), R_OK) != 0)
        path = std::string(dir ? dir : "build/fixtures") + "/mdm/full_" + typ + ".mact";
    const char* r = std::getenv("MULTIACT_BENCH_REPS");
    const int reps = r ? std::max(1, std::atoi(r)) : 2;
    multiact_error err{};
    multiact_model_params mp = multiact_model_default_params();
    mp.verify_checksum = 0;  // the CRC pass would touch every page of the file: not part of a run
    const char* cm = std::getenv("MULTIACT_BENCH_COMPUTE");
    const bool bf16 = cm && !std::strcmp(cm, "bf16");
    if (bf16) mp.compute = MULTIACT_COMPUTE_BF16;
    multiact_model* m = multiact_model_load(path.c_str(), &mp, &err);
    if (!m) {
        std::fprintf(stderr, "bench_generate: %s\n", err.message);
        return 1;
    }
    const char* prompt = "a person walks forward and then turns around";
    int32_t ids[64], n_tokens = 0;
    if (multiact_tokenize(m, prompt, ids, nullptr, 64, &n_tokens, &err) != MULTIACT_OK) {
        std::fprintf(stderr, "bench_generate: %s\n", err.message);
        multiact_model_free(m);
        return 1;
    }
    const std::vector<int> threads_list = int_list("MULTIACT_BENCH_THREADS", {1, 2});
    const std::vector<int> frames_list = int_list("MULTIACT_BENCH_FRAMES", {120, 196});
    for (int threads : threads_list) {
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = threads;
        multiact_session* s = multiact_session_create(m, &sp, &err);
        if (!s) {
            std::fprintf(stderr, "bench_generate: %s\n", err.message);
            multiact_model_free(m);
            return 1;
        }
        for (int frames : frames_list) {
            multiact_generate_params gp = multiact_generate_default_params();
            gp.n_frames = frames;
            std::vector<float> joints((size_t)frames * MULTIACT_N_JOINTS * 3);
            std::vector<double> ms;
            double cpu_ms = 1e300;  // process CPU time of the fastest-CPU run (all threads; load-independent-ish)
            for (int k = 0; k < reps; k++) {
                const uint64_t seed = 10 + (uint64_t)k;
                const std::clock_t c0 = std::clock();
                const auto t0 = std::chrono::steady_clock::now();
                if (multiact_generate(s, &prompt, &seed, 1, &gp, nullptr, joints.data(), &err) != MULTIACT_OK) {
                    std::fprintf(stderr, "bench_generate: %s\n", err.message);
                    multiact_session_free(s);
                    multiact_model_free(m);
                    return 1;
                }
                ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                cpu_ms = std::min(cpu_ms, 1e3 * (double)(std::clock() - c0) / CLOCKS_PER_SEC);
            }
            std::sort(ms.begin(), ms.end());
            multiact_memory_report rep{};
            multiact_session_memory(s, &rep);
            std::printf("{\"bench\":\"generate\",\"impl\":\"multiact\",\"frames\":%d,\"threads\":%d,\"type\":\"%s\",%s"
                        "\"ms\":%.1f,\"ms_max\":%.1f,\"peak_rss_mb\":%.1f,\"text_tokens\":%d,"
                        "\"note\":\"kernels %s, session %.1f MiB, scratch %.1f MiB, cpu %.0f ms\"}\n",
                        frames, threads, typ, bf16 ? "\"compute\":\"bf16\"," : "", ms.front(), ms.back(), peak_rss_mb(), (int)n_tokens, multiact_kernel_name(),
                        rep.session_bytes / 1048576.0, rep.scratch_bytes / 1048576.0, cpu_ms);
            std::fflush(stdout);
        }
        multiact_session_free(s);
    }
    multiact_model_free(m);
    return 0;
}

int main(int argc, char** argv) {
    if (argc == 3 && std::strcmp(argv[1], "--type") == 0) return run_type(argv[2]);
    int rc = 0;
    const char* cm = std::getenv("MULTIACT_BENCH_COMPUTE");
    for (const char* typ : {"f32", "bf16", "f16", "q8_0"}) {
        if (cm && !std::strcmp(cm, "bf16") && !std::strcmp(typ, "q8_0")) continue;  // no bf16 form
        std::fflush(stdout);
        const pid_t pid = fork();
        if (pid == 0) {
            char* args[] = {argv[0], const_cast<char*>("--type"), const_cast<char*>(typ), nullptr};
            execv("/proc/self/exe", args);
            std::_Exit(run_type(typ));  // exec failed: measure in the child anyway
        }
        int status = 0;
        if (pid < 0 || waitpid(pid, &status, 0) < 0 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) rc = 1;
    }
    return rc;
}
