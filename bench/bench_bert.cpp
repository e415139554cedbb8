// bench_bert.cpp — one-prompt DistilBERT encode on the full-size twin
// (build/fixtures/bert/full_<type>.mact), 1 and 2 threads; JSON lines for bench/run.py.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench/bench_util.h"
#include "text/bert.h"

// A 12-token prompt ([CLS] ... [SEP]); bench/torch_bert.py encodes the same ids.
static const int32_t kIds[] = {101, 1037, 2711, 7365, 2830, 1998, 2059, 4332, 2105, 2000, 2187, 102};

int main() {
    const char* dir = std::getenv("MULTIACT_FIXTURES");
    const std::string base = std::string(dir ? dir : "build/fixtures") + "/bert/";
    const int32_t n = (int32_t)(sizeof(kIds) / sizeof(kIds[0]));
    std::vector<uint8_t> mask((size_t)n, 1);
    for (const char* typ : {"f32", "f16", "bf16", "q8_0"}) {
        const std::string path = base + "full_" + typ + ".mact";
        multiact::mact_file f;
        multiact_error err{};
        if (f.open(path.c_str(), true, false, &err) != MULTIACT_OK) {
            std::fprintf(stderr, "bench_bert: %s\n", err.message);
            continue;
        }
        multiact::bert_model m;
        if (multiact::bert_load(f, "bert.", &m, &err) != MULTIACT_OK) {
            std::fprintf(stderr, "bench_bert: %s\n", err.message);
            return 1;
        }
        std::vector<float> out((size_t)n * m.hp.dim);
        multiact::arena a;
        if (multiact::arena_init(&a, multiact::bert_scratch_bytes(m.hp, n, 1), &err) != MULTIACT_OK) return 1;
        for (int threads : {1, 2}) {
            multiact::pool* p = threads > 1 ? multiact::pool_create(threads, &err) : nullptr;
            const int warm = 3, reps = 20;
            std::vector<double> ms;
            for (int r = 0; r < warm + reps; r++) {
                const auto t0 = std::chrono::steady_clock::now();
                if (multiact::bert_forward(m, p, &a, kIds, mask.data(), 1, n, out.data(), &err) != MULTIACT_OK) {
                    std::fprintf(stderr, "bench_bert: %s\n", err.message);
                    return 1;
                }
                const auto t1 = std::chrono::steady_clock::now();
                if (r >= warm) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
            }
            std::sort(ms.begin(), ms.end());
            std::printf("{\"bench\":\"bert_encode\",\"impl\":\"multiact\",\"type\":\"%s\",\"tokens\":%d,\"threads\":%d,"
                        "\"ms\":%.3f,\"ms_min\":%.3f,\"ms_max\":%.3f,\"peak_rss_mb\":%.1f}\n",
                        typ, n, threads, ms[ms.size() / 2], ms.front(), ms.back(), peak_rss_mb());
            std::fflush(stdout);
            multiact::pool_free(p);
        }
        multiact::arena_free(&a);
    }
    return 0;
}
