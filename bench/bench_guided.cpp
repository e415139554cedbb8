// bench_guided.cpp — the cost of MultiAct guidance: a 50-step CFG generation
// guided at t̂ = 46 on layer ℓ = 5 (the worst case of ParamGate's candidate
// sets: 3 guided steps × 18 iterations through layers 0…5) against the
// backbone on the same seed, full-size twin, 120 frames, 1 and 2 threads.
// JSON lines for bench/run.py, which prints guided / backbone per implementation.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "multiact.hpp"

int main() {
    const char* dir = std::getenv("MULTIACT_FIXTURES");
    const char* r = std::getenv("MULTIACT_BENCH_REPS");
    const int reps = r ? std::max(1, std::atoi(r)) : 2;
    const char* prompt = "a person walks forward and then turns around";
    for (const char* typ : {"f32", "q8_0"}) {
        const std::string path = std::string(dir ? dir : "build/fixtures") + "/mdm/full_" + typ + ".mact";
        multiact_error err{};
        multiact_model_params mp = multiact_model_default_params();
        mp.verify_checksum = 0;
        multiact_model* m = multiact_model_load(path.c_str(), &mp, &err);
        if (!m) {
            std::fprintf(stderr, "bench_guided: %s\n", err.message);
            return 1;
        }
        for (int threads : {1, 2}) {
            multiact_session_params sp = multiact_session_default_params();
            sp.n_threads = threads;
            sp.max_frames = 120;
            multiact_session* s = multiact_session_create(m, &sp, &err);
            if (!s) {
                std::fprintf(stderr, "bench_guided: %s\n", err.message);
                return 1;
            }
            multiact_generate_params gp = multiact_generate_default_params();
            gp.n_frames = 120;
            std::vector<float> feats((size_t)120 * MULTIACT_N_FEATURES);
            for (int guided = 0; guided < 2; guided++) {
                multiact_guidance_params g = multiact_guidance_default_params();
                if (guided) {
                    g.mode = MULTIACT_MODE_FIXED;
                    g.layer = 5;
                    g.tstop = 46;
                    g.tokens[0] = 3;
                }
                std::vector<double> ms;
                for (int k = 0; k < reps; k++) {
                    const uint64_t seed = 10 + (uint64_t)k;
                    const auto t0 = std::chrono::steady_clock::now();
                    if (multiact_generate_guided(s, &prompt, &seed, 1, &gp, &g, feats.data(), nullptr, &err) != MULTIACT_OK) {
                        std::fprintf(stderr, "bench_guided: %s\n", err.message);
                        return 1;
                    }
                    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
                }
                std::sort(ms.begin(), ms.end());
                multiact_memory_report rep{};
                multiact_session_memory(s, &rep);
                std::printf("{\"bench\":\"guided\",\"impl\":\"multiact\",\"mode\":\"%s\",\"frames\":120,\"threads\":%d,"
                            "\"type\":\"%s\",\"ms\":%.1f,\"ms_max\":%.1f,\"note\":\"guide arena %.1f MiB (peak %.1f)\"}\n",
                            guided ? "guided" : "backbone", threads, typ, ms.front(), ms.back(),
                            rep.guide_bytes / 1048576.0, rep.guide_peak / 1048576.0);
                std::fflush(stdout);
            }
            multiact_session_free(s);
        }
        multiact_model_free(m);
    }
    return 0;
}
