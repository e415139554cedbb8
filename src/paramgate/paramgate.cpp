// paramgate.cpp — the ParamGate rules blob: writer, validating reader, and the
// two table look-ups (t̂ by thresholds, ℓ by nearest [CLS] neighbour).
#include "paramgate/paramgate.h"

#include <cmath>
#include <cstdio>

#include "io/mact.h"
#include "io/npy.h"

namespace multiact {

namespace {

constexpr char MAGIC[4] = {'M', 'A', 'P', 'G'};

void put_u32(std::vector<uint8_t>* b, uint32_t v) {
    for (int i = 0; i < 4; i++) b->push_back((uint8_t)(v >> (8 * i)));
}
void put_u64(std::vector<uint8_t>* b, uint64_t v) {
    for (int i = 0; i < 8; i++) b->push_back((uint8_t)(v >> (8 * i)));
}
void put_f32(std::vector<uint8_t>* b, float f) {
    uint32_t v;
    std::memcpy(&v, &f, 4);
    put_u32(b, v);
}

// Bounds-checked little-endian cursor over the payload.
struct reader {
    const uint8_t* p;
    size_t n, at = 0;
    bool take(size_t k, const uint8_t** q) {
        if (k > n - at) return false;
        *q = p + at;
        at += k;
        return true;
    }
    bool u32(uint32_t* v) {
        const uint8_t* q;
        if (!take(4, &q)) return false;
        *v = (uint32_t)q[0] | (uint32_t)q[1] << 8 | (uint32_t)q[2] << 16 | (uint32_t)q[3] << 24;
        return true;
    }
    bool i32(int32_t* v) {
        uint32_t u;
        if (!u32(&u)) return false;
        std::memcpy(v, &u, 4);
        return true;
    }
    bool f32(float* v) {
        uint32_t u;
        if (!u32(&u)) return false;
        std::memcpy(v, &u, 4);
        return true;
    }
};

uint64_t get_u64(const uint8_t* q) {
    uint64_t v = 0;
    for (int i = 0; i < 8; i++) v |= (uint64_t)q[i] << (8 * i);
    return v;
}
uint32_t get_u32(const uint8_t* q) {
    return (uint32_t)q[0] | (uint32_t)q[1] << 8 | (uint32_t)q[2] << 16 | (uint32_t)q[3] << 24;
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
        for (int32_t i = 0; i < g.dim; i++)
            if ((g.ref_emb[r * (size_t)g.dim + (size_t)i] & 0x7c00u) == 0x7c00u)
                return fail(err, MULTIACT_ERR_FORMAT, "paramgate: reference %zu embedding has a non-finite value", r);
    }
    return MULTIACT_OK;
}

multiact_status paramgate_serialize(const paramgate_rules& g, std::vector<uint8_t>* out, multiact_error* err) {
    multiact_status st = paramgate_validate(g, err);
    if (st != MULTIACT_OK) return st;
    std::vector<uint8_t> p;
    put_u32(&p, g.token_mode);
    put_u32(&p, g.keep_backbone ? 1u : 0u);
    put_f32(&p, g.eta);
    put_u32(&p, (uint32_t)g.iters);
    put_u32(&p, (uint32_t)g.layers.size());
    for (int32_t l : g.layers) put_u32(&p, (uint32_t)l);
    put_u32(&p, (uint32_t)g.steps.size());
    for (int32_t t : g.steps) put_u32(&p, (uint32_t)t);
    for (float k : g.kappa) put_f32(&p, k);
    put_u32(&p, (uint32_t)g.dim);
    put_u32(&p, (uint32_t)g.ref_prompts.size());
    for (size_t r = 0; r < g.ref_prompts.size(); r++) {
        put_u32(&p, (uint32_t)g.ref_layer[r]);
        put_u32(&p, (uint32_t)g.ref_prompts[r].size());
        for (char c : g.ref_prompts[r]) p.push_back((uint8_t)c);
    }
    for (uint16_t h : g.ref_emb) p.push_back((uint8_t)(h & 0xff)), p.push_back((uint8_t)(h >> 8));
    out->clear();
    out->reserve(PARAMGATE_HEADER + p.size());
    for (char c : MAGIC) out->push_back((uint8_t)c);
    put_u32(out, PARAMGATE_VERSION);
    put_u64(out, g.model_hash);
    put_u64(out, (uint64_t)p.size());
    put_u32(out, crc32_update(0, p.data(), p.size()));
    put_u32(out, 0);
    out->resize(PARAMGATE_HEADER + p.size());
    if (!p.empty()) std::memcpy(out->data() + PARAMGATE_HEADER, p.data(), p.size());
    return MULTIACT_OK;
}

multiact_status paramgate_parse(const void* data, size_t size, paramgate_rules* out, multiact_error* err) {
    const uint8_t* b = static_cast<const uint8_t*>(data);
    if (!b || size < PARAMGATE_HEADER)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated: %zu bytes, the header alone is %zu", size,
                    PARAMGATE_HEADER);
    if (std::memcmp(b, MAGIC, 4) != 0) return fail(err, MULTIACT_ERR_FORMAT, "not a paramgate blob (magic is not \"MAPG\")");
    const uint32_t version = get_u32(b + 4);
    if (version != PARAMGATE_VERSION)
        return fail(err, MULTIACT_ERR_VERSION, "paramgate blob version %u; this build reads version %u", version,
                    PARAMGATE_VERSION);
    const uint64_t payload = get_u64(b + 16);
    if (payload != size - PARAMGATE_HEADER)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob %s: header says %llu payload bytes, the file has %zu",
                    payload > size - PARAMGATE_HEADER ? "truncated" : "has trailing bytes", (unsigned long long)payload,
                    size - PARAMGATE_HEADER);
    if (get_u32(b + 28) != 0) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: reserved header field is not 0");
    const uint32_t crc = crc32_update(0, b + PARAMGATE_HEADER, (size_t)payload);
    if (crc != get_u32(b + 24))
        return fail(err, MULTIACT_ERR_CHECKSUM, "paramgate blob checksum mismatch (stored %08x, computed %08x): file is corrupt",
                    get_u32(b + 24), crc);

    paramgate_rules g;
    g.model_hash = get_u64(b + 8);
    reader r{b + PARAMGATE_HEADER, (size_t)payload};
    uint32_t flags = 0, iters = 0, nl = 0, ns = 0, dim = 0, nref = 0;
    if (!r.u32(&g.token_mode) || !r.u32(&flags) || !r.f32(&g.eta) || !r.u32(&iters))
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in φ");
    if (flags > 1) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: unknown flags %08x", flags);
    g.keep_backbone = flags & 1;
    if (iters > 10000) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: r = %u iterations out of range", iters);
    g.iters = (int32_t)iters;
    if (!r.u32(&nl) || nl < 1 || nl > 64) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: layer count missing or outside 1..64");
    g.layers.resize(nl);
    for (auto& l : g.layers)
        if (!r.i32(&l)) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in the layers");
    if (!r.u32(&ns) || ns < 1 || ns > 64) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: step count missing or outside 1..64");
    g.steps.resize(ns);
    for (auto& t : g.steps)
        if (!r.i32(&t)) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in the steps");
    g.kappa.resize(ns - 1);
    for (auto& k : g.kappa)
        if (!r.f32(&k)) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in the thresholds");
    if (!r.u32(&dim) || !r.u32(&nref)) return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated before the references");
    if (dim < 1 || dim > 4096 || nref > 65536)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: %u references of width %u out of range", nref, dim);
    g.dim = (int32_t)dim;
    for (uint32_t i = 0; i < nref; i++) {
        int32_t layer;
        uint32_t len;
        const uint8_t* text;
        if (!r.i32(&layer) || !r.u32(&len))
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in reference %u", i);
        if (len > 4096 || !r.take(len, &text))
            return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: reference %u prompt length %u exceeds the data", i, len);
        g.ref_layer.push_back(layer);
        g.ref_prompts.emplace_back(reinterpret_cast<const char*>(text), len);
    }
    const uint8_t* emb;
    uint64_t eb;
    if (!mul_ok((uint64_t)nref * 2u, dim, &eb) || !r.take((size_t)eb, &emb))
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob truncated in the embeddings (%u x %u halves)", nref, dim);
    g.ref_emb.resize((size_t)nref * dim);
    for (size_t i = 0; i < g.ref_emb.size(); i++) g.ref_emb[i] = (uint16_t)(emb[2 * i] | emb[2 * i + 1] << 8);
    if (r.at != r.n)
        return fail(err, MULTIACT_ERR_FORMAT, "paramgate blob: %zu bytes after the embeddings", r.n - r.at);
    multiact_status st = paramgate_validate(g, err);
    if (st != MULTIACT_OK) return st;
    *out = std::move(g);
    return MULTIACT_OK;
}

multiact_status paramgate_read_file(const char* path, paramgate_rules* out, multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "paramgate: null path");
    FILE* f = std::fopen(path, "rb");
    if (!f) return fail(err, MULTIACT_ERR_IO, "paramgate: cannot open '%s'", path);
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
