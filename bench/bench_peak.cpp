// bench_peak.cpp — what this CPU's multiply-accumulate units can do: a tight
// register-only loop per instruction (16 independent accumulators, no memory
// traffic), run on 1 and 2 threads at once, reported as GMAC/s. bench/run.py
// turns these into each generation row's floor (docs/benchmark.md).
//
// MACs per instruction:
//   x86  vpdpbusd zmm 64 (16 lanes x 4 int8), ymm 32; vdpbf16ps zmm 32 (16 x 2);
//        vfmadd231ps zmm 16, ymm 8; AVX2 int8 (vpmaddubsw + vpmaddwd + vpaddd) ymm 32 per triple.
//   arm  sdot (vdotq_s32) 16; bfdot (vbfdotq_f32) 8; fmla (vfmaq_f32) 4.
// Each ISA part is compiled with a target attribute and run only when CPUID
// (x86, with the OS saving the registers) or HWCAP (aarch64) says the CPU has it,
// so the program runs on any build flags and CPU.
// JSON lines: {"bench":"peak","impl":"multiact","compute":"int8","op":"vpdpbusd zmm","threads":2,"gmacs":..,
//   "cpu_share":..} (cpu_share: the least share of a core a thread had in the best window; < 1: busy machine)
// Usage: bench_peak [--ms N] [--tries N] (best of N windows of about N ms each: default 15 x 30 ms,
// short windows so that a busy machine still gives some undisturbed ones)
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <thread>
#include <ctime>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#define PEAK_X86 1
#include <cpuid.h>
#include <immintrin.h>
#elif defined(__aarch64__)
#define PEAK_ARM 1
#include <arm_neon.h>
#include <sys/auxv.h>
#ifndef HWCAP_ASIMDDP
#define HWCAP_ASIMDDP (1 << 20)
#endif
#ifndef HWCAP2_BF16
#define HWCAP2_BF16 (1 << 14)
#endif
#endif

namespace {

// Values the compiler cannot see, so no loop is folded away.
volatile int32_t g_seed_i = 0x01020304;
volatile float g_seed_f = 1.0f / 1024;
volatile uint64_t g_sink = 0;

// One loop: `iters` rounds of 16 instructions; returns a checksum of the accumulators.
using loop_fn = uint64_t (*)(int64_t iters);

#define PEAK_REP16(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11) X(12) X(13) X(14) X(15)

#if PEAK_X86
__attribute__((target("avx512f,avx512bw,avx512vnni"))) uint64_t loop_vnni512(int64_t iters) {
    const __m512i a = _mm512_set1_epi32(g_seed_i), b = _mm512_set1_epi32(g_seed_i + 1);
#define DECL(i) __m512i c##i = _mm512_set1_epi32(i);
#define STEP(i) c##i = _mm512_dpbusd_epi32(c##i, a, b);
#define SUM(i) s = _mm512_add_epi32(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    __m512i s = _mm512_setzero_si512();
    PEAK_REP16(SUM)
    int32_t v[16];
    _mm512_storeu_si512(v, s);
    return (uint64_t)(uint32_t)v[0];
#undef DECL
#undef STEP
#undef SUM
}

__attribute__((target("avx512f,avx512vl,avx512vnni"))) uint64_t loop_vnni256(int64_t iters) {
    const __m256i a = _mm256_set1_epi32(g_seed_i), b = _mm256_set1_epi32(g_seed_i + 1);
#define DECL(i) __m256i c##i = _mm256_set1_epi32(i);
#define STEP(i) c##i = _mm256_dpbusd_epi32(c##i, a, b);
#define SUM(i) s = _mm256_add_epi32(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    __m256i s = _mm256_setzero_si256();
    PEAK_REP16(SUM)
    int32_t v[8];
    _mm256_storeu_si256((__m256i*)v, s);
    return (uint64_t)(uint32_t)v[0];
#undef DECL
#undef STEP
#undef SUM
}

__attribute__((target("avx512f,avx512bw,avx512bf16"))) uint64_t loop_bf16_512(int64_t iters) {
    const __m512 fa = _mm512_set1_ps(g_seed_f), fb = _mm512_set1_ps(g_seed_f * 3.0f);
    const __m512bh a = _mm512_cvtne2ps_pbh(fa, fa), b = _mm512_cvtne2ps_pbh(fb, fb);
#define DECL(i) __m512 c##i = _mm512_set1_ps((float)i);
#define STEP(i) c##i = _mm512_dpbf16_ps(c##i, a, b);
#define SUM(i) s = _mm512_add_ps(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    __m512 s = _mm512_setzero_ps();
    PEAK_REP16(SUM)
    float v[16];
    _mm512_storeu_ps(v, s);
    return (uint64_t)v[0];
#undef DECL
#undef STEP
#undef SUM
}

__attribute__((target("avx512f"))) uint64_t loop_fma512(int64_t iters) {
    const __m512 a = _mm512_set1_ps(g_seed_f), b = _mm512_set1_ps(g_seed_f * 3.0f);
#define DECL(i) __m512 c##i = _mm512_set1_ps((float)i);
#define STEP(i) c##i = _mm512_fmadd_ps(a, b, c##i);
#define SUM(i) s = _mm512_add_ps(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    __m512 s = _mm512_setzero_ps();
    PEAK_REP16(SUM)
    float v[16];
    _mm512_storeu_ps(v, s);
    return (uint64_t)v[0];
#undef DECL
#undef STEP
#undef SUM
}

// AVX2 has 16 ymm registers: 12 accumulators + the two inputs.
#define PEAK_REP12(X) X(0) X(1) X(2) X(3) X(4) X(5) X(6) X(7) X(8) X(9) X(10) X(11)

__attribute__((target("avx2,fma"))) uint64_t loop_fma256(int64_t iters) {
    const __m256 a = _mm256_set1_ps(g_seed_f), b = _mm256_set1_ps(g_seed_f * 3.0f);
#define DECL(i) __m256 c##i = _mm256_set1_ps((float)i);
#define STEP(i) c##i = _mm256_fmadd_ps(a, b, c##i);
#define SUM(i) s = _mm256_add_ps(s, c##i);
    PEAK_REP12(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP12(STEP) PEAK_REP12(STEP) }
    __m256 s = _mm256_setzero_ps();
    PEAK_REP12(SUM)
    float v[8];
    _mm256_storeu_ps(v, s);
    return (uint64_t)v[0];
#undef DECL
#undef STEP
#undef SUM
}

// The AVX2 int8 dot product of 4-byte groups: u8 x s8 pairs to s16, pairs of s16 to s32, add.
// 6 accumulators (each triple needs a temporary); 4 rounds of 6 triples per iteration = 24 triples.
#define PEAK_REP6(X) X(0) X(1) X(2) X(3) X(4) X(5)
__attribute__((target("avx2"))) uint64_t loop_int8_avx2(int64_t iters) {
    __m256i a = _mm256_set1_epi32(0x01010101 & g_seed_i);
    const __m256i b = _mm256_set1_epi32(0x01010101 & (g_seed_i + 1));
    const __m256i ones = _mm256_set1_epi16(1);
#define DECL(i) __m256i c##i = _mm256_set1_epi32(i);
// The products do not depend on the accumulators: an empty asm that "changes" a
// before each one keeps the compiler from computing them once (no instruction).
#define STEP(i)                 \
    __asm__("" : "+x"(a));      \
    c##i = _mm256_add_epi32(c##i, _mm256_madd_epi16(_mm256_maddubs_epi16(a, b), ones));
#define SUM(i) s = _mm256_add_epi32(s, c##i);
#define ROUND PEAK_REP6(STEP)
    PEAK_REP6(DECL)
    for (int64_t k = 0; k < iters; k++) { ROUND ROUND ROUND ROUND }
    __m256i s = _mm256_setzero_si256();
    PEAK_REP6(SUM)
    int32_t v[8];
    _mm256_storeu_si256((__m256i*)v, s);
    return (uint64_t)(uint32_t)v[0];
#undef ROUND
#undef DECL
#undef STEP
#undef SUM
}

// CPUID leaf 7: sub-leaf 0 EBX/ECX, sub-leaf 1 EAX.
bool cpuid7(unsigned sub, unsigned* a, unsigned* b, unsigned* c, unsigned* d) {
    unsigned maxl = __get_cpuid_max(0, nullptr);
    if (maxl < 7) return false;
    __cpuid_count(7, sub, *a, *b, *c, *d);
    return true;
}
bool os_saves(uint64_t mask) {
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return false;  // OSXSAVE
    uint32_t lo, hi;
    __asm__ __volatile__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return ((((uint64_t)hi << 32) | lo) & mask) == mask;
}
#endif  // PEAK_X86

#if PEAK_ARM
__attribute__((target("arch=armv8.2-a+dotprod"))) uint64_t loop_sdot(int64_t iters) {
    const int8x16_t a = vreinterpretq_s8_s32(vdupq_n_s32(g_seed_i)), b = vreinterpretq_s8_s32(vdupq_n_s32(g_seed_i + 1));
#define DECL(i) int32x4_t c##i = vdupq_n_s32(i);
#define STEP(i) c##i = vdotq_s32(c##i, a, b);
#define SUM(i) s = vaddq_s32(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    int32x4_t s = vdupq_n_s32(0);
    PEAK_REP16(SUM)
    return (uint64_t)vaddvq_s32(s);
#undef DECL
#undef STEP
#undef SUM
}

__attribute__((target("arch=armv8.6-a+bf16"))) uint64_t loop_bfdot(int64_t iters) {
    const float32x4_t fa = vdupq_n_f32(g_seed_f);
    const bfloat16x8_t a = vcombine_bf16(vcvt_bf16_f32(fa), vcvt_bf16_f32(fa));
#define DECL(i) float32x4_t c##i = vdupq_n_f32((float)i);
#define STEP(i) c##i = vbfdotq_f32(c##i, a, a);
#define SUM(i) s = vaddq_f32(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    float32x4_t s = vdupq_n_f32(0);
    PEAK_REP16(SUM)
    return (uint64_t)vaddvq_f32(s);
#undef DECL
#undef STEP
#undef SUM
}

uint64_t loop_fmla(int64_t iters) {
    const float32x4_t a = vdupq_n_f32(g_seed_f), b = vdupq_n_f32(g_seed_f * 3.0f);
#define DECL(i) float32x4_t c##i = vdupq_n_f32((float)i);
#define STEP(i) c##i = vfmaq_f32(c##i, a, b);
#define SUM(i) s = vaddq_f32(s, c##i);
    PEAK_REP16(DECL)
    for (int64_t k = 0; k < iters; k++) { PEAK_REP16(STEP) }
    float32x4_t s = vdupq_n_f32(0);
    PEAK_REP16(SUM)
    return (uint64_t)vaddvq_f32(s);
#undef DECL
#undef STEP
#undef SUM
}
#endif  // PEAK_ARM

struct probe {
    const char* compute;  // int8, bf16, f32: the weight compute type whose floor this sets
    const char* op;
    loop_fn fn;
    double macs_per_iter;
};

std::vector<probe> usable_probes() {
    std::vector<probe> v;
#if PEAK_X86
    __builtin_cpu_init();
    unsigned a = 0, b = 0, c = 0, d = 0;
    const bool ymm = os_saves(0x6), zmm = os_saves(0xe6);
    bool avx2 = false, fma = false, avx512f = false, avx512bw = false, avx512vl = false, vnni = false, bf16 = false;
    if (__get_cpuid(1, &a, &b, &c, &d)) fma = (c >> 12) & 1;
    if (cpuid7(0, &a, &b, &c, &d)) {
        avx2 = (b >> 5) & 1;
        avx512f = (b >> 16) & 1;
        avx512bw = (b >> 30) & 1;
        avx512vl = (b >> 31) & 1;
        vnni = (c >> 11) & 1;
        if (a >= 1 && cpuid7(1, &a, &b, &c, &d)) bf16 = (a >> 5) & 1;
    }
    const bool z = zmm && avx512f && avx512bw && avx512vl;
    if (z && vnni) v.push_back({"int8", "vpdpbusd zmm", loop_vnni512, 16 * 64.0});
    if (z && vnni) v.push_back({"int8", "vpdpbusd ymm", loop_vnni256, 16 * 32.0});
    if (ymm && avx2) v.push_back({"int8", "vpmaddubsw+vpmaddwd+vpaddd ymm", loop_int8_avx2, 24 * 32.0});
    if (z && bf16) v.push_back({"bf16", "vdpbf16ps zmm", loop_bf16_512, 16 * 32.0});
    if (z) v.push_back({"f32", "vfmadd231ps zmm", loop_fma512, 16 * 16.0});
    if (ymm && avx2 && fma) v.push_back({"f32", "vfmadd231ps ymm", loop_fma256, 24 * 8.0});
#elif PEAK_ARM
    const unsigned long hw = getauxval(AT_HWCAP), hw2 = getauxval(AT_HWCAP2);
    if (hw & HWCAP_ASIMDDP) v.push_back({"int8", "sdot", loop_sdot, 16 * 16.0});
    if (hw2 & HWCAP2_BF16) v.push_back({"bf16", "bfdot", loop_bfdot, 16 * 8.0});
    v.push_back({"f32", "fmla", loop_fmla, 16 * 4.0});
#endif
    return v;
}

// One window: wall time of `threads` copies of fn(iters) started together, and the
// smallest share of that time any of them spent on a core (its thread CPU time
// over the wall time): below 1 on a machine busy with other work.
struct window {
    double s, share;
};

double thread_cpu_s() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

window run_threads(loop_fn fn, int64_t iters, int threads) {
    // This thread runs copy 0 itself; the others start first and wait for `go`.
    std::atomic<int> ready{0};
    std::atomic<bool> go{false};
    std::vector<std::thread> ts;
    std::vector<uint64_t> sums((size_t)threads, 0);
    std::vector<double> cpu((size_t)threads, 0);
    auto body = [&](int i) {
        const double c0 = thread_cpu_s();
        sums[(size_t)i] = fn(iters);
        cpu[(size_t)i] = thread_cpu_s() - c0;
    };
    for (int i = 1; i < threads; i++)
        ts.emplace_back([&, i]() {
            ready.fetch_add(1);
            while (!go.load(std::memory_order_acquire)) {
            }
            body(i);
        });
    while (ready.load() < threads - 1) {
    }
    const auto t0 = std::chrono::steady_clock::now();
    go.store(true, std::memory_order_release);
    body(0);
    for (auto& t : ts) t.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (uint64_t x : sums) g_sink = g_sink + x;
    return {s, *std::min_element(cpu.begin(), cpu.end()) / s};
}

}  // namespace

int main(int argc, char** argv) {
    double target_ms = 30;
    int tries = 15;
    for (int i = 1; i < argc; i++) {
        if (!std::strcmp(argv[i], "--ms") && i + 1 < argc) {
            target_ms = std::max(1.0, std::atof(argv[++i]));
        } else if (!std::strcmp(argv[i], "--tries") && i + 1 < argc) {
            tries = std::max(1, std::atoi(argv[++i]));
        } else {
            std::fprintf(stderr, "usage: %s [--ms N] [--tries N]\n", argv[0]);
            return 2;
        }
    }
    const std::vector<probe> probes = usable_probes();
    if (probes.empty()) std::fprintf(stderr, "bench_peak: no probe for this CPU\n");
    const unsigned hw = std::thread::hardware_concurrency();
    for (const probe& p : probes) {
        // Calibrate on one thread: iterations for target_ms.
        int64_t iters = 1 << 12;
        double s = 0;
        for (;;) {
            s = 1e30;
            for (int r = 0; r < 5; r++) s = std::min(s, run_threads(p.fn, iters, 1).s);
            if (s >= 0.003) break;
            iters *= 4;
        }
        iters = std::max<int64_t>(1, (int64_t)((double)iters * (target_ms / 1000.0) / s));
        for (int threads : {1, 2}) {
            window best{1e30, 0};
            for (int r = 0; r < tries; r++) {
                const window w = run_threads(p.fn, iters, threads);
                if (w.s < best.s) best = w;
            }
            const double gmacs = p.macs_per_iter * (double)iters * threads / best.s / 1e9;
            std::printf("{\"bench\":\"peak\",\"impl\":\"multiact\",\"compute\":\"%s\",\"op\":\"%s\",\"threads\":%d,"
                        "\"gmacs\":%.1f,\"ms\":%.1f,\"cpu_share\":%.2f,\"note\":\"%u hardware threads\"}\n",
                        p.compute, p.op, threads, gmacs, best.s * 1e3, best.share, hw);
            std::fflush(stdout);
        }
    }
    return 0;
}
