// test_mdm.cpp — one denoiser forward (conditional and unconditional branch)
// against the PyTorch reference (test/ref/mdm_ref.py, nn.TransformerDecoderLayer)
// on the same container weights and the same text states (fixtures of gen_mdm.py).
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "core/arena.h"
#include "io/mact.h"
#include "cpu/kernels.h"
#include "cpu/ops.h"
#include "model/attention.h"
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
// no_table: compute the step's constants in the pass, as for a timestep past the load-time table.
bool run_forward(const std::string& model, int n_threads, fwd_result* r, int attn_layer = -1, bool no_table = false) {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE_MESSAGE(f.open(fixture("mdm/" + model + ".mact").c_str(), true, true, &err) == MULTIACT_OK, err.message);
    multiact::mdm_model m;
    REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
    CHECK(m.step_rows == m.hp.diffusion_steps);
    if (no_table) m.step_rows = 0;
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
    // Three threads on two cores: which thread takes which chunk varies from run to run.
    fwd_result e;
    REQUIRE(run_forward("full_q8_0", 3, &e));
    CHECK(std::memcmp(c.cfg.data(), e.cfg.data(), c.cfg.size() * sizeof(float)) == 0);
}

TEST_CASE("mdm: the per-step constants made at load equal the ones a pass computes, bit for bit") {
    for (const char* model : {"full_f32", "full_q8_0", "full_f16"}) {
        CAPTURE(model);
        fwd_result a, b;
        REQUIRE(run_forward(model, 2, &a));
        REQUIRE(run_forward(model, 2, &b, -1, true));
        CHECK(std::memcmp(a.cond.data(), b.cond.data(), a.cond.size() * sizeof(float)) == 0);
        CHECK(std::memcmp(a.uncond.data(), b.uncond.data(), a.uncond.size() * sizeof(float)) == 0);
    }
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

// The exact skips of mdm.h against the full computation they replace, layer by
// layer on the small twin: (1) keys/values of the memory E + te projected in
// full vs the per-prompt K_txt/V_txt plus W_v te; (2) the unconditional branch
// (text states zero: every memory row is embed_text.bias + te) through the
// whole attention vs the one vector out_proj(uncond_v + W_v te).
TEST_CASE("mdm: the per-prompt keys/values and the constant unconditional cross-attention equal the full computation") {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE(f.open(fixture("mdm/small_f32.mact").c_str(), true, true, &err) == MULTIACT_OK);
    multiact::mdm_model m;
    REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
    const multiact::mdm_hparams& hp = m.hp;
    multiact_test::npy Hn = must_load_npy(fixture("mdm/fwd_H_" + std::to_string(hp.text_dim) + ".npy"));
    multiact_test::npy pad = must_load_npy(fixture("mdm/fwd_pad.npy"));
    const int B = (int)Hn.shape[0], N = (int)Hn.shape[1], T = 17;
    const int64_t D = hp.latent_dim, hd = D / hp.n_heads, BN = (int64_t)B * N, BT = (int64_t)B * T;
    std::vector<float> Hv = Hn.f32();
    std::vector<uint8_t> padv(pad.bytes.begin(), pad.bytes.end());

    multiact::arena keep, scratch;
    REQUIRE(multiact::arena_init(&keep, multiact::mdm_text_bytes(hp, B, N) + 64, &err) == MULTIACT_OK);
    REQUIRE(multiact::arena_init(&scratch, multiact::mdm_text_scratch_bytes(hp, B, N) + (1 << 20), &err) == MULTIACT_OK);
    multiact::mdm_text text;
    REQUIRE(multiact::mdm_encode_text(m, nullptr, &keep, &scratch, Hv.data(), padv.data(), B, N, &text, &err) == MULTIACT_OK);
    std::vector<float> te((size_t)D);
    REQUIRE(multiact::mdm_timestep_embedding(m, nullptr, &scratch, 37, te.data(), &err) == MULTIACT_OK);

    std::vector<uint8_t> ks(1 << 20);
    std::vector<float> E((size_t)(BN * D)), memc((size_t)(BN * D)), memu((size_t)(BN * D)), kv((size_t)(BN * 2 * D));
    multiact::linear(nullptr, m.embed_text, m.embed_text_b, Hv.data(), hp.text_dim, BN, E.data(), D, ks.data());
    for (int64_t r = 0; r < BN; r++)
        for (int64_t i = 0; i < D; i++) {
            memc[(size_t)(r * D + i)] = E[(size_t)(r * D + i)] + te[(size_t)i];
            memu[(size_t)(r * D + i)] = m.embed_text_b[i] + te[(size_t)i];
        }
    std::vector<float> hq((size_t)(BT * D)), q((size_t)(BT * D)), o((size_t)(BT * D)), full((size_t)(BT * D)),
        fast((size_t)(BT * D)), vte((size_t)D), urow((size_t)(2 * D)), scores((size_t)(T * N));
    for (size_t i = 0; i < hq.size(); i++) hq[i] = std::sin(0.37f * (float)i) * 1.5f;

    auto attend = [&](const float* K, const float* V, float* out) {
        multiact::attention_args a;
        a.n_seq = B; a.heads = hp.n_heads; a.head_dim = hd; a.Tq = T; a.Tk = N;
        a.q = q.data(); a.ldq = D; a.q_seq = T * D;
        a.k = K; a.ldk = 2 * D; a.k_seq = N * 2 * D;
        a.v = V; a.ldv = 2 * D; a.v_seq = N * 2 * D;
        a.o = out; a.ldo = D; a.o_seq = T * D;
        a.mask = padv.data(); a.mask_seq = N;
        a.scores = scores.data(); a.n_slots = 1; a.slot_floats = T * N; a.scale = 1.0f / std::sqrt((float)hd);
        multiact::attention(nullptr, a);
    };
    auto rel = [&](const std::vector<float>& a, const std::vector<float>& b, size_t n) {
        return max_abs_diff(a.data(), b.data(), n) / multiact_test::max_abs(a.data(), n);
    };
    double worst_c = 0, worst_u = 0;
    for (int l = 0; l < hp.n_layers; l++) {
        const multiact::mdm_layer& L = m.layers[l];
        multiact::linear(nullptr, L.ca_q, L.ca_q_b, hq.data(), D, BT, q.data(), D, ks.data());
        multiact::linear(nullptr, L.ca_v, nullptr, te.data(), D, 1, vte.data(), D, ks.data());
        // (1) conditional: full memory vs the per-prompt part + W_v te
        multiact::linear(nullptr, L.ca_kv, L.ca_kv_b, memc.data(), D, BN, kv.data(), 2 * D, ks.data());
        attend(kv.data(), kv.data() + D, o.data());
        multiact::linear(nullptr, L.ca_out, L.ca_out_b, o.data(), D, BT, full.data(), D, ks.data());
        attend(text.kv[l], text.kv[l] + D, o.data());
        multiact::add_row_broadcast(o.data(), BT, D, vte.data());
        multiact::linear(nullptr, L.ca_out, L.ca_out_b, o.data(), D, BT, fast.data(), D, ks.data());
        const double ec = rel(full, fast, full.size());
        // (2) unconditional: the whole attention over identical rows vs one vector
        multiact::linear(nullptr, L.ca_kv, L.ca_kv_b, memu.data(), D, BN, kv.data(), 2 * D, ks.data());
        attend(kv.data(), kv.data() + D, o.data());
        multiact::linear(nullptr, L.ca_out, L.ca_out_b, o.data(), D, BT, full.data(), D, ks.data());
        for (int64_t i = 0; i < D; i++) urow[(size_t)i] = m.uncond_v[(size_t)(l * D + i)] + vte[(size_t)i];
        multiact::linear(nullptr, L.ca_out, L.ca_out_b, urow.data(), D, 1, urow.data() + D, D, ks.data());
        for (int64_t r = 0; r < BT; r++) std::memcpy(&fast[(size_t)(r * D)], urow.data() + D, (size_t)D * sizeof(float));
        const double eu = rel(full, fast, full.size());
        CHECK(ec <= 1e-6);
        CHECK(eu <= 1e-6);
        worst_c = std::fmax(worst_c, ec);
        worst_u = std::fmax(worst_u, eu);
    }
    std::printf("[mdm] exact skips vs full cross-attention: cond rel %.3g, uncond rel %.3g\n", worst_c, worst_u);
    multiact::arena_free(&keep);
    multiact::arena_free(&scratch);
}
