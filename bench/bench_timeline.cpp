// bench_timeline.cpp — a 15 s STMC timeline (docs/timeline.md: three 5 s
// intervals in sequence, plus the same with a right-arm interval across both
// cuts; window 0 and -1) in one multiact_generate_timeline call, against (number of crops) x
// one 120-frame multiact_generate, on the full-size twin
// (build/fixtures/mdm/full_f32.mact). The two are timed alternately, best of
// MULTIACT_BENCH_REPS (default 2). JSON lines for bench/run.py.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "multiact.hpp"

namespace {

double now_ms() {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

int main(int argc, char** argv) {
    const std::string only = argc > 1 ? argv[1] : "";  // run the rows whose name contains this
    const char* dir = std::getenv("MULTIACT_FIXTURES");
    const std::string path = std::string(dir ? dir : "build/fixtures") + "/mdm/full_f32.mact";
    const char* r = std::getenv("MULTIACT_BENCH_REPS");
    const int reps = r ? std::max(1, std::atoi(r)) : 2;
    const char* th = std::getenv("MULTIACT_BENCH_THREADS");
    const int threads = th ? std::max(1, std::atoi(th)) : 2;
    multiact_error err{};
    multiact_model_params mp = multiact_model_default_params();
    mp.verify_checksum = 0;
    multiact_model* m = multiact_model_load(path.c_str(), &mp, &err);
    if (!m) {
        std::fprintf(stderr, "bench_timeline: %s\n", err.message);
        return 1;
    }
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = threads;
    multiact_session* s = multiact_session_create(m, &sp, &err);
    if (!s) {
        std::fprintf(stderr, "bench_timeline: %s\n", err.message);
        multiact_model_free(m);
        return 1;
    }
    const char* timelines[3][3] = {
        {"sequential", "0",
         "a person walks forward # 0 # 5 # legs\na person turns around # 5 # 10 # legs\na person sits down # 10 # 15 # legs\n"},
        {"two-track", "0",
         "a person walks forward # 0 # 5 # legs\na person turns around # 5 # 10 # legs\na person sits down # 10 # 15 # legs\n"
         "a person waves his right hand # 3 # 12 # right arm\n"},
        {"two-track-exact", "-1",
         "a person walks forward # 0 # 5 # legs\na person turns around # 5 # 10 # legs\na person sits down # 10 # 15 # legs\n"
         "a person waves his right hand # 3 # 12 # right arm\n"},
    };
    int rc = 0;
    for (const auto& tlc : timelines) {
        if (!only.empty() && std::string(tlc[0]).find(only) == std::string::npos) continue;
        multiact_timeline_params tp = multiact_timeline_default_params();
        tp.window = std::atoi(tlc[1]);
        multiact_timeline* tl = multiact_timeline_parse(tlc[2], &err);
        multiact_timeline_plan* plan = tl ? multiact_timeline_plan_create(tl, &tp, &err) : nullptr;
        if (!plan) {
            std::fprintf(stderr, "bench_timeline: %s\n", err.message);
            multiact_timeline_free(tl);
            rc = 1;
            continue;
        }
        multiact_timeline_plan_info info{};
        multiact_timeline_plan_get_info(plan, &info);
        multiact_timeline_plan_free(plan);
        std::vector<float> joints((size_t)info.n_frames * MULTIACT_N_JOINTS * 3), j120((size_t)120 * MULTIACT_N_JOINTS * 3);
        multiact_generate_params gp = multiact_generate_default_params();
        gp.n_frames = 120;
        const char* prompt = "a person walks forward";
        double best_tl = 1e300, best_one = 1e300;
        for (int k = 0; k < reps; k++) {
            const uint64_t seed = 10 + (uint64_t)k;
            double t0 = now_ms();
            if (multiact_generate_timeline(s, tl, seed, &tp, nullptr, joints.data(), &err) != MULTIACT_OK) {
                std::fprintf(stderr, "bench_timeline: %s\n", err.message);
                rc = 1;
                break;
            }
            best_tl = std::min(best_tl, now_ms() - t0);
            t0 = now_ms();
            if (multiact_generate(s, &prompt, &seed, 1, &gp, nullptr, j120.data(), &err) != MULTIACT_OK) {
                std::fprintf(stderr, "bench_timeline: %s\n", err.message);
                rc = 1;
                break;
            }
            best_one = std::min(best_one, now_ms() - t0);
        }
        const double budget = info.n_crops * best_one;
        std::printf("{\"bench\":\"timeline\",\"impl\":\"multiact\",\"timeline\":\"%s\",\"frames\":%d,\"crops\":%d,\"window\":%d,"
                    "\"threads\":%d,\"type\":\"f32\",\"ms\":%.1f,\"note\":\"%d crops x one 120-frame sample (%.1f ms) = %.1f ms; "
                    "timeline / that = %.2f\"}\n",
                    tlc[0], (int)info.n_frames, (int)info.n_crops, (int)info.window, threads, best_tl, (int)info.n_crops,
                    best_one, budget, best_tl / budget);
        std::fflush(stdout);
        multiact_timeline_free(tl);
    }
    multiact_session_free(s);
    multiact_model_free(m);
    return rc;
}
