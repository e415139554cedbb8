// paramgate_fit.h — fitting the ParamGate rules from the calibration dataset D
// (docs/method.md §5, paper §4.4) and the cross-validated ablation rows.
#pragma once

#include <string>
#include <vector>

#include "../tool_util.h"

namespace cli {

// The ParamGate rules as fitted here: what multiact_paramgate_rules describes,
// with owned storage.
struct gate_fit {
    uint64_t model_hash = 0;
    multiact_token_mode token_mode = MULTIACT_TOKEN_MODE_ACTION_DETAIL;
    bool     keep_backbone = false;
    float    eta = 0.02f;
    int32_t  iters = 18;
    multiact_step_rule step_rule = MULTIACT_STEP_RAW;  // φ's update rule
    std::vector<int32_t> layers;            // S
    std::vector<int32_t> steps;             // T, t0 > t1 > …
    std::vector<float>   kappa;             // |T| - 1 thresholds
    int32_t  dim = 0;                       // [CLS] width
    std::vector<std::string> ref_prompts;
    std::vector<int32_t> ref_layer;         // ℓ̄ of each reference
    std::vector<float>   ref_emb;           // [n_refs][dim]

    int32_t n_refs() const { return (int32_t)ref_prompts.size(); }
    // The public description of these rules; it points into this object and
    // into *prompts (which holds the C strings).
    multiact_paramgate_rules view(std::vector<const char*>* prompts) const;
};

// Empirical-risk minimisation over 1-D ordered classifiers: samples (x[i],
// label[i]) with labels 0..K-1 ordered along x; finds thresholds κ0 <= … <=
// κ(K-2) (predict class k when κ(k-1) < x <= κ(k)) that misclassify the fewest
// samples, from cumulative label counts over the sorted x (dynamic programming,
// O(K·n) after the sort). Cuts fall only between distinct x values, so tied x
// always get the same class. Among equally good cut sets the lowest last cut
// wins, then the lowest cut before it, and so on. A cut between sorted values
// a < b is κ = (a + b) / 2; a cut below every sample is the next float below the
// smallest x, a cut above every sample the largest x.
multiact_status fit_thresholds(const float* x, const int32_t* label, int32_t n, int32_t K, std::vector<float>* kappa,
                         int32_t* n_wrong, multiact_error* err);

// One guided configuration of one prompt in D, with its per-seed errors.
struct theta_result {
    int32_t cand = 0;        // rank of the token in the prompt's action-detail candidates
    int32_t token = 0;       // WordPiece index m
    int32_t layer = 0;       // ℓ
    int32_t tstop = 0;       // t̂
    std::vector<float> err;  // dual err per seed (same seeds as the backbone)
    float mean() const;
};

struct calib_prompt {
    std::string prompt;
    std::vector<float> cls;            // [CLS] embedding
    std::vector<float> backbone;       // backbone dual err per seed
    std::vector<theta_result> thetas;  // Θ(y)
    float backbone_mean() const;
    // θ̄(y): index of the lowest mean err (first in list order on ties), -1 when empty.
    int32_t best() const;
};

// Rules from the prompts `use` of Y (all when empty): the reference table with
// ℓ̄ and the thresholds on (backbone err, index of t̄ in steps), checked as the
// library checks a blob. φ, the token mode and the model hash are left for the caller.
multiact_status fit_paramgate(const std::vector<calib_prompt>& Y, const std::vector<int32_t>& use,
                        const std::vector<int32_t>& layers, const std::vector<int32_t>& steps, gate_fit* out,
                        multiact_error* err);

// The rows of the paper's ablation table, mean dual err over held-out prompts
// (k-fold over prompts, prompt i in fold i % k).
struct ablation {
    int32_t n_prompts = 0, folds = 0;
    double acc_layer = 0, acc_step = 0;  // fraction with ℓ = ℓ̄(y), t̂ = t̄(y)
    double backbone = 0;
    double fixed = 0;        // one (candidate rank, ℓ, t̂) for every prompt, best on the training folds
    double gate_layer = 0;   // + ℓ by nearest neighbour
    double gate_step = 0;    // + t̂ by thresholds
    double gate_token = 0;   // + token by action-detail (expected over the candidates)
    double tts = 0;          // + test-time scaling (per seed the lowest-err candidate)
    double oracle = 0;       // θ̄(y)
    int32_t fixed_cand = 0, fixed_layer = 0, fixed_tstop = 0;  // fixed θ fitted on all prompts
};

multiact_status cross_validate(const std::vector<calib_prompt>& Y, const std::vector<int32_t>& layers,
                         const std::vector<int32_t>& steps, int32_t folds, ablation* out, multiact_error* err);

// k-means with k = 2 on 1-D values (the distance of (prefix, suffix) to the
// origin): deterministic start at the min and max, Lloyd iterations to a fixed
// point. cluster[i] = 0 for the cluster with the lower centre ("near").
void kmeans2(const std::vector<float>& v, std::vector<int32_t>* cluster, float* c_near, float* c_far);

}  // namespace cli
