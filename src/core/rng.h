// rng.h — the library's own random numbers: Philox4x32-10 (Salmon et al.,
// "Parallel Random Numbers: As Easy as 1, 2, 3", SC'11; Random123's
// philox4x32 with 10 rounds), a counter-based generator, so any value can be
// computed on its own: results never depend on thread count or batch shape.
//
// Gaussian transform (documented, stable across releases):
//   stream (seed, draw): key = {seed & 0xffffffff, seed >> 32};
//   block b = philox4x32_10(ctr = {b, draw, 0x4d41524e ("MARN"), 0}, key) -> 4 words w0..w3;
//   u(w) = (w + 0.5) / 2^32 in (0, 1), in double;
//   r = sqrt(-2 ln u(w0)), a = 2 pi u(w1):  z[4b] = r cos a, z[4b+1] = r sin a
//   (mathf::log_d and mathf::sincos_2pi_d, not libm);
//   likewise (w2, w3) -> z[4b+2], z[4b+3]; each rounded to float.
// The sampler uses draw 0 for x_T and draw 1 + k for the noise after loop step k.
#pragma once

#include "core/common.h"
#include "core/pool.h"

namespace multiact {

void philox4x32_10(const uint32_t ctr[4], const uint32_t key[2], uint32_t out[4]);

// out[i] = z_i of stream (seed, draw) for i in [first, first + n).
void rng_normal(uint64_t seed, uint32_t draw, int64_t first, int64_t n, float* out);
// Same for i in [0, n), split over the pool's threads (identical values).
void rng_normal_par(pool* p, uint64_t seed, uint32_t draw, int64_t n, float* out);

// One uniform 32-bit word of stream (seed, draw) at index i (word i % 4 of block i / 4,
// counter word 2 = 0x4d415255 "MARU"): for deterministic choices elsewhere.
uint32_t rng_u32(uint64_t seed, uint32_t draw, uint64_t i);

}  // namespace multiact
