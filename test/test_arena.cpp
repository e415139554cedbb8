// test_arena.cpp — arenas hand out aligned blocks and report exhaustion.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <unistd.h>

#include "core/arena.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define MULTIACT_TEST_ASAN 1
#endif
#endif
#ifndef MULTIACT_TEST_ASAN
#define MULTIACT_TEST_ASAN 0
#endif

TEST_CASE("arena: aligned blocks, peak, exhaustion returns null") {
    multiact::arena a;
    multiact_error err{};
    REQUIRE(multiact::arena_init(&a, 1000, &err) == MULTIACT_OK);
    CHECK(a.cap == 1024);
    void* p = a.alloc(10);
    void* q = a.alloc(10);
    REQUIRE(p != nullptr);
    REQUIRE(q != nullptr);
    CHECK(reinterpret_cast<uintptr_t>(p) % 64 == 0);
    CHECK(reinterpret_cast<uintptr_t>(q) % 64 == 0);
    CHECK(static_cast<uint8_t*>(q) - static_cast<uint8_t*>(p) == 64);
    CHECK(a.alloc(2000) == nullptr);           // too big: null, arena unchanged
    CHECK(a.used == 74);
    CHECK(a.alloc_n<float>(SIZE_MAX / 2) == nullptr);  // overflowing count
    size_t m = a.mark();
    CHECK(a.alloc(512) != nullptr);
    CHECK(a.peak >= 640);
    a.rewind(m);
    CHECK(a.used == m);
    a.reset();
    CHECK(a.used == 0);
    multiact::arena_free(&a);
    CHECK(a.base == nullptr);
}

#if defined(__linux__)
// Resident pages of this process (/proc/self/statm, second field).
static long resident_pages() {
    FILE* f = std::fopen("/proc/self/statm", "r");
    long size = 0, rss = -1;
    if (f) {
        if (std::fscanf(f, "%ld %ld", &size, &rss) != 2) rss = -1;
        std::fclose(f);
    }
    return rss;
}

TEST_CASE("arena: a large block's pages go back to the system when it is freed") {
    // 16 MiB (under glibc's 32 MiB cap on its dynamic mmap threshold), every
    // page touched: resident memory rises by about that much and falls back
    // after arena_free, however often it is repeated (docs/distribution.md §3;
    // through aligned_alloc the second round's block stayed resident).
    const size_t n = (size_t)16 << 20;
    const long page = sysconf(_SC_PAGESIZE);
    const long before = resident_pages();
    REQUIRE(before > 0);
    for (int round = 0; round < 3; round++) {
        multiact::arena a;
        multiact_error err{};
        REQUIRE(multiact::arena_init(&a, n, &err) == MULTIACT_OK);
        // A heap block made after the arena and kept past its free, as an
        // application's would be: the arena is then not at the top of the heap.
        void* pin = std::malloc(4096);
        uint8_t* p = static_cast<uint8_t*>(a.alloc(n));
        REQUIRE(p != nullptr);
        CHECK(reinterpret_cast<uintptr_t>(p) % 64 == 0);
        for (size_t i = 0; i < n; i += (size_t)page) p[i] = (uint8_t)(i >> 12);
        CHECK(resident_pages() - before >= (long)(n / (size_t)page) * 9 / 10);
        multiact::arena_free(&a);
        CHECK(a.base == nullptr);
        // Under AddressSanitizer the block comes from its allocator, whose quarantine keeps it.
#if !defined(__SANITIZE_ADDRESS__) && !MULTIACT_TEST_ASAN
        CHECK(resident_pages() - before < (long)(n / (size_t)page) / 10);
#endif
        std::free(pin);
    }
}
#endif

TEST_CASE("arena_size: sums 64-aligned blocks and flags overflow") {
    multiact::arena_size s;
    s.add(1);
    s.add(64);
    s.add_n<float>(17);
    CHECK(s.bytes == 64 + 64 + 128);
    CHECK_FALSE(s.overflow);
    s.add(UINT64_MAX - 3);
    CHECK(s.overflow);
}

TEST_CASE("f16/bf16 conversions round to nearest even") {
    CHECK(multiact::f16_to_f32(multiact::f32_to_f16(1.0f)) == 1.0f);
    CHECK(multiact::f32_to_f16(65504.0f) == 0x7bff);
    CHECK(multiact::f32_to_f16(1e6f) == 0x7c00);
    CHECK(multiact::f32_to_f16(-0.0f) == 0x8000);
    CHECK(multiact::f16_to_f32(0x0001) == doctest::Approx(5.960464477539063e-08).epsilon(1e-12));
    CHECK(multiact::f32_to_f16(5.960464477539063e-08f) == 0x0001);
    CHECK(multiact::f32_to_f16(1.0f + 1.0f / 2048) == 0x3c00);             // tie -> even
    CHECK(multiact::f32_to_f16(1.0f + 3.0f / 2048) == 0x3c02);             // tie -> even (up)
    CHECK(multiact::bf16_to_f32(multiact::f32_to_bf16(3.140625f)) == 3.140625f);
    CHECK(multiact::f32_to_bf16(1.0f + 1.0f / 256) == 0x3f80);            // tie -> even
    // every half value survives the round trip
    for (uint32_t h = 0; h < 0x10000; h++) {
        if ((h & 0x7c00) == 0x7c00 && (h & 0x3ff)) continue;  // NaN payloads
        REQUIRE(multiact::f32_to_f16(multiact::f16_to_f32((uint16_t)h)) == h);
    }
}

TEST_CASE("arena_borrow: the borrower works in the lender's free tail and is restored with its peak") {
    multiact_error err{};
    multiact::arena lender, dst;
    REQUIRE(multiact::arena_init(&lender, 1 << 16, &err) == MULTIACT_OK);
    REQUIRE(multiact::arena_init(&dst, 1 << 12, &err) == MULTIACT_OK);
    uint8_t* own = dst.base;
    REQUIRE(lender.alloc(100) != nullptr);  // kept by the lender: the tail starts at 128
    {
        multiact::arena_borrow b(&dst, &lender);
        REQUIRE(b.active());
        CHECK(dst.base == lender.base + 128);
        CHECK(dst.cap == (size_t)1 << 12);
        CHECK(dst.used == 0);
        CHECK(dst.alloc(1000) == lender.base + 128);
        CHECK(dst.alloc(4096) == nullptr);  // the borrowed arena keeps dst's own size
    }
    CHECK(dst.base == own);
    CHECK(dst.peak >= 1000);
    CHECK(lender.peak >= 128 + 1000);
    CHECK(lender.used == 100);  // the lender itself is untouched
    {
        multiact::arena tiny;
        REQUIRE(multiact::arena_init(&tiny, 1024, &err) == MULTIACT_OK);
        multiact::arena_borrow b(&dst, &tiny);  // tail smaller than dst: nothing changes
        CHECK_FALSE(b.active());
        CHECK(dst.base == own);
        multiact::arena_free(&tiny);
    }
    multiact::arena_free(&lender);
    multiact::arena_free(&dst);
}
