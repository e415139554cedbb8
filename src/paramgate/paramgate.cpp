// paramgate.cpp — the ParamGate rules as a .mact file (keys in paramgate.h):
// writer, validating reader, and the two table look-ups (t̂ by thresholds, ℓ
// by nearest [CLS] neighbour).
#include "core/util.h"
#include "paramgate/paramgate.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "io/mact.h"
#include "io/mact_write.h"
#include "io/npy.h"

namespace multiact {

namespace {

// Every paramgate.* key a version-1 rules file has; version 2 adds the optional
// STEP_RULE; any other paramgate.* key is refused.
constexpr char STEP_RULE[] = "paramgate.step_rule";
const char* const KEYS[] = {"paramgate.version",  "paramgate.model_hash", "paramgate.token_mode", "paramgate.keep_backbone",
                            "paramgate.eta",      "paramgate.iters",      "paramgate.layers",     "paramgate.steps",
                            "paramgate.kappa",    "paramgate.dim",        "paramgate.ref_layers", "paramgate.ref_prompts"};
constexpr char EMB[] = "paramgate.ref_emb";

// The rules a validated container holds; every key is checked for presence, type and range.
multiact_status rules_from(const mact_file& f, paramgate_rules* out, multiact_error* err) {
    std::string arch;
    const mact_kv* ak = f.find_kv("general.architecture");
    if (!ak || ak->typ != KV_STR)
        return fail(err, MULTIACT_ERR_MODEL, "not a ParamGate rules file: no general.architecture string (expected \"%s\")",
                    PARAMGATE_ARCH);
    f.get_str("general.architecture", &arch, nullptr);
    if (arch != PARAMGATE_ARCH)
        return fail(err, MULTIACT_ERR_MODEL,
                    "not a ParamGate rules file: general.architecture is \"%s\", expected \"%s\"%s", arch.c_str(),
                    PARAMGATE_ARCH, arch == "mdm_trans_dec" ? " (this is a model: pass it as the model)" : "");
    for (const mact_kv& kv : f.metadata()) {
        if (kv.key.compare(0, 10, "paramgate.") != 0) continue;
        bool known = false;
        for (const char* k : KEYS) known = known || kv.key == k;
        known = known || kv.key == STEP_RULE;
        if (!known) return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: unknown key '%s'", kv.key.c_str());
    }
    uint32_t version = 0, iters = 0, dim = 0;
    multiact_status st = f.get_u32("paramgate.version", &version, err);
    if (st != MULTIACT_OK) return st;
    if (version < 1 || version > PARAMGATE_VERSION)
        return fail(err, MULTIACT_ERR_VERSION, "paramgate rules version %u; this build reads versions 1..%u", version,
                    PARAMGATE_VERSION);
    paramgate_rules g;
    if (f.find_kv(STEP_RULE)) {  // absent: the raw rule (every version-1 file)
        if (version < 2)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: '%s' in a version-1 file (it needs version 2)", STEP_RULE);
        if ((st = f.get_u32(STEP_RULE, &g.step_rule, err)) != MULTIACT_OK) return st;
    }
    if ((st = f.get_u64("paramgate.model_hash", &g.model_hash, err)) != MULTIACT_OK ||
        (st = f.get_u32("paramgate.token_mode", &g.token_mode, err)) != MULTIACT_OK ||
        (st = f.get_bool("paramgate.keep_backbone", &g.keep_backbone, err)) != MULTIACT_OK ||
        (st = f.get_f32("paramgate.eta", &g.eta, err)) != MULTIACT_OK ||
        (st = f.get_u32("paramgate.iters", &iters, err)) != MULTIACT_OK ||
        (st = f.get_i32_array("paramgate.layers", &g.layers, err)) != MULTIACT_OK ||
        (st = f.get_i32_array("paramgate.steps", &g.steps, err)) != MULTIACT_OK ||
        (st = f.get_u32("paramgate.dim", &dim, err)) != MULTIACT_OK ||
        (st = f.get_i32_array("paramgate.ref_layers", &g.ref_layer, err)) != MULTIACT_OK ||
        (st = f.get_str_array("paramgate.ref_prompts", &g.ref_prompts, err)) != MULTIACT_OK)
        return st;
    if (iters > 10000) return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: r = %u iterations out of range", iters);
    g.iters = (int32_t)iters;
    const mact_kv* kk = f.find_kv("paramgate.kappa");
    if (!kk || kk->typ != KV_ARR || kk->elem != KV_F32)
        return fail(err, MULTIACT_ERR_MODEL, "paramgate rules: 'paramgate.kappa' %s", kk ? "is not an array of f32" : "is missing");
    g.kappa.resize((size_t)kk->count);  // bounded by the table bytes
    if (kk->count) std::memcpy(g.kappa.data(), kk->value, (size_t)kk->count * 4);
    if (dim < 1 || dim > 4096) return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: embedding width %u outside 1..4096", dim);
    g.dim = (int32_t)dim;
    const size_t n = g.ref_prompts.size();
    if (n > 65536) return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: %zu references (at most 65536)", n);
    if (g.ref_layer.size() != n)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: %zu reference prompts but %zu reference layers", n,
                    g.ref_layer.size());
    for (const mact_tensor& t : f.tensors())
        if (t.name != EMB || !n)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate rules: unexpected tensor '%s'", t.name.c_str());
    if (n) {
        const mact_tensor* t = nullptr;
        if ((st = f.expect(EMB, {(int64_t)n, (int64_t)dim}, 1u << TYPE_F16, &t, err)) != MULTIACT_OK) return st;
        const uint8_t* q = static_cast<const uint8_t*>(t->data);
        g.ref_emb.resize(n * dim);
        for (size_t i = 0; i < g.ref_emb.size(); i++) g.ref_emb[i] = (uint16_t)(q[2 * i] | q[2 * i + 1] << 8);
    }
    if ((st = paramgate_validate(g, err)) != MULTIACT_OK) return st;
    *out = std::move(g);
    return MULTIACT_OK;
}

}  // namespace

void paramgate_rules::add_reference(const std::string& prompt, int32_t best_layer, const float* emb) {
    ref_prompts.push_back(prompt);
    ref_layer.push_back(best_layer);
    for (int32_t i = 0; i < dim; i++) ref_emb.push_back(f32_to_f16(emb[i]));
}

void paramgate_rules::reference(int32_t r, float* out) const {
    const uint16_t* q = ref_emb.data() + (size_t)r * dim;
    for (int32_t i = 0; i < dim; i++) out[i] = f16_to_f32(q[i]);
}

multiact_status paramgate_validate(const paramgate_rules& g, multiact_error* err) {
    if (g.token_mode > 1) return fail(err, MULTIACT_ERR_FORMAT, "paramgate: token mode %u unknown", g.token_mode);
    if (!std::isfinite(g.eta) || g.eta < 0 || g.iters < 0 || g.iters > 10000)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: φ = (η %g, r %d) out of range", (double)g.eta, (int)g.iters);
    if (g.step_rule > 1)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: step_rule %u unknown (0 = raw, 1 = normalized)", g.step_rule);
    if (g.layers.empty() || g.layers.size() > 64)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: %zu candidate layers (need 1..64)", g.layers.size());
    for (size_t i = 0; i < g.layers.size(); i++) {
        if (g.layers[i] < 0 || g.layers[i] > 63)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: layer %d outside 0..63", (int)g.layers[i]);
        for (size_t j = 0; j < i; j++)
            if (g.layers[j] == g.layers[i])
                return fail(err, MULTIACT_ERR_FORMAT, "paramgate: layer %d listed twice", (int)g.layers[i]);
    }
    if (g.steps.empty() || g.steps.size() > 64)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: %zu candidate steps (need 1..64)", g.steps.size());
    for (size_t i = 0; i < g.steps.size(); i++) {
        if (g.steps[i] < -1 || g.steps[i] > 999)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: step %d outside -1..999", (int)g.steps[i]);
        if (i > 0 && g.steps[i] >= g.steps[i - 1])
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: steps must decrease (t0 > t1 > …), got %d then %d",
                        (int)g.steps[i - 1], (int)g.steps[i]);
    }
    if (g.kappa.size() + 1 != g.steps.size())
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: %zu thresholds for %zu steps (need steps - 1)", g.kappa.size(),
                    g.steps.size());
    for (size_t i = 0; i < g.kappa.size(); i++) {
        if (!std::isfinite(g.kappa[i])) return fail(err, MULTIACT_ERR_FORMAT, "paramgate: threshold κ%zu is not finite", i);
        if (i > 0 && g.kappa[i] < g.kappa[i - 1])
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: thresholds decrease (κ%zu = %g < κ%zu = %g)", i,
                        (double)g.kappa[i], i - 1, (double)g.kappa[i - 1]);
    }
    if (g.dim < 1 || g.dim > 4096) return fail(err, MULTIACT_ERR_FORMAT, "paramgate: embedding width %d outside 1..4096", (int)g.dim);
    const size_t n = g.ref_prompts.size();
    if (n > 65536) return fail(err, MULTIACT_ERR_FORMAT, "paramgate: %zu references (at most 65536)", n);
    if (g.ref_layer.size() != n || g.ref_emb.size() != n * (size_t)g.dim)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference arrays disagree in length");
    for (size_t r = 0; r < n; r++) {
        bool known = false;
        for (int32_t l : g.layers) known = known || l == g.ref_layer[r];
        if (!known)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference %zu has layer %d, not one of the candidate layers", r,
                        (int)g.ref_layer[r]);
        if (g.ref_prompts[r].size() > 4096)
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference %zu prompt longer than 4096 bytes", r);
        if (!utf8_valid(g.ref_prompts[r].data(), g.ref_prompts[r].size()) ||
            std::memchr(g.ref_prompts[r].data(), 0, g.ref_prompts[r].size()))
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference %zu prompt is not UTF-8 without NUL", r);
        for (int32_t i = 0; i < g.dim; i++)
            if ((g.ref_emb[r * (size_t)g.dim + (size_t)i] & 0x7c00u) == 0x7c00u)
                return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference %zu embedding has a non-finite value", r);
    }
    return MULTIACT_OK;
}

multiact_status paramgate_serialize(const paramgate_rules& g, std::vector<uint8_t>* out, multiact_error* err) {
    multiact_status st = paramgate_validate(g, err);
    if (st != MULTIACT_OK) return st;
    mact_writer w;
    w.add_str("general.architecture", PARAMGATE_ARCH);
    // The lowest version that holds the rules: raw rules give the bytes of a version-1 file.
    w.add_u32("paramgate.version", g.step_rule != 0 ? 2u : 1u);
    w.add_u64("paramgate.model_hash", g.model_hash);
    w.add_u32("paramgate.token_mode", g.token_mode);
    w.add_bool("paramgate.keep_backbone", g.keep_backbone);
    w.add_f32("paramgate.eta", g.eta);
    w.add_u32("paramgate.iters", (uint32_t)g.iters);
    w.add_i32_array("paramgate.layers", g.layers);
    w.add_i32_array("paramgate.steps", g.steps);
    w.add_f32_array("paramgate.kappa", g.kappa);
    w.add_u32("paramgate.dim", (uint32_t)g.dim);
    w.add_i32_array("paramgate.ref_layers", g.ref_layer);
    w.add_str_array("paramgate.ref_prompts", g.ref_prompts);
    if (g.step_rule != 0) w.add_u32(STEP_RULE, g.step_rule);
    std::vector<uint8_t> emb;
    emb.reserve(g.ref_emb.size() * 2);
    for (uint16_t h : g.ref_emb) emb.push_back((uint8_t)(h & 0xff)), emb.push_back((uint8_t)(h >> 8));
    if (g.n_refs() > 0) w.add_tensor(EMB, TYPE_F16, {(int64_t)g.n_refs(), (int64_t)g.dim}, emb.data(), emb.size());
    return w.serialize(out, err);
}

multiact_status paramgate_parse(const void* data, size_t size, paramgate_rules* out, multiact_error* err) {
    if (!data || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate_parse: null data or output");
    if (size >= 4 && std::memcmp(data, "MAPG", 4) == 0)
        return fail(err, MULTIACT_ERR_VERSION,
                    "an old-format ParamGate blob (magic \"MAPG\"); rules are .mact files now: run multiact calibrate again");
    // The container reader wants 8-byte aligned memory (its f32 arrays are then aligned).
    std::vector<uint64_t> copy;
    if ((uintptr_t)data % 8 != 0) {
        copy.resize(size / 8 + 1);
        std::memcpy(copy.data(), data, size);
        data = copy.data();
    }
    mact_file f;
    const multiact_status st = f.open_memory(data, size, true, err);
    if (st != MULTIACT_OK) return st;
    return rules_from(f, out, err);
}

multiact_status paramgate_read_file(const char* path, paramgate_rules* out, multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate: null path");
    FILE* f = std::fopen(path, "rb");
    if (!f) return fail(err, MULTIACT_ERR_IO, "paramgate: cannot open '%s': %s", path, std::strerror(errno));
    std::vector<uint8_t> bytes;
    uint8_t buf[65536];
    size_t k;
    while ((k = std::fread(buf, 1, sizeof buf, f)) > 0) {
        bytes.insert(bytes.end(), buf, buf + k);
        if (bytes.size() > (size_t)1 << 30) {
            std::fclose(f);
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate: '%s' is larger than 1 GiB", path);
        }
    }
    const bool bad = std::ferror(f) != 0;
    std::fclose(f);
    if (bad) return fail(err, MULTIACT_ERR_IO, "paramgate: read error on '%s'", path);
    multiact_status st = paramgate_parse(bytes.data(), bytes.size(), out, err);
    if (st != MULTIACT_OK && err) {
        std::string m = std::string("'") + path + "': " + err->message;
        std::snprintf(err->message, sizeof err->message, "%s", m.c_str());
    }
    return st;
}

multiact_status paramgate_write_file(const char* path, const paramgate_rules& g, multiact_error* err) {
    std::vector<uint8_t> bytes;
    multiact_status st = paramgate_serialize(g, &bytes, err);
    if (st != MULTIACT_OK) return st;
    return write_file_atomic(path, bytes.data(), bytes.size(), err);
}

int32_t paramgate_step(const paramgate_rules& g, float backbone_err) {
    for (size_t i = 0; i < g.kappa.size(); i++)
        if (backbone_err <= g.kappa[i]) return g.steps[i];
    return g.steps.back();
}

int32_t paramgate_nearest(const paramgate_rules& g, const float* cls, float* dist) {
    int32_t best = -1;
    double bd = 0;
    for (int32_t r = 0; r < g.n_refs(); r++) {
        const uint16_t* q = g.ref_emb.data() + (size_t)r * g.dim;
        double d = 0;
        for (int32_t i = 0; i < g.dim; i++) {
            const double e = (double)cls[i] - (double)f16_to_f32(q[i]);
            d += e * e;
        }
        if (best < 0 || d < bd) {
            best = r;
            bd = d;
        }
    }
    if (dist) *dist = best < 0 ? 0.0f : (float)std::sqrt(bd);
    return best;
}

}  // namespace multiact
