// test_pool.cpp — the thread pool runs every share exactly once; split_range tiles
// [0, n); pool_for_chunks hands out every chunk once, and a stalled thread only its own.
#include <doctest/doctest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "core/pool.h"

namespace {
struct count_ctx {
    std::atomic<int> hits[8];
    std::atomic<int> bad_nth{0};
    int expect_nth = 0;
};
void count_fn(int ith, int nth, void* c) {
    count_ctx* cc = static_cast<count_ctx*>(c);
    if (nth != cc->expect_nth) cc->bad_nth++;
    if (ith >= 0 && ith < 8) cc->hits[ith]++;
}
}  // namespace

TEST_CASE("pool: every ith runs exactly once per pool_run, for 1..5 threads") {
    for (int n = 1; n <= 5; n++) {
        multiact_error err{};
        multiact::pool* p = multiact::pool_create(n, &err);
        REQUIRE(p != nullptr);
        CHECK(multiact::pool_threads(p) == n);
        count_ctx c;
        for (auto& h : c.hits) h = 0;
        c.expect_nth = n;
        const int runs = 2000;
        for (int r = 0; r < runs; r++) multiact::pool_run(p, count_fn, &c);
        CHECK(c.bad_nth.load() == 0);
        for (int i = 0; i < 8; i++) CHECK(c.hits[i].load() == (i < n ? runs : 0));
        multiact::pool_free(p);
    }
}

TEST_CASE("pool: workers that fell asleep still wake up") {
    multiact_error err{};
    multiact::pool* p = multiact::pool_create(3, &err);
    REQUIRE(p != nullptr);
    count_ctx c;
    for (auto& h : c.hits) h = 0;
    c.expect_nth = 3;
    for (int r = 0; r < 3; r++) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));  // longer than the spin phase
        multiact::pool_run(p, count_fn, &c);
    }
    for (int i = 0; i < 3; i++) CHECK(c.hits[i].load() == 3);
    multiact::pool_free(p);
}

TEST_CASE("pool: the caller's writes are visible to workers and theirs to the caller") {
    multiact_error err{};
    multiact::pool* p = multiact::pool_create(4, &err);
    REQUIRE(p != nullptr);
    std::vector<int64_t> data(4000);
    for (int r = 0; r < 200; r++) {
        for (size_t i = 0; i < data.size(); i++) data[i] = (int64_t)i + r;
        auto f = [&](int ith, int nth) {
            int64_t b, e;
            multiact::split_range((int64_t)data.size(), ith, nth, &b, &e);
            for (int64_t i = b; i < e; i++) data[i] = data[i] * 2 + 1;
        };
        multiact::pool_for(p, f);
        bool ok = true;
        for (size_t i = 0; i < data.size(); i++) ok = ok && data[i] == ((int64_t)i + r) * 2 + 1;
        REQUIRE(ok);
    }
    multiact::pool_free(p);
}

TEST_CASE("pool: a pool_run from inside a task runs inline instead of deadlocking") {
    multiact_error err{};
    multiact::pool* p = multiact::pool_create(2, &err);
    REQUIRE(p != nullptr);
    std::atomic<int> outer{0}, inner{0}, inner_nth_bad{0};
    auto f = [&](int, int) {
        outer++;
        auto g = [&](int ith, int nth) {
            if (ith != 0 || nth != 1) inner_nth_bad++;
            inner++;
        };
        multiact::pool_for(p, g);
    };
    for (int r = 0; r < 100; r++) multiact::pool_for(p, f);
    CHECK(outer.load() == 200);
    CHECK(inner.load() == 200);
    CHECK(inner_nth_bad.load() == 0);
    count_ctx c;  // and the pool still works normally afterwards
    for (auto& h : c.hits) h = 0;
    c.expect_nth = 2;
    multiact::pool_run(p, count_fn, &c);
    CHECK(c.hits[0].load() == 1);
    CHECK(c.hits[1].load() == 1);
    multiact::pool_free(p);
}

TEST_CASE("pool: null pool runs inline; bad thread counts are errors") {
    count_ctx c;
    for (auto& h : c.hits) h = 0;
    c.expect_nth = 1;
    multiact::pool_run(nullptr, count_fn, &c);
    CHECK(c.hits[0].load() == 1);
    CHECK(multiact::pool_threads(nullptr) == 1);
    multiact_error err{};
    CHECK(multiact::pool_create(0, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("n_threads") != std::string::npos);
    multiact::pool_free(nullptr);  // no-op
}

TEST_CASE("split_range: contiguous, disjoint, aligned shares covering [0, n)") {
    for (int64_t n : {0, 1, 2, 7, 16, 17, 263, 512, 1000}) {
        for (int nth = 1; nth <= 5; nth++) {
            for (int64_t align : {1, 4, 16}) {
                int64_t prev = 0;
                for (int ith = 0; ith < nth; ith++) {
                    int64_t b, e;
                    multiact::split_range(n, ith, nth, &b, &e, align);
                    CHECK(b == prev);
                    CHECK(e >= b);
                    if (e < n) CHECK(e % align == 0);
                    prev = e;
                }
                CHECK(prev == n);
            }
        }
    }
    int64_t b, e;
    multiact::split_range(263, 1, 2, &b, &e, 16);  // 17 units of 16: 9 then 8
    CHECK(b == 144);
    CHECK(e == 263);
}

TEST_CASE("pool_for_chunks: every chunk exactly once, whole and in bounds, for 1..5 threads") {
    for (int n_thr = 1; n_thr <= 5; n_thr++) {
        multiact_error err{};
        multiact::pool* p = multiact::pool_create(n_thr, &err);
        REQUIRE(p != nullptr);
        for (int64_t n : {0, 1, 5, 16, 17, 263, 1000}) {
            for (int64_t chunk : {1, 3, 16, 64, 2000}) {
                std::vector<std::atomic<int>> hit((size_t)n + 1);
                std::atomic<int> bad{0};
                auto f = [&](int64_t b, int64_t e, int ith) {
                    if (b < 0 || e > n || b >= e || b % chunk != 0 || (e != n && e - b != chunk) || ith < 0 ||
                        ith >= n_thr)
                        bad++;
                    for (int64_t i = b; i < e && i < n; i++) hit[(size_t)i]++;
                };
                multiact::pool_for_chunks(p, n, chunk, f);
                CHECK(bad.load() == 0);
                int wrong = 0;
                for (int64_t i = 0; i < n; i++) wrong += hit[(size_t)i].load() != 1;
                CHECK(wrong == 0);
            }
        }
        multiact::pool_free(p);
    }
}

TEST_CASE("pool_for_chunks: the other threads take the chunks a stalled thread would have had") {
    multiact_error err{};
    multiact::pool* p = multiact::pool_create(3, &err);
    REQUIRE(p != nullptr);
    std::atomic<int> taken[3];
    for (auto& t : taken) t = 0;
    std::atomic<int> stalled{-1};
    auto f = [&](int64_t b, int64_t, int ith) {
        taken[ith]++;
        if (b == 0) {  // the first chunk handed out stalls its thread, as a descheduled one would
            stalled = ith;
            std::this_thread::sleep_for(std::chrono::milliseconds(300));
        }
    };
    multiact::pool_for_chunks(p, 64, 1, f);
    REQUIRE(stalled.load() >= 0);
    CHECK(taken[0] + taken[1] + taken[2] == 64);
    CHECK(taken[stalled.load()].load() == 1);  // 63 trivial chunks take far less than 300 ms
    // split_range would have left it 21 or 22 of them.
    multiact::pool_free(p);
}
