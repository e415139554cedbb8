// bench_gemm.cpp — speed of multiact::linear for every weight type on the model's
// shapes. One JSON object per line:
//   {"bench":"gemm","impl":"multiact","type":"f32","M":120,"K":512,"N":512,"threads":1,"ms":..,"ms_min":..,
//    "gflops":..,"note":"kernels avx512-vnni"}   (ms = median of --reps runs after 3 warm-ups)
// Usage: bench_gemm [--threads 1,2] [--types f32,f16,bf16,q8_0] [--reps N] [--quick] [--compute bf16]
// --compute bf16: kernels.h linear_bf16 (the bf16 dot of compute mode bf16) instead, rows with
// "compute":"bf16", "gmacs" and the MDM's N = 3072 shape too; Q8_0 has no bf16 form.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "cpu/kernels.h"

namespace {

std::vector<std::string> split_list(const char* s) {
    std::vector<std::string> out;
    std::string cur;
    for (const char* p = s;; p++) {
        if (*p == ',' || *p == 0) {
            if (!cur.empty()) out.push_back(cur);
            cur.clear();
            if (!*p) break;
        } else {
            cur += *p;
        }
    }
    return out;
}

bool type_from_name(const std::string& s, multiact::type* t) {
    for (int i = 0; i < (int)multiact::TYPE_COUNT; i++)
        if (s == multiact::type_name((multiact::type)i)) {
            *t = (multiact::type)i;
            return true;
        }
    return false;
}

uint32_t lcg(uint64_t* s) {
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(*s >> 40);
}
float uni(uint64_t* s) { return (float)(lcg(s) & 0xffffff) / 16777216.0f - 0.5f; }

}  // namespace

int main(int argc, char** argv) {
    std::vector<int> threads = {1, 2};
    std::vector<std::string> types = {"f32", "f16", "bf16", "q8_0"};
    int reps = 15;
    bool quick = false, bf16 = false;
    for (int i = 1; i < argc; i++) {
        if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) {
            threads.clear();
            for (auto& t : split_list(argv[++i])) threads.push_back(std::atoi(t.c_str()));
        } else if (!std::strcmp(argv[i], "--types") && i + 1 < argc) {
            types = split_list(argv[++i]);
        } else if (!std::strcmp(argv[i], "--reps") && i + 1 < argc) {
            reps = std::max(1, std::atoi(argv[++i]));
        } else if (!std::strcmp(argv[i], "--quick")) {
            quick = true;
        } else if (!std::strcmp(argv[i], "--compute") && i + 1 < argc) {
            bf16 = !std::strcmp(argv[++i], "bf16");
        } else {
            std::fprintf(stderr, "usage: %s [--threads 1,2] [--types f32,f16,bf16,q8_0] [--reps N] [--quick] [--compute bf16]\n",
                         argv[0]);
            return 2;
        }
    }
    struct kn { int64_t K, N; };
    std::vector<kn> shapes = {{512, 512}, {512, 1024}, {512, 1536}, {1024, 512}};
    std::vector<int64_t> Ms = {120, 240, 392};
    if (quick) {
        shapes.resize(2);
        Ms = {120, 392};
    }
    if (bf16) {
        shapes.push_back({512, 3072});
        types.erase(std::remove(types.begin(), types.end(), std::string("q8_0")), types.end());
    }
    std::fprintf(stderr, "bench_gemm: kernels %s\n", multiact_kernel_name());

    const int64_t maxK = 1024, maxN = 3072, maxM = 392;
    uint64_t seed = 42;
    std::vector<float> x((size_t)(maxM * maxK)), w((size_t)(maxN * maxK)), bias((size_t)maxN);
    std::vector<float> y((size_t)(maxM * maxN));
    for (auto& v : x) v = uni(&seed);
    for (auto& v : w) v = uni(&seed) * 0.1f;
    for (auto& v : bias) v = uni(&seed);

    for (int nt : threads) {
        multiact_error err{};
        multiact::pool* p = multiact::pool_create(nt, &err);
        if (!p) {
            std::fprintf(stderr, "bench_gemm: %s\n", err.message);
            return 1;
        }
        for (const std::string& tn : types) {
            multiact::type t;
            if (!type_from_name(tn, &t)) {
                std::fprintf(stderr, "bench_gemm: unknown type '%s'\n", tn.c_str());
                return 2;
            }
            for (const kn& s : shapes) {
                // weights of this shape in storage type t
                std::vector<uint8_t> wb((size_t)(s.N * multiact::row_bytes(t, s.K)));
                for (int64_t r = 0; r < s.N; r++) {
                    const float* src = &w[(size_t)(r * s.K)];
                    uint8_t* dst = &wb[(size_t)(r * multiact::row_bytes(t, s.K))];
                    if (t == multiact::TYPE_F32) {
                        std::memcpy(dst, src, (size_t)s.K * 4);
                    } else if (t == multiact::TYPE_Q8_0) {
                        multiact::quantize_row_q8_0_ref(src, reinterpret_cast<multiact::block_q8_0*>(dst), s.K);
                    } else {
                        uint16_t* h = reinterpret_cast<uint16_t*>(dst);
                        for (int64_t k = 0; k < s.K; k++)
                            h[k] = t == multiact::TYPE_F16 ? multiact::f32_to_f16(src[k]) : multiact::f32_to_bf16(src[k]);
                    }
                }
                multiact::weight W;
                W.typ = t;
                W.rows = s.N;
                W.cols = s.K;
                W.data = wb.data();
                // Pre-packed at load, as the models run it (kernels.h linear_pack), when the backend has a form.
                std::vector<uint8_t> pk(multiact::linear_pack_bytes(W) + 64);
                void* pkd = reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(pk.data()) + 63) & ~(uintptr_t)63);
                if (pk.size() > 64) multiact::linear_pack(W, pkd);
                if (bf16) {
                    pk.assign(multiact::linear_bf16_pack_bytes(W) + 64, 0);
                    pkd = reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(pk.data()) + 63) & ~(uintptr_t)63);
                    multiact::linear_bf16_pack(W, pkd);
                }
                for (int packed = bf16 ? 1 : 0; packed < (pk.size() > 64 ? 2 : 1); packed++)
                for (int64_t M : Ms) {
                    std::vector<uint8_t> scratch(bf16 ? multiact::linear_bf16_scratch_bytes(M, s.K)
                                                      : multiact::linear_scratch_bytes(W, M) + 1);
                    std::vector<double> ms;
                    for (int r = 0; r < reps + 3; r++) {
                        auto t0 = std::chrono::steady_clock::now();
                        if (bf16)
                            multiact::linear_bf16(p, W, pkd, bias.data(), x.data(), s.K, M, y.data(), s.N, scratch.data());
                        else
                            multiact::linear_packed(p, W, packed ? pkd : nullptr, bias.data(), x.data(), s.K, M,
                                                    y.data(), s.N, scratch.data());
                        auto t1 = std::chrono::steady_clock::now();
                        if (r >= 3) ms.push_back(std::chrono::duration<double, std::milli>(t1 - t0).count());
                    }
                    std::sort(ms.begin(), ms.end());
                    const double med = ms[ms.size() / 2];
                    const double gflops = 2.0 * (double)M * (double)s.K * (double)s.N / (med * 1e6);
                    char extra[96] = "";
                    if (bf16) std::snprintf(extra, sizeof extra, "\"compute\":\"bf16\",\"gmacs\":%.2f,", gflops / 2.0);
                    std::printf("{\"bench\":\"gemm\",\"impl\":\"multiact\",\"type\":\"%s\",\"M\":%lld,\"K\":%lld,"
                                "\"N\":%lld,\"threads\":%d,\"ms\":%.4f,\"ms_min\":%.4f,\"gflops\":%.2f,"
                                "%s\"note\":\"kernels %s%s\"}\n",
                                tn.c_str(), (long long)M, (long long)s.K, (long long)s.N, nt, med, ms[0], gflops,
                                extra,
                                multiact_kernel_name(), packed ? ", weights packed at load" : "");
                    std::fflush(stdout);
                }
            }
        }
        multiact::pool_free(p);
    }
    return 0;
}
