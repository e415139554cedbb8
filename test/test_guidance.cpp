// test_guidance.cpp — MultiAct guidance against PyTorch autograd on the same
// weights (test/ref/gen_guidance.py): attention maps, ∇_{x_t} L_atn, x_t after
// 18 iterations, a full guided generation; A&E* raises its own score.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "cpu/kernels.h"
#include "guide/guidance.h"
#include "guide/tweights.h"
#include "model/mdm.h"
#include "model/sampler.h"
#include "model/schedule.h"
#include "test_util.h"

using multiact_test::fixture;
using multiact_test::must_load_npy;

namespace {

struct guided_model {
    multiact::mact_file f;
    multiact::mdm_model m;
    multiact::arena keep, scratch, work, tw_arena;
    multiact::guide_tweights tw;
    multiact::mdm_text text;
    std::vector<uint8_t> pad;
    std::vector<float> H;
    multiact::guide_step_consts c;

    explicit guided_model(const std::string& name) {
        multiact_error err{};
        REQUIRE_MESSAGE(f.open(fixture("mdm/" + name + ".mact").c_str(), true, false, &err) == MULTIACT_OK, err.message);
        REQUIRE_MESSAGE(multiact::mdm_load(f, "mdm.", &m, &err) == MULTIACT_OK, err.message);
        const int32_t B = 2, N = 9, T = 96;
        REQUIRE(multiact::arena_init(&keep, multiact::mdm_text_bytes(m.hp, B, N) + multiact::guide_consts_bytes(m.hp), &err) == MULTIACT_OK);
        REQUIRE(multiact::arena_init(&scratch, multiact::mdm_scratch_bytes(m.hp, B, T, N, 1) + multiact::mdm_text_scratch_bytes(m.hp, B, N),
                               &err) == MULTIACT_OK);
        REQUIRE(multiact::arena_init(&work, multiact::guide_arena_bytes(m.hp, T, N, m.hp.n_layers - 1, 1, 2), &err) == MULTIACT_OK);
        H = must_load_npy(fixture("guidance/g_H_" + std::to_string(m.hp.text_dim) + ".npy")).f32();
        auto p = must_load_npy(fixture("guidance/g_pad.npy"));
        pad.assign(p.bytes.begin(), p.bytes.end());
        REQUIRE_MESSAGE(multiact::mdm_encode_text(m, nullptr, &keep, &scratch, H.data(), pad.data(), B, N, &text, &err) == MULTIACT_OK,
                        err.message);
        c.wv_te = keep.alloc_n<float>((size_t)m.hp.n_layers * m.hp.latent_dim);
        REQUIRE(c.wv_te != nullptr);
    }
    // Backward products through transposed copies in the file's storage type.
    void use_tweights(multiact::type copy = multiact::TYPE_COUNT) {
        multiact_error err{};
        const int32_t last = m.hp.n_layers - 1;
        REQUIRE(multiact::arena_init(&tw_arena, multiact::tweights_bytes(m, last, copy) + 64, &err) == MULTIACT_OK);
        REQUIRE_MESSAGE(multiact::tweights_build(m, last, &tw_arena, &tw, &err, copy) == MULTIACT_OK, err.message);
        c.tw = &tw;
    }
    ~guided_model() {
        multiact::arena_free(&keep);
        multiact::arena_free(&scratch);
        multiact::arena_free(&work);
        multiact::arena_free(&tw_arena);
    }
};

double rel_err(const std::vector<float>& a, const std::vector<float>& ref) {
    REQUIRE(a.size() == ref.size());
    const double scale = multiact_test::max_abs(ref.data(), ref.size());
    return multiact_test::max_abs_diff(a.data(), ref.data(), a.size()) / (scale > 0 ? scale : 1.0);
}

// gen_guidance.py's θ = (m = 3, ℓ = 5) and φ = (η = 50, r = 18): the random
// twins' attention gradients are tiny, so η is large enough to move x_t.
multiact::guide_params paper_params() {
    multiact::guide_params gp;
    gp.layer = 5;
    gp.tokens[0] = 3;
    gp.eta = 50.0f;
    gp.iters = 18;
    return gp;
}

void check_model(const std::string& name, double tol_grad, double tol_x18, double tol_attn, double tol_loss,
                 bool tweights = false) {
    guided_model G(name);
    if (tweights) G.use_tweights();
    multiact_error err{};
    const int32_t T = 96, F = 263;
    std::vector<float> x = must_load_npy(fixture("guidance/g_x.npy")).f32();
    std::vector<float> x1(x.begin() + T * F, x.end());  // sample 1: the padded text
    REQUIRE(multiact::guide_prepare_step(G.m, nullptr, &G.scratch, 49, &G.c, &err) == MULTIACT_OK);

    // Attention maps of every layer from the denoiser's capture (conditional pass).
    const auto ref_attn = must_load_npy(fixture("guidance/" + name + "_attn.npy"));
    const int32_t L = G.m.hp.n_layers, N = 9;
    REQUIRE(ref_attn.numel() == (int64_t)L * 2 * T * N);
    const std::vector<float> ra = ref_attn.f32();
    double worst_attn = 0;
    for (int32_t l = 0; l < L; l++) {
        std::vector<float> x0((size_t)2 * T * F), attn((size_t)2 * T * N);
        multiact::mdm_step s;
        s.B = 2;
        s.T = T;
        s.t = 49;
        s.branches = multiact::MDM_COND_ONLY;
        s.x_t = x.data();
        s.x0 = x0.data();
        s.text = &G.text;
        s.attn = attn.data();
        s.attn_layer = l;
        REQUIRE_MESSAGE(multiact::mdm_denoise(G.m, nullptr, &G.scratch, s, &err) == MULTIACT_OK, err.message);
        worst_attn = std::fmax(worst_attn, multiact_test::max_abs_diff(attn.data(), ra.data() + (size_t)l * 2 * T * N, attn.size()));
    }
    MESSAGE(name, ": attention maps max abs error ", worst_attn);
    CHECK(worst_attn <= tol_attn);

    // ∇_{x_t} L_atn at one guided step.
    float loss = 0;
    std::vector<float> grad((size_t)T * F);
    const multiact::guide_params gp = paper_params();
    REQUIRE_MESSAGE(multiact::guide_multiact_grad(G.m, nullptr, &G.work, G.text, 1, G.c, x1.data(), T, gp, &loss, grad.data(),
                                            &err) == MULTIACT_OK,
                    err.message);
    const float ref_loss = must_load_npy(fixture("guidance/" + name + "_loss.npy")).f32()[0];
    const double eg = rel_err(grad, must_load_npy(fixture("guidance/" + name + "_grad.npy")).f32());
    MESSAGE(name, ": loss ", loss, " (PyTorch ", ref_loss, "), gradient relative error ", eg);
    CHECK(loss == doctest::Approx(ref_loss).epsilon(tol_loss));
    CHECK(eg <= tol_grad);

    // x_t after the 18 iterations.
    std::vector<float> losses((size_t)gp.iters);
    const std::vector<float> x_before = x1;
    REQUIRE(multiact::guide_multiact(G.m, nullptr, &G.work, G.text, 1, G.c, x1.data(), T, gp, losses.data(), &err) == MULTIACT_OK);
    const auto ref18 = must_load_npy(fixture("guidance/" + name + "_x18.npy")).f32();
    const double e18 = multiact_test::max_abs_diff(x1.data(), ref18.data(), ref18.size());
    MESSAGE(name, ": x_t after 18 iterations max abs error ", e18, "; loss ", losses[0], " -> ", losses[gp.iters - 1]);
    CHECK(e18 <= tol_x18);
    // The displacement itself (x18 − x) agrees, not only x18 (it can be small).
    std::vector<float> moved(x1.size()), moved_ref(x1.size());
    for (size_t i = 0; i < x1.size(); i++) {
        moved[i] = x1[i] - x_before[i];
        moved_ref[i] = ref18[i] - x_before[i];
    }
    const double ed = rel_err(moved, moved_ref);
    MESSAGE(name, ": displacement max ", multiact_test::max_abs(moved_ref.data(), moved_ref.size()), ", relative error ", ed);
    CHECK(ed <= tol_grad * 10);
    CHECK(losses[gp.iters - 1] < losses[0]);  // guidance lowers its own loss
}

}  // namespace

TEST_CASE("guidance: MultiAct gradient, iterations and attention maps match PyTorch autograd (small twin, f32)") {
    check_model("small_f32", 1e-4, 1e-4, 1e-5, 1e-5);
}

TEST_CASE("guidance: MultiAct gradient, iterations and attention maps match PyTorch autograd (full twin, f32)") {
    check_model("full_f32", 1e-4, 1e-4, 1e-5, 1e-5);
}

TEST_CASE("guidance: q8_0 storage against PyTorch on the stored weights (activations quantized: looser)") {
    // The reference runs f32 activations; the C++ rounds every linear input to
    // Q8_0, which moved the loss by 4.7e-5 relative on a 2-core AVX2 machine.
    check_model("full_q8_0", 2e-2, 2e-3, 2e-3, 2e-4);
}

TEST_CASE("guidance: a q8_0 file's transposed bf16 panels equal linear_bf16_pack of its dequantized transpose") {
    guided_model G("full_q8_0");
    G.use_tweights();
    REQUIRE(G.tw.dot);
    const multiact::mdm_layer& L = G.m.layers[2];
    const multiact::weight* pairs[][2] = {{&L.sa_qkv, &G.tw.sa_qkv[2]}, {&L.lin2, &G.tw.lin2[2]}, {&G.m.layers[0].ca_out, &G.tw.ca_out[0]}};
    for (auto& wt : pairs) {
        const multiact::weight& W = *wt[0];
        REQUIRE(W.typ == multiact::TYPE_Q8_0);
        CAPTURE(W.rows);
        CAPTURE(W.cols);
        // Wᵀ in f32, built element by element from the dequantized rows.
        std::vector<float> row((size_t)W.cols), t((size_t)W.rows * W.cols);
        for (int64_t r = 0; r < W.rows; r++) {
            multiact::dequantize_row(W.typ, static_cast<const uint8_t*>(W.data) + r * multiact::row_bytes(W.typ, W.cols),
                                     row.data(), W.cols);
            for (int64_t c = 0; c < W.cols; c++) t[(size_t)(c * W.rows + r)] = row[(size_t)c];
        }
        multiact::weight tf;
        tf.typ = multiact::TYPE_F32;
        tf.rows = W.cols;
        tf.cols = W.rows;
        tf.data = t.data();
        const size_t bytes = multiact::linear_bf16_pack_bytes(tf);
        REQUIRE(bytes > 0);
        std::vector<uint32_t> want(bytes / 4 + 16);
        uint32_t* w64 = reinterpret_cast<uint32_t*>((reinterpret_cast<uintptr_t>(want.data()) + 63) & ~(uintptr_t)63);
        multiact::linear_bf16_pack(tf, w64);
        CHECK(wt[1]->rows == W.cols);
        CHECK(wt[1]->cols == W.rows);
        CHECK(std::memcmp(wt[1]->data, w64, bytes) == 0);
    }
}

TEST_CASE("guidance: q8_0 with the backward through transposed copies against PyTorch on the stored weights") {
    // Same tolerances as the f32 backward above: the bf16 copies round each
    // weight once more (2^-9 relative), well inside the activations' Q8_0 rounding.
    check_model("full_q8_0", 2e-2, 2e-3, 2e-3, 2e-4, true);
}

namespace {

// ∇x of one guided step with and without transposed copies (same weights),
// as the relative error of the former against the latter.
double own_type_grad_error(const char* name, multiact::type copy) {
    guided_model A(name), B(name);
    B.use_tweights(copy);
    multiact_error err{};
    const int32_t T = 96, F = 263;
    std::vector<float> x = must_load_npy(fixture("guidance/g_x.npy")).f32();
    std::vector<float> x1(x.begin() + T * F, x.end());
    REQUIRE(multiact::guide_prepare_step(A.m, nullptr, &A.scratch, 49, &A.c, &err) == MULTIACT_OK);
    REQUIRE(multiact::guide_prepare_step(B.m, nullptr, &B.scratch, 49, &B.c, &err) == MULTIACT_OK);
    const multiact::guide_params gp = paper_params();
    float la = 0, lb = 0;
    std::vector<float> ga((size_t)T * F), gb((size_t)T * F);
    REQUIRE_MESSAGE(multiact::guide_multiact_grad(A.m, nullptr, &A.work, A.text, 1, A.c, x1.data(), T, gp, &la, ga.data(), &err) ==
                        MULTIACT_OK,
                    err.message);
    REQUIRE_MESSAGE(multiact::guide_multiact_grad(B.m, nullptr, &B.work, B.text, 1, B.c, x1.data(), T, gp, &lb, gb.data(), &err) ==
                        MULTIACT_OK,
                    err.message);
    CHECK(la == lb);  // the forward is the same computation
    const double e = rel_err(gb, ga);
    MESSAGE(std::string(name), " (copies ", std::string(multiact::type_name(copy == multiact::TYPE_COUNT ? multiact::tweights_type(A.m.layers[0].lin1.typ) : copy)),
            std::string(B.tw.dot ? ", bf16 dot" : ""), "): own-type backward vs f32 backward, gradient relative error ", e);
    return e;
}

}  // namespace

TEST_CASE("guidance: the backward through transposed copies matches the f32 backward on the same weights") {
    // f16 / bf16 files: the copies hold the same values, only the summation
    // order differs (a partial sum per 64-row tile versus one sum over K <= 1536
    // terms): a few f32 ulps per product, < 1e-5 relative after the ~36
    // products of layers 0…5. The error must be non-zero: the copies are used.
    for (const char* name : {"full_f16", "full_bf16"}) {
        const double e = own_type_grad_error(name, multiact::TYPE_COUNT);
        CHECK(e <= 1e-5);
        CHECK(e > 0.0);
    }
    // q8_0 files, bf16 copies: each weight rounded once to 8 mantissa bits,
    // |error| <= 2^-9 relative (RMS 2^-9/√3 ≈ 0.11 %); independent roundings
    // over the K terms of a product keep that relative size, and ~36 products
    // in series add in quadrature (√36 ≈ 6): ≈ 0.7 % RMS of an entry, bounded
    // here by 1e-2 of the largest entry. The default copies are the bf16 dot's
    // panels, which round the gradient rows to bf16 as well (2^-9 relative
    // each, the same size again: at most √2 more); a plain bf16 matrix
    // (TYPE_BF16) keeps the gradients f32. Both stay under 1e-2.
    const double e_bf16 = own_type_grad_error("full_q8_0", multiact::TYPE_COUNT);
    CHECK(e_bf16 <= 1e-2);
    CHECK(e_bf16 > 0.0);
    const double e_plain = own_type_grad_error("full_q8_0", multiact::TYPE_BF16);
    CHECK(e_plain <= 1e-2);
    CHECK(e_plain != e_bf16);  // the default is the dot form
    // The int8 alternative (why the copies are not q8_0): rounding the gradient
    // rows to Q8_0 in the product loses the small entries of blocks dominated by
    // one large entry; measured 16 % of the largest entry.
    const double e_q8 = own_type_grad_error("full_q8_0", multiact::TYPE_Q8_0);
    CHECK(e_q8 > 4 * e_bf16);
}

namespace {

// Two samples on one tape (guide_multiact_batch) against each alone: the
// matrix products see both samples' rows, the attentions each its own frames
// and text (sample 1's is padded), so every bit must agree; sample 1 alone is
// the PyTorch-checked gradient of check_model. Run at 1, 2 and 3 threads, for the
// f32 backward and the q8_0 file's transposed copies.
void check_batched(const std::string& name, bool tweights) {
    guided_model G(name);
    if (tweights) G.use_tweights();
    multiact_error err{};
    const int32_t T = 96, F = 263, N = 9;
    multiact::arena work2;
    REQUIRE(multiact::arena_init(&work2, multiact::guide_arena_bytes(G.m.hp, T, N, 5, 2, 2), &err) == MULTIACT_OK);
    std::vector<float> x = must_load_npy(fixture("guidance/g_x.npy")).f32();
    REQUIRE(x.size() == (size_t)2 * T * F);
    REQUIRE(multiact::guide_prepare_step(G.m, nullptr, &G.scratch, 49, &G.c, &err) == MULTIACT_OK);
    multiact::guide_params gp[2] = {paper_params(), paper_params()};
    gp[0].tokens[0] = 2;  // each sample its own token, sample 0 two of them
    gp[0].n_tokens = 2;
    gp[0].tokens[1] = 5;
    gp[0].iters = gp[1].iters = 4;  // the property is per iteration; four keep the test short
    gp[1].eta = 30.0f;
    multiact::pool* p2 = multiact::pool_create(2, &err);
    multiact::pool* p3 = multiact::pool_create(3, &err);  // more threads than cores on a 2-core machine
    REQUIRE(p2 != nullptr);
    REQUIRE(p3 != nullptr);
    std::vector<float> g_first;
    for (multiact::pool* p : {(multiact::pool*)nullptr, p2, p3}) {
        std::vector<float> g_batch((size_t)2 * T * F), g_one((size_t)2 * T * F);
        float l_batch[2] = {0, 0}, l_one[2] = {0, 0};
        REQUIRE_MESSAGE(multiact::guide_multiact_grad_batch(G.m, p, &work2, G.text, 0, 2, G.c, x.data(), T, gp, l_batch,
                                                            g_batch.data(), &err) == MULTIACT_OK,
                        err.message);
        for (int32_t b = 0; b < 2; b++)
            REQUIRE(multiact::guide_multiact_grad(G.m, p, &G.work, G.text, b, G.c, x.data() + (size_t)b * T * F, T, gp[b],
                                                  &l_one[b], g_one.data() + (size_t)b * T * F, &err) == MULTIACT_OK);
        CHECK(l_batch[0] == l_one[0]);
        CHECK(l_batch[1] == l_one[1]);
        CHECK(l_batch[0] != l_batch[1]);
        CHECK(multiact_test::max_abs_diff(g_batch.data(), g_one.data(), g_batch.size()) == 0.0);
        CHECK(multiact_test::max_abs(g_batch.data(), g_batch.size()) > 0.0);
        if (g_first.empty()) g_first = g_batch;
        CHECK(std::memcmp(g_first.data(), g_batch.data(), g_batch.size() * sizeof(float)) == 0);  // any thread count
        // Four iterations of both, each with its own step size.
        std::vector<float> xb = x, x0(x.begin(), x.begin() + T * F), x1(x.begin() + T * F, x.end());
        std::vector<float> losses((size_t)2 * 4);
        REQUIRE(multiact::guide_multiact_batch(G.m, p, &work2, G.text, 0, 2, G.c, xb.data(), T, gp, losses.data(), &err) ==
                MULTIACT_OK);
        REQUIRE(multiact::guide_multiact(G.m, p, &G.work, G.text, 0, G.c, x0.data(), T, gp[0], nullptr, &err) == MULTIACT_OK);
        REQUIRE(multiact::guide_multiact(G.m, p, &G.work, G.text, 1, G.c, x1.data(), T, gp[1], nullptr, &err) == MULTIACT_OK);
        CHECK(multiact_test::max_abs_diff(xb.data(), x0.data(), x0.size()) == 0.0);
        CHECK(multiact_test::max_abs_diff(xb.data() + T * F, x1.data(), x1.size()) == 0.0);
        CHECK(losses[0] == l_one[0]);
        CHECK(losses[4] == l_one[1]);
        CHECK(losses[3] < losses[0]);
        CHECK(losses[7] < losses[4]);
    }
    // A tape's samples share one layer and iteration count; the arena holds two.
    gp[1].layer = 4;
    std::vector<float> g((size_t)2 * T * F);
    CHECK(multiact::guide_multiact_grad_batch(G.m, nullptr, &work2, G.text, 0, 2, G.c, x.data(), T, gp, nullptr, g.data(), &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("one layer") != std::string::npos);
    gp[1].layer = 5;
    CHECK(multiact::guide_multiact_grad_batch(G.m, nullptr, &work2, G.text, 1, 2, G.c, x.data(), T, gp, nullptr, g.data(), &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("outside the batch") != std::string::npos);
    multiact::pool_free(p2);
    multiact::pool_free(p3);
    multiact::arena_free(&work2);
}

}  // namespace

TEST_CASE("guidance: samples on one tape give each sample's own gradient and update, bit for bit (small twin)") {
    check_batched("small_f32", false);
}

TEST_CASE("guidance: samples on one tape, bit for bit (full twin, f32 and the q8_0 file's copies)") {
    check_batched("full_f32", false);
    check_batched("full_q8_0", true);
}

namespace {

struct gen_ctx {
    guided_model* G;
    const float* noise;  // [B][1+steps][T][F]
    int32_t B, T;
    multiact::arena* scratch;
    bool guide;
};

multiact_status denoise_cb(void* u, int32_t t, const float* x_t, float* x0, multiact_error* err) {
    gen_ctx* c = static_cast<gen_ctx*>(u);
    multiact::mdm_step s;
    s.B = c->B;
    s.T = c->T;
    s.t = t;
    s.branches = multiact::MDM_CFG;
    s.guidance = 2.5f;
    s.x_t = x_t;
    s.x0 = x0;
    s.text = &c->G->text;
    return multiact::mdm_denoise(c->G->m, nullptr, c->scratch, s, err);
}

multiact_status noise_cb(void* u, int32_t draw, float* out, multiact_error*) {
    gen_ctx* c = static_cast<gen_ctx*>(u);
    const size_t n = (size_t)c->T * 263;
    for (int32_t b = 0; b < c->B; b++)
        std::memcpy(out + b * n, c->noise + ((size_t)b * 51 + (size_t)draw) * n, n * sizeof(float));
    return MULTIACT_OK;
}

multiact_status pre_step_cb(void* u, int32_t t, float* x_t, multiact_error* err) {
    gen_ctx* c = static_cast<gen_ctx*>(u);
    if (!c->guide || t <= 46) return MULTIACT_OK;
    multiact_status st = multiact::guide_prepare_step(c->G->m, nullptr, c->scratch, t, &c->G->c, err);
    for (int32_t b = 0; b < c->B && st == MULTIACT_OK; b++)
        st = multiact::guide_multiact(c->G->m, nullptr, &c->G->work, c->G->text, b, c->G->c, x_t + (size_t)b * c->T * 263, c->T,
                                paper_params(), nullptr, err);
    return st;
}

}  // namespace

TEST_CASE("guidance: a full guided 50-step CFG generation matches PyTorch (t̂ = 46, ℓ = 5, m = 3)") {
    for (const char* name : {"small_f32", "full_f32"}) {
        guided_model G(name);
        multiact_error err{};
        const int32_t B = 2, T = 96, F = 263;
        const std::vector<float> noise = must_load_npy(fixture("guidance/g_noise.npy")).f32();
        multiact::schedule sch;
        REQUIRE(multiact::schedule_cosine(50, &sch, &err) == MULTIACT_OK);
        gen_ctx ctx{&G, noise.data(), B, T, &G.scratch, true};
        multiact::sampler_fns fns;
        fns.denoise = denoise_cb;
        fns.noise = noise_cb;
        fns.pre_step = pre_step_cb;
        fns.user = &ctx;
        const size_t n = (size_t)B * T * F;
        std::vector<float> x(n), x0(n), nz(n);
        REQUIRE_MESSAGE(multiact::sample_ddpm(sch, fns, (int64_t)n, x.data(), x0.data(), nz.data(), &err) == MULTIACT_OK, err.message);
        const auto ref = must_load_npy(fixture(std::string("guidance/") + name + "_guided_x0.npy")).f32();
        const double e = multiact_test::max_abs_diff(x.data(), ref.data(), n);
        MESSAGE(std::string(name), ": guided final x0 max abs error ", e, " (max |x0| ", multiact_test::max_abs(ref.data(), n), ")");
        CHECK(e <= 1e-3);

        // The same noise unguided: the guided path is reproduced far more closely
        // than guidance moves the result (on random twins the later steps damp it).
        guided_model G2(name);
        gen_ctx ctx2{&G2, noise.data(), B, T, &G2.scratch, false};
        fns.user = &ctx2;
        std::vector<float> xu(n);
        REQUIRE(multiact::sample_ddpm(sch, fns, (int64_t)n, xu.data(), x0.data(), nz.data(), &err) == MULTIACT_OK);
        const double moved = multiact_test::max_abs_diff(x.data(), xu.data(), n);
        MESSAGE(std::string(name), ": guided vs unguided final x0 differ by ", moved);
        CHECK(moved > 10 * e);
    }
}

TEST_CASE("guidance: A&E* raises the worst token's smoothed attention score") {
    guided_model G("small_f32");
    multiact_error err{};
    const int32_t T = 96, F = 263;
    std::vector<float> x = must_load_npy(fixture("guidance/g_x.npy")).f32();
    x.resize((size_t)T * F);  // sample 0
    REQUIRE(multiact::guide_prepare_step(G.m, nullptr, &G.scratch, 49, &G.c, &err) == MULTIACT_OK);
    multiact::aande_params ap;
    ap.tokens[0] = 3;
    ap.scale_factor = 2.0f;
    ap.max_refine = 5;
    float s0 = 0, s1 = 0;
    std::vector<float> xs = x;
    REQUIRE(multiact::guide_aande(G.m, nullptr, &G.work, G.text, 0, G.c, xs.data(), T, 1, 50, ap, &s0, &err) == MULTIACT_OK);
    for (int k = 2; k < 6; k++)
        REQUIRE(multiact::guide_aande(G.m, nullptr, &G.work, G.text, 0, G.c, xs.data(), T, k, 50, ap, &s1, &err) == MULTIACT_OK);
    MESSAGE("A&E* score ", s0, " -> ", s1);
    CHECK(s1 > s0);
    CHECK(multiact_test::max_abs_diff(xs.data(), x.data(), x.size()) > 0);
    // Steps past max_step leave x_t alone.
    std::vector<float> xk = x;
    REQUIRE(multiact::guide_aande(G.m, nullptr, &G.work, G.text, 0, G.c, xk.data(), T, 30, 50, ap, nullptr, &err) == MULTIACT_OK);
    CHECK(xk == x);
}

TEST_CASE("guidance: bad parameters are errors that name the value") {
    guided_model G("small_f32");
    multiact_error err{};
    std::vector<float> x((size_t)96 * 263, 0.1f), g(x.size());
    REQUIRE(multiact::guide_prepare_step(G.m, nullptr, &G.scratch, 49, &G.c, &err) == MULTIACT_OK);
    multiact::guide_params gp = paper_params();
    gp.layer = 8;
    CHECK(multiact::guide_multiact_grad(G.m, nullptr, &G.work, G.text, 0, G.c, x.data(), 96, gp, nullptr, g.data(), &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("layer 8") != std::string::npos);
    gp = paper_params();
    gp.tokens[0] = 8;  // sample 1 has 7 real tokens: index 8 is padding
    CHECK(multiact::guide_multiact_grad(G.m, nullptr, &G.work, G.text, 1, G.c, x.data(), 96, gp, nullptr, g.data(), &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("token index 8") != std::string::npos);
    gp = paper_params();
    gp.eta = NAN;
    CHECK(multiact::guide_multiact(G.m, nullptr, &G.work, G.text, 0, G.c, x.data(), 96, gp, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    multiact::arena tiny;
    REQUIRE(multiact::arena_init(&tiny, 1 << 16, &err) == MULTIACT_OK);
    CHECK(multiact::guide_multiact_grad(G.m, nullptr, &tiny, G.text, 0, G.c, x.data(), 96, paper_params(), nullptr, g.data(),
                                  &err) == MULTIACT_ERR_OUT_OF_MEMORY);
    multiact::arena_free(&tiny);
}
