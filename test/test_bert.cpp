// test_bert.cpp — the DistilBERT encoder against the PyTorch reference
// (test/ref/distilbert_ref.py, fixtures from test/ref/gen_bert.py).
//
// The published check (HF DistilBertModelIntergrationTest, docs/backbone.md §5.4) needs
// the real distilbert-base-uncased weights, which are not available here; the
// twins below have seeded random weights, so that check is not reproduced.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "text/bert.h"
#include "test_util.h"

namespace {

const char* const kStorages[] = {"f32", "f16", "bf16", "q8_0"};

struct model_file {
    multiact::mact_file f;
    multiact::bert_model m;
};

// Opens bert/<name>.mact and loads it (fails the test when missing).
bool open_model(const std::string& name, model_file* mf) {
    multiact_error err{};
    const std::string path = multiact_test::fixture("bert/" + name + ".mact");
    multiact_status st = mf->f.open(path.c_str(), true, true, &err);
    INFO("opening ", path, ": ", err.message);
    REQUIRE(st == MULTIACT_OK);
    st = multiact::bert_load(mf->f, "bert.", &mf->m, &err);
    INFO("bert_load ", path, ": ", err.message);
    REQUIRE(st == MULTIACT_OK);
    return true;
}

struct batch {
    int32_t B = 0, n = 0;
    std::vector<int32_t> ids;
    std::vector<uint8_t> mask;
    std::vector<int32_t> lens;
};

batch load_batch() {
    batch b;
    multiact_test::npy ids = multiact_test::must_load_npy(multiact_test::fixture("bert/ids.npy"));
    multiact_test::npy mask = multiact_test::must_load_npy(multiact_test::fixture("bert/mask.npy"));
    REQUIRE(ids.shape.size() == 2);
    REQUIRE(mask.shape == ids.shape);
    b.B = (int32_t)ids.shape[0];
    b.n = (int32_t)ids.shape[1];
    for (int64_t v : ids.i64()) b.ids.push_back((int32_t)v);
    for (int64_t v : mask.i64()) b.mask.push_back((uint8_t)v);
    for (int32_t r = 0; r < b.B; r++) {
        int32_t len = 0;
        for (int32_t t = 0; t < b.n; t++) len += b.mask[(size_t)r * b.n + t];
        b.lens.push_back(len);
    }
    return b;
}

// last_hidden_state of the C++ encoder for ids/mask [B][n].
std::vector<float> encode(const multiact::bert_model& m, int threads, const int32_t* ids, const uint8_t* mask, int32_t B,
                          int32_t n) {
    multiact_error err{};
    multiact::pool* p = threads > 1 ? multiact::pool_create(threads, &err) : nullptr;
    if (threads > 1) REQUIRE(p != nullptr);
    multiact::arena a;
    REQUIRE(multiact::arena_init(&a, multiact::bert_scratch_bytes(m.hp, n, B), &err) == MULTIACT_OK);
    std::vector<float> out((size_t)B * n * m.hp.dim, -1.0f);
    const multiact_status st = multiact::bert_forward(m, p, &a, ids, mask, B, n, out.data(), &err);
    INFO(err.message);
    CHECK(st == MULTIACT_OK);
    CHECK(a.used == 0);
    multiact::arena_free(&a);
    multiact::pool_free(p);
    return out;
}

std::vector<float> encode(const multiact::bert_model& m, int threads, const batch& b) {
    return encode(m, threads, b.ids.data(), b.mask.data(), b.B, b.n);
}

// ref_<name>.npy, PyTorch's last_hidden_state [B][n][dim] for the batch.
std::vector<float> ref(const std::string& name, const batch& b, int32_t dim) {
    multiact_test::npy r = multiact_test::must_load_npy(multiact_test::fixture("bert/ref_" + name + ".npy"));
    REQUIRE(r.shape == std::vector<int64_t>{b.B, b.n, dim});
    return r.f32();
}

// Max abs error over every row (real and pad).
double max_err(const std::vector<float>& a, const std::vector<float>& b) {
    REQUIRE(a.size() == b.size());
    return multiact_test::max_abs_diff(a.data(), b.data(), a.size());
}
double mean_err(const std::vector<float>& a, const std::vector<float>& b) {
    REQUIRE(a.size() == b.size());
    double sum = 0;
    for (size_t i = 0; i < a.size(); i++) sum += std::fabs((double)a[i] - (double)b[i]);
    return sum / (double)a.size();
}

// Parity on one twin: every storage type against PyTorch on the same
// (storage-rounded) weights; the error against the f32 weights is reported.
void parity(const char* twin) {
    const batch b = load_batch();
    for (const char* s : kStorages) {
        const std::string name = std::string(twin) + "_" + s;
        CAPTURE(name);
        model_file mf;
        open_model(name, &mf);
        const int32_t D = mf.m.hp.dim;
        const std::vector<float> got = encode(mf.m, 2, b);
        const std::vector<float> stored = ref(name, b, D);
        const double e_same = max_err(got, stored);
        const double e_src = max_err(got, ref(std::string(twin) + "_src", b, D));
        const double scale = multiact_test::max_abs(got.data(), got.size());
        MESSAGE(name << ": max|err| vs PyTorch on the stored weights " << e_same << ", vs the f32 weights " << e_src
                     << " (max|h| " << scale << ")");
        if (std::strcmp(s, "q8_0") == 0) {
            // Q8_0 linears also round their inputs to Q8_0 (kernels.h); PyTorch on the
            // dequantized weights does not. ref_<twin>_q8_0_actq is PyTorch with that input
            // rounding. Rounding to a 1/127 grid is discontinuous: a 1e-6 difference flips
            // some codes and, layer after layer, decorrelates two runs down to the size of
            // the rounding noise itself (seen on the full twin, also between two PyTorch runs
            // whose weights differ by 1e-6). So the bound is that noise floor, not 1e-4.
            const std::vector<float> actq = ref(name + "_actq", b, D);
            const double floor_max = max_err(actq, stored), floor_mean = mean_err(actq, stored);
            const double m_same = mean_err(got, stored);
            MESSAGE(name << ": vs PyTorch with Q8_0 inputs max|err| " << max_err(got, actq) << " mean "
                         << mean_err(got, actq) << "; vs the stored weights mean " << m_same
                         << "; noise floor |actq - stored| max " << floor_max << " mean " << floor_mean);
            CHECK(e_same <= 1.5 * floor_max + 1e-4);
            CHECK(m_same <= 1.5 * floor_mean + 1e-5);
        } else {
            CHECK(e_same <= 1e-4);
        }
        CHECK(e_src <= (std::strcmp(s, "f32") == 0 ? 1e-4 : 0.5));
        if (std::strcmp(s, "f32") == 0) CHECK(e_src == e_same);  // the f32 container is the source exactly
    }
}

}  // namespace

TEST_CASE("bert: small twin matches PyTorch for every storage type") { parity("small"); }

TEST_CASE("bert: full-size twin matches PyTorch for every storage type") { parity("full"); }

TEST_CASE("bert: head_dim 24 (scale not a power of two) matches PyTorch") {
    const batch b = load_batch();
    model_file mf;
    open_model("odd_f32", &mf);
    CHECK(mf.m.hp.dim / mf.m.hp.n_heads == 24);
    const std::vector<float> got = encode(mf.m, 1, b);
    const double e = max_err(got, ref("odd_f32", b, mf.m.hp.dim));
    MESSAGE("odd_f32: max|err| " << e);
    CHECK(e <= 1e-4);
}

TEST_CASE("bert: the HF integration-test input (key 0 masked) matches PyTorch on the full twin") {
    // Same ids/mask as HF's test; the expected numbers there need the real weights (not here).
    multiact_test::npy ids = multiact_test::must_load_npy(multiact_test::fixture("bert/hf_ids.npy"));
    multiact_test::npy mask = multiact_test::must_load_npy(multiact_test::fixture("bert/hf_mask.npy"));
    REQUIRE(ids.shape == std::vector<int64_t>{1, 11});
    std::vector<int32_t> iv;
    std::vector<uint8_t> mv;
    for (int64_t v : ids.i64()) iv.push_back((int32_t)v);
    for (int64_t v : mask.i64()) mv.push_back((uint8_t)v);
    REQUIRE(mv[0] == 0);
    model_file mf;
    open_model("full_f32", &mf);
    const std::vector<float> got = encode(mf.m, 2, iv.data(), mv.data(), 1, 11);
    multiact_test::npy r = multiact_test::must_load_npy(multiact_test::fixture("bert/ref_full_f32_hf.npy"));
    REQUIRE(r.shape == std::vector<int64_t>{1, 11, mf.m.hp.dim});
    const double e = max_err(got, r.f32());
    MESSAGE("full_f32, HF input: max|err| " << e);
    CHECK(e <= 1e-4);
}

TEST_CASE("bert: padded batch equals unpadded per-prompt runs on the real tokens") {
    const batch b = load_batch();
    REQUIRE(b.B >= 2);
    bool lengths_differ = false;
    for (int32_t r = 1; r < b.B; r++) lengths_differ = lengths_differ || b.lens[r] != b.lens[0];
    REQUIRE(lengths_differ);
    for (const char* s : {"f32", "q8_0"}) {
        model_file mf;
        open_model(std::string("small_") + s, &mf);
        const int32_t D = mf.m.hp.dim;
        const std::vector<float> padded = encode(mf.m, 2, b);
        double worst = 0;
        for (int32_t r = 0; r < b.B; r++) {
            const int32_t len = b.lens[r];
            // right padding: the real tokens are the first len positions
            for (int32_t t = 0; t < len; t++) REQUIRE(b.mask[(size_t)r * b.n + t] == 1);
            std::vector<uint8_t> ones((size_t)len, 1);
            const std::vector<float> alone = encode(mf.m, 2, b.ids.data() + (size_t)r * b.n, ones.data(), 1, len);
            worst = std::max(worst, multiact_test::max_abs_diff(alone.data(), padded.data() + (size_t)r * b.n * D,
                                                          (size_t)len * D));
        }
        MESSAGE("small_" << std::string(s) << ": padded vs unpadded max|diff| " << worst);
        CHECK(worst <= 1e-5);
    }
}

TEST_CASE("bert: 1 and 2 threads give identical bits") {
    const batch b = load_batch();
    for (const char* s : kStorages) {
        CAPTURE(s);
        model_file mf;
        open_model(std::string("small_") + s, &mf);
        const std::vector<float> one = encode(mf.m, 1, b);
        const std::vector<float> two = encode(mf.m, 2, b);
        const std::vector<float> three = encode(mf.m, 3, b);
        CHECK(std::memcmp(one.data(), two.data(), one.size() * sizeof(float)) == 0);
        CHECK(std::memcmp(one.data(), three.data(), one.size() * sizeof(float)) == 0);
    }
}

TEST_CASE("bert: bad input is rejected with a status and a message") {
    model_file mf;
    open_model("small_f32", &mf);
    const multiact::bert_model& m = mf.m;
    multiact_error err{};
    const int32_t n = 4;
    int32_t ids[2 * n] = {101, 2000, 2001, 102, 101, 2000, 102, 0};
    uint8_t mask[2 * n] = {1, 1, 1, 1, 1, 1, 1, 0};
    std::vector<float> out((size_t)2 * m.hp.max_positions * m.hp.dim);
    multiact::arena a;
    REQUIRE(multiact::arena_init(&a, multiact::bert_scratch_bytes(m.hp, m.hp.max_positions + 1, 2), &err) == MULTIACT_OK);

    SUBCASE("well-formed input passes") { CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, out.data(), &err) == MULTIACT_OK); }
    SUBCASE("more tokens than positions") {
        std::vector<int32_t> many((size_t)m.hp.max_positions + 1, 2000);
        std::vector<uint8_t> ones(many.size(), 1);
        CHECK(multiact::bert_forward(m, nullptr, &a, many.data(), ones.data(), 1, (int32_t)many.size(), out.data(), &err) ==
              MULTIACT_ERR_INVALID_ARG);
        CHECK(std::string(err.message).find("positions") != std::string::npos);
    }
    SUBCASE("token id outside the vocabulary") {
        ids[5] = m.hp.vocab_size;
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(std::string(err.message).find("vocabulary") != std::string::npos);
        ids[5] = -1;
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    }
    SUBCASE("a sequence with every token masked") {
        for (int t = 0; t < n; t++) mask[n + t] = 0;
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    }
    SUBCASE("mask value other than 0/1, empty batch, null pointers") {
        mask[2] = 7;
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        mask[2] = 1;
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 0, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, 0, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(multiact::bert_forward(m, nullptr, &a, nullptr, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(multiact::bert_forward(m, nullptr, nullptr, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(multiact::bert_forward(m, nullptr, &a, ids, mask, 2, n, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    }
    SUBCASE("scratch arena too small, exactly large enough") {
        const size_t need = multiact::bert_scratch_bytes(m.hp, n, 2);
        multiact::arena small;
        REQUIRE(multiact::arena_init(&small, need - 4096, &err) == MULTIACT_OK);
        small.used = small.cap - (need - 4096);  // exactly need - 4096 usable bytes
        const size_t before = small.used;
        CHECK(multiact::bert_forward(m, nullptr, &small, ids, mask, 2, n, out.data(), &err) == MULTIACT_ERR_OUT_OF_MEMORY);
        CHECK(small.used == before);
        multiact::arena_free(&small);
        std::vector<uint8_t> mem(need);
        multiact::arena exact;
        multiact::arena_init_external(&exact, mem.data(), mem.size());
        CHECK(multiact::bert_forward(m, nullptr, &exact, ids, mask, 2, n, out.data(), &err) == MULTIACT_OK);
        CHECK(exact.used == 0);
    }
    CHECK(a.used == 0);
    multiact::arena_free(&a);
}

TEST_CASE("bert: bert_load names what is wrong in a container") {
    // bad_<what>.mact: the odd twin with one defect each (gen_bert.py).
    struct bad { const char* file; const char* needle; };
    const bad cases[] = {
        {"bad_missing_tensor", "transformer.layer.1.ffn.lin2.bias"},
        {"bad_shape", "attention.k_lin.weight"},
        {"bad_norm_type", "sa_layer_norm.weight"},
        {"bad_pos_type", "position_embeddings"},
        {"bad_missing_key", "n_heads"},
        {"bad_heads", "n_heads"},
    };
    for (const bad& c : cases) {
        CAPTURE(c.file);
        multiact::mact_file f;
        multiact_error err{};
        const std::string path = multiact_test::fixture(std::string("bert/") + c.file + ".mact");
        REQUIRE(f.open(path.c_str(), false, true, &err) == MULTIACT_OK);
        multiact::bert_model m;
        CHECK(multiact::bert_load(f, "bert.", &m, &err) == MULTIACT_ERR_MODEL);
        INFO(err.message);
        CHECK(std::string(err.message).find(c.needle) != std::string::npos);
    }
    // A good container read with the wrong prefix fails the same way.
    model_file good;
    open_model("odd_f32", &good);
    multiact::bert_model m;
    multiact_error err{};
    CHECK(multiact::bert_load(good.f, "mdm.", &m, &err) == MULTIACT_ERR_MODEL);
}
