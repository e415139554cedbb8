// test_paramgate.cpp — ParamGate: the rules file (.mact) and its errors, ERM
// thresholds against exhaustive search and hand-made cuts, nearest neighbour,
// cross-validation on a dataset with a known answer, action-detail tokens,
// and test-time scaling on the small MDM twin.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <string>
#include <unistd.h>
#include <vector>

#include "paramgate/action_detail.h"
#include "core/common.h"
#include "io/mact.h"
#include "io/mact_write.h"
#include "paramgate/paramgate.h"
#include "../examples/cli/calib/paramgate_fit.h"
#include "test_util.h"

using namespace multiact;
using namespace cli;  // the fitter (examples/cli/calib)

namespace {

paramgate_rules sample_rules(int32_t dim = 16) {
    paramgate_rules g;
    g.model_hash = 0x0123456789abcdefull;
    g.token_mode = 1;
    g.keep_backbone = true;
    g.eta = 0.02f;
    g.iters = 18;
    g.layers = {3, 4, 5};
    g.steps = {48, 47, 46};
    g.kappa = {2.5f, 4.5f};
    g.dim = dim;
    std::vector<float> e((size_t)dim);
    for (int r = 0; r < 3; r++) {
        for (int32_t i = 0; i < dim; i++) e[(size_t)i] = std::sin(0.7f * (float)(i + 1) * (float)(r + 1));
        g.add_reference("a person walks while waving " + std::to_string(r), g.layers[(size_t)r], e.data());
    }
    return g;
}

std::vector<uint8_t> blob_of(const paramgate_rules& g) {
    std::vector<uint8_t> b;
    REQUIRE(paramgate_serialize(g, &b, nullptr) == MULTIACT_OK);
    return b;
}

// The rules file written here key by key (the format as docs/paramgate_format.md
// lists it), leaving out `skip` so that a test can add a wrong version of it.
mact_writer rules_writer(const paramgate_rules& g, const std::string& skip = "") {
    mact_writer w;
    auto want = [&](const char* k) { return skip != k; };
    if (want("general.architecture")) w.add_str("general.architecture", "multiact_paramgate");
    if (want("paramgate.version")) w.add_u32("paramgate.version", 1);
    if (want("paramgate.model_hash")) w.add_u64("paramgate.model_hash", g.model_hash);
    if (want("paramgate.token_mode")) w.add_u32("paramgate.token_mode", g.token_mode);
    if (want("paramgate.keep_backbone")) w.add_bool("paramgate.keep_backbone", g.keep_backbone);
    if (want("paramgate.eta")) w.add_f32("paramgate.eta", g.eta);
    if (want("paramgate.iters")) w.add_u32("paramgate.iters", (uint32_t)g.iters);
    if (want("paramgate.layers")) w.add_i32_array("paramgate.layers", g.layers);
    if (want("paramgate.steps")) w.add_i32_array("paramgate.steps", g.steps);
    if (want("paramgate.kappa")) w.add_f32_array("paramgate.kappa", g.kappa);
    if (want("paramgate.dim")) w.add_u32("paramgate.dim", (uint32_t)g.dim);
    if (want("paramgate.ref_layers")) w.add_i32_array("paramgate.ref_layers", g.ref_layer);
    if (want("paramgate.ref_prompts")) w.add_str_array("paramgate.ref_prompts", g.ref_prompts);
    if (want("paramgate.ref_emb") && g.n_refs() > 0)
        w.add_tensor("paramgate.ref_emb", TYPE_F16, {(int64_t)g.n_refs(), (int64_t)g.dim}, g.ref_emb.data(), g.ref_emb.size() * 2);
    return w;
}

std::vector<uint8_t> bytes_of(const mact_writer& w) {
    std::vector<uint8_t> b;
    multiact_error err{};
    REQUIRE_MESSAGE(w.serialize(&b, &err) == MULTIACT_OK, err.message);
    return b;
}

// Re-seals a hand-edited file (its size and CRC) so that only the edited bytes are wrong.
void reseal(std::vector<uint8_t>* b) {
    const uint64_t size = b->size();
    for (int i = 0; i < 8; i++) (*b)[48 + (size_t)i] = (uint8_t)(size >> (8 * i));
    const uint32_t crc = crc32_update(0, b->data() + 64, b->size() - 64);
    for (int i = 0; i < 4; i++) (*b)[56 + (size_t)i] = (uint8_t)(crc >> (8 * i));
}

// Offset of the first byte after `key`'s name in the tables (its u32 value type).
size_t after_key(const std::vector<uint8_t>& b, const std::string& key) {
    for (size_t i = 64; i + 4 + key.size() <= b.size(); i++)
        if ((size_t)b[i] == key.size() && b[i + 1] == 0 && b[i + 2] == 0 && b[i + 3] == 0 &&
            std::memcmp(&b[i + 4], key.data(), key.size()) == 0)
            return i + 4 + key.size();
    FAIL("key not found: ", key);
    return 0;
}

multiact_status parse(const std::vector<uint8_t>& b, multiact_error* err) {
    paramgate_rules r;
    *err = multiact_error{};
    return paramgate_parse(b.data(), b.size(), &r, err);
}

bool has(const multiact_error& e, const char* s) { return std::string(e.message).find(s) != std::string::npos; }

// Fewest misclassified by any ordered 3-class cut pair, by exhaustive search.
int32_t brute_force_3(const std::vector<float>& x, const std::vector<int32_t>& lab) {
    std::vector<float> cand{-1e30f};
    for (float v : x) cand.push_back(v);
    int32_t best = (int32_t)x.size();
    for (float k0 : cand)
        for (float k1 : cand) {
            if (k1 < k0) continue;
            int32_t wrong = 0;
            for (size_t i = 0; i < x.size(); i++) {
                const int32_t p = x[i] <= k0 ? 0 : x[i] <= k1 ? 1 : 2;
                wrong += p != lab[i];
            }
            best = std::min(best, wrong);
        }
    return best;
}

}  // namespace

TEST_CASE("paramgate rules file: round trip keeps every field") {
    const paramgate_rules g = sample_rules();
    const std::vector<uint8_t> b = blob_of(g);
    paramgate_rules r;
    multiact_error err{};
    REQUIRE(paramgate_parse(b.data(), b.size(), &r, &err) == MULTIACT_OK);
    CHECK(r.model_hash == g.model_hash);
    CHECK(r.token_mode == 1);
    CHECK(r.keep_backbone);
    CHECK(r.eta == 0.02f);
    CHECK(r.iters == 18);
    CHECK(r.layers == g.layers);
    CHECK(r.steps == g.steps);
    CHECK(r.kappa == g.kappa);
    CHECK(r.dim == 16);
    CHECK(r.ref_prompts == g.ref_prompts);
    CHECK(r.ref_layer == g.ref_layer);
    CHECK(r.ref_emb == g.ref_emb);
    CHECK(blob_of(r) == b);
    // f16 storage: within half an f16 ulp of the original embedding.
    std::vector<float> e(16), q(16);
    for (int32_t i = 0; i < 16; i++) e[(size_t)i] = std::sin(0.7f * (float)(i + 1) * 2.0f);
    r.reference(1, q.data());
    for (int32_t i = 0; i < 16; i++)
        CHECK(std::fabs(q[(size_t)i] - e[(size_t)i]) <= std::ldexp(std::fabs(e[(size_t)i]), -11) + 1e-7f);
    // The library writes exactly the key list of the format (rules_writer here).
    CHECK(bytes_of(rules_writer(g)) == b);
    // As a container: 13 keys and one f16 tensor [n_refs, dim] holding the halves.
    mact_file f;
    REQUIRE(f.open_memory(b.data(), b.size(), true, &err) == MULTIACT_OK);
    CHECK(f.metadata().size() == 13);
    REQUIRE(f.tensors().size() == 1);
    const mact_tensor* t = nullptr;
    REQUIRE(f.expect("paramgate.ref_emb", {3, 16}, 1u << TYPE_F16, &t, &err) == MULTIACT_OK);
    CHECK(std::memcmp(t->data, g.ref_emb.data(), 96) == 0);
    CHECK(b.size() % 64 == 0);
    CHECK(b.size() < 1024);

    SUBCASE("no references: no tensor; one step: no thresholds") {
        paramgate_rules h = g;
        h.ref_prompts.clear();
        h.ref_layer.clear();
        h.ref_emb.clear();
        h.steps = {40};
        h.kappa.clear();
        const std::vector<uint8_t> hb = blob_of(h);
        REQUIRE(paramgate_parse(hb.data(), hb.size(), &r, &err) == MULTIACT_OK);
        CHECK(r.n_refs() == 0);
        CHECK(r.dim == 16);
        CHECK(r.steps == std::vector<int32_t>{40});
        CHECK(r.kappa.empty());
        CHECK(paramgate_step(r, 1e9f) == 40);
        REQUIRE(f.open_memory(hb.data(), hb.size(), true, &err) == MULTIACT_OK);
        CHECK(f.tensors().empty());
    }
    SUBCASE("any alignment of the caller's buffer") {
        std::vector<uint8_t> shifted(b.size() + 3);
        std::memcpy(shifted.data() + 3, b.data(), b.size());
        REQUIRE(paramgate_parse(shifted.data() + 3, b.size(), &r, &err) == MULTIACT_OK);
        CHECK(r.ref_emb == g.ref_emb);
    }
}

TEST_CASE("paramgate rules file: corrupt, truncated, wrong version and malformed files get clear errors") {
    const paramgate_rules g = sample_rules();
    const std::vector<uint8_t> good = blob_of(g);
    multiact_error err{};
    SUBCASE("a flipped byte fails the checksum") {
        for (size_t at : {(size_t)70, good.size() / 2, good.size() - 40}) {
            std::vector<uint8_t> b = good;
            b[at] ^= 0x40;
            CHECK(parse(b, &err) == MULTIACT_ERR_CHECKSUM);
            CHECK(has(err, "checksum"));
        }
    }
    SUBCASE("truncated anywhere") {
        for (size_t n : {(size_t)0, (size_t)10, (size_t)63, (size_t)64, good.size() / 2, good.size() - 1}) {
            CAPTURE(n);
            paramgate_rules r;
            err = multiact_error{};
            CHECK(paramgate_parse(good.data(), n, &r, &err) == MULTIACT_ERR_FORMAT);
            CHECK(has(err, "truncated"));
        }
    }
    SUBCASE("trailing bytes") {
        std::vector<uint8_t> b = good;
        b.push_back(0);
        CHECK(parse(b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "trailing"));
    }
    SUBCASE("a newer container version") {
        std::vector<uint8_t> b = good;
        b[4] = 2;
        CHECK(parse(b, &err) == MULTIACT_ERR_VERSION);
        CHECK(has(err, "version 2"));
    }
    SUBCASE("a newer rules version") {
        mact_writer w = rules_writer(g, "paramgate.version");
        w.add_u32("paramgate.version", 3);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_VERSION);
        CHECK(has(err, "rules version 3"));
        w = rules_writer(g, "paramgate.version");
        w.add_u32("paramgate.version", 0);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_VERSION);
    }
    SUBCASE("bad magic, and the old MAPG blob") {
        std::vector<uint8_t> b = good;
        b[0] = 'X';
        CHECK(parse(b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "magic"));
        std::memcpy(b.data(), "MAPG", 4);
        CHECK(parse(b, &err) == MULTIACT_ERR_VERSION);
        CHECK(has(err, "old-format"));
    }
    SUBCASE("a count that exceeds the data, with a valid checksum") {
        std::vector<uint8_t> b = good;
        const size_t at = after_key(b, "paramgate.ref_prompts") + 8;  // type, element type, then the count
        CHECK(b[at] == 3);
        b[at] = 200;
        reseal(&b);
        CHECK(parse(b, &err) == MULTIACT_ERR_FORMAT);
        CHECK_MESSAGE((has(err, "runs past the tables") || has(err, "cannot fit")), err.message);
    }
    SUBCASE("decreasing thresholds, with a valid checksum") {
        std::vector<uint8_t> b = good;
        const size_t at = after_key(b, "paramgate.kappa");
        const float k = 1.0f;  // κ1 = 1 < κ0 = 2.5
        std::memcpy(&b[align_up(at + 16, 8) + 4], &k, 4);
        reseal(&b);
        CHECK(parse(b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "thresholds decrease"));
    }
    SUBCASE("every key is required") {
        for (const char* k : {"general.architecture", "paramgate.version", "paramgate.model_hash", "paramgate.token_mode",
                              "paramgate.keep_backbone", "paramgate.eta", "paramgate.iters", "paramgate.layers",
                              "paramgate.steps", "paramgate.kappa", "paramgate.dim", "paramgate.ref_layers",
                              "paramgate.ref_prompts", "paramgate.ref_emb"}) {
            CAPTURE(k);
            CHECK(parse(bytes_of(rules_writer(g, k)), &err) == MULTIACT_ERR_MODEL);
            CHECK_MESSAGE(has(err, std::string(k).substr(std::string(k).find('.') + 1).c_str()), err.message);
        }
    }
    SUBCASE("keys of the wrong type") {
        mact_writer w = rules_writer(g, "paramgate.eta");
        w.add_u32("paramgate.eta", 1);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        CHECK(has(err, "'paramgate.eta' is u32, expected f32"));
        w = rules_writer(g, "paramgate.layers");
        w.add_f32_array("paramgate.layers", {3, 4, 5});
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        CHECK(has(err, "array of f32, expected an array of i32"));
        w = rules_writer(g, "paramgate.keep_backbone");
        w.add_u32("paramgate.keep_backbone", 1);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        w = rules_writer(g, "paramgate.kappa");
        w.add_i32_array("paramgate.kappa", {2, 4});
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        CHECK(has(err, "kappa"));
    }
    SUBCASE("values out of range") {
        struct { const char* key; uint32_t v; const char* msg; } cases[] = {
            {"paramgate.iters", 10001, "iterations"}, {"paramgate.dim", 0, "width 0"},
            {"paramgate.dim", 4097, "width 4097"},    {"paramgate.token_mode", 2, "token mode 2"},
        };
        for (const auto& c : cases) {
            CAPTURE(c.key);
            mact_writer w = rules_writer(g, c.key);
            w.add_u32(c.key, c.v);
            CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
            CHECK_MESSAGE(has(err, c.msg), err.message);
        }
        mact_writer w = rules_writer(g, "paramgate.ref_layers");
        w.add_i32_array("paramgate.ref_layers", {3, 4});
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "3 reference prompts but 2 reference layers"));
        w = rules_writer(g, "paramgate.layers");
        w.add_i32_array("paramgate.layers", {3, 4, 64});
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "outside 0..63"));
        w = rules_writer(g, "paramgate.ref_prompts");
        w.add_str_array("paramgate.ref_prompts", {"a", "b\xc0\xaf", "c"});  // an overlong '/'
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "not UTF-8"));
    }
    SUBCASE("the embeddings tensor: shape, type, values, and nothing else") {
        mact_writer w = rules_writer(g, "paramgate.ref_emb");
        w.add_tensor("paramgate.ref_emb", TYPE_F16, {3, 15}, g.ref_emb.data(), 90);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        CHECK(has(err, "shape [3, 15]"));
        std::vector<float> e32(48, 0.5f);
        w = rules_writer(g, "paramgate.ref_emb");
        w.add_tensor("paramgate.ref_emb", TYPE_F32, {3, 16}, e32.data(), 192);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
        CHECK(has(err, "stored as f32"));
        std::vector<uint16_t> nan = g.ref_emb;
        nan[20] = 0x7e00;
        w = rules_writer(g, "paramgate.ref_emb");
        w.add_tensor("paramgate.ref_emb", TYPE_F16, {3, 16}, nan.data(), 96);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "reference 1 embedding has a non-finite value"));
        w = rules_writer(g);
        w.add_tensor("extra", TYPE_F32, {1}, e32.data(), 4);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "unexpected tensor 'extra'"));
        w = rules_writer(g);
        w.add_u32("paramgate.extra", 1);
        CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "unknown key 'paramgate.extra'"));
        w = rules_writer(g);
        w.add_str("general.name", "other namespaces are free");
        CHECK(parse(bytes_of(w), &err) == MULTIACT_OK);
    }
    SUBCASE("the writer refuses invalid rules") {
        paramgate_rules h = sample_rules();
        h.ref_layer[0] = 7;  // not in S
        std::vector<uint8_t> b;
        CHECK(paramgate_serialize(h, &b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "candidate layers"));
        h = sample_rules();
        h.steps = {46, 47, 48};
        CHECK(paramgate_serialize(h, &b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "decrease"));
        h = sample_rules();
        h.ref_prompts[2] = std::string("nul\0inside", 10);
        CHECK(paramgate_serialize(h, &b, &err) == MULTIACT_ERR_FORMAT);
        CHECK(has(err, "UTF-8 without NUL"));
    }
}

TEST_CASE("paramgate rules file: the step rule (version 2) round trips; version 1 and raw rules read as raw") {
    paramgate_rules g = sample_rules();
    multiact_error err{};
    paramgate_rules r;
    // Raw rules are written as the version-1 file they always were (no new key).
    CHECK(g.step_rule == 0);
    CHECK(blob_of(g) == bytes_of(rules_writer(g)));
    // A version-1 file reads as raw.
    std::vector<uint8_t> v1 = bytes_of(rules_writer(g));
    g.step_rule = 1;
    REQUIRE(paramgate_parse(v1.data(), v1.size(), &r, &err) == MULTIACT_OK);
    CHECK(r.step_rule == 0);
    // Normalized: version 2 with paramgate.step_rule = 1, every other field kept.
    const std::vector<uint8_t> b = blob_of(g);
    REQUIRE(paramgate_parse(b.data(), b.size(), &r, &err) == MULTIACT_OK);
    CHECK(r.step_rule == 1);
    CHECK(r.eta == g.eta);
    CHECK(r.layers == g.layers);
    CHECK(r.kappa == g.kappa);
    CHECK(r.ref_emb == g.ref_emb);
    CHECK(blob_of(r) == b);
    mact_file f;
    REQUIRE(f.open_memory(b.data(), b.size(), true, &err) == MULTIACT_OK);
    uint32_t version = 0, rule = 9;
    CHECK(f.get_u32("paramgate.version", &version, &err) == MULTIACT_OK);
    CHECK(version == 2);
    CHECK(f.get_u32("paramgate.step_rule", &rule, &err) == MULTIACT_OK);
    CHECK(rule == 1);
    CHECK(f.metadata().size() == 14);
    // Version 2 without the key: raw.
    mact_writer w = rules_writer(g, "paramgate.version");
    w.add_u32("paramgate.version", 2);
    std::vector<uint8_t> v2 = bytes_of(w);
    REQUIRE(paramgate_parse(v2.data(), v2.size(), &r, &err) == MULTIACT_OK);
    CHECK(r.step_rule == 0);
    // Bad values and a key the version does not have.
    w = rules_writer(g, "paramgate.version");
    w.add_u32("paramgate.version", 2);
    w.add_u32("paramgate.step_rule", 7);
    CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
    CHECK_MESSAGE(has(err, "step_rule 7"), err.message);
    w = rules_writer(g, "paramgate.version");
    w.add_u32("paramgate.version", 2);
    w.add_f32("paramgate.step_rule", 1.0f);
    CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_MODEL);
    CHECK_MESSAGE(has(err, "step_rule"), err.message);
    w = rules_writer(g);
    w.add_u32("paramgate.step_rule", 1);
    CHECK(parse(bytes_of(w), &err) == MULTIACT_ERR_FORMAT);
    CHECK_MESSAGE(has(err, "version-1"), err.message);
    g.step_rule = 2;
    std::vector<uint8_t> none;
    CHECK(paramgate_serialize(g, &none, &err) == MULTIACT_ERR_FORMAT);
    CHECK(has(err, "step_rule 2"));
    // The shipped blobs are version-1 files: raw, as calibrated.
    for (const char* path : {"models/paramgate.mact", "models/paramgate_paper_phi.mact"}) {
        CAPTURE(path);
        REQUIRE_MESSAGE(paramgate_read_file(path, &r, &err) == MULTIACT_OK, err.message);
        CHECK(r.step_rule == 0);
    }
}

TEST_CASE("paramgate rules file: a model is not rules, rules are not a model") {
    multiact_error err{};
    paramgate_rules r;
    const std::string model = multiact_test::fixture("mdm/small_f32.mact");
    CHECK(paramgate_read_file(model.c_str(), &r, &err) == MULTIACT_ERR_MODEL);
    CHECK_MESSAGE(has(err, "not a ParamGate rules file: general.architecture is \"mdm_trans_dec\""), err.message);
    CHECK(has(err, "this is a model"));
    CHECK(paramgate_read_file(multiact_test::fixture("evaluator/eval_full.mact").c_str(), &r, &err) == MULTIACT_ERR_MODEL);
    CHECK(has(err, "\"t2m_evaluator\", expected \"multiact_paramgate\""));
    CHECK(paramgate_read_file(multiact_test::fixture("mact/empty.mact").c_str(), &r, &err) == MULTIACT_ERR_MODEL);
    CHECK(has(err, "no general.architecture"));

    const std::string path = "/tmp/test_paramgate_kind_" + std::to_string((long long)getpid()) + ".mact";
    REQUIRE(paramgate_write_file(path.c_str(), sample_rules(), &err) == MULTIACT_OK);
    CHECK(multiact_model_load(path.c_str(), nullptr, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_MODEL);
    CHECK_MESSAGE(has(err, "'multiact_paramgate', expected 'mdm_trans_dec'"), err.message);
    CHECK(multiact_evaluator_load(path.c_str(), nullptr, &err) == nullptr);
    CHECK(has(err, "not a T2M evaluator"));
    std::remove(path.c_str());
}

TEST_CASE("paramgate rules file: the loader checks the model it was calibrated for") {
    multiact_error err{};
    multiact_model* m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
    REQUIRE_MESSAGE(m, err.message);
    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(m, &info) == MULTIACT_OK);
    const std::string path = "/tmp/test_paramgate_" + std::to_string((long long)getpid()) + ".mact";
    paramgate_rules g = sample_rules(info.text_dim);
    g.model_hash = info.file_hash;
    REQUIRE(paramgate_write_file(path.c_str(), g, &err) == MULTIACT_OK);
    multiact_paramgate* pg = multiact_paramgate_load(path.c_str(), m, &err);
    REQUIRE_MESSAGE(pg, err.message);
    multiact_paramgate_info pi{};
    REQUIRE(multiact_paramgate_get_info(pg, &pi) == MULTIACT_OK);
    CHECK(pi.n_refs == 3);
    CHECK(pi.n_steps == 3);
    CHECK(pi.kappa[1] == 4.5f);
    CHECK(pi.model_hash == info.file_hash);
    multiact_paramgate_free(pg);

    g.model_hash = info.file_hash ^ 1;
    REQUIRE(paramgate_write_file(path.c_str(), g, &err) == MULTIACT_OK);
    CHECK(multiact_paramgate_load(path.c_str(), m, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_MODEL);
    CHECK(has(err, "calibrated for"));

    g = sample_rules(info.text_dim + 1);
    g.model_hash = info.file_hash;
    REQUIRE(paramgate_write_file(path.c_str(), g, &err) == MULTIACT_OK);
    CHECK(multiact_paramgate_load(path.c_str(), m, &err) == nullptr);
    CHECK(has(err, "width"));

    CHECK(multiact_paramgate_load("/nonexistent/pg.mact", m, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_IO);
    std::remove(path.c_str());
    multiact_model_free(m);
}

TEST_CASE("ERM thresholds: hand-made cases with known optimal cuts") {
    std::vector<float> k;
    int32_t wrong = -1;
    SUBCASE("separable") {
        const float x[] = {1, 2, 3, 4, 5, 6};
        const int32_t y[] = {0, 0, 1, 1, 2, 2};
        REQUIRE(fit_thresholds(x, y, 6, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 0);
        CHECK(k == std::vector<float>{2.5f, 4.5f});
    }
    SUBCASE("unsorted input, same answer") {
        const float x[] = {5, 1, 4, 2, 6, 3};
        const int32_t y[] = {2, 0, 1, 0, 2, 1};
        REQUIRE(fit_thresholds(x, y, 6, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 0);
        CHECK(k == std::vector<float>{2.5f, 4.5f});
    }
    SUBCASE("two optimal cut sets: the lower first cut wins") {
        // (κ0 after x=1 or after x=3, κ1 after x=5) both misclassify one sample.
        const float x[] = {1, 2, 3, 4, 5, 6, 7};
        const int32_t y[] = {0, 1, 0, 1, 1, 2, 2};
        REQUIRE(fit_thresholds(x, y, 7, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 1);
        CHECK(k == std::vector<float>{1.5f, 5.5f});
    }
    SUBCASE("tied x never split") {
        // Splitting the two x = 1 would be perfect but is not a 1-D classifier.
        const float x[] = {1, 1, 2, 2, 3, 3};
        const int32_t y[] = {0, 1, 1, 1, 2, 2};
        REQUIRE(fit_thresholds(x, y, 6, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 1);
        CHECK(k[0] < 1.0f);
        CHECK(k[0] == std::nextafter(1.0f, -INFINITY));
        CHECK(k[1] == 2.5f);
    }
    SUBCASE("one class only: every other class is empty") {
        const float x[] = {3, 1, 2};
        const int32_t y[] = {2, 2, 2};
        REQUIRE(fit_thresholds(x, y, 3, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 0);
        CHECK(k[0] == k[1]);
        CHECK(k[1] < 1.0f);
        const int32_t z[] = {0, 0, 0};
        REQUIRE(fit_thresholds(x, z, 3, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 0);
        CHECK(k == std::vector<float>{3.0f, 3.0f});
    }
    SUBCASE("reversed order: one sample right at best") {
        const float x[] = {1, 2, 3};
        const int32_t y[] = {2, 1, 0};
        REQUIRE(fit_thresholds(x, y, 3, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        CHECK(wrong == 2);
    }
    SUBCASE("bad input") {
        const float x[] = {1, NAN};
        const int32_t y[] = {0, 3};
        multiact_error err{};
        CHECK(fit_thresholds(x, y, 2, 3, &k, &wrong, &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(fit_thresholds(x, y, 0, 3, &k, &wrong, &err) == MULTIACT_ERR_INVALID_ARG);
    }
}

TEST_CASE("ERM thresholds: as good as exhaustive search on random data, with ties") {
    std::mt19937 rng(7);
    for (int trial = 0; trial < 200; trial++) {
        const int n = 1 + (int)(rng() % 14);
        std::vector<float> x((size_t)n);
        std::vector<int32_t> y((size_t)n);
        for (int i = 0; i < n; i++) {
            x[(size_t)i] = (float)(rng() % 6);  // many ties
            y[(size_t)i] = (int32_t)(rng() % 3);
        }
        std::vector<float> k;
        int32_t wrong = -1;
        REQUIRE(fit_thresholds(x.data(), y.data(), n, 3, &k, &wrong, nullptr) == MULTIACT_OK);
        int32_t w2 = 0;  // the returned thresholds really achieve the count
        for (int i = 0; i < n; i++) w2 += (x[(size_t)i] <= k[0] ? 0 : x[(size_t)i] <= k[1] ? 1 : 2) != y[(size_t)i];
        CHECK(w2 == wrong);
        CHECK(wrong == brute_force_3(x, y));
        CHECK(k[0] <= k[1]);
    }
}

TEST_CASE("paramgate: t̂ by thresholds and ℓ by nearest [CLS] neighbour") {
    paramgate_rules g = sample_rules(4);
    CHECK(paramgate_step(g, 1.0f) == 48);
    CHECK(paramgate_step(g, 2.5f) == 48);  // err <= κ0
    CHECK(paramgate_step(g, 2.6f) == 47);
    CHECK(paramgate_step(g, 4.5f) == 47);
    CHECK(paramgate_step(g, 9.0f) == 46);
    g.ref_prompts.clear();
    g.ref_layer.clear();
    g.ref_emb.clear();
    const float a[4] = {1.25f, 0, 0, 0}, b[4] = {0, 1.25f, 0, 0}, c[4] = {0, 1.25f, 0, 0};  // exact in f16
    g.add_reference("a", 3, a);
    g.add_reference("b", 5, b);
    g.add_reference("c", 4, c);  // same as b: the lower index wins
    float d = -1;
    const float q[4] = {0.25f, 1.25f, 0, 0};
    CHECK(paramgate_nearest(g, q, &d) == 1);
    CHECK(d == doctest::Approx(0.25).epsilon(1e-6));
    const float q2[4] = {1.0f, 0, 0, 1.0f};
    CHECK(paramgate_nearest(g, q2, &d) == 0);
    CHECK(d == doctest::Approx(std::sqrt(0.25 * 0.25 + 1.0)).epsilon(1e-6));
    CHECK(paramgate_nearest(paramgate_rules{}, q, &d) == -1);
}

TEST_CASE("paramgate fit + cross-validation on a dataset with a known answer") {
    // 8 prompts: [CLS] in two clusters (best layer 3 / 5), backbone err low (best
    // t̂ 48) or high (best 46); two candidate tokens, candidate 0 better on average.
    std::vector<calib_prompt> Y;
    const std::vector<int32_t> S{3, 4, 5}, T{48, 47, 46};
    for (int i = 0; i < 8; i++) {
        calib_prompt y;
        y.prompt = "prompt " + std::to_string(i);
        const int cluster = i % 2, group = (i / 2) % 2;
        y.cls = {cluster ? 0.0f : 1.0f, cluster ? 1.0f : 0.0f, 0.01f * (float)i, 0};
        const float be = group ? 11.0f + 0.1f * (float)i : 1.0f + 0.1f * (float)i;
        y.backbone = {be, be};
        const int32_t lbest = cluster ? 5 : 3, tbest = group ? 46 : 48;
        for (int c = 0; c < 2; c++)
            for (int32_t l : S)
                for (int32_t t : T) {
                    theta_result r;
                    r.cand = c;
                    r.token = 2 + c;
                    r.layer = l;
                    r.tstop = t;
                    const float base = 10.0f + (l != lbest ? 5.0f : 0.0f) + (t != tbest ? 3.0f : 0.0f);
                    r.err = c == 0 ? std::vector<float>{base, base + 2} : std::vector<float>{base + 1.5f, base + 1.5f};
                    y.thetas.push_back(r);
                }
        Y.push_back(y);
    }
    gate_fit g;
    REQUIRE(fit_paramgate(Y, {}, S, T, &g, nullptr) == MULTIACT_OK);
    CHECK(g.n_refs() == 8);
    CHECK(g.ref_layer == std::vector<int32_t>{3, 5, 3, 5, 3, 5, 3, 5});
    REQUIRE(g.kappa.size() == 2);
    CHECK(g.kappa[0] == g.kappa[1]);  // t̄ = 47 never best: empty middle class
    CHECK(g.kappa[0] > 1.7f);
    CHECK(g.kappa[0] < 11.2f);
    ablation a;
    REQUIRE(cross_validate(Y, S, T, 4, &a, nullptr) == MULTIACT_OK);
    CHECK(a.acc_layer == 1.0);
    CHECK(a.acc_step == 1.0);
    CHECK(a.oracle == doctest::Approx(11.0));
    CHECK(a.gate_step == doctest::Approx(11.0));
    CHECK(a.gate_token == doctest::Approx(11.25));  // mean of the two candidates
    CHECK(a.tts == doctest::Approx(10.75));         // per seed: min(10, 11.5), min(12, 11.5)
    CHECK(a.fixed > 11.0 + 1.0);                    // no single (ℓ, t̂) suits every prompt
    CHECK(a.gate_layer <= a.fixed);
    CHECK(a.backbone == doctest::Approx((1.0 + 1.1 + 1.4 + 1.5 + 11.2 + 11.3 + 11.6 + 11.7) / 8).epsilon(1e-5));
    multiact_error err{};
    CHECK(cross_validate(Y, S, T, 9, &a, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("kmeans2 on distances to the origin") {
    std::vector<int32_t> c;
    float lo = 0, hi = 0;
    kmeans2({1.0f, 10.0f, 1.2f, 0.9f, 11.0f}, &c, &lo, &hi);
    CHECK(c == std::vector<int32_t>{0, 1, 0, 0, 1});
    CHECK(lo == doctest::Approx(3.1 / 3));
    CHECK(hi == doctest::Approx(10.5));
    kmeans2({2.0f, 2.0f}, &c, &lo, &hi);
    CHECK(c == std::vector<int32_t>{0, 0});
}

TEST_CASE("action-detail tokens: classes by rule and lexicon") {
    CHECK(classify_word("backward", "", "", "", "") == TOKEN_DIRECTION);
    CHECK(classify_word("sideways", "", "", "", "") == TOKEN_DIRECTION);
    CHECK(classify_word("slowly", "", "", "", "") == TOKEN_MANNER);
    CHECK(classify_word("energetically", "", "", "", "") == TOKEN_MANNER);  // -ly rule, not in a list
    CHECK(classify_word("only", "", "", "", "") == TOKEN_NONE);
    CHECK(classify_word("drunk", "", "", "", "") == TOKEN_STYLE);
    CHECK(classify_word("zombie", "", "", "-", "like") == TOKEN_STYLE);
    CHECK(classify_word("penguin", "a", "like", "", "") == TOKEN_STYLE);
    CHECK(classify_word("hand", "right", "his", "", "") == TOKEN_BODY);
    CHECK(classify_word("waving", "", "", "", "") == TOKEN_VERB);
    CHECK(classify_word("running", "", "", "", "") == TOKEN_VERB);   // doubled consonant
    CHECK(classify_word("danced", "", "", "", "") == TOKEN_VERB);    // restored e
    CHECK(classify_word("carries", "", "", "", "") == TOKEN_VERB);   // -ies
    CHECK(classify_word("somersaulting", "", "", "", "") == TOKEN_VERB);  // -ing fallback
    for (const char* w : {"a", "the", "person", "his", "her", "while", "and", "is", "with", "someone", "something", ","})
        CHECK_MESSAGE(classify_word(w, "", "", "", "") == TOKEN_NONE, w);
    CHECK(action_detail_pick(123, 1) == 0);
    int32_t seen[4] = {0, 0, 0, 0};
    for (uint64_t s = 0; s < 64; s++) {
        const int32_t p = action_detail_pick(s, 4);
        REQUIRE(p >= 0);
        REQUIRE(p < 4);
        CHECK(p == action_detail_pick(s, 4));
        seen[p]++;
    }
    for (int i = 0; i < 4; i++) CHECK(seen[i] > 0);
}

TEST_CASE("action-detail tokens of example prompts (real WordPiece vocabulary)") {
    multiact_error err{};
    multiact_model* m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
    REQUIRE_MESSAGE(m, err.message);
    auto words = [&](const char* p) {
        multiact_action_token t[16];
        int32_t n = 0;
        REQUIRE(multiact_action_tokens(m, p, t, 16, &n, &err) == MULTIACT_OK);
        std::vector<std::string> w;
        for (int32_t i = 0; i < n && i < 16; i++) {
            w.push_back(std::string(t[i].word) + "/" + multiact_token_class_name(t[i].cls));
            // The index names the word's first WordPiece.
            int32_t ids[64], wi[64], nn = 0;
            REQUIRE(multiact_tokenize(m, p, ids, wi, 64, &nn, &err) == MULTIACT_OK);
            CHECK(wi[t[i].index] == t[i].word_index);
            CHECK((t[i].index == 0 || wi[t[i].index - 1] != t[i].word_index));
        }
        return w;
    };
    CHECK(words("a person walks backward while waving his right hand") ==
          std::vector<std::string>{"backward/direction", "right/direction", "walks/verb", "waving/verb", "hand/body"});
    CHECK(words("A person jumps slowly like a zombie") ==
          std::vector<std::string>{"slowly/manner", "zombie/style", "jumps/verb"});
    CHECK(words("someone turns around while pointing forward") ==
          std::vector<std::string>{"around/direction", "forward/direction", "turns/verb", "pointing/verb"});
    CHECK(words("a drunk man staggers to the left and then sits down") ==
          std::vector<std::string>{"left/direction", "down/direction", "drunk/style", "staggers/verb", "sits/verb"});
    // A word split into pieces is named at its first piece; repeated words once.
    CHECK(words("a person cartwheels, cartwheels again") == std::vector<std::string>{"cartwheels/verb"});
    CHECK(words("the person and his") == std::vector<std::string>{});
    int32_t n = -1;
    CHECK(multiact_action_tokens(m, "", nullptr, 0, &n, &err) == MULTIACT_ERR_TEXT);
    CHECK(multiact_action_tokens(m, "a person walks", nullptr, 0, &n, &err) == MULTIACT_OK);
    CHECK(n == 1);
    multiact_model_free(m);
}

namespace {

struct tts_fixture {
    multiact_model* m = nullptr;
    multiact_session* s = nullptr;
    multiact_paramgate gate;
    multiact_error err{};
    explicit tts_fixture(int32_t max_batch) {
        m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m, err.message);
        multiact_model_info info{};
        REQUIRE(multiact_model_get_info(m, &info) == MULTIACT_OK);
        multiact_session_params sp = multiact_session_default_params();
        sp.max_batch = max_batch;
        sp.max_frames = 40;
        sp.max_guided_layer = 5;
        s = multiact_session_create(m, &sp, &err);
        REQUIRE_MESSAGE(s, err.message);
        paramgate_rules& g = gate.rules;
        g.model_hash = info.file_hash;
        g.token_mode = 1;
        g.layers = {3, 4, 5};
        g.steps = {48, 47, 46};
        g.kappa = {-1e6f, 1e6f};  // every backbone err maps to t̂ = 47
        g.dim = info.text_dim;
        std::vector<float> e((size_t)g.dim, 0.1f);
        g.add_reference("a person runs", 4, e.data());
    }
    ~tts_fixture() {
        multiact_session_free(s);
        multiact_model_free(m);
    }
};

// Scores the backbone call (n == 1 first) with `first`, the candidates with base + i·step.
struct fake_scores {
    float first = 1, base = 5, step = 1;
    int calls = 0;
    static multiact_status fn(void* u, const char* const*, const float*, int32_t n, int32_t, multiact_deviation* out, multiact_error*) {
        fake_scores& f = *static_cast<fake_scores*>(u);
        for (int32_t i = 0; i < n; i++) {
            out[i] = multiact_deviation{};
            out[i].dual = f.calls == 0 ? f.first : f.base + f.step * (float)i;
        }
        f.calls++;
        return MULTIACT_OK;
    }
};

const char* const TTS_PROMPT = "a person walks backward while waving his right hand";

}  // namespace

TEST_CASE("multiact generation: keep-backbone option, ties, action-detail mode, batch limits") {
    tts_fixture fx(4);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 40;
    const uint64_t seed = 5;
    std::vector<float> bb((size_t)40 * MULTIACT_N_FEATURES), out(bb.size());
    REQUIRE(multiact_generate(fx.s, &TTS_PROMPT, &seed, 1, &gp, bb.data(), nullptr, &fx.err) == MULTIACT_OK);
    multiact_multiact_params mp = multiact_multiact_default_params();
    mp.token_mode = MULTIACT_TOKEN_MODE_TTS;
    multiact_multiact_report rep{};
    fake_scores f;
    deviation_scorer sc;
    sc.fn = fake_scores::fn;
    sc.user = &f;

    SUBCASE("backbone best and kept") {
        mp.keep_backbone = 1;
        REQUIRE(generate_multiact(fx.s, sc, &fx.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), nullptr, &rep, &fx.err) ==
                MULTIACT_OK);
        CHECK(rep.n_tried == 4);
        CHECK(rep.winner == -1);
        CHECK(rep.err == 1.0f);
        CHECK(multiact_test::max_abs_diff(out.data(), bb.data(), bb.size()) == 0.0);
        CHECK(rep.choice.layer == 4);
        CHECK(rep.choice.tstop == 47);
        CHECK(std::string(rep.choice.neighbour_prompt) == "a person runs");
    }
    SUBCASE("backbone best but not kept (the default): the best candidate") {
        f.base = 9;
        f.step = -1;  // the last candidate is best
        REQUIRE(generate_multiact(fx.s, sc, &fx.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), nullptr, &rep, &fx.err) ==
                MULTIACT_OK);
        CHECK(rep.winner == 3);
        CHECK(rep.err == 6.0f);
        CHECK(rep.choice.token == rep.tried_tokens[3]);
        CHECK(std::string(rep.choice.candidates[rep.choice.pick].word) == "waving");
    }
    SUBCASE("tied candidates: the first") {
        f.step = 0;
        REQUIRE(generate_multiact(fx.s, sc, &fx.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), nullptr, &rep, &fx.err) ==
                MULTIACT_OK);
        CHECK(rep.winner == 0);
        CHECK(std::string(rep.choice.candidates[rep.choice.pick].word) == "backward");
    }
    SUBCASE("action-detail: one guided generation with the seeded pick") {
        mp.token_mode = MULTIACT_TOKEN_MODE_ACTION_DETAIL;
        REQUIRE(generate_multiact(fx.s, sc, &fx.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), nullptr, &rep, &fx.err) ==
                MULTIACT_OK);
        CHECK(rep.n_tried == 1);
        CHECK(rep.choice.n_candidates == 5);
        CHECK(rep.choice.pick == action_detail_pick(seed, 4));
        CHECK(rep.tried_tokens[0] == rep.choice.candidates[rep.choice.pick].index);
    }
    SUBCASE("more candidates than the session's batch") {
        tts_fixture small(2);
        multiact_error e{};
        CHECK(generate_multiact(small.s, sc, &small.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), nullptr, &rep, &e) ==
              MULTIACT_ERR_INVALID_ARG);
        CHECK(has(e, "max_batch"));
    }
}

TEST_CASE("test-time scaling with the T2M evaluator twin picks the lowest-err candidate") {
    tts_fixture fx(4);
    // The twins' attention is nearly uniform: a large η makes the candidates differ.
    fx.gate.rules.eta = 200.0f;
    multiact_evaluator* ev =
        multiact_evaluator_load(multiact_test::fixture("evaluator/eval_full.mact").c_str(), nullptr, &fx.err);
    REQUIRE_MESSAGE(ev, fx.err.message);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 40;
    const uint64_t seed = 11;
    const size_t per = (size_t)40 * MULTIACT_N_FEATURES;
    std::vector<float> out(per), joints((size_t)40 * MULTIACT_N_JOINTS * 3);
    multiact_multiact_params mp = multiact_multiact_default_params();
    mp.token_mode = MULTIACT_TOKEN_MODE_TTS;
    multiact_multiact_report rep{};
    REQUIRE(multiact_generate_multiact(fx.s, ev, &fx.gate, TTS_PROMPT, seed, &gp, &mp, out.data(), joints.data(), &rep,
                                 &fx.err) == MULTIACT_OK);
    REQUIRE(rep.n_tried == 4);
    // Independently: the backbone and each candidate generated on its own and scored.
    std::vector<float> f(per);
    multiact_deviation d{};
    REQUIRE(multiact_generate(fx.s, &TTS_PROMPT, &seed, 1, &gp, f.data(), nullptr, &fx.err) == MULTIACT_OK);
    REQUIRE(multiact_eval_deviation(ev, &TTS_PROMPT, f.data(), 1, 40, &d, &fx.err) == MULTIACT_OK);
    CHECK(rep.backbone.dual == doctest::Approx(d.dual).epsilon(1e-5));
    CHECK(rep.backbone.n_parts == 2);
    int32_t best = -1;
    float best_err = 0;
    std::vector<float> best_f;
    for (int32_t i = 0; i < rep.n_tried; i++) {
        multiact_guidance_params gd = multiact_guidance_default_params();
        gd.mode = MULTIACT_MODE_FIXED;
        gd.layer = 4;
        gd.tstop = 47;
        gd.tokens[0] = rep.tried_tokens[i];
        gd.eta = 200.0f;
        REQUIRE(multiact_generate_guided(fx.s, &TTS_PROMPT, &seed, 1, &gp, &gd, f.data(), nullptr, &fx.err) == MULTIACT_OK);
        REQUIRE(multiact_eval_deviation(ev, &TTS_PROMPT, f.data(), 1, 40, &d, &fx.err) == MULTIACT_OK);
        CHECK(rep.tried[i].dual == doctest::Approx(d.dual).epsilon(1e-4));
        { char b[128]; std::snprintf(b, sizeof b, "token %d err %.9g", (int)rep.tried_tokens[i], (double)d.dual); MESSAGE(b); }
        if (best < 0 || d.dual < best_err) best = i, best_err = d.dual, best_f = f;
    }
    CHECK(rep.winner == best);
    CHECK(rep.err == doctest::Approx(best_err).epsilon(1e-4));
    CHECK(multiact_test::max_abs_diff(out.data(), best_f.data(), per) < 1e-3 * (1 + multiact_test::max_abs(best_f.data(), per)));
    multiact_evaluator_free(ev);
}

TEST_CASE("paramgate rules file: resealed random corruptions are rejected or parse to valid rules, never crash") {
    const std::vector<uint8_t> good = blob_of(sample_rules());
    std::mt19937 rng(3);
    int rejected = 0, checksum = 0;
    for (int trial = 0; trial < 3000; trial++) {
        std::vector<uint8_t> b = good;
        const int flips = 1 + (int)(rng() % 4);
        for (int k = 0; k < flips; k++) b[64 + rng() % (b.size() - 64)] = (uint8_t)rng();
        if (rng() % 4 == 0) b.resize(64 + rng() % (b.size() - 64));
        reseal(&b);
        paramgate_rules r;
        multiact_error err{};
        const multiact_status st = paramgate_parse(b.data(), b.size(), &r, &err);
        checksum += st == MULTIACT_ERR_CHECKSUM;
        if (st != MULTIACT_OK) {
            rejected++;
            CHECK(err.message[0] != '\0');
        } else {
            CHECK(paramgate_validate(r, nullptr) == MULTIACT_OK);
        }
    }
    MESSAGE("resealed rules corruptions rejected: " << rejected << " of 3000");
    CHECK(checksum == 0);  // every rejection came from a check of the contents
    CHECK(rejected > 2000);
    // The header is outside the CRC: corrupt it too, without resealing.
    for (int trial = 0; trial < 2000; trial++) {
        std::vector<uint8_t> b = good;
        const int flips = 1 + (int)(rng() % 3);
        for (int k = 0; k < flips; k++) b[rng() % 64] = (uint8_t)rng();
        paramgate_rules r;
        multiact_error err{};
        if (paramgate_parse(b.data(), b.size(), &r, &err) != MULTIACT_OK) CHECK(err.message[0] != '\0');
        else CHECK(paramgate_validate(r, nullptr) == MULTIACT_OK);
    }
}
