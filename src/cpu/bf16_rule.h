// bf16_rule.h — the bf16 dot's scalar rule (cpu/isa.h canonical arithmetic):
// the rounding of an f32 to bf16 and one accumulation step, in plain C++.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace multiact {

// VCVTNEPS2BF16 per element: denormals give +-0, NaN a quiet NaN, otherwise
// round to nearest even (a normal f32 never rounds to a bf16 denormal).
// Selects, not branches, so that loops of it vectorize.
inline uint16_t bf16_round(float v) {
    uint32_t u;
    std::memcpy(&u, &v, 4);
    const uint32_t rne = (u + 0x7fffu + ((u >> 16) & 1u)) >> 16;
    const uint32_t r = (u & 0x7fffffffu) > 0x7f800000u ? (u >> 16) | 0x40u : rne;
    return (uint16_t)((u & 0x7f800000u) == 0 ? (u >> 16) & 0x8000u : r);
}

inline float bf16_value(uint16_t h) {
    const uint32_t u = (uint32_t)h << 16;
    float f;
    std::memcpy(&f, &u, 4);
    return f;
}

// st(acc, a * b): the exact sum rounded to 24 bits with an unbounded exponent,
// flushed to +-0 below 2^-126; inputs below 2^-126 count as +-0. fma gives the
// same bits unless its result is a nonzero below 2^-125: then all of acc, a * b
// are below about 2^-100 and |a|, |b| < 2^26, so the same sum scaled by 2^64
// rounds as a normal number, and is exactly unscaled or flushed.
inline float bf16_flush(float v) { return std::fabs(v) < 0x1p-126f ? std::copysign(0.0f, v) : v; }
inline float bf16_step(float acc, float a, float b) {
    acc = bf16_flush(acc);
    a = bf16_flush(a);
    b = bf16_flush(b);
    const float t = std::fma(a, b, acc);
    const float at = std::fabs(t);
    if (at == 0.0f || !(at < 0x1p-125f)) return t;
    const float s = std::fma(a * 0x1p32f, b * 0x1p32f, acc * 0x1p64f);
    return std::fabs(s) < 0x1p-62f ? std::copysign(0.0f, s) : s * 0x1p-64f;
}

}  // namespace multiact
