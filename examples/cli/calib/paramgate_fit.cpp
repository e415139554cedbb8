// paramgate_fit.cpp — ERM thresholds, the ParamGate tables from D, k-fold
// cross-validation of the predictors, and 1-D two-means for the pruning.
#include "paramgate_fit.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <tuple>

namespace cli {

multiact_paramgate_rules gate_fit::view(std::vector<const char*>* prompts) const {
    prompts->clear();
    for (const auto& p : ref_prompts) prompts->push_back(p.c_str());
    multiact_paramgate_rules r{};
    r.model_hash = model_hash;
    r.token_mode = token_mode;
    r.keep_backbone = keep_backbone ? 1 : 0;
    r.eta = eta;
    r.iters = iters;
    r.n_layers = (int32_t)layers.size();
    r.layers = layers.data();
    r.n_steps = (int32_t)steps.size();
    r.steps = steps.data();
    r.kappa = kappa.data();
    r.dim = dim;
    r.n_refs = n_refs();
    r.ref_prompts = prompts->data();
    r.ref_layers = ref_layer.data();
    r.ref_emb = ref_emb.data();
    r.step_rule = step_rule;
    return r;
}

namespace {

// A gate of the library built from g (its checks, its nearest-neighbour and threshold rules).
multiact_paramgate* make_gate(const gate_fit& g, multiact_error* err) {
    std::vector<const char*> prompts;
    const multiact_paramgate_rules r = g.view(&prompts);
    return multiact_paramgate_create(&r, err);
}

}  // namespace

multiact_status fit_thresholds(const float* x, const int32_t* label, int32_t n, int32_t K, std::vector<float>* kappa,
                         int32_t* n_wrong, multiact_error* err) {
    if (n < 1 || !x || !label) return fail(err, MULTIACT_ERR_INVALID_ARG, "thresholds: no samples to fit");
    if (K < 1 || K > 64) return fail(err, MULTIACT_ERR_INVALID_ARG, "thresholds: %d classes (need 1..64)", (int)K);
    for (int32_t i = 0; i < n; i++) {
        if (!std::isfinite(x[i])) return fail(err, MULTIACT_ERR_INVALID_ARG, "thresholds: sample %d is not finite", (int)i);
        if (label[i] < 0 || label[i] >= K)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "thresholds: sample %d has label %d outside 0..%d", (int)i,
                        (int)label[i], (int)K - 1);
    }
    std::vector<int32_t> ord((size_t)n);
    for (int32_t i = 0; i < n; i++) ord[(size_t)i] = i;
    std::stable_sort(ord.begin(), ord.end(), [&](int32_t a, int32_t b) { return x[a] < x[b]; });
    std::vector<float> xs((size_t)n);
    for (int32_t i = 0; i < n; i++) xs[(size_t)i] = x[ord[(size_t)i]];
    // Allowed cut positions p (class boundary before sorted sample p).
    std::vector<int32_t> P{0};
    for (int32_t i = 1; i < n; i++)
        if (xs[(size_t)i - 1] < xs[(size_t)i]) P.push_back(i);
    P.push_back(n);
    const size_t np = P.size();
    // cum[k][j]: samples of class k among the first P[j] sorted ones.
    std::vector<std::vector<int32_t>> cum((size_t)K, std::vector<int32_t>(np, 0));
    for (int32_t k = 0; k < K; k++) {
        int32_t c = 0, at = 0;
        for (size_t j = 0; j < np; j++) {
            for (; at < P[j]; at++) c += label[ord[(size_t)at]] == k;
            cum[(size_t)k][j] = c;
        }
    }
    kappa->clear();
    if (K == 1) {
        if (n_wrong) *n_wrong = 0;
        return MULTIACT_OK;
    }
    // f[k][j]: most correct samples with classes 0..k covering [0, P[j]); back[k][j] the cut before class k.
    std::vector<std::vector<int32_t>> f((size_t)K - 1, std::vector<int32_t>(np)), back((size_t)K - 1, std::vector<int32_t>(np, 0));
    for (size_t j = 0; j < np; j++) f[0][j] = cum[0][j];
    for (int32_t k = 1; k <= K - 2; k++) {
        int32_t best = 0, arg = -1;
        for (size_t j = 0; j < np; j++) {
            const int32_t v = f[(size_t)k - 1][j] - cum[(size_t)k][j];
            if (arg < 0 || v > best) best = v, arg = (int32_t)j;  // strict: the lowest cut on ties
            f[(size_t)k][j] = best + cum[(size_t)k][j];
            back[(size_t)k][j] = arg;
        }
    }
    int32_t best = -1, arg = 0;
    for (size_t j = 0; j < np; j++) {
        const int32_t v = f[(size_t)K - 2][j] + cum[(size_t)K - 1][np - 1] - cum[(size_t)K - 1][j];
        if (v > best) best = v, arg = (int32_t)j;
    }
    std::vector<int32_t> cut((size_t)K - 1);
    for (int32_t k = K - 2; k >= 0; k--) {
        cut[(size_t)k] = arg;
        arg = back[(size_t)k][(size_t)arg];
    }
    for (int32_t k = 0; k < K - 1; k++) {
        const int32_t p = P[(size_t)cut[(size_t)k]];
        float t;
        if (p == 0) {
            t = std::nextafter(xs[0], -INFINITY);
        } else if (p == n) {
            t = xs[(size_t)n - 1];
        } else {
            const float a = xs[(size_t)p - 1], b = xs[(size_t)p];
            t = (float)(0.5 * ((double)a + (double)b));
            if (!(t < b) || !std::isfinite(t)) t = a;
        }
        kappa->push_back(t);
    }
    if (n_wrong) *n_wrong = n - best;
    return MULTIACT_OK;
}

float theta_result::mean() const {
    double s = 0;
    for (float e : err) s += e;
    return err.empty() ? INFINITY : (float)(s / (double)err.size());
}

float calib_prompt::backbone_mean() const {
    double s = 0;
    for (float e : backbone) s += e;
    return backbone.empty() ? INFINITY : (float)(s / (double)backbone.size());
}

int32_t calib_prompt::best() const {
    int32_t b = -1;
    float be = 0;
    for (size_t i = 0; i < thetas.size(); i++) {
        const float e = thetas[i].mean();
        if (b < 0 || e < be) b = (int32_t)i, be = e;
    }
    return b;
}

namespace {

int32_t index_of(const std::vector<int32_t>& v, int32_t x) {
    for (size_t i = 0; i < v.size(); i++)
        if (v[i] == x) return (int32_t)i;
    return -1;
}

const theta_result* find_theta(const calib_prompt& y, int32_t cand, int32_t layer, int32_t tstop) {
    for (const auto& t : y.thetas)
        if (t.cand == cand && t.layer == layer && t.tstop == tstop) return &t;
    return nullptr;
}

int32_t n_cands(const calib_prompt& y) {
    int32_t m = 0;
    for (const auto& t : y.thetas) m = std::max(m, t.cand + 1);
    return m;
}

// (cand, layer, tstop) with the lowest mean err over the prompts `use` that have it (all must).
std::tuple<int32_t, int32_t, int32_t> fixed_best(const std::vector<calib_prompt>& Y, const std::vector<int32_t>& use) {
    std::map<std::tuple<int32_t, int32_t, int32_t>, std::pair<double, int32_t>> acc;
    for (int32_t i : use)
        for (const auto& t : Y[(size_t)i].thetas) {
            auto& a = acc[std::make_tuple(t.cand, t.layer, t.tstop)];
            a.first += t.mean();
            a.second++;
        }
    std::tuple<int32_t, int32_t, int32_t> best{0, 0, 0};
    double be = INFINITY;
    for (const auto& kv : acc) {
        if (kv.second.second != (int32_t)use.size()) continue;
        const double m = kv.second.first / kv.second.second;
        if (m < be) be = m, best = kv.first;
    }
    return best;
}

}  // namespace

multiact_status fit_paramgate(const std::vector<calib_prompt>& Y, const std::vector<int32_t>& use_in,
                        const std::vector<int32_t>& layers, const std::vector<int32_t>& steps, gate_fit* out,
                        multiact_error* err) {
    std::vector<int32_t> use = use_in;
    if (use.empty())
        for (size_t i = 0; i < Y.size(); i++) use.push_back((int32_t)i);
    if (use.empty()) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate fit: no prompts");
    gate_fit g;
    g.layers = layers;
    g.steps = steps;
    g.dim = (int32_t)Y[(size_t)use[0]].cls.size();
    std::vector<float> x;
    std::vector<int32_t> lab;
    for (int32_t i : use) {
        if (i < 0 || (size_t)i >= Y.size()) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate fit: prompt %d unknown", (int)i);
        const calib_prompt& y = Y[(size_t)i];
        const int32_t b = y.best();
        if (b < 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate fit: prompt %d has no guided results", (int)i);
        if ((int32_t)y.cls.size() != g.dim)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate fit: prompt %d has a [CLS] of width %zu, not %d", (int)i,
                        y.cls.size(), (int)g.dim);
        const theta_result& t = y.thetas[(size_t)b];
        const int32_t k = index_of(steps, t.tstop);
        if (k < 0 || index_of(layers, t.layer) < 0)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate fit: prompt %d's best θ (layer %d, step %d) is outside S × T",
                        (int)i, (int)t.layer, (int)t.tstop);
        g.ref_prompts.push_back(y.prompt);
        g.ref_layer.push_back(t.layer);
        g.ref_emb.insert(g.ref_emb.end(), y.cls.begin(), y.cls.end());
        x.push_back(y.backbone_mean());
        lab.push_back(k);
    }
    multiact_status st = fit_thresholds(x.data(), lab.data(), (int32_t)x.size(), (int32_t)steps.size(), &g.kappa, nullptr, err);
    if (st != MULTIACT_OK) return st;
    multiact_paramgate* check = make_gate(g, err);
    if (!check) return err ? err->status : MULTIACT_ERR_INVALID_ARG;
    multiact_paramgate_free(check);
    *out = std::move(g);
    return MULTIACT_OK;
}

multiact_status cross_validate(const std::vector<calib_prompt>& Y, const std::vector<int32_t>& layers,
                         const std::vector<int32_t>& steps, int32_t folds, ablation* out, multiact_error* err) {
    const int32_t n = (int32_t)Y.size();
    if (n < 2 || folds < 2 || folds > n)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "cross-validation: %d folds over %d prompts (need 2 <= folds <= prompts)",
                    (int)folds, (int)n);
    ablation a;
    a.n_prompts = n;
    a.folds = folds;
    for (int32_t f = 0; f < folds; f++) {
        std::vector<int32_t> train, test;
        for (int32_t i = 0; i < n; i++) (i % folds == f ? test : train).push_back(i);
        gate_fit g;
        multiact_status st = fit_paramgate(Y, train, layers, steps, &g, err);
        if (st != MULTIACT_OK) return st;
        std::unique_ptr<multiact_paramgate, void (*)(multiact_paramgate*)> gate(make_gate(g, err), multiact_paramgate_free);
        if (!gate) return err ? err->status : MULTIACT_ERR_INVALID_ARG;
        const auto fx = fixed_best(Y, train);
        for (int32_t i : test) {
            const calib_prompt& y = Y[(size_t)i];
            const int32_t nc = n_cands(y);
            if (nc < 1 || (int32_t)y.cls.size() != g.dim)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "cross-validation: prompt %d has no candidates or a bad [CLS]", (int)i);
            const theta_result& bt = y.thetas[(size_t)y.best()];
            int32_t layer = -1;
            multiact_paramgate_nearest(gate.get(), y.cls.data(), &layer, nullptr);
            const int32_t tstop = multiact_paramgate_step(gate.get(), y.backbone_mean());
            a.acc_layer += layer == bt.layer;
            a.acc_step += tstop == bt.tstop;
            const int32_t fc = std::get<0>(fx) % nc;  // a prompt with fewer candidates wraps around
            const theta_result* t_fixed = find_theta(y, fc, std::get<1>(fx), std::get<2>(fx));
            const theta_result* t_layer = find_theta(y, fc, layer, std::get<2>(fx));
            const theta_result* t_step = find_theta(y, fc, layer, tstop);
            if (!t_fixed || !t_layer || !t_step)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "cross-validation: prompt %d lacks a θ of the grid", (int)i);
            a.backbone += y.backbone_mean();
            a.fixed += t_fixed->mean();
            a.gate_layer += t_layer->mean();
            a.gate_step += t_step->mean();
            a.oracle += bt.mean();
            double tok = 0;
            std::vector<float> best_seed;
            for (int32_t c = 0; c < nc; c++) {
                const theta_result* t = find_theta(y, c, layer, tstop);
                if (!t) return fail(err, MULTIACT_ERR_INVALID_ARG, "cross-validation: prompt %d lacks candidate %d", (int)i, (int)c);
                tok += t->mean();
                if (best_seed.empty()) best_seed = t->err;
                if (t->err.size() != best_seed.size())
                    return fail(err, MULTIACT_ERR_INVALID_ARG, "cross-validation: prompt %d has unequal seed counts", (int)i);
                for (size_t s = 0; s < best_seed.size(); s++) best_seed[s] = std::min(best_seed[s], t->err[s]);
            }
            a.gate_token += tok / nc;
            double ts = 0;
            for (float e : best_seed) ts += e;
            a.tts += best_seed.empty() ? 0.0 : ts / (double)best_seed.size();
        }
    }
    for (double* v : {&a.acc_layer, &a.acc_step, &a.backbone, &a.fixed, &a.gate_layer, &a.gate_step, &a.gate_token,
                      &a.tts, &a.oracle})
        *v /= n;
    std::vector<int32_t> all;
    for (int32_t i = 0; i < n; i++) all.push_back(i);
    const auto fx = fixed_best(Y, all);
    a.fixed_cand = std::get<0>(fx);
    a.fixed_layer = std::get<1>(fx);
    a.fixed_tstop = std::get<2>(fx);
    *out = a;
    return MULTIACT_OK;
}

void kmeans2(const std::vector<float>& v, std::vector<int32_t>* cluster, float* c_near, float* c_far) {
    cluster->assign(v.size(), 0);
    if (v.empty()) {
        *c_near = *c_far = 0;
        return;
    }
    double lo = *std::min_element(v.begin(), v.end()), hi = *std::max_element(v.begin(), v.end());
    for (int it = 0; it < 200; it++) {
        double s[2] = {0, 0};
        int64_t c[2] = {0, 0};
        bool changed = false;
        for (size_t i = 0; i < v.size(); i++) {
            const int32_t k = std::fabs(v[i] - hi) < std::fabs(v[i] - lo) ? 1 : 0;  // ties go to "near"
            changed = changed || (*cluster)[i] != k;
            (*cluster)[i] = k;
            s[k] += v[i];
            c[k]++;
        }
        if (c[0]) lo = s[0] / (double)c[0];
        if (c[1]) hi = s[1] / (double)c[1];
        if (!changed && it > 0) break;
    }
    *c_near = (float)lo;
    *c_far = (float)hi;
}

}  // namespace cli
