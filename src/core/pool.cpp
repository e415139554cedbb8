// pool.cpp — persistent worker threads. pool_run publishes (fn, ctx) by
// bumping a generation counter; workers spin briefly on it (GEMM calls come
// back to back) and then sleep on a condition variable. Nothing allocates
// after pool_create.
#include "core/pool.h"

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <new>
#include <thread>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define MULTIACT_CPU_RELAX() _mm_pause()
#elif defined(__aarch64__)
#define MULTIACT_CPU_RELAX() __asm__ __volatile__("yield")
#else
#define MULTIACT_CPU_RELAX() ((void)0)
#endif

namespace multiact {

namespace {
// How long a thread spins before it sleeps (microseconds).
constexpr int64_t kSpinMicros = 200;
constexpr int kPauseSpins = 2000;  // a few microseconds
// Sleepers re-check their condition this often, a safety net under the
// (seq_cst) handshake that makes every wake-up explicit.
constexpr std::chrono::milliseconds kSleepSlice(5);

// Spins on pred with pause for a few microseconds, then keeps polling with
// sched_yield (so a thread of ours sharing this core gets to run), and gives
// up after kSpinMicros.
template <class Pred> bool spin_until(Pred pred) {
    for (int i = 0; i < kPauseSpins; i++) {
        if (pred()) return true;
        MULTIACT_CPU_RELAX();
    }
    const auto t0 = std::chrono::steady_clock::now();
    for (;;) {
        for (int i = 0; i < 16; i++) {
            if (pred()) return true;
            std::this_thread::yield();
        }
        const auto dt = std::chrono::steady_clock::now() - t0;
        if (std::chrono::duration_cast<std::chrono::microseconds>(dt).count() > kSpinMicros) return pred();
    }
}
}  // namespace

struct pool {
    int n = 1;
    std::thread* workers = nullptr;  // n - 1 of them

    std::mutex mu;
    std::condition_variable cv_work;  // workers wait for a new generation
    std::condition_variable cv_done;  // the caller waits for pending == 0

    std::atomic<uint64_t> gen{0};
    std::atomic<int> pending{0};
    std::atomic<int> sleepers{0};     // workers blocked (or about to block) on cv_work
    std::atomic<bool> caller_waits{false};
    std::atomic<bool> quit{false};
    std::atomic<bool> busy{false};    // a pool_run is in progress

    pool_fn fn = nullptr;
    void* ctx = nullptr;
};

static void worker_main(pool* p, int ith) {
    uint64_t seen = 0;
    for (;;) {
        auto fresh = [&] { return p->gen.load() != seen || p->quit.load(); };
        if (!spin_until(fresh)) {
            std::unique_lock<std::mutex> lk(p->mu);
            p->sleepers.fetch_add(1);
            while (!p->cv_work.wait_for(lk, kSleepSlice, fresh)) {
            }
            p->sleepers.fetch_sub(1);
        }
        if (p->quit.load()) return;
        seen = p->gen.load();
        p->fn(ith, p->n, p->ctx);
        if (p->pending.fetch_sub(1) == 1 && p->caller_waits.load()) {
            std::lock_guard<std::mutex> lk(p->mu);
            p->cv_done.notify_one();
        }
    }
}

pool* pool_create(int n_threads, multiact_error* err) {
    if (n_threads < 1 || n_threads > 1024) {
        fail(err, MULTIACT_ERR_INVALID_ARG, "pool_create: n_threads must be in [1, 1024], got %d", n_threads);
        return nullptr;
    }
    pool* p = new (std::nothrow) pool;
    if (!p) {
        fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "pool_create: out of memory");
        return nullptr;
    }
    p->n = n_threads;
    if (n_threads > 1) {
        p->workers = static_cast<std::thread*>(::operator new(sizeof(std::thread) * (n_threads - 1), std::nothrow));
        if (!p->workers) {
            delete p;
            fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "pool_create: out of memory");
            return nullptr;
        }
        for (int i = 1; i < n_threads; i++) {
            try {
                new (&p->workers[i - 1]) std::thread(worker_main, p, i);
            } catch (...) {
                p->n = i;  // the threads started so far are joined by pool_free
                pool_free(p);
                fail(err, MULTIACT_ERR_UNSUPPORTED, "pool_create: could not start thread %d of %d", i, n_threads);
                return nullptr;
            }
        }
    }
    return p;
}

void pool_free(pool* p) {
    if (!p) return;
    {
        std::lock_guard<std::mutex> lk(p->mu);
        p->quit.store(true);
    }
    p->cv_work.notify_all();
    for (int i = 1; i < p->n; i++) {
        p->workers[i - 1].join();
        p->workers[i - 1].~thread();
    }
    ::operator delete(p->workers);
    delete p;
}

int pool_threads(const pool* p) { return p ? p->n : 1; }

void pool_run(pool* p, pool_fn fn, void* ctx) {
    // Single thread, or a nested / concurrent call (from inside a task or from
    // another thread): run inline rather than deadlock on the busy workers.
    if (!p || p->n == 1 || p->busy.exchange(true, std::memory_order_acquire)) {
        fn(0, 1, ctx);
        return;
    }
    p->fn = fn;
    p->ctx = ctx;
    p->pending.store(p->n - 1, std::memory_order_relaxed);
    p->gen.fetch_add(1, std::memory_order_seq_cst);
    // A worker registers as sleeper before its last look at gen (both seq_cst),
    // so either it sees the new generation or we see it asleep and wake it.
    if (p->sleepers.load(std::memory_order_seq_cst) > 0) {
        std::lock_guard<std::mutex> lk(p->mu);
        p->cv_work.notify_all();
    }
    fn(0, p->n, ctx);
    auto done = [&] { return p->pending.load() == 0; };
    if (!spin_until(done)) {
        std::unique_lock<std::mutex> lk(p->mu);
        p->caller_waits.store(true);
        while (!p->cv_done.wait_for(lk, kSleepSlice, done)) {
        }
        p->caller_waits.store(false);
    }
    p->busy.store(false, std::memory_order_release);
}

}  // namespace multiact
