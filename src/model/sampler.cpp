// sampler.cpp — p_sample / p_sample_loop of guided-diffusion (docs/backbone.md §7.5–7.6).
#include "model/sampler.h"

namespace multiact {

void posterior_step(const schedule& s, int32_t t, const float* x0, const float* x_t, const float* noise, int64_t n,
                    float* out) {
    const step_coefs c = schedule_step(s, t);
    // float32 arithmetic in PyTorch's order: (coef1 * x0 + coef2 * x_t) + sigma * noise.
    if (t > 0) {
        for (int64_t i = 0; i < n; i++) {
            const float mean = c.coef1 * x0[i] + c.coef2 * x_t[i];
            out[i] = mean + c.sigma * noise[i];
        }
    } else {
        for (int64_t i = 0; i < n; i++) out[i] = c.coef1 * x0[i] + c.coef2 * x_t[i];
    }
}

multiact_status sample_ddpm(const schedule& s, const sampler_fns& fns, int64_t n, float* x, float* x0, float* noise,
                      multiact_error* err) {
    if (!fns.denoise || !fns.noise || !x || !x0 || !noise || n < 1)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "sample_ddpm: missing model, noise source or buffers");
    if (fns.t_start >= s.steps || fns.t_start < -1 || (fns.t_start >= 0 && !fns.pre_step))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "sample_ddpm: start step %d outside -1..%d or without a hook to supply x_t",
                    (int)fns.t_start, (int)s.steps - 1);
    multiact_status st = fns.t_start < 0 ? fns.noise(fns.user, 0, x, err) : MULTIACT_OK;
    if (st != MULTIACT_OK) return st;
    for (int32_t k = 0; k < s.steps; k++) {
        const int32_t t = s.steps - 1 - k;
        if (fns.t_start >= 0 && t > fns.t_start) {  // draws are indexed by step: skipping them changes nothing after
            if (fns.progress && fns.progress(k + 1, s.steps, fns.progress_user) != 0)
                return fail(err, MULTIACT_ERR_CANCELLED, "cancelled by the progress callback after step %d of %d", (int)(k + 1),
                            (int)s.steps);
            continue;
        }
        if (fns.pre_step && (st = fns.pre_step(fns.user, t, x, err)) != MULTIACT_OK) return st;
        if ((st = fns.denoise(fns.user, t, x, x0, err)) != MULTIACT_OK) return st;
        // The reference draws noise every step, t = 0 included (unused there).
        if ((st = fns.noise(fns.user, 1 + k, noise, err)) != MULTIACT_OK) return st;
        posterior_step(s, t, x0, x, noise, n, x);
        if (fns.progress && fns.progress(k + 1, s.steps, fns.progress_user) != 0 && k + 1 < s.steps)
            return fail(err, MULTIACT_ERR_CANCELLED, "cancelled by the progress callback after step %d of %d", (int)(k + 1),
                        (int)s.steps);
    }
    return MULTIACT_OK;
}

}  // namespace multiact
