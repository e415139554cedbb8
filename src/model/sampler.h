// sampler.h — the DDPM loop of MDM (docs/backbone.md §6–7), kept apart from the model:
//   x = noise draw 0 (x_T)
//   for k = 0 .. steps-1, t = steps-1-k:
//       pre_step(t, x)                may edit x_t in place (MultiAct guidance)
//       x0 = denoise(t, x)            the x̂0 parameterization (CFG model)
//       x  = coef1[t] x0 + coef2[t] x + (t > 0 ? sigma_t * noise draw 1+k : 0)
//       progress(k + 1, steps)        once per step, after it; non-zero before
//                                     the last step: MULTIACT_ERR_CANCELLED
// with fixed small, clipped posterior variance, no clamp of x0, no noise at t = 0.
// t_start >= 0 resumes a trajectory: no x_T draw, the steps t > t_start are not
// run (only reported to progress), and pre_step(t_start, x) must supply x_t.
// Nothing here allocates: every buffer is the caller's.
#pragma once

#include "core/common.h"
#include "model/schedule.h"

namespace multiact {

struct sampler_fns {
    // x0[n] = model prediction of x_0 at timestep t from x_t[n].
    multiact_status (*denoise)(void* user, int32_t t, const float* x_t, float* x0, multiact_error* err) = nullptr;
    // Writes draw `draw` (0 = x_T, 1 + k = noise after loop step k) of n values.
    multiact_status (*noise)(void* user, int32_t draw, float* out, multiact_error* err) = nullptr;
    // Optional, before the model evaluation of every step; may modify x_t.
    multiact_status (*pre_step)(void* user, int32_t t, float* x_t, multiact_error* err) = nullptr;
    void* user = nullptr;
    multiact_progress_fn progress = nullptr;
    void* progress_user = nullptr;
    int32_t t_start = -1;  // -1: the whole loop from x_T; else the first step run (needs pre_step)
};

// x_{t-1} from x̂0 and x_t (posterior mean + sigma_t * noise; noise ignored at t = 0).
// In place is allowed (out == x_t).
void posterior_step(const schedule& s, int32_t t, const float* x0, const float* x_t, const float* noise, int64_t n,
                    float* out);

// Runs the whole loop; on return x[n] holds the final sample x_0. x0 and noise
// are caller buffers of n floats each.
multiact_status sample_ddpm(const schedule& s, const sampler_fns& fns, int64_t n, float* x, float* x0, float* noise,
                      multiact_error* err);

}  // namespace multiact
