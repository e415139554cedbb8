// schedule.cpp — cosine betas and posterior tables (docs/backbone.md §7.1–7.3).
#include "model/schedule.h"

#include <cmath>

#include "core/mathf.h"

namespace multiact {

namespace {
// abar(tau) = cos^2((tau + 0.008) / 1.008 * pi / 2), Python math in float64; cos correctly
// rounded (mathf::cos_cr), as glibc's is on these arguments, on every target.
double cosine_abar(double tau) {
    const double pi = 3.141592653589793;
    const double c = mathf::cos_cr((tau + 0.008) / 1.008 * pi / 2.0);
    return c * c;
}
}  // namespace

multiact_status schedule_cosine(int32_t steps, schedule* s, multiact_error* err) {
    if (steps < 1 || steps > 1000) return fail(err, MULTIACT_ERR_MODEL, "diffusion steps %d outside 1..1000", (int)steps);
    const size_t n = (size_t)steps;
    std::vector<double> base(n);
    for (size_t i = 0; i < n; i++) {
        const double t1 = (double)i / steps, t2 = (double)(i + 1) / steps;
        base[i] = std::fmin(1.0 - cosine_abar(t2) / cosine_abar(t1), 0.999);
    }
    // Base diffusion: alphas_cumprod from the clipped betas (np.cumprod order).
    std::vector<double> abar(n);
    double acc = 1.0;
    for (size_t i = 0; i < n; i++) {
        acc *= 1.0 - base[i];
        abar[i] = acc;
    }
    // SpacedDiffusion (respace.py): betas re-derived from alphas_cumprod, then every table rebuilt.
    s->steps = steps;
    s->betas.assign(n, 0.0);
    double last = 1.0;
    for (size_t i = 0; i < n; i++) {
        s->betas[i] = 1.0 - abar[i] / last;
        last = abar[i];
    }
    s->alphas_cumprod.assign(n, 0.0);
    s->alphas_cumprod_prev.assign(n, 0.0);
    s->posterior_variance.assign(n, 0.0);
    s->posterior_log_variance_clipped.assign(n, 0.0);
    s->coef1.assign(n, 0.0);
    s->coef2.assign(n, 0.0);
    acc = 1.0;
    for (size_t i = 0; i < n; i++) {
        acc *= 1.0 - s->betas[i];
        s->alphas_cumprod[i] = acc;
        s->alphas_cumprod_prev[i] = i == 0 ? 1.0 : s->alphas_cumprod[i - 1];
    }
    for (size_t i = 0; i < n; i++) {
        const double b = s->betas[i], a = 1.0 - b;
        const double ac = s->alphas_cumprod[i], ap = s->alphas_cumprod_prev[i];
        s->posterior_variance[i] = b * (1.0 - ap) / (1.0 - ac);
        s->coef1[i] = b * std::sqrt(ap) / (1.0 - ac);
        s->coef2[i] = (1.0 - ap) * std::sqrt(a) / (1.0 - ac);
    }
    // log of [var[1], var[1], var[2], ...]: the t = 0 entry (0) is replaced by var[1].
    for (size_t i = 0; i < n; i++) {
        const double v = i == 0 ? (n > 1 ? s->posterior_variance[1] : s->posterior_variance[0]) : s->posterior_variance[i];
        s->posterior_log_variance_clipped[i] = mathf::log_d(v);
    }
    return MULTIACT_OK;
}

step_coefs schedule_step(const schedule& s, int32_t t) {
    step_coefs c;
    c.coef1 = (float)s.coef1[(size_t)t];
    c.coef2 = (float)s.coef2[(size_t)t];
    // torch.exp(0.5 * log_variance) in float32, rounded once from double.
    c.sigma = (float)mathf::exp_d((double)(0.5f * (float)s.posterior_log_variance_clipped[(size_t)t]));
    return c;
}

}  // namespace multiact
