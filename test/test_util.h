// test_util.h — helpers shared by the tests: fixture paths, a small .npy
// reader for the arrays the PyTorch reference scripts write, error metrics, a
// seeded generator of test values.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace multiact_test {

// $MULTIACT_FIXTURES/<rel> (default build/fixtures). Fixtures come from test/ref/gen_*.py.
inline std::string fixture(const std::string& rel) {
    const char* d = std::getenv("MULTIACT_FIXTURES");
    return std::string(d ? d : "build/fixtures") + "/" + rel;
}

struct npy {
    std::vector<int64_t> shape;
    std::string descr;            // "<f4", "<i4", "<i8", "<f8", "|u1"
    std::vector<uint8_t> bytes;   // raw little-endian payload, C order
    int64_t numel() const { int64_t n = 1; for (auto s : shape) n *= s; return n; }
    std::vector<float> f32() const;          // converts f4/f8/i4/i8 to float
    std::vector<int64_t> i64() const;        // converts integer types to int64
};

// Reads a plain (non-pickled) .npy v1/v2 file; returns false with a message on failure.
bool load_npy(const std::string& path, npy* out, std::string* why);
// Loads or fails the current test with the path in the message.
npy must_load_npy(const std::string& path);

inline double max_abs_diff(const float* a, const float* b, size_t n) {
    double m = 0;
    for (size_t i = 0; i < n; i++) m = std::fmax(m, std::fabs((double)a[i] - (double)b[i]));
    return m;
}
inline double max_abs(const float* a, size_t n) {
    double m = 0;
    for (size_t i = 0; i < n; i++) m = std::fmax(m, std::fabs((double)a[i]));
    return m;
}

// xorshift64 (Marsaglia 2003) with a seed mixer: the kernel tests' inputs.
struct xorshift {
    uint64_t s;
    explicit xorshift(uint64_t seed) : s(seed * 0x9E3779B97F4A7C15ull + 1) {}
    uint32_t next() {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        return (uint32_t)(s >> 11);
    }
    float uni() { return (float)(next() & 0xffffff) / 16777216.0f * 2.0f - 1.0f; }  // [-1, 1)
};

}  // namespace multiact_test
