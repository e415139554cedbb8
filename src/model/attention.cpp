// attention.cpp — jobs (sequence, head), taken in turn by the workers.
#include "model/attention.h"

#include <atomic>

#include "cpu/kernels.h"
#include "cpu/ops.h"

namespace multiact {

namespace {

// P = softmax(scale · Q_h K_hᵀ) of job (s, h) into S [Tq][Tk].
void probs_of(const attention_args& a, int64_t s, int64_t h, float* S) {
    gemm_nt_f32(nullptr, a.Tq, a.Tk, a.head_dim, a.scale, a.q + s * a.q_seq + h * a.head_dim, a.ldq,
                a.k + s * a.k_seq + h * a.head_dim, a.ldk, S, a.Tk);
    softmax_rows(nullptr, S, a.Tq, a.Tk, 1.0f, a.mask ? a.mask + s * a.mask_seq : nullptr);
}

float* slot(const attention_args& a, int ith) {
    return a.scores + (size_t)ith * (size_t)(a.slot_floats > 0 ? a.slot_floats : a.Tq * a.Tk);
}

// Workers that take part: every thread when maps are kept, else one per slot.
int workers(const attention_args& a, int nth) {
    if (a.keep || nth <= a.n_slots) return nth;
    return a.n_slots > 1 ? (int)a.n_slots : 1;
}

}  // namespace

void attention(pool* p, const attention_args& a) {
    const int64_t map = a.Tq * a.Tk, n_jobs = a.n_seq * a.heads;
    std::atomic<int64_t> next{0};  // threads take the jobs in turn (pool.h pool_for_chunks)
    auto job = [&](int ith, int nth) {
        if (ith >= workers(a, nth)) return;
        for (int64_t j = next.fetch_add(1, std::memory_order_relaxed); j < n_jobs;
             j = next.fetch_add(1, std::memory_order_relaxed)) {
            const int64_t s = j / a.heads, h = j % a.heads;
            float* S = a.keep ? a.scores + j * map : slot(a, ith);
            probs_of(a, s, h, S);
            if (a.v)
                gemm_nn_f32(nullptr, a.Tq, a.head_dim, a.Tk, S, a.Tk, a.v + s * a.v_seq + h * a.head_dim, a.ldv,
                            a.o + s * a.o_seq + h * a.head_dim, a.ldo, false);
        }
    };
    pool_for(p, job);
    if (!a.avg) return;
    // Head average per sequence; work buffers were overwritten, so they are recomputed.
    auto average = [&](int ith, int nth) {
        const int nw = workers(a, nth);
        if (ith >= nw) return;
        int64_t b, e;
        split_range(a.n_seq, ith, nw, &b, &e);
        for (int64_t s = b; s < e; s++) {
            float* A = a.avg + s * map;
            for (int64_t i = 0; i < map; i++) A[i] = 0.0f;
            for (int64_t h = 0; h < a.heads; h++) {
                const float* P = a.scores + (s * a.heads + h) * map;
                if (!a.keep) {
                    float* S = slot(a, ith);
                    probs_of(a, s, h, S);
                    P = S;
                }
                add_inplace(A, P, map);
            }
            scale_inplace(A, 1.0f / (float)a.heads, map);
        }
    };
    pool_for(p, average);
}

}  // namespace multiact
