// isa.cpp — CPU feature detection and the choice of backend (see isa.h).
#include "cpu/isa.h"

#include <atomic>
#include <cstdlib>
#include <cstring>

#if MULTIACT_X86
#include <cpuid.h>
#endif

namespace multiact {
namespace isa {

#if MULTIACT_X86
// The OS saves the register state in `mask` (XCR0) on context switches.
static bool os_saves(uint64_t mask) {
    unsigned a, b, c, d;
    if (!__get_cpuid(1, &a, &b, &c, &d) || !(c & (1u << 27))) return false;  // OSXSAVE
    uint32_t lo, hi;
    __asm__ __volatile__("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));
    return ((((uint64_t)hi << 32) | lo) & mask) == mask;
}
// F16C from CPUID.1:ECX bit 29: clang 14's __builtin_cpu_supports has no "f16c".
static bool has_f16c() {
    unsigned a, b, c, d;
    return __get_cpuid(1, &a, &b, &c, &d) && (c & (1u << 29));
}
#endif

static features detect() {
    features f{};
#if MULTIACT_X86
    __builtin_cpu_init();
    f.avx2 = os_saves(0x6) &&  // XMM | YMM
             __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && has_f16c();
    f.avx512 = f.avx2 && os_saves(0xe6) &&  // + opmask, ZMM_Hi256, Hi16_ZMM
               __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
               __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq");
    f.avx512vnni = f.avx512 && __builtin_cpu_supports("avx512vnni");
    {
        unsigned a, b, c, d;  // CPUID.(EAX=7, ECX=1):EAX bit 5 = AVX512_BF16
        f.avx512bf16 = f.avx512vnni && __get_cpuid_count(7, 1, &a, &b, &c, &d) && (a & (1u << 5));
    }
#elif defined(__aarch64__) && defined(__ARM_NEON)
    f.neon = true;  // aarch64: chosen at compile time
#if defined(__ARM_FEATURE_DOTPROD)
    f.dotprod = true;
#endif
#endif
    return f;
}

const features& cpu_features() {
    static const features f = detect();
    return f;
}

static int list_usable(const backend* out[kMaxBackends]) {
    const features& f = cpu_features();
    int n = 0;
    out[n++] = &be_scalar;
#if MULTIACT_BUILD_AVX2
    if (f.avx2) out[n++] = &be_avx2;
#endif
#if MULTIACT_BUILD_AVX512
    if (f.avx512) out[n++] = &be_avx512;
    if (f.avx512vnni) out[n++] = &be_avx512_vnni;
    if (f.avx512bf16) out[n++] = &be_avx512_bf16;
#endif
#if MULTIACT_BUILD_NEON
    if (f.neon) out[n++] = &be_neon;
#endif
    (void)f;
    return n;
}

int usable_backends(const backend* out[kMaxBackends]) { return list_usable(out); }

const backend& pick(const char* want) {
    const backend* u[kMaxBackends];
    const int n = list_usable(u);
    for (int i = 0; want && i < n; i++)
        if (!std::strcmp(want, u[i]->name)) return *u[i];
    return *u[n - 1];
}

static std::atomic<const backend*> g_forced{nullptr};

const backend& active() {
    static const backend* const b = &pick(std::getenv("MULTIACT_KERNELS"));
    const backend* f = g_forced.load(std::memory_order_acquire);
    return f ? *f : *b;
}

void force_backend(const backend& b) { g_forced.store(&b, std::memory_order_release); }

}  // namespace isa
}  // namespace multiact
