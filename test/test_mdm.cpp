// test_mdm.cpp — one denoiser forward (conditional and unconditional branch)
// against the PyTorch reference (test/ref/mdm_ref.py, nn.TransformerDecoderLayer)
// on the same container weights and the same text states (fixtures of gen_mdm.py).
#include <doctest/doctest.h>

#include <cstdio>
#include <vector>

#include "core/arena.h"
#include "io/mact.h"
#include "model/mdm.h"
#include "core/pool.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::max_abs_diff;
using multiact_test::must_load_npy;

namespace {

struct fwd_result {
    std::vector<float> cond, uncond, cfg, attn;
    int B = 0, T = 0, N = 0;
};

// Runs the fixture forward of `model` (t = 37) with both branches in one pass.
bool run_forward(const std::string& model, int n_threads, fwd_result* r, int attn_layer = -1) {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE_MESSAGE(f.open(fixture("mdm/" + model + ".mact").c_str(), true, true, &err) == MULTIACT_OK, err.message);
    multiact::mdm_model m;
    REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
    const multiact::mdm_hparams& hp = m.hp;
    multiact_test::npy x = must_load_npy(fixture("mdm/fwd_x.npy"));
    multiact_test::npy H = must_load_npy(fixture("mdm/fwd_H_" + std::to_string(hp.text_dim) + ".npy"));
    multiact_test::npy pad = must_load_npy(fixture("mdm/fwd_pad.npy"));
    const int B = (int)x.shape[0], T = (int)x.shape[1], N = (int)H.shape[1];
    std::vector<float> xv = x.f32(), Hv = H.f32();
    std::vector<uint8_t> padv(pad.bytes.begin(), pad.bytes.end());

    multiact::pool* p = n_threads > 1 ? multiact::pool_create(n_threads, &err) : nullptr;
    multiact::arena keep, scratch;
    REQUIRE(multiact::arena_init(&keep, multiact::mdm_text_bytes(hp, B, N) + 64, &err) == MULTIACT_OK);
    const size_t sb = multiact::mdm_scratch_bytes(hp, B, T, N, n_threads);
    const size_t tb = multiact::mdm_text_scratch_bytes(hp, B, N);
    REQUIRE(multiact::arena_init(&scratch, sb > tb ? sb : tb, &err) == MULTIACT_OK);
    multiact::mdm_text text;
    REQUIRE_MESSAGE(multiact::mdm_encode_text(m, p, &keep, &scratch, Hv.data(), padv.data(), B, N, &text, &err) == MULTIACT_OK,
                    err.message);
    CHECK(scratch.used == 0);
    const size_t n = (size_t)B * T * hp.n_features;
    std::vector<float> raw(2 * n), x0(n);
    r->attn.assign((size_t)B * T * N, -1.0f);
    multiact::mdm_step s;
    s.B = B;
    s.T = T;
    s.t = 37;
    s.guidance = 2.5f;
    s.x_t = xv.data();
    s.x0 = x0.data();
    s.text = &text;
    s.raw = raw.data();
    if (attn_layer >= 0) {
        s.attn = r->attn.data();
        s.attn_layer = attn_layer;
    }
    const multiact_status st = multiact::mdm_denoise(m, p, &scratch, s, &err);
    CHECK_MESSAGE(st == MULTIACT_OK, err.message);
    CHECK(scratch.used == 0);
    CHECK(scratch.peak <= sb);
    r->cond.assign(raw.begin(), raw.begin() + (long)n);
    r->uncond.assign(raw.begin() + (long)n, raw.end());
    r->cfg = x0;
    r->B = B;
    r->T = T;
    r->N = N;
    multiact::pool_free(p);
    multiact::arena_free(&keep);
    multiact::arena_free(&scratch);
    return st == MULTIACT_OK;
}

void check_against(const std::string& model, const std::string& ref, double tol, int n_threads = 1) {
    fwd_result r;
    REQUIRE(run_forward(model, n_threads, &r));
    multiact_test::npy c = must_load_npy(fixture("mdm/" + ref + "_fwd_cond.npy"));
    multiact_test::npy u = must_load_npy(fixture("mdm/" + ref + "_fwd_uncond.npy"));
    std::vector<float> cv = c.f32(), uv = u.f32();
    REQUIRE(cv.size() == r.cond.size());
    REQUIRE(uv.size() == r.uncond.size());
    const double ec = max_abs_diff(r.cond.data(), cv.data(), cv.size());
    const double eu = max_abs_diff(r.uncond.data(), uv.data(), uv.size());
    std::printf("[mdm] forward %-10s vs torch(%-9s): cond max abs %.3g, uncond %.3g (|out| max %.3g)\n",
                model.c_str(), ref.c_str(), ec, eu, multiact_test::max_abs(cv.data(), cv.size()));
    CHECK(ec <= tol);
    CHECK(eu <= tol);
    // CFG combination u + s (c - u) of the same pass.
    double ecfg = 0;
    for (size_t i = 0; i < cv.size(); i++) {
        const float want = r.uncond[i] + 2.5f * (r.cond[i] - r.uncond[i]);
        ecfg = std::fmax(ecfg, std::fabs((double)want - r.cfg[i]));
    }
    CHECK(ecfg == 0.0);
}

}  // namespace

TEST_CASE("mdm: one forward matches PyTorch TransformerDecoder, small twin (latent 64), f32") {
    check_against("small_f32", "small_f32", 1e-4);
}

TEST_CASE("mdm: one forward matches PyTorch on a container written by weights_converter/convert.py") {
    check_against("conv_small", "conv_small", 1e-4);
}

TEST_CASE("mdm: one forward matches PyTorch TransformerDecoder, full-size twin, f32, 1 and 2 threads") {
    check_against("full_f32", "full_f32", 1e-4, 1);
    check_against("full_f32", "full_f32", 1e-4, 2);
}

TEST_CASE("mdm: forward with f16 / bf16 / q8_0 storage vs PyTorch on the stored weights and vs f32") {
    // Against PyTorch on the storage-rounded weights: only activation rounding differs
    // (q8_0 also quantizes the activations to 8 bits per block, hence its looser bound).
    check_against("full_f16", "full_f16", 1e-4);
    check_against("full_bf16", "full_bf16", 1e-4);
    check_against("full_q8_0", "full_q8_0", 5e-2);
    // Against the f32 model: reported; bounded loosely (weights are rounded).
    check_against("full_f16", "full_f32", 5e-3);
    check_against("full_bf16", "full_f32", 3e-2);
    check_against("full_q8_0", "full_f32", 1e-1);
}

TEST_CASE("mdm: thread count does not change a single bit") {
    fwd_result a, b;
    REQUIRE(run_forward("full_f32", 1, &a));
    REQUIRE(run_forward("full_f32", 2, &b));
    CHECK(std::memcmp(a.cfg.data(), b.cfg.data(), a.cfg.size() * sizeof(float)) == 0);
    fwd_result c, d;
    REQUIRE(run_forward("full_q8_0", 1, &c));
    REQUIRE(run_forward("full_q8_0", 2, &d));
    CHECK(std::memcmp(c.cfg.data(), d.cfg.data(), c.cfg.size() * sizeof(float)) == 0);
}

TEST_CASE("mdm: recorded cross-attention maps are distributions over the unpadded tokens") {
    fwd_result r;
    REQUIRE(run_forward("small_f32", 1, &r, 3));
    multiact_test::npy pad = must_load_npy(fixture("mdm/fwd_pad.npy"));
    for (int b = 0; b < r.B; b++)
        for (int i = 0; i < r.T; i++) {
            double sum = 0;
            for (int k = 0; k < r.N; k++) {
                const float a = r.attn[((size_t)b * r.T + i) * r.N + k];
                if (pad.bytes[(size_t)b * r.N + k]) CHECK(a == 0.0f);
                CHECK(a >= 0.0f);
                sum += a;
            }
            CHECK(sum == doctest::Approx(1.0).epsilon(1e-5));
        }
}

TEST_CASE("mdm: load rejects a container whose metadata and tensors disagree") {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE(f.open(fixture("mdm/small_f32.mact").c_str(), true, true, &err) == MULTIACT_OK);
    multiact::mdm_model m;
    // The small twin read with the wrong prefix has no MDM metadata at all.
    CHECK(multiact::mdm_load(f, "bert.", &m, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("bert.latent_dim") != std::string::npos);
}
