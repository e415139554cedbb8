// test_bf16.cpp — the bf16 dot (compute mode bf16, src/cpu/isa.h): the rule by
// hand, the CPU's VDPBF16PS against the plain-C++ rule on values that hit
// ties, denormals and overflow, every backend bit for bit against the oracle
// on odd shapes and thread counts; the MDM in bf16 mode against PyTorch f32,
// load errors, the memory report and the heap in the step loop.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "cpu/bf16_rule.h"
#include "cpu/isa.h"
#include "cpu/kernels.h"
#include "test_util.h"

using namespace multiact;

namespace {

using xrng = multiact_test::xorshift;

// A value of one of the kinds the rule treats specially (f16-safe keeps it in f16 range).
float special(xrng& r, bool f16_safe) {
    const float sign = (r.next() & 1) ? -1.0f : 1.0f;
    switch (r.next() % 8) {
        case 4: {  // an exact tie between two bf16 values
            const uint32_t u = (uint32_t)(0x3c000000u + (r.next() % 0x4000000u)) & 0xffff0000u;
            uint32_t t = u | 0x8000u;
            float f;
            std::memcpy(&f, &t, 4);
            return sign * f;
        }
        case 5: if (f16_safe) break; return sign * std::ldexp(1.0f + (float)(r.next() % 100) / 128.0f, -127 - (int)(r.next() % 20));
        case 6: if (f16_safe) break; return sign * std::ldexp(1.0f + (float)(r.next() % 128) / 128.0f, -60 - (int)(r.next() % 8));
        case 7: if (f16_safe) break; return sign * std::ldexp(1.0f + (float)(r.next() % 128) / 128.0f, 56 + (int)(r.next() % 10));
        default: break;
    }
    return r.uni();
}

struct bweight {
    std::vector<uint8_t> bytes;
    weight w;
};
bweight make_w(type t, int64_t rows, int64_t cols, const std::vector<float>& v) {
    bweight b;
    b.bytes.resize((size_t)(rows * row_bytes(t, cols)));
    for (int64_t i = 0; i < rows * cols; i++) {
        if (t == TYPE_F32) std::memcpy(b.bytes.data() + 4 * i, &v[(size_t)i], 4);
        else {
            const uint16_t h = t == TYPE_F16 ? f32_to_f16(v[(size_t)i]) : f32_to_bf16(v[(size_t)i]);
            std::memcpy(b.bytes.data() + 2 * i, &h, 2);
        }
    }
    b.w.typ = t;
    b.w.rows = rows;
    b.w.cols = cols;
    b.w.data = b.bytes.data();
    return b;
}

// Equal bits, any NaN equal to any NaN (payloads are not part of the rule).
bool same(const std::vector<float>& a, const std::vector<float>& b, size_t* where = nullptr) {
    if (a.size() != b.size()) return false;
    for (size_t i = 0; i < a.size(); i++) {
        if (std::isnan(a[i]) && std::isnan(b[i])) continue;
        if (std::memcmp(&a[i], &b[i], 4) != 0) {
            if (where) *where = i;
            return false;
        }
    }
    return true;
}

std::vector<const isa::backend*> backends() {
    const isa::backend* t[isa::kMaxBackends];
    const int n = isa::usable_backends(t);
    return std::vector<const isa::backend*>(t, t + n);
}

struct packed {
    std::vector<uint8_t> store;
    void* at = nullptr;
    explicit packed(const weight& W) : store(linear_bf16_pack_bytes(W) + 64) {
        at = store.data() + (64 - reinterpret_cast<uintptr_t>(store.data()) % 64) % 64;
        linear_bf16_pack(W, at);
    }
};

float f(uint32_t u) {
    float v;
    std::memcpy(&v, &u, 4);
    return v;
}

}  // namespace

TEST_CASE("bf16: rounding to bf16 is VCVTNEPS2BF16's (ties to even, denormals to zero, NaN quiet)") {
    CHECK(bf16_round(1.0f) == 0x3f80);
    CHECK(bf16_round(f(0x3f808000u)) == 0x3f80);  // 1 + 2^-8: tie, even stays
    CHECK(bf16_round(f(0x3f818000u)) == 0x3f82);  // 1 + 3 * 2^-8: tie, up to even
    CHECK(bf16_round(f(0x3f808001u)) == 0x3f81);  // just above the tie
    CHECK(bf16_round(f(0x00400000u)) == 0x0000);  // f32 denormal
    CHECK(bf16_round(f(0x807fffffu)) == 0x8000);  // negative denormal keeps its sign
    CHECK(bf16_round(f(0x00800000u)) == 0x0080);  // smallest normal stays
    CHECK(bf16_round(f(0x7f7fffffu)) == 0x7f80);  // FLT_MAX rounds to inf
    CHECK(bf16_round(f(0x7fa00000u)) == 0x7fe0);  // signalling NaN comes out quiet
    CHECK(bf16_round(-0.0f) == 0x8000);
}

TEST_CASE("bf16: one linear by hand (rounding of x, pair order, flushed input)") {
    // x = [2^-130, 2^12, -(1 + 2^-8), 1, 1 + 3 * 2^-8] (K = 5, one zero pad).
    const float x[5] = {std::ldexp(1.0f, -130), 4096.0f, -1.00390625f, 1.0f, 1.01171875f};
    // row 0: pair 0 gives 2^12 * 2^12 = 2^24 (odd k first) + 0 (2^-130 counts as 0);
    //        pair 1: odd k = 3 first: 2^24 + 1 is a tie -> 2^24; then bf(-(1 + 2^-8)) = -1: 2^24 - 1.
    //        (k order with f32 FMAs ends at 2^24 instead.)
    // row 1: only k = 4: bf(1 + 3 * 2^-8) = 1 + 2^-6.
    // row 2: only k = 0: 2^-130 * 2^100, but 2^-130 is flushed: 0 (f32 FMAs: 2^-30).
    const std::vector<float> Wv = {std::ldexp(1.0f, 100), 4096.0f, 1.0f, 1.0f, 0.0f,
                                   0.0f, 0.0f, 0.0f, 0.0f, 1.0f,
                                   std::ldexp(1.0f, 100), 0.0f, 0.0f, 0.0f, 0.0f};
    const float bias[3] = {0.0f, 0.5f, 0.0f};
    const float want[3] = {16777215.0f, 1.015625f + 0.5f, 0.0f};
    for (type t : {TYPE_F32, TYPE_BF16}) {
        bweight bw = make_w(t, 3, 5, Wv);
        std::vector<float> ref(3, -7.0f);
        linear_bf16_ref(bw.w, bias, x, 5, 1, ref.data(), 3);
        for (int i = 0; i < 3; i++) CHECK(ref[(size_t)i] == want[i]);
        packed pk(bw.w);
        std::vector<uint8_t> scratch(linear_bf16_scratch_bytes(1, 5));
        for (const isa::backend* b : backends()) {
            INFO("backend ", b->name, " type ", type_name(t));
            isa::force_backend(*b);
            std::vector<float> y(3, -7.0f);
            linear_bf16(nullptr, bw.w, pk.at, bias, x, 5, 1, y.data(), 3, scratch.data());
            for (int i = 0; i < 3; i++) CHECK(y[(size_t)i] == want[i]);
        }
        isa::force_backend(isa::pick(std::getenv("MULTIACT_KERNELS")));
        // The storage arithmetic differs exactly where the rule says.
        std::vector<float> st(3);
        linear_scalar(bw.w, bias, x, 5, 1, st.data(), 3, nullptr);
        CHECK(st[0] == 16777216.0f);
        CHECK(st[1] == 1.01171875f + 0.5f);
        CHECK(st[2] == std::ldexp(1.0f, -30));
    }
}

TEST_CASE("bf16: the accumulation step is exactly fma under FTZ/DAZ with tininess after rounding") {
    const float m = std::ldexp(1.0f, -126);
    // 2^-126 + 2^-149 - 11 * 2^-152 = 2^-126 - 3 * 2^-152: IEEE fma rounds it (denormal spacing
    // 2^-149) up to 2^-126; rounded to 24 bits it is 2^-126 - 2^-150 < 2^-126, so it flushes.
    CHECK(bf16_step(m + std::ldexp(1.0f, -149), std::ldexp(11.0f, -80), -std::ldexp(1.0f, -72)) == 0.0f);
    CHECK(std::fma(std::ldexp(11.0f, -80), -std::ldexp(1.0f, -72), m + std::ldexp(1.0f, -149)) == m);
    // 2^-126 - 2^-152 rounds to 2^-126 both ways: kept.
    CHECK(bf16_step(m + std::ldexp(1.0f, -149), std::ldexp(9.0f, -80), -std::ldexp(1.0f, -72)) == m);
    // A negative tiny result flushes to -0; an exact cancellation is +0.
    const float z = bf16_step(-0.0f, std::ldexp(1.0f, -80), -std::ldexp(1.0f, -60));
    CHECK((z == 0.0f && std::signbit(z)));
    const float c = bf16_step(1.0f, -1.0f, 1.0f);
    CHECK((c == 0.0f && !std::signbit(c)));
    // Denormal accumulator or factors count as zero.
    CHECK(bf16_step(std::ldexp(1.0f, -140), 0.0f, 0.0f) == 0.0f);
    CHECK(bf16_step(1.0f, std::ldexp(1.0f, -130), std::ldexp(1.0f, 100)) == 1.0f);
    // An exact product beyond FLT_MAX that the sum brings back into range stays finite:
    // 2.25 * 2^127 - (2 - 2^-23) * 2^127 = 2^125 (1 + 2^-21).
    CHECK(bf16_step(-3.4028235e38f, 1.5f * std::ldexp(1.0f, 127), 1.5f) == std::ldexp(1.0f + std::ldexp(1.0f, -21), 125));
}

TEST_CASE("bf16: every backend's kernel equals the rule on raw pair words (ties, denormals, overflow)") {
    // M rows x 16 outputs x 3 pairs of arbitrary bf16 words (any exponent, denormal
    // bf16 inputs too): three accumulation steps per pair chain from an acc != 0.
    xrng r(11);
    const int64_t M = 64, pairs = 3, N = 16;
    auto word = [&](int kind) -> uint16_t {
        const uint16_t s = (uint16_t)(r.next() & 0x8000u), mant = (uint16_t)(r.next() & 0x7f);
        int e;
        switch (kind) {
            case 0: e = 120 + (int)(r.next() % 15); break;   // near 1
            case 1: e = (int)(r.next() % 255); break;        // anything finite, denormals too
            case 2: e = (int)(r.next() % 40); break;         // tiny: products and sums underflow
            case 3: e = 64 + (int)(r.next() % 4); break;     // products near 2^-126 against kind 2
            default: e = 72 + (int)(r.next() % 8); break;    // products from 2^-124 up: IEEE FMAs suffice (isa_bf16_neon.cpp)
        }
        return (uint16_t)(s | (uint16_t)(e << 7) | mant);
    };
    for (int kind = 0; kind < 5; kind++) {
        INFO("kind ", kind);
        std::vector<uint32_t> xb((size_t)(M * 16)), wp((size_t)(pairs * 16));
        for (int64_t m = 0; m < M; m++)
            for (int64_t p = 0; p < pairs; p++)
                xb[(size_t)(m * 16 + p)] = (uint32_t)word(kind) | (uint32_t)word(kind == 3 ? 2 : kind) << 16;
        for (auto& w : wp) w = (uint32_t)word(kind) | (uint32_t)word(kind) << 16;
        alignas(64) uint32_t wpa[pairs * 16];
        std::memcpy(wpa, wp.data(), sizeof wpa);
        std::vector<float> ref((size_t)(M * N), -7.0f);
        isa::linear_bf16_scalar(wpa, pairs, nullptr, xb.data(), 16, M, ref.data(), N, 0, N);
        for (const isa::backend* b : backends()) {
            INFO("backend ", b->name);
            std::vector<float> y((size_t)(M * N), -7.0f);
            b->linear_bf16(wpa, pairs, nullptr, xb.data(), 16, M, y.data(), N, 0, N);
            size_t at = 0;
            const bool ok = same(ref, y, &at);
            if (!ok) INFO("first difference at ", at, ": ", ref[at], " vs ", y[at]);
            CHECK(ok);
        }
        // The oracle over pair words is the rule written from scratch.
        for (int64_t m = 0; m < M; m++)
            for (int64_t n = 0; n < N; n++) {
                float acc = 0.0f;
                for (int64_t p = 0; p < pairs; p++) {
                    const uint32_t a = xb[(size_t)(m * 16 + p)], w = wp[(size_t)(p * 16 + n)];
                    acc = bf16_step(acc, bf16_value((uint16_t)(a >> 16)), bf16_value((uint16_t)(w >> 16)));
                    acc = bf16_step(acc, bf16_value((uint16_t)a), bf16_value((uint16_t)w));
                }
                const float got = ref[(size_t)(m * N + n)];
                if (!(std::isnan(acc) && std::isnan(got))) REQUIRE(std::memcmp(&acc, &got, 4) == 0);
            }
    }
}

TEST_CASE("bf16: linear_bf16 equals the oracle bit for bit on odd shapes, every backend, type and thread count") {
    struct shape { int64_t M, K, N; };
    const shape shapes[] = {{1, 1, 1}, {3, 2, 17}, {7, 5, 33}, {241, 65, 50}, {13, 513, 70}, {2, 1024, 263},
                            {240, 512, 96}, {6, 300, 130}};
    multiact_error err{};
    pool* p2 = pool_create(2, &err);
    pool* p3 = pool_create(3, &err);
    REQUIRE((p2 && p3));
    for (const shape& s : shapes)
        for (type t : {TYPE_F32, TYPE_F16, TYPE_BF16}) {
            INFO("M ", s.M, " K ", s.K, " N ", s.N, " type ", type_name(t));
            xrng r((uint64_t)(s.M * 131 + s.K * 7 + s.N + t));
            std::vector<float> x((size_t)(s.M * (s.K + 3))), Wv((size_t)(s.N * s.K)), bias((size_t)s.N);
            for (auto& v : x) v = special(r, false);
            for (auto& v : Wv) v = special(r, t == TYPE_F16) * 0.25f;
            for (auto& v : bias) v = r.uni();
            bweight bw = make_w(t, s.N, s.K, Wv);
            std::vector<float> ref((size_t)(s.M * s.N), -7.0f);
            linear_bf16_ref(bw.w, bias.data(), x.data(), s.K + 3, s.M, ref.data(), s.N);
            packed pk(bw.w);
            std::vector<uint8_t> scratch(linear_bf16_scratch_bytes(s.M, s.K));
            for (const isa::backend* b : backends()) {
                isa::force_backend(*b);
                for (pool* p : {(pool*)nullptr, p2, p3}) {
                    INFO("backend ", b->name, " threads ", pool_threads(p));
                    std::vector<float> y((size_t)(s.M * s.N), -7.0f);
                    linear_bf16(p, bw.w, pk.at, bias.data(), x.data(), s.K + 3, s.M, y.data(), s.N, scratch.data());
                    size_t at = 0;
                    const bool ok = same(ref, y, &at);
                    if (!ok) INFO("first difference at ", at, ": ", ref[at], " vs ", y[at]);
                    CHECK(ok);
                }
            }
            isa::force_backend(isa::pick(std::getenv("MULTIACT_KERNELS")));
        }
    pool_free(p2);
    pool_free(p3);
}

TEST_CASE("bf16: no packed form for Q8_0; missing packed data or scratch gives NaN, never a crash") {
    std::vector<block_q8_0> q(4);
    weight w;
    w.typ = TYPE_Q8_0;
    w.rows = 2;
    w.cols = 64;
    w.data = q.data();
    CHECK(linear_bf16_pack_bytes(w) == 0);
    const std::vector<float> Wv(2 * 3, 1.0f);
    bweight bw = make_w(TYPE_F32, 2, 3, Wv);
    CHECK(linear_bf16_pack_bytes(bw.w) == 16 * 2 * 4);  // one 16-row group, two pairs
    const float x[3] = {1, 2, 3};
    float y[2] = {0, 0};
    linear_bf16(nullptr, bw.w, nullptr, nullptr, x, 3, 1, y, 2, nullptr);
    CHECK((std::isnan(y[0]) && std::isnan(y[1])));
}

// ---------------------------------------------------------------- the MDM in compute mode bf16

namespace multiact_test {
uint64_t heap_allocations();  // test/alloc_hooks.cpp
}

#include "core/arena.h"
#include "io/mact.h"
#include "model/mdm.h"

namespace {

struct bf_fwd {
    std::vector<float> cond, uncond;
};

// One denoiser pass (t = 37, both branches) of the gen_mdm.py fixture inputs.
void forward(const std::string& model, int32_t compute, int n_threads, bf_fwd* r) {
    mact_file f;
    multiact_error err{};
    REQUIRE_MESSAGE(f.open(multiact_test::fixture("mdm/" + model + ".mact").c_str(), true, true, &err) == MULTIACT_OK,
                    err.message);
    mdm_model m;
    REQUIRE_MESSAGE(mdm_load(f, "mdm.", &m, &err, compute) == MULTIACT_OK, err.message);
    const mdm_hparams& hp = m.hp;
    CHECK(hp.compute == compute);
    multiact_test::npy x = multiact_test::must_load_npy(multiact_test::fixture("mdm/fwd_x.npy"));
    multiact_test::npy H =
        multiact_test::must_load_npy(multiact_test::fixture("mdm/fwd_H_" + std::to_string(hp.text_dim) + ".npy"));
    multiact_test::npy pad = multiact_test::must_load_npy(multiact_test::fixture("mdm/fwd_pad.npy"));
    const int B = (int)x.shape[0], T = (int)x.shape[1], N = (int)H.shape[1];
    std::vector<float> xv = x.f32(), Hv = H.f32();
    std::vector<uint8_t> padv(pad.bytes.begin(), pad.bytes.end());
    pool* p = n_threads > 1 ? pool_create(n_threads, &err) : nullptr;
    arena keep, scratch;
    REQUIRE(arena_init(&keep, mdm_text_bytes(hp, B, N) + 64, &err) == MULTIACT_OK);
    const size_t sb = mdm_scratch_bytes(hp, B, T, N, n_threads), tb = mdm_text_scratch_bytes(hp, B, N);
    REQUIRE(arena_init(&scratch, sb > tb ? sb : tb, &err) == MULTIACT_OK);
    mdm_text text;
    REQUIRE(mdm_encode_text(m, p, &keep, &scratch, Hv.data(), padv.data(), B, N, &text, &err) == MULTIACT_OK);
    const size_t n = (size_t)B * T * hp.n_features;
    std::vector<float> raw(2 * n), x0(n);
    mdm_step s;
    s.B = B;
    s.T = T;
    s.t = 37;
    s.x_t = xv.data();
    s.x0 = x0.data();
    s.text = &text;
    s.raw = raw.data();
    CHECK_MESSAGE(mdm_denoise(m, p, &scratch, s, &err) == MULTIACT_OK, err.message);
    CHECK(scratch.peak <= sb);
    r->cond.assign(raw.begin(), raw.begin() + (long)n);
    r->uncond.assign(raw.begin() + (long)n, raw.end());
    pool_free(p);
    arena_free(&keep);
    arena_free(&scratch);
}

// max |a - b| / max |b| over both branches.
double rel_err(const bf_fwd& r, const std::string& ref) {
    const std::vector<float> c = multiact_test::must_load_npy(multiact_test::fixture("mdm/" + ref + "_fwd_cond.npy")).f32();
    const std::vector<float> u =
        multiact_test::must_load_npy(multiact_test::fixture("mdm/" + ref + "_fwd_uncond.npy")).f32();
    REQUIRE(c.size() == r.cond.size());
    REQUIRE(u.size() == r.uncond.size());
    const double e = std::fmax(multiact_test::max_abs_diff(r.cond.data(), c.data(), c.size()),
                               multiact_test::max_abs_diff(r.uncond.data(), u.data(), u.size()));
    const double s = std::fmax(multiact_test::max_abs(c.data(), c.size()), multiact_test::max_abs(u.data(), u.size()));
    return e / s;
}

bool same_fwd(const bf_fwd& a, const bf_fwd& b) { return same(a.cond, b.cond) && same(a.uncond, b.uncond); }

}  // namespace

TEST_CASE("bf16: MDM forward in compute mode bf16 vs PyTorch f32 on the same weights, full-size twins") {
    // Tolerance: bf(.) keeps 8 significant bits, so every activation and (for f16 files) every
    // weight carries a relative error of at most 2^-9; a product then at most ~2^-8 = 3.9e-3, and a
    // sum of K products with independent rounding errors a relative error of about that size of
    // its typical magnitude. Eight post-norm layers of five such matrices in series (the norms
    // keep the scale, residuals add the errors): about sqrt(40) * 3.9e-3 = 2.5e-2 of the output
    // scale if the layers' errors were independent and not damped. Measured 2.5e-3 (bf16 file) and
    // 4.8e-3 (f16 file: its weights are rounded too); bound 2.5e-2.
    // PyTorch's own bf16 matmul accumulates differently, so the reference is f32 (gen_mdm.py).
    for (const char* model : {"full_bf16", "full_f16"}) {
        bf_fwd r;
        forward(model, MULTIACT_COMPUTE_BF16, 2, &r);
        const double e = rel_err(r, model);
        std::printf("[bf16] forward %s in bf16 dots vs torch f32 on its weights: max abs err / max |out| = %.3g\n", model, e);
        CHECK(e < 2.5e-2);
        CHECK(e > 1e-5);  // the bf16 path really ran (storage mode is within 1e-4 absolute)
        // Against the f32 model the weight rounding adds to it.
        const double e32 = rel_err(r, "full_f32");
        std::printf("[bf16] forward %s in bf16 dots vs torch f32 model: %.3g\n", model, e32);
        CHECK(e32 < 5e-2);
    }
}

TEST_CASE("bf16: MDM forward is bit-identical for 1 and 2 threads (full-size twin) and on every backend (small twin)") {
    bf_fwd a, b;
    forward("full_bf16", MULTIACT_COMPUTE_BF16, 1, &a);
    forward("full_bf16", MULTIACT_COMPUTE_BF16, 2, &b);
    CHECK(same_fwd(a, b));
    // Every backend on the small twin (the scalar oracle is slow at full size).
    const isa::backend& keep = isa::active();
    bf_fwd ref;
    isa::force_backend(isa::be_scalar);
    forward("small_f32", MULTIACT_COMPUTE_BF16, 1, &ref);
    for (const isa::backend* be : backends()) {
        INFO("backend ", be->name);
        isa::force_backend(*be);
        bf_fwd r;
        forward("small_f32", MULTIACT_COMPUTE_BF16, 2, &r);
        CHECK(same_fwd(ref, r));
    }
    isa::force_backend(keep);
    // Storage mode is untouched by the option: differs from bf16 mode.
    bf_fwd st;
    forward("small_f32", MULTIACT_COMPUTE_STORAGE, 1, &st);
    CHECK(!same_fwd(ref, st));
}

TEST_CASE("bf16: load rejects a bad compute value and Q8_0 weights, naming what is wrong") {
    multiact_error err{};
    multiact_model_params mp = multiact_model_default_params();
    CHECK(mp.compute == MULTIACT_COMPUTE_STORAGE);
    mp.compute = 7;
    CHECK(multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), &mp, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("multiact_model_params.compute = 7") != std::string::npos);
    mp.compute = -1;
    CHECK(multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), &mp, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    mp.compute = MULTIACT_COMPUTE_BF16;
    err = multiact_error{};
    CHECK(multiact_model_load(multiact_test::fixture("mdm/full_q8_0.mact").c_str(), &mp, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("q8_0") != std::string::npos);
    CHECK(std::string(err.message).find("MULTIACT_COMPUTE_BF16") != std::string::npos);
    // Direct loader: the same checks.
    mact_file f;
    REQUIRE(f.open(multiact_test::fixture("mdm/small_f32.mact").c_str(), true, true, &err) == MULTIACT_OK);
    mdm_model m;
    CHECK(mdm_load(f, "mdm.", &m, &err, 2) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("compute = 2") != std::string::npos);
}

TEST_CASE("bf16: the memory report counts the bf16 copy; model info reports the mode; the step loop allocates nothing") {
    multiact_error err{};
    const std::string path = multiact_test::fixture("mdm/small_f32.mact");
    multiact_model* ms = multiact_model_load(path.c_str(), nullptr, &err);
    REQUIRE_MESSAGE(ms, err.message);
    multiact_model_params mp = multiact_model_default_params();
    mp.compute = MULTIACT_COMPUTE_BF16;
    multiact_model* mb = multiact_model_load(path.c_str(), &mp, &err);
    REQUIRE_MESSAGE(mb, err.message);
    multiact_model_info info{};
    REQUIRE(multiact_model_get_info(mb, &info) == MULTIACT_OK);
    CHECK(info.compute == MULTIACT_COMPUTE_BF16);
    const int64_t D = info.latent_dim, FF = info.ff_size, F = MULTIACT_N_FEATURES;
    // The step loop's matrices as 16-row panels of k pairs (4 bytes), each 64-byte rounded.
    auto panel = [](int64_t rows, int64_t cols) {
        const uint64_t b = (uint64_t)((rows + 15) / 16 * 16) * (uint64_t)((cols + 1) / 2) * 4;
        return (b + 63) / 64 * 64;
    };
    const uint64_t per_layer = panel(3 * D, D) + 3 * panel(D, D) + panel(FF, D) + panel(D, FF);
    const uint64_t copy = (uint64_t)info.n_layers * per_layer + panel(F, D) + 64;
    REQUIRE(multiact_model_get_info(ms, &info) == MULTIACT_OK);
    CHECK(info.compute == MULTIACT_COMPUTE_STORAGE);

    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = 2;
    sp.max_batch = 2;
    multiact_session* ss = multiact_session_create(ms, &sp, &err);
    multiact_session* sb = multiact_session_create(mb, &sp, &err);
    REQUIRE((ss && sb));
    multiact_memory_report rs{}, rb{};
    REQUIRE(multiact_session_memory(ss, &rs) == MULTIACT_OK);
    REQUIRE(multiact_session_memory(sb, &rb) == MULTIACT_OK);
    CHECK(rb.weights_bytes - rs.weights_bytes == copy);
    CHECK(rb.scratch_bytes >= rs.scratch_bytes);

    struct log_t {
        std::vector<uint64_t> allocs;
    } log;
    log.allocs.reserve(64);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = MULTIACT_MAX_FRAMES;
    gp.progress = [](int32_t, int32_t, void* u) {
        static_cast<log_t*>(u)->allocs.push_back(multiact_test::heap_allocations());
        return 0;
    };
    gp.progress_user = &log;
    const char* prompts[2] = {"a person walks forward", "a person jumps"};
    const uint64_t seeds[2] = {1, 2};
    std::vector<float> fa((size_t)2 * MULTIACT_MAX_FRAMES * MULTIACT_N_FEATURES), fb(fa.size());
    REQUIRE_MESSAGE(multiact_generate(sb, prompts, seeds, 2, &gp, fa.data(), nullptr, &err) == MULTIACT_OK, err.message);
    REQUIRE(log.allocs.size() == 50);
    CHECK(log.allocs.front() == log.allocs.back());
    REQUIRE(multiact_session_memory(sb, &rb) == MULTIACT_OK);
    CHECK(rb.scratch_peak <= rb.scratch_bytes);
    for (float v : fa) REQUIRE(std::isfinite(v));
    // The same seeds give the same motion again; storage mode gives a different one.
    gp.progress = nullptr;
    std::vector<float> fa2(fa.size());
    REQUIRE(multiact_generate(sb, prompts, seeds, 2, &gp, fa2.data(), nullptr, &err) == MULTIACT_OK);
    CHECK(same(fa, fa2));
    REQUIRE(multiact_generate(ss, prompts, seeds, 2, &gp, fb.data(), nullptr, &err) == MULTIACT_OK);
    CHECK(!same(fa, fb));
    multiact_session_free(ss);
    multiact_session_free(sb);
    multiact_model_free(ms);
    multiact_model_free(mb);
}
