// schedule.h — the Gaussian-diffusion tables of MDM's sampler (docs/backbone.md §7):
// cosine betas, re-derived as SpacedDiffusion does, and the float64 posterior
// coefficients. The sampler casts each entry to float32 at use (docs/backbone.md §7.5).
#pragma once

#include <vector>

#include "core/common.h"

namespace multiact {

struct schedule {
    int32_t steps = 0;
    // Each of length `steps`, indexed by t = 0..steps-1, float64 as in guided-diffusion.
    std::vector<double> betas, alphas_cumprod, alphas_cumprod_prev;
    std::vector<double> posterior_variance, posterior_log_variance_clipped;
    std::vector<double> coef1, coef2;  // posterior mean = coef1 * x0 + coef2 * x_t
};

// The "cosine" schedule of Nichol & Dhariwal for `steps` steps (1..1000),
// with beta clipped at 0.999, followed by the respacing re-derivation
// beta'_i = 1 - abar_i / abar_{i-1} (all steps kept, docs/backbone.md §7.2).
multiact_status schedule_cosine(int32_t steps, schedule* s, multiact_error* err);

// Per-step float32 values the sampler uses (cast from the float64 tables, and
// sigma = exp(0.5 * (float)log_var) in float32 as PyTorch computes it).
struct step_coefs {
    float coef1, coef2, sigma;
};
step_coefs schedule_step(const schedule& s, int32_t t);

}  // namespace multiact
