// fuzz_paramgate.cpp — feeds bytes as a ParamGate rules file (.mact,
// general.architecture "multiact_paramgate") to paramgate_parse, the reader
// behind multiact_paramgate_load: the container checks, then every paramgate.*
// key and the reference table. Rules that parse must validate, write back to
// bytes that parse to the same rules, and answer the two look-ups (t̂ by
// thresholds, nearest reference) in range. Seeds: generated rules (make_seeds)
// and models/paramgate*.mact.
#include <vector>

#include "fuzz_common.h"
#include "paramgate/paramgate.h"

namespace multiact_fuzz {
namespace paramgate_target {

bool same(const multiact::paramgate_rules& a, const multiact::paramgate_rules& b) {
    return a.model_hash == b.model_hash && a.token_mode == b.token_mode && a.keep_backbone == b.keep_backbone &&
           std::memcmp(&a.eta, &b.eta, sizeof a.eta) == 0 && a.iters == b.iters && a.layers == b.layers &&
           a.steps == b.steps && a.kappa.size() == b.kappa.size() &&
           (a.kappa.empty() || std::memcmp(a.kappa.data(), b.kappa.data(), a.kappa.size() * sizeof(float)) == 0) &&
           a.dim == b.dim && a.ref_prompts == b.ref_prompts && a.ref_layer == b.ref_layer && a.ref_emb == b.ref_emb;
}

void use(const multiact::paramgate_rules& g) {
    multiact_error err{};
    if (multiact::paramgate_validate(g, &err) != MULTIACT_OK) broken("paramgate_validate", err.message);
    std::vector<uint8_t> bytes;
    if (multiact::paramgate_serialize(g, &bytes, &err) != MULTIACT_OK) broken("paramgate_serialize", err.message);
    multiact::paramgate_rules back;
    if (multiact::paramgate_parse(bytes.data(), bytes.size(), &back, &err) != MULTIACT_OK) broken("re-parse", err.message);
    if (!same(g, back)) broken("paramgate round trip", "rules differ after write and read");
    const float errs[] = {-1.0f, 0.0f, 0.5f, 1.0f, 1e30f};
    for (float e : errs) {
        const int32_t t = multiact::paramgate_step(g, e);
        bool known = false;
        for (int32_t s : g.steps) known = known || s == t;
        if (!known) broken("paramgate_step", "returned a step not in T");
    }
    std::vector<float> cls((size_t)g.dim, 0.25f);
    float dist = -1.0f;
    const int32_t r = multiact::paramgate_nearest(g, cls.data(), &dist);
    if (r < -1 || r >= g.n_refs() || (g.n_refs() > 0 && r < 0) || !(dist >= 0.0f)) broken("paramgate_nearest", "out of range");
}

}  // namespace paramgate_target

int paramgate(const uint8_t* data, size_t size) {
    multiact::paramgate_rules g;
    multiact_error err{};
    const multiact_status st = multiact::paramgate_parse(data, size, &g, &err);
    if (st != MULTIACT_OK) {
        expect_error(st, err, "paramgate_parse");
        return 0;
    }
    paramgate_target::use(g);
    return 0;
}

}  // namespace multiact_fuzz

#ifndef MULTIACT_FUZZ_NO_MAIN
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return multiact_fuzz::paramgate(data, size); }
#endif
