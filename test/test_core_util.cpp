// test_core_util.cpp — FNV-1a 64 and splitmix64 against their published
// vectors; the strict UTF-8 decoder and validator, the type traits and
// dequantize_row on hand-made data.
#include <doctest/doctest.h>

#include <cstring>

#include "core/common.h"
#include "core/util.h"

using namespace multiact;

TEST_CASE("util: FNV-1a 64 and splitmix64 equal their reference vectors") {
    CHECK(fnv1a64(FNV1A64_BASIS, "", 0) == 14695981039346656037ull);
    CHECK(fnv1a64(FNV1A64_BASIS, "a", 1) == 0xaf63dc4c8601ec8cull);
    CHECK(fnv1a64(FNV1A64_BASIS, "foobar", 6) == 0x85944171f73967e8ull);
    CHECK(fnv1a64(fnv1a64(FNV1A64_BASIS, "foo", 3), "bar", 3) == 0x85944171f73967e8ull);  // chaining
    uint64_t s = 0;  // Vigna's splitmix64.c from seed 0
    CHECK(splitmix64_next(&s) == 0xe220a8397b1dcdafull);
    CHECK(splitmix64_next(&s) == 0x6e789e6aa1b965f4ull);
    CHECK(splitmix64_next(&s) == 0x06c45d188009454full);
    CHECK(s == 3 * 0x9e3779b97f4a7c15ull);
}

TEST_CASE("util: UTF-8 decode / encode / validate, strict") {
    struct ok_case { const char* s; uint32_t cp; int len; };
    const ok_case ok[] = {{"A", 0x41, 1}, {"\xC3\xA9", 0xE9, 2}, {"\xE2\x82\xAC", 0x20AC, 3},
                          {"\xF0\x9F\x98\x80", 0x1F600, 4}, {"\xF4\x8F\xBF\xBF", 0x10FFFF, 4}};
    for (const ok_case& c : ok) {
        uint32_t cp = 0;
        const size_t n = std::strlen(c.s);
        CHECK(utf8_decode(reinterpret_cast<const unsigned char*>(c.s), n, 0, &cp) == c.len);
        CHECK(cp == c.cp);
        char buf[4];
        REQUIRE(utf8_encode(c.cp, buf) == c.len);
        CHECK(std::memcmp(buf, c.s, n) == 0);
        CHECK(utf8_valid(c.s, n));
    }
    const char* bad[] = {"\xC0\xAF",          // overlong '/'
                         "\xE0\x80\xAF",      // overlong, 3 bytes
                         "\xED\xA0\x80",      // surrogate U+D800
                         "\xF4\x90\x80\x80",  // U+110000
                         "\xC3",              // truncated
                         "\xE2\x82",          // truncated
                         "\x80",              // lone continuation
                         "\xC3\x41",          // bad continuation
                         "\xFF"};
    for (const char* b : bad) {
        uint32_t cp = 0;
        CHECK(utf8_decode(reinterpret_cast<const unsigned char*>(b), std::strlen(b), 0, &cp) == 0);
        CHECK_FALSE(utf8_valid(b, std::strlen(b)));
    }
    const char with_nul[] = {'a', 0, 'b'};
    CHECK(utf8_valid(with_nul, 3));
    CHECK_FALSE(utf8_valid(with_nul, 3, false));
    CHECK(utf8_valid("", 0, false));
}

TEST_CASE("types: the traits table and dequantize_row on hand-made rows") {
    CHECK(std::strcmp(type_info(TYPE_BF16).name, "bf16") == 0);
    CHECK(type_block_size(TYPE_Q8_0) == 32);
    CHECK(type_block_bytes(TYPE_Q8_0) == 34);
    CHECK(row_bytes(TYPE_F16, 6) == 12);
    const bool unknown_has_no_fn = type_info(TYPE_COUNT).to_f32 == nullptr;
    CHECK(unknown_has_no_fn);
    CHECK(std::strcmp(type_name((type)99), "?") == 0);

    float y[33];
    const float f[2] = {1.5f, -2.25f};
    dequantize_row(TYPE_F32, f, y, 2);
    CHECK(y[0] == 1.5f);
    CHECK(y[1] == -2.25f);
    // f16 1.0, -2.0, 2^-24 (subnormal) and bf16 1.0, -0.5, stored at an odd address.
    const uint8_t h[7] = {0, 0x00, 0x3C, 0x00, 0xC0, 0x01, 0x00};
    dequantize_row(TYPE_F16, h + 1, y, 3);
    CHECK(y[0] == 1.0f);
    CHECK(y[1] == -2.0f);
    CHECK(y[2] == 5.9604644775390625e-08f);
    const uint8_t b[5] = {0, 0x80, 0x3F, 0x00, 0xBF};
    dequantize_row(TYPE_BF16, b + 1, y, 2);
    CHECK(y[0] == 1.0f);
    CHECK(y[1] == -0.5f);
    block_q8_0 q;
    q.d = 0x3800;  // f16 0.5
    for (int i = 0; i < QK8_0; i++) q.qs[i] = (int8_t)(i - 16);
    y[32] = 7.0f;
    dequantize_row(TYPE_Q8_0, &q, y, 32);
    for (int i = 0; i < QK8_0; i++) CHECK(y[i] == 0.5f * (float)(i - 16));
    CHECK(y[32] == 7.0f);  // one block written, no more
    dequantize_row(TYPE_COUNT, f, y, 1);  // unknown type: nothing written
    CHECK(y[0] == -8.0f);
}
