// isa_avx512.cpp — the AVX-512 (F/BW/VL/DQ) backends: avx512, whose Q8_0
// GEMM is the AVX2 one, and avx512-vnni, whose int8 GEMM uses VPDPBUSD
// through a function-level target (a run-time dispatch build compiles it
// without global VNNI flags).
//
// avx512-bf16 is avx512-vnni with the VDPBF16PS bf16 dot.
// f32/f16/bf16 GEMM: vec_gemm.h with 6 x 64 register tiles (4 vectors) and
// panels of 128 k; row kernels: vec_rows.h.
#include "cpu/isa.h"

#if MULTIACT_BUILD_AVX512
#if !(defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__) && \
      defined(__FMA__) && defined(__F16C__))
#error "isa_avx512.cpp needs -mavx512f -mavx512bw -mavx512vl -mavx512dq -mfma -mf16c (added when MULTIACT_DISPATCH=1)"
#endif
#include <cmath>
#include <cstring>

#include "cpu/vec.h"
#include "cpu/vec_gemm.h"
#include "cpu/vec_rows.h"

namespace multiact {
namespace isa {
namespace {

MULTIACT_INLINE __mmask16 tail_mask(int64_t n) {
    return n >= 16 ? (__mmask16)0xffff : n <= 0 ? (__mmask16)0 : (__mmask16)((1u << n) - 1);
}

// Q8_0 activations as signed bytes with f32 scales and, per block, -128 * sum(q),
// the layout the VPDPBUSD kernels read (weights are the u8 side, w + 128, so an
// activation quad is the instruction's broadcast operand): per row, nb scales,
// nb corrections, then K bytes; rows 64-byte aligned.
struct q8u_layout {
    int64_t nb, row_stride;  // bytes per row
    explicit q8u_layout(int64_t K) : nb(K / QK8_0), row_stride((int64_t)align_up((uint64_t)(nb * 8 + K), 64)) {}
    float* d(void* base, int64_t m) const { return (float*)((uint8_t*)base + m * row_stride); }
    int32_t* c(void* base, int64_t m) const { return (int32_t*)((uint8_t*)base + m * row_stride + nb * 4); }
    int8_t* q(void* base, int64_t m) const { return (int8_t*)((uint8_t*)base + m * row_stride + nb * 8); }
    const float* d(const void* base, int64_t m) const { return (const float*)((const uint8_t*)base + m * row_stride); }
    const int32_t* c(const void* base, int64_t m) const {
        return (const int32_t*)((const uint8_t*)base + m * row_stride + nb * 4);
    }
    const int8_t* q(const void* base, int64_t m) const { return (const int8_t*)((const uint8_t*)base + m * row_stride + nb * 8); }
};

// ---------------------------------------------------------------- Q8_0 activations

// One block of 32: the reference rule (d = amax / 127, q = round half away
// from zero of x * (1 / d)) on vectors; returns d and the two halves of q as int32.
MULTIACT_INLINE float quant_block(const float* x, __m512i* q0, __m512i* q1) {
    const __m512 x0 = _mm512_loadu_ps(x), x1 = _mm512_loadu_ps(x + 16);
    const float amax = _mm512_reduce_max_ps(_mm512_max_ps(_mm512_abs_ps(x0), _mm512_abs_ps(x1)));
    const float d = amax / 127.0f;
    const float id = d != 0.0f ? 1.0f / d : 0.0f;
    const __m512 vid = _mm512_set1_ps(id), half = _mm512_set1_ps(0.5f);
    #pragma GCC unroll 16
    for (int h = 0; h < 2; h++) {
        const __m512 r = _mm512_mul_ps(h ? x1 : x0, vid);
        const __m512 t = _mm512_roundscale_ps(r, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC);
        const __m512 f = _mm512_sub_ps(r, t);  // exact
        const __mmask16 up = _mm512_cmp_ps_mask(_mm512_abs_ps(f), half, _CMP_GE_OQ);
        const __m512 one = _mm512_or_ps(_mm512_set1_ps(1.0f), _mm512_and_ps(r, _mm512_set1_ps(-0.0f)));
        const __m512i qi = _mm512_cvttps_epi32(_mm512_mask_add_ps(t, up, t, one));
        *(h ? q1 : q0) = qi;
    }
    return d;
}

void quantize_row_q8_0_avx512(const float* x, block_q8_0* y, int64_t n) {
    for (int64_t b = 0; b < n / QK8_0; b++) {
        __m512i q0, q1;
        const float d = quant_block(x + b * QK8_0, &q0, &q1);
        y[b].d = f32_to_f16(d);
        _mm_storeu_si128(reinterpret_cast<__m128i*>(y[b].qs), _mm512_cvtepi32_epi8(q0));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(y[b].qs + 16), _mm512_cvtepi32_epi8(q1));
    }
}

size_t q8u_x_bytes(int64_t M, int64_t K) { return (size_t)(M * q8u_layout(K).row_stride); }

void q8u_prepare(const float* x, int64_t ldx, int64_t K, int64_t m0, int64_t m1, int64_t, void* xq) {
    const q8u_layout L(K);
    for (int64_t m = m0; m < m1; m++) {
        float* d = L.d(xq, m);
        int32_t* c = L.c(xq, m);
        int8_t* q = L.q(xq, m);
        for (int64_t b = 0; b < L.nb; b++) {
            __m512i q0, q1;
            d[b] = f16_to_f32(f32_to_f16(quant_block(x + m * ldx + b * QK8_0, &q0, &q1)));
            // In unsigned arithmetic: a block holding NaN or infinity (a model whose
            // activations are not finite) converts to the integer indefinite, and its
            // sum wraps instead of overflowing; its scale is not finite either, so
            // the outputs it reaches are not finite whatever this word holds.
            const uint32_t sum = (uint32_t)_mm512_reduce_add_epi32(_mm512_add_epi32(q0, q1));
            c[b] = (int32_t)(0u - 128u * sum);
            _mm_storeu_si128(reinterpret_cast<__m128i*>(q + b * QK8_0), _mm512_cvtepi32_epi8(q0));
            _mm_storeu_si128(reinterpret_cast<__m128i*>(q + b * QK8_0 + 16), _mm512_cvtepi32_epi8(q1));
        }
    }
}

// ---------------------------------------------------------------- Q8_0 x Q8_0 with VPDPBUSD
// Weights are w + 128 as u8, activations s8 (q8u_layout); the int32 accumulator
// of each block starts at the activation block's -128 * sum(q), so it ends at the
// exact signed dot product (the same integers, hence the same bits, as u8
// activations against s8 weights). Packed weights, per group of 16 rows and per
// block of 32 k (QG bytes): w + 128 as [8 k-quads][16 rows][4 bytes], then f32
// scales [16]. A whole matrix packs once (q8_pack, at load) as [row group][block];
// unpacked weights are packed per call, a chunk of QKB blocks at a time.
#define MULTIACT_VNNI __attribute__((target("avx512vnni")))

// Tile shapes measured on the target (Zen-class AVX-512): 2 x 6 beat 3 x 4, 4 x 3, 1 x 12, 2 x 8.
constexpr int QV = 2;                        // row groups (16 weight rows each) per panel
constexpr int QROWS = 16 * QV;
constexpr int QMR = 6;                       // activation rows per tile
constexpr int QG = 512 + 64;                 // packed bytes per (group, block)
constexpr int QKB = 16;                      // blocks per chunk of the per-call packing

// Blocks [b0, b0 + nbc) of rows [n, n + nv) (nv <= 16; missing rows are zero) into dst[b * QG].
MULTIACT_VNNI void pack_q8_group(const uint8_t* W, int64_t rs, int64_t n, int64_t nv, int64_t b0, int64_t nbc,
                                 uint8_t* dst) {
    const __m512i idx = _mm512_mullo_epi32(_mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
                                           _mm512_set1_epi32((int)rs));
    const __m512i flip = _mm512_set1_epi8((char)0x80), zero = _mm512_setzero_si512();
    const __mmask16 rm = tail_mask(nv);
    for (int64_t b = 0; b < nbc; b++) {
        uint8_t* pb = dst + b * QG;
        const uint8_t* base = W + n * rs + (b0 + b) * (int64_t)sizeof(block_q8_0);
        #pragma GCC unroll 16
        for (int g = 0; g < 8; g++) {
            const __m512i wg = _mm512_mask_i32gather_epi32(zero, rm, idx, base + 2 + 4 * g, 1);
            _mm512_store_si512(reinterpret_cast<__m512i*>(pb + g * 64), _mm512_xor_si512(wg, flip));
        }
        const __m512i dh = _mm512_mask_i32gather_epi32(zero, rm, idx, base, 1);
        _mm512_store_ps(reinterpret_cast<float*>(pb + 512), _mm512_cvtph_ps(_mm512_cvtepi32_epi16(dh)));
    }
}

MULTIACT_INLINE int32_t load_i32(const uint8_t* p) {
    int32_t v;
    std::memcpy(&v, p, 4);
    return v;
}

// y[0:R, 0:nv] over nbc blocks of activation rows xq (q bytes) / xd (scales), rows xs bytes apart;
// pw[v]: the packed blocks of row group v.
template <int R>
MULTIACT_VNNI MULTIACT_INLINE void q8_tile(int64_t nbc, const uint8_t* const* pw, const int8_t* xq, const float* xd,
                                           const int32_t* xc, int64_t xs, float* y, int64_t ldy, int64_t nv, bool first, bool last,
                                           const float* bias) {
    __mmask16 cm[QV];
    #pragma GCC unroll 16
    for (int v = 0; v < QV; v++) cm[v] = tail_mask(nv - 16 * v);
    __m512 facc[R][QV];
    #pragma GCC unroll 16
    for (int r = 0; r < R; r++)
        #pragma GCC unroll 16
        for (int v = 0; v < QV; v++)
            facc[r][v] = first ? _mm512_setzero_ps() : _mm512_maskz_loadu_ps(cm[v], y + r * ldy + 16 * v);
    for (int64_t b = 0; b < nbc; b++) {
        const uint8_t* pb[QV];
        #pragma GCC unroll 16
        for (int v = 0; v < QV; v++) pb[v] = pw[v] + b * QG;
        __m512i iacc[R][QV];
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const __m512i c = _mm512_set1_epi32(*reinterpret_cast<const int32_t*>(reinterpret_cast<const uint8_t*>(xc + b) + r * xs));
            #pragma GCC unroll 16
            for (int v = 0; v < QV; v++) iacc[r][v] = c;
        }
        #pragma GCC unroll 16
        for (int g = 0; g < 8; g++) {
            __m512i w[QV];
            #pragma GCC unroll 16
            for (int v = 0; v < QV; v++) w[v] = _mm512_load_si512(reinterpret_cast<const __m512i*>(pb[v] + g * 64));
            #pragma GCC unroll 16
            for (int r = 0; r < R; r++) {
                const __m512i xb = _mm512_set1_epi32(load_i32(reinterpret_cast<const uint8_t*>(xq) + r * xs + b * QK8_0 + 4 * g));
                #pragma GCC unroll 16
                for (int v = 0; v < QV; v++) iacc[r][v] = _mm512_dpbusd_epi32(iacc[r][v], w[v], xb);
            }
        }
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            const __m512 dx = _mm512_set1_ps(*reinterpret_cast<const float*>(reinterpret_cast<const uint8_t*>(xd + b) + r * xs));
            #pragma GCC unroll 16
            for (int v = 0; v < QV; v++) {
                const __m512 sc = _mm512_mul_ps(dx, _mm512_load_ps(reinterpret_cast<const float*>(pb[v] + 512)));
                facc[r][v] = _mm512_fmadd_ps(_mm512_cvtepi32_ps(iacc[r][v]), sc, facc[r][v]);
            }
        }
    }
    #pragma GCC unroll 16
    for (int v = 0; v < QV; v++) {
        const __m512 bv = last && bias ? _mm512_maskz_loadu_ps(cm[v], bias + 16 * v) : _mm512_setzero_ps();
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++) {
            if (last && bias) facc[r][v] = _mm512_add_ps(facc[r][v], bv);
            _mm512_mask_storeu_ps(y + r * ldy + 16 * v, cm[v], facc[r][v]);
        }
    }
}

template <int R>
MULTIACT_VNNI MULTIACT_INLINE void q8_tail(int64_t rows, int64_t nbc, const uint8_t* const* pw, const int8_t* xq,
                                           const float* xd, const int32_t* xc, int64_t xs, float* y, int64_t ldy, int64_t nv, bool first,
                                           bool last, const float* bias) {
    if (rows == R) {
        q8_tile<R>(nbc, pw, xq, xd, xc, xs, y, ldy, nv, first, last, bias);
    } else if constexpr (R > 1) {
        q8_tail<R - 1>(rows, nbc, pw, xq, xd, xc, xs, y, ldy, nv, first, last, bias);
    }
}

// Activation rows [m0, m1) against one panel (blocks [b0, b0 + nbc)) of output columns [n, n + nv).
MULTIACT_VNNI void q8_panel_rows(const q8u_layout& L, const void* xqv, int64_t m0, int64_t m1,
                                 const uint8_t* const* pw, int64_t b0, int64_t nbc, float* y, int64_t ldy, int64_t n,
                                 int64_t nv, bool first, bool last, const float* bias) {
    const float* bn = bias ? bias + n : nullptr;
    int64_t m = m0;
    for (; m + QMR <= m1; m += QMR)
        q8_tile<QMR>(nbc, pw, L.q(xqv, m) + b0 * QK8_0, L.d(xqv, m) + b0, L.c(xqv, m) + b0, L.row_stride, y + m * ldy + n,
                     ldy, nv, first, last, bn);
    if (m < m1)
        q8_tail<QMR - 1>(m1 - m, nbc, pw, L.q(xqv, m) + b0 * QK8_0, L.d(xqv, m) + b0, L.c(xqv, m) + b0, L.row_stride,
                         y + m * ldy + n, ldy, nv, first, last, bn);
}

// The canonical rule on the q8u layout, one output at a time (rows too wide for the gathers).
void linear_q8u_plain(const weight& W, const float* bias, const void* xqv, int64_t M, float* y, int64_t ldy,
                      int64_t n0, int64_t n1) {
    const q8u_layout L(W.cols);
    const block_q8_0* wb = static_cast<const block_q8_0*>(W.data);
    for (int64_t m = 0; m < M; m++)
        for (int64_t n = n0; n < n1; n++) {
            float acc = 0.0f;
            for (int64_t b = 0; b < L.nb; b++) {
                const int8_t* xq = L.q(xqv, m) + b * QK8_0;
                const block_q8_0& w = wb[n * L.nb + b];
                int32_t s = 0;
                for (int i = 0; i < QK8_0; i++) s += (int32_t)xq[i] * (int32_t)w.qs[i];
                acc = std::fma((float)s, L.d(xqv, m)[b] * f16_to_f32(w.d), acc);
            }
            y[m * ldy + n] = bias ? acc + bias[n] : acc;
        }
}

constexpr int64_t kMaxGatherRow = 1 << 26;  // gather offsets are int32

MULTIACT_VNNI void linear_q8_vnni(const weight& W, const float* bias, const void* xqv, int64_t M, float* y, int64_t ldy,
                                  int64_t n0, int64_t n1) {
    const int64_t rs = row_bytes(TYPE_Q8_0, W.cols);
    if (rs > kMaxGatherRow) {
        linear_q8u_plain(W, bias, xqv, M, y, ldy, n0, n1);
        return;
    }
    const q8u_layout L(W.cols);
    const uint8_t* w = static_cast<const uint8_t*>(W.data);
    alignas(64) uint8_t panel[QV][QKB * QG];
    const uint8_t* pw[QV];
    for (int v = 0; v < QV; v++) pw[v] = panel[v];
    for (int64_t n = n0; n < n1; n += QROWS) {
        const int64_t nv = n1 - n < QROWS ? n1 - n : QROWS;
        for (int64_t b0 = 0;; b0 += QKB) {
            const int64_t nbc = L.nb - b0 < QKB ? L.nb - b0 : QKB;
            for (int v = 0; v < QV; v++) pack_q8_group(w, rs, n + 16 * v, nv - 16 * v, b0, nbc, panel[v]);
            const bool last = b0 + nbc >= L.nb;
            q8_panel_rows(L, xqv, 0, M, pw, b0, nbc, y, ldy, n, nv, b0 == 0, last, bias);
            if (last) break;
        }
    }
}

size_t q8_pack_bytes_vnni(int64_t rows, int64_t cols) {
    if (rows <= 0 || cols <= 0 || cols % QK8_0 || row_bytes(TYPE_Q8_0, cols) > kMaxGatherRow) return 0;
    return (size_t)(((rows + 15) / 16) * (cols / QK8_0) * QG);
}

MULTIACT_VNNI void q8_pack_vnni(const weight& W, void* dst) {
    const int64_t rs = row_bytes(TYPE_Q8_0, W.cols), nb = W.cols / QK8_0;
    for (int64_t j = 0; j * 16 < W.rows; j++)
        pack_q8_group(static_cast<const uint8_t*>(W.data), rs, 16 * j, W.rows - 16 * j, 0, nb,
                      static_cast<uint8_t*>(dst) + j * nb * QG);
}

// Same bits as linear_q8_vnni: each output column sums its blocks in order (chunks of
// QKB blocks pass partial sums through y exactly). Rows go in bands of QMB so that a
// band's activations stay in L1 while the pre-packed panels stream from L2
// (docs/kernels.md §2).
constexpr int64_t QMB = 4 * QMR;

MULTIACT_VNNI void linear_q8_packed_vnni(const weight& W, const void* packed, const float* bias, const void* xqv,
                                         int64_t M, float* y, int64_t ldy, int64_t n0, int64_t n1) {
    const q8u_layout L(W.cols);
    const uint8_t* base = static_cast<const uint8_t*>(packed);
    for (int64_t m0 = 0; m0 < M; m0 += QMB) {
        const int64_t m1 = M - m0 < QMB ? M : m0 + QMB;
        for (int64_t n = n0; n < n1; n += QROWS) {
            const int64_t nv = n1 - n < QROWS ? n1 - n : QROWS;
            for (int64_t b0 = 0;; b0 += QKB) {
                const int64_t nbc = L.nb - b0 < QKB ? L.nb - b0 : QKB;
                const uint8_t* pw[QV];
                for (int v = 0; v < QV; v++) {
                    const int64_t j = n / 16 + (nv > 16 * v ? v : 0);  // a missing group reads group 0 (masked)
                    pw[v] = base + (j * L.nb + b0) * QG;
                }
                const bool last = b0 + nbc >= L.nb;
                q8_panel_rows(L, xqv, m0, m1, pw, b0, nbc, y, ldy, n, nv, b0 == 0, last, bias);
                if (last) break;
            }
        }
    }
}

using V = vec::avx512;
// Measured: 6 x 64 with k chunks of 128 (32 KiB panel) is at least as fast as 8 x 48, 12 x 32, k = 256.
using G = vec::gemm<V, 4, 6, 128>;

}  // namespace

const backend be_avx512 = {
    "avx512",
    G::linear_fp,
    q8_x_bytes_avx2,
    q8_prepare_avx2,
    linear_q8_avx2,
    G::gemm_nt,
    G::gemm_nn,
    vec::dot_f32<V>,
    dot_q8_0_avx2,
    quantize_row_q8_0_avx512,
    vec::softmax_row<V>,
    vec::layer_norm_row<V>,
    vec::gelu_row<V>,
    vec::silu_row<V>,
    vec::gelu_backward_row<V>,
    vec::add_row<V>,
    vec::layer_norm_backward_row<V>,
    vec::conv_tile<V>,
    nullptr,
    nullptr,
    nullptr,
    bf16_prepare_avx512,
    linear_bf16_fma512,
};

const backend be_avx512_vnni = {
    "avx512-vnni",
    G::linear_fp,
    q8u_x_bytes,
    q8u_prepare,
    linear_q8_vnni,
    G::gemm_nt,
    G::gemm_nn,
    vec::dot_f32<V>,
    dot_q8_0_avx2,
    quantize_row_q8_0_avx512,
    vec::softmax_row<V>,
    vec::layer_norm_row<V>,
    vec::gelu_row<V>,
    vec::silu_row<V>,
    vec::gelu_backward_row<V>,
    vec::add_row<V>,
    vec::layer_norm_backward_row<V>,
    vec::conv_tile<V>,
    q8_pack_bytes_vnni,
    q8_pack_vnni,
    linear_q8_packed_vnni,
    bf16_prepare_avx512,
    linear_bf16_fma512,
};

// avx512-vnni with the bf16 dot on VDPBF16PS (isa_bf16_avx512.cpp).
const backend be_avx512_bf16 = {
    "avx512-bf16",
    G::linear_fp,
    q8u_x_bytes,
    q8u_prepare,
    linear_q8_vnni,
    G::gemm_nt,
    G::gemm_nn,
    vec::dot_f32<V>,
    dot_q8_0_avx2,
    quantize_row_q8_0_avx512,
    vec::softmax_row<V>,
    vec::layer_norm_row<V>,
    vec::gelu_row<V>,
    vec::silu_row<V>,
    vec::gelu_backward_row<V>,
    vec::add_row<V>,
    vec::layer_norm_backward_row<V>,
    vec::conv_tile<V>,
    q8_pack_bytes_vnni,
    q8_pack_vnni,
    linear_q8_packed_vnni,
    bf16_prepare_avx512,
    linear_bf16_dpbf16,
};

}  // namespace isa
}  // namespace multiact
#endif
