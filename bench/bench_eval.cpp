// bench_eval.cpp — scoring one 196-frame motion against one caption with the
// T2M evaluator (full-size twin from make fixtures): caption processing, text
// and motion embeddings, MM-dist. JSON lines for bench/run.py (torch_eval.py twin).
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "multiact.hpp"

int main() {
    const char* fx = std::getenv("MULTIACT_FIXTURES");
    const std::string path = std::string(fx ? fx : "build/fixtures") + "/evaluator/eval_full.mact";
    multiact_error err{};
    multiact_evaluator* ev = multiact_evaluator_load(path.c_str(), nullptr, &err);
    if (!ev) { std::fprintf(stderr, "bench_eval: %s (run make fixtures)\n", err.message); return 1; }
    const int D = multiact_evaluator_embed_dim(ev);
    std::vector<float> feats(196 * MULTIACT_N_FEATURES), te(D), me(D);
    for (int t = 0; t < 196; t++)
        for (int d = 0; d < MULTIACT_N_FEATURES; d++) feats[t * MULTIACT_N_FEATURES + d] = 0.1f * std::sin(0.05f * t * (1 + d % 7) + d);
    const char* caption = "a person walks forward while waving his right hand";  // same as torch_eval.py
    std::vector<double> ms;
    double dist = 0;
    for (int r = 0; r < 3 + 20; r++) {
        const auto t0 = std::chrono::steady_clock::now();
        if (multiact_eval_text_embedding(ev, caption, te.data(), &err) != MULTIACT_OK ||
            multiact_eval_motion_embedding(ev, feats.data(), 196, me.data(), &err) != MULTIACT_OK) {
            std::fprintf(stderr, "bench_eval: %s\n", err.message);
            return 1;
        }
        double s = 0;
        for (int i = 0; i < D; i++) s += (double)(te[i] - me[i]) * (te[i] - me[i]);
        dist = std::sqrt(s);
        const auto t1 = std::chrono::steady_clock::now();
        if (r >= 3) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
    }
    std::sort(ms.begin(), ms.end());
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    std::printf("{\"bench\":\"eval\",\"impl\":\"multiact\",\"type\":\"f32\",\"frames\":196,\"threads\":1,"
                "\"ms\":%.3f,\"ms_min\":%.3f,\"ms_max\":%.3f,\"peak_rss_mb\":%.1f,\"note\":\"mm_dist %.4f\"}\n",
                ms[ms.size() / 2], ms.front(), ms.back(), ru.ru_maxrss / 1024.0, dist);
    multiact_evaluator_free(ev);
    return 0;
}
