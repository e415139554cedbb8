// pool.h — the session's thread pool. Work is split by output rows into
// contiguous ranges fixed by (n, nth), so results never depend on the thread
// count. pool_run never allocates.
#pragma once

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
