// common.h — internal foundation shared by every part of the library:
// status/error reporting, element types, half-precision conversion, the
// Q8_0 block layout, and the weight view the kernels consume.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <cstdio>
#include <cstdarg>

#include "multiact.hpp"

namespace multiact {

// ---------------------------------------------------------------- errors
// Sets *err (if non-null) and returns the status, so call sites read
//   return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': offset out of range", name);
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
multiact_status fail(multiact_error* err, multiact_status st, const char* fmt, ...);

// Checked size arithmetic: false on overflow.
inline bool mul_ok(uint64_t a, uint64_t b, uint64_t* out) {
    if (a != 0 && b > UINT64_MAX / a) return false;
    *out = a * b;
    return true;
}
inline bool add_ok(uint64_t a, uint64_t b, uint64_t* out) {
    if (b > UINT64_MAX - a) return false;
    *out = a + b;
    return true;
}
inline uint64_t align_up(uint64_t x, uint64_t a) { return (x + (a - 1)) & ~(a - 1); }

// ---------------------------------------------------------------- types
// Element types. Values are stored in .mact files: append only, never renumber.
enum type : uint32_t {
    TYPE_F32  = 0,
    TYPE_F16  = 1,
    TYPE_BF16 = 2,
    TYPE_Q8_0 = 3,  // blocks of 32 int8 with one f16 scale (ggml's Q8_0 layout)
    TYPE_COUNT
};

constexpr int QK8_0 = 32;
struct block_q8_0 {
    uint16_t d;          // f16 scale: x ≈ d * qs[i]
    int8_t   qs[QK8_0];
};
static_assert(sizeof(block_q8_0) == 34, "Q8_0 block must be 34 bytes");


// IEEE half / bfloat16 <-> float by bit manipulation (no tables, no globals).
inline float f16_to_f32(uint16_t h) {
    const uint32_t sign = (uint32_t)(h & 0x8000u) << 16;
    uint32_t exp = (h >> 10) & 0x1fu;
    uint32_t man = h & 0x3ffu;
    uint32_t bits;
    if (exp == 0) {
        if (man == 0) {
            bits = sign;
        } else {  // subnormal: normalise
            exp = 127 - 15 + 1;
            while ((man & 0x400u) == 0) { man <<= 1; exp--; }
            man &= 0x3ffu;
            bits = sign | (exp << 23) | (man << 13);
        }
    } else if (exp == 31) {
        bits = sign | 0x7f800000u | (man << 13);
    } else {
        bits = sign | ((exp + 127 - 15) << 23) | (man << 13);
    }
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}
// Round-to-nearest-even float -> half, the same rounding as numpy/torch.
inline uint16_t f32_to_f16(float f) {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint32_t sign = (x >> 16) & 0x8000u;
    const uint32_t ax = x & 0x7fffffffu;
    if (ax >= 0x7f800000u) return (uint16_t)(sign | 0x7c00u | (ax > 0x7f800000u ? 0x200u : 0));
    if (ax >= 0x477ff000u) return (uint16_t)(sign | 0x7c00u);  // overflow -> inf
    if (ax < 0x38800000u) {                                       // subnormal or zero
        if (ax < 0x33000000u) return (uint16_t)sign;
        const uint32_t e = ax >> 23;
        const uint32_t m = (ax & 0x7fffffu) | 0x800000u;
        const uint32_t shift = 126 - e;  // 14..24
        uint32_t r = m >> (shift);
        const uint32_t rem = m & ((1u << shift) - 1);
        const uint32_t half = 1u << (shift - 1);
        if (rem > half || (rem == half && (r & 1u))) r++;
        return (uint16_t)(sign | r);
    }
    uint32_t r = ((ax >> 13) - ((127 - 15) << 10));
    const uint32_t rem = ax & 0x1fffu;
    if (rem > 0x1000u || (rem == 0x1000u && (r & 1u))) r++;
    return (uint16_t)(sign | r);
}
inline float bf16_to_f32(uint16_t h) {
    const uint32_t bits = (uint32_t)h << 16;
    float f;
    std::memcpy(&f, &bits, 4);
    return f;
}
inline uint16_t f32_to_bf16(float f) {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    if ((x & 0x7fffffffu) > 0x7f800000u) return (uint16_t)((x >> 16) | 0x40u);  // quiet NaN
    const uint32_t lsb = (x >> 16) & 1u;
    return (uint16_t)((x + 0x7fffu + lsb) >> 16);
}

// Reference Q8_0 quantisation of one row (n multiple of 32): d = max|x|/127,
// q = round(x/d). The converter implements the same rule in numpy.
void quantize_row_q8_0_ref(const float* x, block_q8_0* y, int64_t n);
void dequantize_row_q8_0(const block_q8_0* x, float* y, int64_t n);

// ---------------------------------------------------------------- type traits
// One row per storage type: its name in files and messages, elements and bytes
// per block, and the dequantization of a row of n elements (n a multiple of
// block_size) to f32. An unknown type gets {"?", 1, 0, nullptr}.
struct type_traits {
    const char* name;
    int64_t     block_size;
    int64_t     block_bytes;
    void (*to_f32)(const void* row, float* y, int64_t n);
};
const type_traits& type_info(type t);

inline const char* type_name(type t) { return type_info(t).name; }
inline int64_t type_block_size(type t) { return type_info(t).block_size; }
inline int64_t type_block_bytes(type t) { return type_info(t).block_bytes; }
// Bytes of a row of n elements; n must be a multiple of the block size.
inline int64_t row_bytes(type t, int64_t n) { return n / type_block_size(t) * type_block_bytes(t); }
// y[0, n) = the f32 values of a row stored as t (row may be unaligned); no-op for an unknown type.
void dequantize_row(type t, const void* row, float* y, int64_t n);

// ---------------------------------------------------------------- weights
// A 2-D weight matrix as stored in a container, PyTorch layout [rows = out, cols = in],
// row-major, rows contiguous (row_bytes(type, cols) apart). Borrowed, never owned.
struct weight {
    type        typ  = TYPE_F32;
    int64_t     rows = 0;
    int64_t     cols = 0;
    const void* data = nullptr;
};

}  // namespace multiact
