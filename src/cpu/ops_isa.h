// ops_isa.h — the per-ISA row kernels behind ops.h, shared by ops.cpp, the
// ops_<isa>.cpp twins and their tests (internal; not part of the contract).
//
// Selection: by default at compile time (__AVX512F__, then __AVX2__ && __FMA__,
// then __ARM_NEON). With -DMULTIACT_DISPATCH=1 the x86 twins are compiled with their
// own ISA flags and picked at run time with __builtin_cpu_supports.
#pragma once

#include "cpu/ops.h"

#if defined(MULTIACT_DISPATCH) && (defined(__x86_64__) || defined(__i386__))
#define MULTIACT_OPS_RUNTIME 1
#define MULTIACT_OPS_AVX2 1
#define MULTIACT_OPS_AVX512 1
#else
#define MULTIACT_OPS_RUNTIME 0
#if defined(__AVX2__) && defined(__FMA__)
#define MULTIACT_OPS_AVX2 1
#endif
#if defined(__AVX512F__)
#define MULTIACT_OPS_AVX512 1
#endif
#if defined(__ARM_NEON) && defined(__aarch64__)
#define MULTIACT_OPS_NEON 1
#endif
#endif

namespace multiact {

// Output channels per conv1d tile and output steps per tile call.
constexpr int CONV_OB = 16;
constexpr int CONV_TB = 4;

// acc[t][j] = sum_{k < nk} sum_{i < cc} Wp[(k * cc + i) * CONV_OB + j] * xr[t * nk + k][i]
// for t < nt (1..CONV_TB), j < CONV_OB; each lane sums in the order k, then i.
typedef void (*conv_tile_fn)(const float* Wp, int64_t nk, int64_t cc, const float* const* xr, int nt,
                             float* acc);

// One ISA's kernels. Each row function handles one row of n.
struct ops_isa {
    const char* name;
    void (*softmax_row)(float* x, int64_t n, float scale, const uint8_t* mask);
    void (*layer_norm_row)(const float* x, int64_t n, const float* gamma, const float* beta, float eps,
                           float* y);
    void (*gelu)(float* x, int64_t n);
    void (*silu)(float* x, int64_t n);
    conv_tile_fn conv_tile;
};

// The scalar set (always), and each compiled set, or null when it was not
// compiled or this CPU lacks it.
const ops_isa* ops_isa_scalar();
const ops_isa* ops_isa_avx2();
const ops_isa* ops_isa_avx512();
const ops_isa* ops_isa_neon();
// The set the public entry points use.
const ops_isa* ops_isa_active();

// conv1d driven by a chosen tile kernel (the public conv1d uses the active one).
void conv1d_with(const ops_isa* isa, pool* p, const float* x, int64_t L_in, int64_t C_in, const float* W,
                 const float* bias, int64_t C_out, int64_t K, int64_t stride, int64_t pad, float* y);

// Defined in the ops_<isa>.cpp files when compiled.
namespace avx2 { extern const ops_isa table; }
namespace avx512 { extern const ops_isa table; }
namespace neon { extern const ops_isa table; }

}  // namespace multiact
