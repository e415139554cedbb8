// pool.h — the session's thread pool. Work is split by output rows, either
// into contiguous ranges fixed by (n, nth) or into chunks that threads take in
// turn; an output row's arithmetic never depends on which thread computes it,
// so results never depend on the thread count. pool_run never allocates.
#pragma once

#include <atomic>

#include "core/common.h"

namespace multiact {

struct pool;

// n_threads >= 1; n_threads - 1 workers are started (none for 1).
pool* pool_create(int n_threads, multiact_error* err);
void  pool_free(pool* p);
int   pool_threads(const pool* p);  // 1 for a null pool

typedef void (*pool_fn)(int ith, int nth, void* ctx);
// Runs fn(ith, nth, ctx) for ith = 0..nth-1 (0 on the calling thread) and
// returns when all are done. A null pool runs fn(0, 1, ctx) inline.
void pool_run(pool* p, pool_fn fn, void* ctx);

// Calls f(ith, nth) on every thread; F is any callable, passed by reference.
template <class F> void pool_for(pool* p, F& f) {
    pool_run(p, [](int ith, int nth, void* c) { (*static_cast<F*>(c))(ith, nth); }, &f);
}

// Calls f(b, e, ith) for the chunks [b, e) of [0, n), each `chunk` long (the
// last may be shorter), handed to whichever thread asks next: a thread that is
// descheduled, or shares its core with other work, takes fewer chunks instead
// of holding the others at the end of the call.
template <class F> void pool_for_chunks(pool* p, int64_t n, int64_t chunk, F& f) {
    if (n <= 0) return;
    if (chunk < 1) chunk = 1;
    const int64_t count = (n + chunk - 1) / chunk;
    std::atomic<int64_t> next{0};
    auto take = [&](int ith, int) {
        for (int64_t c = next.fetch_add(1, std::memory_order_relaxed); c < count;
             c = next.fetch_add(1, std::memory_order_relaxed)) {
            const int64_t b = c * chunk;
            f(b, b + chunk < n ? b + chunk : n, ith);
        }
    };
    if (count == 1) take(0, 1);
    else pool_for(p, take);
}

// The [*b, *e) share of [0, n) for thread ith of nth, boundaries multiples of align.
inline void split_range(int64_t n, int ith, int nth, int64_t* b, int64_t* e, int64_t align = 1) {
    const int64_t units = (n + align - 1) / align;
    const int64_t per = units / nth, rem = units % nth;
    int64_t ub = ith * per + (ith < rem ? ith : rem);
    int64_t ue = ub + per + (ith < rem ? 1 : 0);
    *b = ub * align < n ? ub * align : n;
    *e = ue * align < n ? ue * align : n;
}

}  // namespace multiact
