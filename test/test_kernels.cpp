// test_kernels.cpp — the matrix kernels against hand-derived values, a
// double-precision reference, and their scalar twins (bit for bit: every
// ISA follows the same canonical operation order, see src/cpu/isa.h),
// on odd shapes and tails, for every weight type and thread count.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(__x86_64__) || defined(__i386__)
#include <cpuid.h>
#endif

#include "cpu/isa.h"
#include "cpu/kernels.h"
#include "test_util.h"

namespace {

using rng = multiact_test::xorshift;

std::vector<float> rand_vec(size_t n, uint64_t seed, float scale = 1.0f) {
    rng r(seed);
    std::vector<float> v(n);
    for (auto& x : v) x = r.uni() * scale;
    return v;
}

// Weights stored as type t from an f32 master [rows, cols]; `deq` is what the storage holds, as f32.
struct test_weight {
    std::vector<uint8_t> bytes;
    std::vector<float> deq;
    multiact::weight w;
};
test_weight make_weight(multiact::type t, int64_t rows, int64_t cols, const std::vector<float>& master) {
    test_weight tw;
    tw.bytes.resize((size_t)(rows * multiact::row_bytes(t, cols)));
    tw.deq.resize((size_t)(rows * cols));
    for (int64_t r = 0; r < rows && cols > 0; r++) {
        const float* src = master.data() + r * cols;
        float* dq = tw.deq.data() + r * cols;
        uint8_t* dst = tw.bytes.data() + r * multiact::row_bytes(t, cols);
        if (t == multiact::TYPE_F32) {
            std::memcpy(dst, src, (size_t)cols * 4);
            std::memcpy(dq, src, (size_t)cols * 4);
        } else if (t == multiact::TYPE_F16 || t == multiact::TYPE_BF16) {
            uint16_t* h = reinterpret_cast<uint16_t*>(dst);
            for (int64_t k = 0; k < cols; k++) {
                h[k] = t == multiact::TYPE_F16 ? multiact::f32_to_f16(src[k]) : multiact::f32_to_bf16(src[k]);
                dq[k] = t == multiact::TYPE_F16 ? multiact::f16_to_f32(h[k]) : multiact::bf16_to_f32(h[k]);
            }
        } else {
            multiact::block_q8_0* b = reinterpret_cast<multiact::block_q8_0*>(dst);
            multiact::quantize_row_q8_0_ref(src, b, cols);
            multiact::dequantize_row_q8_0(b, dq, cols);
        }
    }
    tw.w.typ = t;
    tw.w.rows = rows;
    tw.w.cols = cols;
    tw.w.data = tw.bytes.data();
    return tw;
}

bool same_bits(const float* a, const float* b, size_t n) { return std::memcmp(a, b, n * sizeof(float)) == 0; }

const multiact::type kAllTypes[] = {multiact::TYPE_F32, multiact::TYPE_F16, multiact::TYPE_BF16, multiact::TYPE_Q8_0};

// Runs linear (SIMD, through pool p) and linear_scalar on the same input; returns both outputs.
void run_both(multiact::pool* p, const multiact::weight& w, const float* bias, const std::vector<float>& x, int64_t ldx,
              int64_t M, int64_t ldy, std::vector<float>* fast, std::vector<float>* slow) {
    std::vector<uint8_t> scratch(multiact::linear_scratch_bytes(w, M) + 1);
    fast->assign((size_t)(M * ldy), -7.0f);
    slow->assign((size_t)(M * ldy), -7.0f);
    multiact::linear(p, w, bias, x.data(), ldx, M, fast->data(), ldy, scratch.data());
    multiact::linear_scalar(w, bias, x.data(), ldx, M, slow->data(), ldy, scratch.data());
}

// One kernel table's linear over columns [0, s) and [s, N) (two ranges, as two threads would).
void table_linear(const multiact::isa::backend& kt, const multiact::weight& w, const float* bias, const std::vector<float>& x,
                  int64_t ldx, int64_t M, int64_t ldy, std::vector<float>* y) {
    y->assign((size_t)(M * ldy), -7.0f);
    const int64_t s = w.rows / 3;
    if (w.typ == multiact::TYPE_Q8_0) {
        std::vector<uint8_t> xq(kt.q8_x_bytes(M, w.cols) + 64);
        void* a = xq.data() + (64 - reinterpret_cast<uintptr_t>(xq.data()) % 64) % 64;
        kt.q8_prepare(x.data(), ldx, w.cols, 0, M / 2, M, a);
        kt.q8_prepare(x.data(), ldx, w.cols, M / 2, M, M, a);
        if (s > 0) kt.linear_q8(w, bias, a, M, y->data(), ldy, 0, s);
        kt.linear_q8(w, bias, a, M, y->data(), ldy, s, w.rows);
    } else {
        if (s > 0) kt.linear_fp(w, bias, x.data(), ldx, M, y->data(), ldy, 0, s);
        kt.linear_fp(w, bias, x.data(), ldx, M, y->data(), ldy, s, w.rows);
    }
}

std::vector<const multiact::isa::backend*> tables() {
    const multiact::isa::backend* t[multiact::isa::kMaxBackends];
    const int n = multiact::isa::usable_backends(t);
    return std::vector<const multiact::isa::backend*>(t, t + n);
}

}  // namespace

// What the CPU offers, asked here independently of isa.cpp (no OS-state check).
static std::string expected_kernel_name() {
    std::string e = "scalar";
#if MULTIACT_BUILD_AVX2
    __builtin_cpu_init();
    unsigned a, b, c, d;  // F16C: CPUID.1:ECX bit 29 (clang 14's __builtin_cpu_supports lacks "f16c")
    const bool f16c = __get_cpuid(1, &a, &b, &c, &d) && (c & (1u << 29));
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") && f16c) e = "avx2";
#endif
#if MULTIACT_BUILD_AVX512
    if (e == "avx2" && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512dq"))
        e = __builtin_cpu_supports("avx512vnni") ? "avx512-vnni" : "avx512";
    if (e == "avx512-vnni") {
        unsigned a7, b7, c7, d7;  // AVX512_BF16: CPUID.(7,1):EAX bit 5
        if (__get_cpuid_count(7, 1, &a7, &b7, &c7, &d7) && (a7 & (1u << 5))) e = "avx512-bf16";
    }
#endif
#if MULTIACT_BUILD_NEON && defined(__ARM_FEATURE_DOTPROD)
    e = "neon-dotprod";
#elif MULTIACT_BUILD_NEON
    e = "neon";
#endif
    return e;
}

TEST_CASE("kernels: the kernel name reports the backend that runs, matrix and row kernels alike") {
    const std::string name = multiact_kernel_name();
    const std::string best = expected_kernel_name();
    MESSAGE("kernels: ", name, " (best for this CPU and build: ", best, ")");
#if !MULTIACT_DISPATCH
    // a compile-time build has exactly the backends its flags allow
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__) && defined(__AVX512DQ__) && \
    defined(__FMA__) && defined(__F16C__)
    CHECK(best.rfind("avx512", 0) == 0);
#elif defined(__AVX2__) && defined(__FMA__) && defined(__F16C__)
    CHECK(best == "avx2");
#elif defined(__aarch64__) && defined(__ARM_NEON)
    CHECK(best.rfind("neon", 0) == 0);
#else
    CHECK(best == "scalar");
#endif
#endif
    auto ts = tables();
    REQUIRE(!ts.empty());
    CHECK(std::string(ts[0]->name) == "scalar");
    CHECK(std::string(ts.back()->name) == best);
    CHECK(&multiact::isa::pick(nullptr) == ts.back());
    CHECK(&multiact::isa::pick("no-such-isa") == ts.back());
    for (auto* t : ts) CHECK(&multiact::isa::pick(t->name) == t);
    const char* env = std::getenv("MULTIACT_KERNELS");
    CHECK(&multiact::isa::active() == &multiact::isa::pick(env));
    CHECK(name == multiact::isa::active().name);
    if (!env) CHECK(name == best);
    for (auto* t : ts) MESSAGE("usable backend: ", std::string(t->name));
}

TEST_CASE("linear: hand-derived small cases, every weight type") {
    // y = x·Wᵀ + b with x = [1, 2, 3], W = [[1, 0, -1], [2, 2, 2]], b = [0.5, -1] -> [-1.5, 11]
    const std::vector<float> x = {1, 2, 3};
    const std::vector<float> W = {1, 0, -1, 2, 2, 2};
    const float b[2] = {0.5f, -1.0f};
    for (multiact::type t : {multiact::TYPE_F32, multiact::TYPE_F16, multiact::TYPE_BF16}) {
        test_weight tw = make_weight(t, 2, 3, W);
        std::vector<float> fast, slow;
        run_both(nullptr, tw.w, b, x, 3, 1, 2, &fast, &slow);
        CHECK(fast[0] == -1.5f);
        CHECK(fast[1] == 11.0f);
        CHECK(slow[0] == -1.5f);
        CHECK(slow[1] == 11.0f);
    }
    // Q8_0 with max |value| = 127 per block: scale 1, so the integer dot is exact.
    std::vector<float> xq(64), Wq(2 * 64);
    double expect0 = 0, expect1 = 0;
    for (int k = 0; k < 64; k++) {
        xq[k] = (k % 32 == 0) ? 127.0f : (float)((k * 7) % 41 - 20);
        Wq[k] = (k % 32 == 1) ? -127.0f : (float)((k * 5) % 23 - 11);
        Wq[64 + k] = (k % 32 == 2) ? 127.0f : 1.0f;
        expect0 += (double)xq[k] * Wq[k];
        expect1 += (double)xq[k] * Wq[64 + k];
    }
    test_weight tw = make_weight(multiact::TYPE_Q8_0, 2, 64, Wq);
    std::vector<float> fast, slow;
    run_both(nullptr, tw.w, nullptr, xq, 64, 1, 2, &fast, &slow);
    CHECK(fast[0] == (float)expect0);
    CHECK(fast[1] == (float)expect1);
    CHECK(slow[0] == (float)expect0);
    CHECK(slow[1] == (float)expect1);
}

TEST_CASE("linear: K = 0 gives the bias (or 0), M = 0 or N = 0 writes nothing") {
    const float bias[3] = {1.5f, -2.0f, 0.25f};
    const std::vector<float> x(4, 9.0f);
    for (multiact::type t : kAllTypes) {
        test_weight tw = make_weight(t, 3, 0, {});
        for (const float* b : {(const float*)bias, (const float*)nullptr}) {
            std::vector<float> fast, slow;
            run_both(nullptr, tw.w, b, x, 0, 2, 3, &fast, &slow);
            for (int i = 0; i < 6; i++) {
                CHECK(fast[(size_t)i] == (b ? bias[i % 3] : 0.0f));
                CHECK(slow[(size_t)i] == (b ? bias[i % 3] : 0.0f));
            }
        }
        std::vector<float> y(4, -7.0f), scratch(64);
        multiact::linear(nullptr, tw.w, bias, x.data(), 0, 0, y.data(), 3, scratch.data());
        tw.w.rows = 0;
        multiact::linear(nullptr, tw.w, bias, x.data(), 0, 1, y.data(), 3, scratch.data());
        for (float v : y) CHECK(v == -7.0f);
    }
}

TEST_CASE("linear_scalar f32 vs a double-precision reference") {
    const int64_t M = 9, K = 333, N = 21;
    auto x = rand_vec((size_t)(M * K), 1);
    auto Wm = rand_vec((size_t)(N * K), 2);
    auto bias = rand_vec((size_t)N, 3);
    test_weight tw = make_weight(multiact::TYPE_F32, N, K, Wm);
    std::vector<float> y((size_t)(M * N));
    multiact::linear_scalar(tw.w, bias.data(), x.data(), K, M, y.data(), N, nullptr);
    for (int64_t m = 0; m < M; m++)
        for (int64_t n = 0; n < N; n++) {
            double ref = bias[(size_t)n], mag = 0;
            for (int64_t k = 0; k < K; k++) {
                ref += (double)x[(size_t)(m * K + k)] * Wm[(size_t)(n * K + k)];
                mag += std::fabs((double)x[(size_t)(m * K + k)] * Wm[(size_t)(n * K + k)]);
            }
            // serial f32 accumulation: |error| <= (K + 1) u sum|x w| + u |result|
            const double bound = (K + 1) * std::ldexp(1.0, -24) * (mag + std::fabs(bias[(size_t)n])) + 1e-30;
            REQUIRE(std::fabs(y[(size_t)(m * N + n)] - ref) <= bound);
        }
}

TEST_CASE("linear: every kernel table equals the scalar oracle bit for bit on odd shapes, every type") {
    const int64_t sizes[] = {1, 2, 3, 5, 7, 8, 15, 16, 17, 31, 33, 63, 65};
    const int64_t ks_fp[] = {1, 3, 8, 17, 31, 64, 65, 129, 300};
    const int64_t ks_q8[] = {32, 64, 96, 160, 288};
    const auto ts = tables();
    int cases = 0;
    for (multiact::type t : kAllTypes) {
        for (size_t i = 0; i < sizeof(sizes) / sizeof(sizes[0]); i++) {
            for (size_t j = 0; j < sizeof(sizes) / sizeof(sizes[0]); j++) {
                const int64_t M = sizes[i], N = sizes[j] + (i % 3 == 0 ? 64 : 0);
                const int64_t K = t == multiact::TYPE_Q8_0 ? ks_q8[(i + 2 * j) % 5] : ks_fp[(i + 2 * j) % 9];
                const int64_t ldx = K + (int64_t)(j % 2) * 3, ldy = N + (int64_t)(i % 2) * 5;
                auto x = rand_vec((size_t)(M * ldx), 10 + i * 31 + j);
                auto Wm = rand_vec((size_t)(N * K), 20 + i * 37 + j, 0.5f);
                auto bias = rand_vec((size_t)N, 30 + j);
                test_weight tw = make_weight(t, N, K, Wm);
                const float* b = (i + j) % 2 ? bias.data() : nullptr;
                std::vector<float> ref, got;
                run_both(nullptr, tw.w, b, x, ldx, M, ldy, &got, &ref);
                INFO("type ", multiact::type_name(t), " M ", M, " K ", K, " N ", N);
                REQUIRE(same_bits(got.data(), ref.data(), ref.size()));  // the public entry (active table)
                for (auto* kt : ts) {
                    INFO("table ", std::string(kt->name));
                    table_linear(*kt, tw.w, b, x, ldx, M, ldy, &got);
                    REQUIRE(same_bits(got.data(), ref.data(), ref.size()));
                }
                cases++;
            }
        }
    }
    CHECK(cases == 4 * 13 * 13);
}

TEST_CASE("linear: real layer shapes match the scalar oracle and are thread-count independent") {
    struct shape { int64_t M, K, N; };
    const shape shapes[] = {{120, 512, 512}, {37, 768, 263}, {61, 1024, 96}};
    std::vector<multiact::pool*> pools;
    for (int n = 1; n <= 4; n++) {
        multiact_error err{};
        pools.push_back(multiact::pool_create(n, &err));
        REQUIRE(pools.back() != nullptr);
    }
    for (multiact::type t : kAllTypes) {
        for (const shape& s : shapes) {
            auto x = rand_vec((size_t)(s.M * s.K), (uint64_t)(s.K + s.N));
            auto Wm = rand_vec((size_t)(s.N * s.K), (uint64_t)(s.K * 3 + s.N), 0.05f);
            auto bias = rand_vec((size_t)s.N, 5);
            test_weight tw = make_weight(t, s.N, s.K, Wm);
            std::vector<float> ref, slow, fast;
            run_both(pools[0], tw.w, bias.data(), x, s.K, s.M, s.N, &ref, &slow);
            INFO("type ", multiact::type_name(t), " M ", s.M, " K ", s.K, " N ", s.N);
            CHECK(same_bits(ref.data(), slow.data(), ref.size()));
            for (int n = 2; n <= 4; n++) {
                run_both(pools[(size_t)n - 1], tw.w, bias.data(), x, s.K, s.M, s.N, &fast, &slow);
                CHECK(same_bits(ref.data(), fast.data(), ref.size()));
            }
            // A row computed alone (another tile position) gives the same bits.
            const int64_t m = s.M - 1;
            std::vector<float> xrow(x.begin() + m * s.K, x.begin() + (m + 1) * s.K), one;
            run_both(pools[1], tw.w, bias.data(), xrow, s.K, 1, s.N, &one, &slow);
            CHECK(same_bits(one.data(), &ref[(size_t)(m * s.N)], (size_t)s.N));
            // Storage types agree with f32 on the dequantized weights within their precision.
            std::vector<float> yd((size_t)(s.M * s.N));
            test_weight tf = make_weight(multiact::TYPE_F32, s.N, s.K, tw.deq);
            multiact::linear(pools[1], tf.w, bias.data(), x.data(), s.K, s.M, yd.data(), s.N, nullptr);
            const double tol = t == multiact::TYPE_Q8_0 ? 0.02 * multiact_test::max_abs(yd.data(), yd.size()) : 1e-4;
            CHECK(multiact_test::max_abs_diff(yd.data(), ref.data(), ref.size()) <= tol);
        }
    }
    for (auto* p : pools) multiact::pool_free(p);
}

TEST_CASE("linear_packed: weights packed at load give the scalar oracle's bits, any thread count, any backend") {
    struct shape { int64_t M, K, N; };
    const shape shapes[] = {{240, 512, 1536}, {37, 1024, 263}, {7, 64, 40}, {1, 512, 16}};
    multiact_error err{};
    multiact::pool* p2 = multiact::pool_create(2, &err);
    multiact::pool* p3 = multiact::pool_create(3, &err);
    REQUIRE((p2 && p3));
    const multiact::isa::backend& keep = multiact::isa::active();
    for (const multiact::isa::backend* kt : tables()) {
        multiact::isa::force_backend(*kt);
        INFO("backend ", kt->name);
        for (multiact::type t : kAllTypes) {
            for (const shape& s : shapes) {
                INFO("type ", multiact::type_name(t), " M ", s.M, " K ", s.K, " N ", s.N);
                auto x = rand_vec((size_t)(s.M * s.K), (uint64_t)(s.K + 7 * s.N));
                auto Wm = rand_vec((size_t)(s.N * s.K), (uint64_t)(s.K + s.N), 0.05f);
                auto bias = rand_vec((size_t)s.N, 9);
                test_weight tw = make_weight(t, s.N, s.K, Wm);
                const size_t pb = multiact::linear_pack_bytes(tw.w);
                // Only Q8_0 on a backend with a packed layout has one (the others run linear).
                if (t != multiact::TYPE_Q8_0 || !kt->q8_pack_bytes) CHECK(pb == 0);
                std::vector<uint8_t> store(pb + 64);
                void* pk = store.data() + (64 - reinterpret_cast<uintptr_t>(store.data()) % 64) % 64;
                if (pb) multiact::linear_pack(tw.w, pk);
                std::vector<uint8_t> scratch(multiact::linear_scratch_bytes(tw.w, s.M) + 1);
                std::vector<float> ref((size_t)(s.M * s.N), -7.0f), y;
                multiact::linear_scalar(tw.w, bias.data(), x.data(), s.K, s.M, ref.data(), s.N, scratch.data());
                for (multiact::pool* p : {(multiact::pool*)nullptr, p2, p3}) {
                    y.assign(ref.size(), -7.0f);
                    multiact::linear_packed(p, tw.w, pb ? pk : nullptr, bias.data(), x.data(), s.K, s.M, y.data(), s.N,
                                            scratch.data());
                    CHECK(same_bits(ref.data(), y.data(), ref.size()));
                }
                if (pb) {
                    // Data packed by another backend is never read as this one's: linear runs instead.
                    multiact::isa::force_backend(multiact::isa::be_scalar);
                    y.assign(ref.size(), -7.0f);
                    multiact::linear_packed(p2, tw.w, pk, bias.data(), x.data(), s.K, s.M, y.data(), s.N, scratch.data());
                    CHECK(same_bits(ref.data(), y.data(), ref.size()));
                    multiact::isa::force_backend(*kt);
                }
            }
        }
    }
    multiact::isa::force_backend(keep);
    multiact::pool_free(p2);
    multiact::pool_free(p3);
}

TEST_CASE("gemm_nt / gemm_nn: scalar vs double reference, SIMD vs scalar bit for bit, any thread count") {
    struct shape { int64_t M, N, K; };
    // the last two are big enough to be split across threads (by columns, then by rows)
    const shape shapes[] = {{1, 1, 1},     {3, 5, 7},     {17, 33, 64},   {65, 31, 15},
                            {120, 120, 64}, {7, 200, 128}, {150, 9, 3},    {392, 392, 64}, {200, 70, 300}};
    std::vector<multiact::pool*> pools;
    for (int n = 1; n <= 3; n++) {
        multiact_error err{};
        pools.push_back(multiact::pool_create(n, &err));
    }
    for (const shape& s : shapes) {
        INFO("M ", s.M, " N ", s.N, " K ", s.K);
        const int64_t lda = s.K + 2, ldb_nt = s.K + 1, ldb_nn = s.N + 3, ldc = s.N + 4;
        auto A = rand_vec((size_t)(s.M * lda), (uint64_t)s.M);
        auto Bt = rand_vec((size_t)(s.N * ldb_nt), (uint64_t)s.N + 100);
        auto Bn = rand_vec((size_t)(s.K * ldb_nn), (uint64_t)s.N + 200);
        auto C0 = rand_vec((size_t)(s.M * ldc), 7);
        const float alpha = 0.125f;
        std::vector<float> nt_slow(C0), nn_slow(C0), nna_slow(C0);
        multiact::gemm_nt_f32_scalar(s.M, s.N, s.K, alpha, A.data(), lda, Bt.data(), ldb_nt, nt_slow.data(), ldc);
        multiact::gemm_nn_f32_scalar(s.M, s.N, s.K, A.data(), lda, Bn.data(), ldb_nn, nn_slow.data(), ldc, false);
        multiact::gemm_nn_f32_scalar(s.M, s.N, s.K, A.data(), lda, Bn.data(), ldb_nn, nna_slow.data(), ldc, true);
        double worst = 0;
        for (int64_t i = 0; i < s.M; i++)
            for (int64_t j = 0; j < s.N; j++) {
                double nt = 0, nn = 0, mag_t = 0, mag_n = 0;
                for (int64_t k = 0; k < s.K; k++) {
                    nt += (double)A[(size_t)(i * lda + k)] * Bt[(size_t)(j * ldb_nt + k)];
                    nn += (double)A[(size_t)(i * lda + k)] * Bn[(size_t)(k * ldb_nn + j)];
                    mag_t += std::fabs((double)A[(size_t)(i * lda + k)] * Bt[(size_t)(j * ldb_nt + k)]);
                    mag_n += std::fabs((double)A[(size_t)(i * lda + k)] * Bn[(size_t)(k * ldb_nn + j)]);
                }
                const double u = std::ldexp(1.0, -24);
                const size_t at = (size_t)(i * ldc + j);
                worst = std::fmax(worst, std::fabs(nt_slow[at] - alpha * nt) / ((s.K + 1) * u * alpha * mag_t + 1e-30));
                worst = std::fmax(worst, std::fabs(nn_slow[at] - nn) / ((s.K + 1) * u * mag_n + 1e-30));
                worst = std::fmax(worst, std::fabs(nna_slow[at] - (nn + C0[at])) /
                                             ((s.K + 2) * u * (mag_n + std::fabs(C0[at])) + 1e-30));
            }
        CHECK(worst <= 1.0);
        for (multiact::pool* p : pools) {
            std::vector<float> nt(C0), nn(C0), nna(C0);
            multiact::gemm_nt_f32(p, s.M, s.N, s.K, alpha, A.data(), lda, Bt.data(), ldb_nt, nt.data(), ldc);
            multiact::gemm_nn_f32(p, s.M, s.N, s.K, A.data(), lda, Bn.data(), ldb_nn, nn.data(), ldc, false);
            multiact::gemm_nn_f32(p, s.M, s.N, s.K, A.data(), lda, Bn.data(), ldb_nn, nna.data(), ldc, true);
            INFO("threads ", multiact::pool_threads(p));
            CHECK(same_bits(nt.data(), nt_slow.data(), nt.size()));  // padding columns untouched too
            CHECK(same_bits(nn.data(), nn_slow.data(), nn.size()));
            CHECK(same_bits(nna.data(), nna_slow.data(), nna.size()));
        }
        for (auto* kt : tables()) {
            INFO("table ", std::string(kt->name));
            std::vector<float> nt(C0), nn(C0), nna(C0);
            const int64_t sm = s.M / 2, sn = s.N / 3;  // four rectangles
            const int64_t mr[3] = {0, sm, s.M}, nr[3] = {0, sn, s.N};
            for (int a = 0; a < 2; a++)
                for (int c = 0; c < 2; c++) {
                    if (mr[a] == mr[a + 1] || nr[c] == nr[c + 1]) continue;
                    kt->gemm_nt(mr[a], mr[a + 1], nr[c], nr[c + 1], s.K, alpha, A.data(), lda, Bt.data(), ldb_nt,
                                nt.data(), ldc);
                    kt->gemm_nn(mr[a], mr[a + 1], nr[c], nr[c + 1], s.K, A.data(), lda, Bn.data(), ldb_nn, nn.data(),
                                ldc, false);
                    kt->gemm_nn(mr[a], mr[a + 1], nr[c], nr[c + 1], s.K, A.data(), lda, Bn.data(), ldb_nn, nna.data(),
                                ldc, true);
                }
            CHECK(same_bits(nt.data(), nt_slow.data(), nt.size()));
            CHECK(same_bits(nn.data(), nn_slow.data(), nn.size()));
            CHECK(same_bits(nna.data(), nna_slow.data(), nna.size()));
        }
    }
    for (auto* p : pools) multiact::pool_free(p);
}

TEST_CASE("dot_f32 and dot_q8_0 equal their scalar twins bit for bit on tails") {
    for (int64_t n : {0, 1, 2, 3, 5, 7, 8, 15, 16, 17, 31, 33, 63, 65, 127, 1000, 1024}) {
        auto x = rand_vec((size_t)n, (uint64_t)n + 1), y = rand_vec((size_t)n, (uint64_t)n + 2);
        double ref = 0, mag = 0;
        for (int64_t i = 0; i < n; i++) {
            ref += (double)x[(size_t)i] * y[(size_t)i];
            mag += std::fabs((double)x[(size_t)i] * y[(size_t)i]);
        }
        const double bound = (n + 1) * std::ldexp(1.0, -24) * mag + 1e-30;
        INFO("n ", n);
        CHECK(std::fabs(multiact::dot_f32(n, x.data(), y.data()) - ref) <= bound);
        const float oracle = multiact::dot_f32_scalar(n, x.data(), y.data());
        CHECK(std::fabs(oracle - ref) <= bound);
        for (auto* kt : tables()) {
            const float d = kt->dot_f32(n, x.data(), y.data());
            CHECK(std::memcmp(&d, &oracle, 4) == 0);  // 16 lanes on every backend
        }
    }
    for (int64_t n : {32, 64, 96, 256, 1024, 3072}) {
        auto x = rand_vec((size_t)n, (uint64_t)n + 3, 3.0f), y = rand_vec((size_t)n, (uint64_t)n + 4, 0.1f);
        std::vector<multiact::block_q8_0> qx((size_t)(n / 32)), qy((size_t)(n / 32));
        multiact::quantize_row_q8_0_ref(x.data(), qx.data(), n);
        multiact::quantize_row_q8_0_ref(y.data(), qy.data(), n);
        const float fast = multiact::dot_q8_0(n, qx.data(), qy.data()), slow = multiact::dot_q8_0_scalar(n, qx.data(), qy.data());
        INFO("n ", n);
        CHECK(std::memcmp(&fast, &slow, 4) == 0);
        for (auto* kt : tables()) {
            const float f = kt->dot_q8_0(n, qx.data(), qy.data());
            CHECK(std::memcmp(&f, &slow, 4) == 0);
        }
        // the scalar rule by hand: per block an exact integer dot times both scales
        double ref = 0;
        for (int64_t b = 0; b < n / 32; b++) {
            int32_t s = 0;
            for (int i = 0; i < 32; i++) s += qx[(size_t)b].qs[i] * qy[(size_t)b].qs[i];
            ref += (double)s * multiact::f16_to_f32(qx[(size_t)b].d) * multiact::f16_to_f32(qy[(size_t)b].d);
        }
        CHECK(std::fabs(slow - ref) <= 1e-5 * std::fabs(ref) + 1e-6);
    }
}

TEST_CASE("quantize_row_q8_0 equals the reference, ties round away from zero, round trip bounded") {
    std::vector<std::vector<float>> rows;
    rows.push_back(rand_vec(1024, 11));
    rows.push_back(rand_vec(96, 12, 1e-3f));
    rows.push_back(rand_vec(64, 13, 3e4f));
    rows.push_back(std::vector<float>(64, 0.0f));  // zero blocks: d = 0, q = 0
    std::vector<float> ties(64, 0.0f);
    // scale 1 (max 127): x/d lands exactly on .5; lround goes away from zero
    const float tv[] = {127.0f, 2.5f, -2.5f, 0.5f, -0.5f, 1.5f, -1.5f, 126.5f, -126.5f, 3.49999f, 64.5f};
    for (size_t i = 0; i < sizeof(tv) / sizeof(tv[0]); i++) ties[i] = tv[i];
    for (int i = 32; i < 64; i++) ties[(size_t)i] = (float)(i - 48) * 0.25f + (i == 32 ? -12.7f : 0.0f);
    rows.push_back(ties);
    // tiny blocks: d is an f32 subnormal (1 / d stays finite); elements subnormal too
    std::vector<float> denorm(32, 1e-40f);
    denorm[3] = -1e-36f;
    denorm[9] = 7e-37f;
    rows.push_back(denorm);
    for (const auto& r : rows) {
        const int64_t n = (int64_t)r.size();
        std::vector<multiact::block_q8_0> a((size_t)(n / 32)), b((size_t)(n / 32));
        multiact::quantize_row_q8_0(r.data(), a.data(), n);
        multiact::quantize_row_q8_0_ref(r.data(), b.data(), n);
        INFO("row of ", n, " first ", r[0]);
        REQUIRE(std::memcmp(a.data(), b.data(), a.size() * sizeof(multiact::block_q8_0)) == 0);
        for (auto* kt : tables()) {
            INFO("table ", std::string(kt->name));
            std::vector<multiact::block_q8_0> c((size_t)(n / 32));
            kt->quantize_row_q8_0(r.data(), c.data(), n);
            REQUIRE(std::memcmp(c.data(), b.data(), c.size() * sizeof(multiact::block_q8_0)) == 0);
        }
        std::vector<float> back((size_t)n);
        multiact::dequantize_row_q8_0(a.data(), back.data(), n);
        for (int64_t blk = 0; blk < n / 32; blk++) {
            float amax = 0;
            for (int i = 0; i < 32; i++) amax = std::fmax(amax, std::fabs(r[(size_t)(blk * 32 + i)]));
            const double d = amax / 127.0, d16 = multiact::f16_to_f32(a[(size_t)blk].d);
            const double bound = 0.5 * d + 127 * std::fabs(d - d16) + 1e-6 * d + 1e-45;
            for (int i = 0; i < 32; i++)
                CHECK(std::fabs(back[(size_t)(blk * 32 + i)] - r[(size_t)(blk * 32 + i)]) <= bound);
        }
    }
    std::vector<multiact::block_q8_0> q(2);
    multiact::quantize_row_q8_0(ties.data(), q.data(), 64);
    CHECK(q[0].d == 0x3c00);  // 1.0
    CHECK(q[0].qs[1] == 3);
    CHECK(q[0].qs[2] == -3);
    CHECK(q[0].qs[3] == 1);
    CHECK(q[0].qs[4] == -1);
    CHECK(q[0].qs[7] == 127);
    CHECK(q[0].qs[8] == -127);
    CHECK(q[0].qs[9] == 3);
    CHECK(q[0].qs[10] == 65);
}
