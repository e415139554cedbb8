// vec_gemm.h — the f32/f16/bf16 GEMM driver (linear, gemm_nt, gemm_nn),
// written once over a vector traits type V (vec.h); each
// isa_<isa>.cpp instantiates gemm<V, NV, MR, KC> with its tile sizes.
//
// Weight panels of NR = NV * V::W rows x KC k are transposed (widened to f32)
// into a stack buffer; an MR x NR register tile then runs a broadcast-FMA loop
// over k: one FMA chain per output element, in k order, as isa.h requires.
// Partial sums between k chunks pass through the output (exact f32 values).
#pragma once

#include <cmath>

#include "cpu/isa.h"
#include "cpu/vec.h"

namespace multiact {
namespace vec {

enum epi_kind { EPI_NONE, EPI_BIAS, EPI_ALPHA, EPI_ACCUM };
struct epilogue {
    epi_kind kind;
    const float* bias;  // indexed by output column
    float alpha;
};

template <class V, int NV, int MR, int KC> struct gemm {
    using f = typename V::f;
    static constexpr int W = V::W;
    static constexpr int NR = NV * W;  // output columns per panel

    template <type T> static MULTIACT_INLINE f load_w(const uint8_t* row, int64_t k) {
        if (T == TYPE_F32) return V::load(reinterpret_cast<const float*>(row) + k);
        if (T == TYPE_F16) return V::load_f16(reinterpret_cast<const uint16_t*>(row) + k);
        return V::load_bf16(reinterpret_cast<const uint16_t*>(row) + k);
    }
    template <type T> static MULTIACT_INLINE float load1(const uint8_t* row, int64_t k) {
        if (T == TYPE_F32) return reinterpret_cast<const float*>(row)[k];
        const uint16_t h = reinterpret_cast<const uint16_t*>(row)[k];
        return T == TYPE_F16 ? f16_to_f32(h) : bf16_to_f32(h);
    }

    static MULTIACT_INLINE void transpose_store(f r[W], float* dst) {
        V::transpose(r);
        #pragma GCC unroll 16
        for (int e = 0; e < W; e++) V::store(dst + e * NR, r[e]);
    }

    // buf[k][j] = W[n + j][k0 + k] for j < NR, k < kc; rows j >= nv are zero.
    template <type T>
    static void pack_panel(const uint8_t* Wt, int64_t rs, int64_t n, int64_t nv, int64_t k0, int64_t kc, float* buf) {
        #pragma GCC unroll 16
        for (int g = 0; g < NV; g++) {
            const uint8_t* row0 = Wt + (n + g * W) * rs;
            const int64_t rows = nv - g * W;  // valid rows of this group
            int64_t kk = 0;
            if (rows >= W) {
                for (; kk + W <= kc; kk += W) {
                    f r[W];
                    #pragma GCC unroll 16
                    for (int i = 0; i < W; i++) r[i] = load_w<T>(row0 + i * rs, k0 + kk);
                    transpose_store(r, buf + kk * NR + g * W);
                }
            } else if (rows > 0) {
                for (; kk + W <= kc; kk += W) {
                    f r[W];
                    #pragma GCC unroll 16
                    for (int i = 0; i < W; i++) r[i] = i < rows ? load_w<T>(row0 + i * rs, k0 + kk) : V::zero();
                    transpose_store(r, buf + kk * NR + g * W);
                }
            }
            for (; kk < kc; kk++)
                #pragma GCC unroll 16
                for (int i = 0; i < W; i++) {
                    const int64_t j = g * W + i;
                    buf[kk * NR + j] = j < nv ? load1<T>(Wt + (n + j) * rs, k0 + kk) : 0.0f;
                }
        }
    }

    static MULTIACT_INLINE f load_cols(const float* p, int64_t nv) { return nv >= W ? V::load(p) : V::load_n(p, nv); }
    static MULTIACT_INLINE void store_cols(float* p, int64_t nv, f v) {
        if (nv >= W) V::store(p, v);
        else if (nv > 0) V::store_n(p, v, nv);
    }

    // c[0:R, 0:nv] (+)= a[0:R, 0:kc] * b[0:kc, 0:NR]; first: start from 0, else
    // from c; last: apply the epilogue. MASKB: b has only nv columns in memory.
    template <int R, bool MASKB>
    static MULTIACT_INLINE void tile(int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                                     int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
        int64_t nvj[NV];
        #pragma GCC unroll 16
        for (int j = 0; j < NV; j++) nvj[j] = nv - j * W;
        f acc[R][NV];
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++)
            #pragma GCC unroll 16
            for (int j = 0; j < NV; j++) acc[r][j] = first ? V::zero() : load_cols(c + r * ldc + W * j, nvj[j]);
        for (int64_t k = 0; k < kc; k++) {
            f bv[NV];
            #pragma GCC unroll 16
            for (int j = 0; j < NV; j++)
                bv[j] = MASKB ? V::load_n(b + k * ldb + W * j, nvj[j]) : V::load(b + k * ldb + W * j);
            #pragma GCC unroll 16
            for (int r = 0; r < R; r++) {
                const f av = V::set1(a[r * lda + k]);
                #pragma GCC unroll 16
                for (int j = 0; j < NV; j++) acc[r][j] = V::fma(av, bv[j], acc[r][j]);
            }
        }
        if (last && ep.kind != EPI_NONE) {
            #pragma GCC unroll 16
            for (int j = 0; j < NV; j++) {
                if (ep.kind == EPI_BIAS) {
                    const f bj = load_cols(ep.bias + col0 + W * j, nvj[j]);
                    #pragma GCC unroll 16
                    for (int r = 0; r < R; r++) acc[r][j] = V::add(acc[r][j], bj);
                } else if (ep.kind == EPI_ALPHA) {
                    const f al = V::set1(ep.alpha);
                    #pragma GCC unroll 16
                    for (int r = 0; r < R; r++) acc[r][j] = V::mul(al, acc[r][j]);
                } else {
                    #pragma GCC unroll 16
                    for (int r = 0; r < R; r++) acc[r][j] = V::add(load_cols(c + r * ldc + W * j, nvj[j]), acc[r][j]);
                }
            }
        }
        #pragma GCC unroll 16
        for (int r = 0; r < R; r++)
            #pragma GCC unroll 16
            for (int j = 0; j < NV; j++) store_cols(c + r * ldc + W * j, nvj[j], acc[r][j]);
    }

    // The last rows (fewer than MR) of a tile_rows call.
    template <int R, bool MASKB>
    static MULTIACT_INLINE void tile_tail(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b,
                                          int64_t ldb, float* c, int64_t ldc, int64_t nv, bool first, bool last,
                                          const epilogue& ep, int64_t col0) {
        if (rows == R) {
            tile<R, MASKB>(kc, a, lda, b, ldb, c, ldc, nv, first, last, ep, col0);
        } else if constexpr (R > 1) {
            tile_tail<R - 1, MASKB>(rows, kc, a, lda, b, ldb, c, ldc, nv, first, last, ep, col0);
        }
    }

    template <bool MASKB>
    static void tile_rows(int64_t rows, int64_t kc, const float* a, int64_t lda, const float* b, int64_t ldb, float* c,
                          int64_t ldc, int64_t nv, bool first, bool last, const epilogue& ep, int64_t col0) {
        int64_t m = 0;
        for (; m + MR <= rows; m += MR)
            tile<MR, MASKB>(kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep, col0);
        if (m < rows)
            tile_tail<MR - 1, MASKB>(rows - m, kc, a + m * lda, lda, b, ldb, c + m * ldc, ldc, nv, first, last, ep,
                                     col0);
    }

    // y[0:M, n0:n1] for weight rows of type T (rs bytes apart), K columns.
    template <type T>
    static void panel_gemm(const uint8_t* Wt, int64_t rs, int64_t K, const float* x, int64_t ldx, int64_t M, float* y,
                           int64_t ldy, int64_t n0, int64_t n1, const epilogue& ep) {
        alignas(64) float buf[KC * NR];
        for (int64_t n = n0; n < n1; n += NR) {
            const int64_t nv = n1 - n < NR ? n1 - n : NR;
            for (int64_t k0 = 0;; k0 += KC) {
                const int64_t kc = K - k0 < KC ? K - k0 : KC;
                pack_panel<T>(Wt, rs, n, nv, k0, kc, buf);
                const bool last = k0 + kc >= K;
                tile_rows<false>(M, kc, x + k0, ldx, buf, NR, y + n, ldy, nv, k0 == 0, last, ep, n);
                if (last) break;
            }
        }
    }

    static void linear_fp(const weight& Wm, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                          int64_t ldy, int64_t n0, int64_t n1) {
        const epilogue ep = {bias ? EPI_BIAS : EPI_NONE, bias, 1.0f};
        const uint8_t* w = static_cast<const uint8_t*>(Wm.data);
        const int64_t rs = row_bytes(Wm.typ, Wm.cols);
        switch (Wm.typ) {
            case TYPE_F16: panel_gemm<TYPE_F16>(w, rs, Wm.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
            case TYPE_BF16: panel_gemm<TYPE_BF16>(w, rs, Wm.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
            default: panel_gemm<TYPE_F32>(w, rs, Wm.cols, x, ldx, M, y, ldy, n0, n1, ep); break;
        }
    }

    static void gemm_nt(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, float alpha, const float* A,
                        int64_t lda, const float* B, int64_t ldb, float* C, int64_t ldc) {
        const epilogue ep = {EPI_ALPHA, nullptr, alpha};
        panel_gemm<TYPE_F32>(reinterpret_cast<const uint8_t*>(B), ldb * 4, K, A + m0 * lda, lda, m1 - m0,
                             C + m0 * ldc, ldc, n0, n1, ep);
    }

    static void gemm_nn(int64_t m0, int64_t m1, int64_t n0, int64_t n1, int64_t K, const float* A, int64_t lda,
                        const float* B, int64_t ldb, float* C, int64_t ldc, bool accumulate) {
        const epilogue ep = {accumulate ? EPI_ACCUM : EPI_NONE, nullptr, 1.0f};
        for (int64_t n = n0; n < n1; n += NR) {
            const int64_t nv = n1 - n < NR ? n1 - n : NR;
            const float* a = A + m0 * lda;
            float* c = C + m0 * ldc + n;
            if (nv == NR) tile_rows<false>(m1 - m0, K, a, lda, B + n, ldb, c, ldc, nv, true, true, ep, n);
            else tile_rows<true>(m1 - m0, K, a, lda, B + n, ldb, c, ldc, nv, true, true, ep, n);
        }
    }
};

}  // namespace vec
}  // namespace multiact
