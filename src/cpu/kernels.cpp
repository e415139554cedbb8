// kernels.cpp — the public matrix entry points: threading over the active
// backend's kernels (isa.h), and the scalar oracle entries.
#include <cmath>
#include <cstring>

#include "cpu/isa.h"
#include "cpu/kernels.h"

namespace multiact {

// ================================================================ entry points

using isa::active;

size_t linear_scratch_bytes(const weight& W, int64_t M) {
    if (W.typ != TYPE_Q8_0 || M <= 0) return 0;
    const size_t a = isa::q8_x_bytes_scalar(M, W.cols), b = active().q8_x_bytes(M, W.cols);
    return (a > b ? a : b) + 64;
}

static void* align64(void* p) {
    return reinterpret_cast<void*>((reinterpret_cast<uintptr_t>(p) + 63) & ~static_cast<uintptr_t>(63));
}

// Threads take a matrix product's output columns in chunks of kColChunk
// (pool_for_chunks: whole register tiles, 8 or more chunks for the model's
// products, each reading its weight columns once for all rows), and rows in
// chunks of kRowChunk (a multiple of the f32 tiles' 6 rows).
constexpr int64_t kColChunk = 64;
constexpr int64_t kRowChunk = 24;
// Products smaller than this (multiply-adds) run on the calling thread: a
// hand-off costs more than the work. Results are the same either way.
constexpr double kMinParallelMacs = 1 << 20;

static pool* worth_threads(pool* p, int64_t M, int64_t N, int64_t K) {
    return (double)M * (double)N * (double)(K > 0 ? K : 1) < kMinParallelMacs ? nullptr : p;
}

// Quantises the M activation rows into the backend's Q8_0 layout in scratch
// (threads split the rows) and returns where it starts.
static void* q8_prepare_rows(pool* p, const isa::backend& kt, const float* x, int64_t ldx, int64_t K, int64_t M,
                             void* scratch) {
    void* xq = align64(scratch);
    auto prep = [&](int64_t b, int64_t e, int) { kt.q8_prepare(x, ldx, K, b, e, M, xq); };
    pool_for_chunks(p, M, 16, prep);
    return xq;
}

void linear(pool* p, const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
            int64_t ldy, void* scratch) {
    if (M <= 0 || W.rows <= 0) return;
    const isa::backend& kt = active();
    p = worth_threads(p, M, W.rows, W.cols);
    if (W.typ == TYPE_Q8_0) {
        if (!scratch) {  // contract violation: make it visible, never crash
            for (int64_t m = 0; m < M; m++)
                for (int64_t n = 0; n < W.rows; n++) y[m * ldy + n] = std::nanf("");
            return;
        }
        void* xq = q8_prepare_rows(p, kt, x, ldx, W.cols, M, scratch);
        auto run = [&](int64_t b, int64_t e, int) { kt.linear_q8(W, bias, xq, M, y, ldy, b, e); };
        pool_for_chunks(p, W.rows, kColChunk, run);
        return;
    }
    auto run = [&](int64_t b, int64_t e, int) { kt.linear_fp(W, bias, x, ldx, M, y, ldy, b, e); };
    pool_for_chunks(p, W.rows, kColChunk, run);
}

// Packed data: a 64-byte header naming the backend that packed it, then its layout.
constexpr size_t kPackHeader = 64;

size_t linear_pack_bytes(const weight& W) {
    const isa::backend& kt = active();
    if (W.typ != TYPE_Q8_0 || !kt.q8_pack_bytes) return 0;
    const size_t b = kt.q8_pack_bytes(W.rows, W.cols);
    return b ? b + kPackHeader : 0;
}

void linear_pack(const weight& W, void* dst) {
    const isa::backend* kt = &active();
    std::memcpy(dst, &kt, sizeof kt);
    kt->q8_pack(W, static_cast<uint8_t*>(dst) + kPackHeader);
}

void linear_packed(pool* p, const weight& W, const void* packed, const float* bias, const float* x, int64_t ldx,
                   int64_t M, float* y, int64_t ldy, void* scratch) {
    const isa::backend& kt = active();
    const isa::backend* owner = nullptr;
    if (packed) std::memcpy(&owner, packed, sizeof owner);
    if (owner != &kt || W.typ != TYPE_Q8_0 || !scratch || M <= 0 || W.rows <= 0) {
        linear(p, W, bias, x, ldx, M, y, ldy, scratch);
        return;
    }
    const uint8_t* pk = static_cast<const uint8_t*>(packed) + kPackHeader;
    p = worth_threads(p, M, W.rows, W.cols);
    void* xq = q8_prepare_rows(p, kt, x, ldx, W.cols, M, scratch);
    auto run = [&](int64_t b, int64_t e, int) { kt.linear_q8_packed(W, pk, bias, xq, M, y, ldy, b, e); };
    pool_for_chunks(p, W.rows, kColChunk, run);
}

void linear_scalar(const weight& W, const float* bias, const float* x, int64_t ldx, int64_t M, float* y,
                   int64_t ldy, void* scratch) {
    if (M <= 0 || W.rows <= 0) return;
    if (W.typ == TYPE_Q8_0) {
        if (!scratch) {
            for (int64_t m = 0; m < M; m++)
                for (int64_t n = 0; n < W.rows; n++) y[m * ldy + n] = std::nanf("");
            return;
        }
        void* xq = align64(scratch);
        isa::be_scalar.q8_prepare(x, ldx, W.cols, 0, M, M, xq);
        isa::be_scalar.linear_q8(W, bias, xq, M, y, ldy, 0, W.rows);
        return;
    }
    isa::be_scalar.linear_fp(W, bias, x, ldx, M, y, ldy, 0, W.rows);
}

// Threads take chunks of the longer output side; every element's arithmetic
// is fixed by the canonical rule, so the split never changes results.
template <class Rect> static void split_rect(pool* p, int64_t M, int64_t N, int64_t K, Rect& rect) {
    p = worth_threads(p, M, N, K);
    if (N >= M || N >= 64 * pool_threads(p)) {
        auto cols = [&](int64_t b, int64_t e, int) { rect(0, M, b, e); };
        pool_for_chunks(p, N, kColChunk, cols);
    } else {
        auto rows = [&](int64_t b, int64_t e, int) { rect(b, e, 0, N); };
        pool_for_chunks(p, M, kRowChunk, rows);
    }
}

void gemm_nt_f32(pool* p, int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                 const float* B, int64_t ldb, float* C, int64_t ldc) {
    if (M <= 0 || N <= 0) return;
    const isa::backend& kt = active();
    auto rect = [&](int64_t m0, int64_t m1, int64_t n0, int64_t n1) {
        kt.gemm_nt(m0, m1, n0, n1, K, alpha, A, lda, B, ldb, C, ldc);
    };
    split_rect(p, M, N, K, rect);
}

void gemm_nn_f32(pool* p, int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                 int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    if (M <= 0 || N <= 0) return;
    const isa::backend& kt = active();
    auto rect = [&](int64_t m0, int64_t m1, int64_t n0, int64_t n1) {
        kt.gemm_nn(m0, m1, n0, n1, K, A, lda, B, ldb, C, ldc, accumulate);
    };
    split_rect(p, M, N, K, rect);
}

void gemm_nt_f32_scalar(int64_t M, int64_t N, int64_t K, float alpha, const float* A, int64_t lda,
                        const float* B, int64_t ldb, float* C, int64_t ldc) {
    if (M > 0 && N > 0) isa::be_scalar.gemm_nt(0, M, 0, N, K, alpha, A, lda, B, ldb, C, ldc);
}

void gemm_nn_f32_scalar(int64_t M, int64_t N, int64_t K, const float* A, int64_t lda, const float* B,
                        int64_t ldb, float* C, int64_t ldc, bool accumulate) {
    if (M > 0 && N > 0) isa::be_scalar.gemm_nn(0, M, 0, N, K, A, lda, B, ldb, C, ldc, accumulate);
}

float dot_f32(int64_t n, const float* x, const float* y) { return active().dot_f32(n, x, y); }
float dot_q8_0(int64_t n, const block_q8_0* x, const block_q8_0* y) { return active().dot_q8_0(n, x, y); }
void quantize_row_q8_0(const float* x, block_q8_0* y, int64_t n) { active().quantize_row_q8_0(x, y, n); }

}  // namespace multiact

