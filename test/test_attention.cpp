// test_attention.cpp — the shared multi-head attention against a float64
// softmax(s Q Kᵀ) V written out here, on strided packed operands with a key
// mask; kept maps, per-worker buffers and the head average give the same
// bits for 1, 2 and 3 threads, also with fewer buffers than threads.
#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/pool.h"
#include "model/attention.h"

namespace {

constexpr int64_t S = 3, H = 3, HD = 5, TQ = 7, TK = 6, D = H * HD;

struct data {
    std::vector<float> qkv, o, scores, avg;  // qkv: per sequence [TQ rows][3D] (Q | K | V), keys the first TK rows
    std::vector<uint8_t> mask;
    data() : qkv((size_t)(S * TQ * 3 * D)), o((size_t)(S * TQ * D), -1.0f), mask((size_t)(S * TK), 0) {
        std::mt19937 rng(7);
        std::normal_distribution<float> n(0.0f, 1.0f);
        for (float& x : qkv) x = n(rng);
        mask[(size_t)(0 * TK + 5)] = 1;  // sequence 0: last key padded
        mask[(size_t)(2 * TK + 0)] = 1;  // sequence 2: first two keys padded
        mask[(size_t)(2 * TK + 1)] = 1;
    }
    multiact::attention_args args(float scale) {
        multiact::attention_args a;
        a.n_seq = S; a.heads = H; a.head_dim = HD; a.Tq = TQ; a.Tk = TK;
        a.q = qkv.data();         a.ldq = 3 * D; a.q_seq = TQ * 3 * D;
        a.k = qkv.data() + D;     a.ldk = 3 * D; a.k_seq = TQ * 3 * D;
        a.v = qkv.data() + 2 * D; a.ldv = 3 * D; a.v_seq = TQ * 3 * D;
        a.o = o.data();           a.ldo = D;     a.o_seq = TQ * D;
        a.mask = mask.data(); a.mask_seq = TK;
        a.scale = scale;
        return a;
    }
};

// Reference probabilities P[s][h][i][j] and outputs O[s][i][h*HD + d] in double.
void reference(const data& x, float scale, std::vector<double>* P, std::vector<double>* O) {
    P->assign((size_t)(S * H * TQ * TK), 0.0);
    O->assign((size_t)(S * TQ * D), 0.0);
    for (int64_t s = 0; s < S; s++)
        for (int64_t h = 0; h < H; h++)
            for (int64_t i = 0; i < TQ; i++) {
                const float* q = &x.qkv[(size_t)((s * TQ + i) * 3 * D + h * HD)];
                double e[TK], mx = -INFINITY, sum = 0;
                for (int64_t j = 0; j < TK; j++) {
                    const float* k = &x.qkv[(size_t)((s * TQ + j) * 3 * D + D + h * HD)];
                    double dot = 0;
                    for (int64_t d = 0; d < HD; d++) dot += (double)q[d] * k[d];
                    e[j] = x.mask[(size_t)(s * TK + j)] ? -INFINITY : scale * dot;
                    mx = std::fmax(mx, e[j]);
                }
                for (int64_t j = 0; j < TK; j++) sum += (e[j] = std::isinf(e[j]) ? 0.0 : std::exp(e[j] - mx));
                for (int64_t j = 0; j < TK; j++) {
                    const double p = e[j] / sum;
                    (*P)[(size_t)(((s * H + h) * TQ + i) * TK + j)] = p;
                    const float* v = &x.qkv[(size_t)((s * TQ + j) * 3 * D + 2 * D + h * HD)];
                    for (int64_t d = 0; d < HD; d++) (*O)[(size_t)((s * TQ + i) * D + h * HD + d)] += p * v[d];
                }
            }
}

}  // namespace

TEST_CASE("attention: outputs, kept maps and head averages match a float64 reference, any thread count") {
    const float scale = 1.0f / std::sqrt((float)HD);
    data x;
    std::vector<double> P, O;
    reference(x, scale, &P, &O);

    std::vector<float> o_ref, kept_ref, avg_ref;
    for (int nth = 1; nth <= 3; nth++) {
        CAPTURE(nth);
        multiact_error err{};
        multiact::pool* p = multiact::pool_create(nth, &err);
        REQUIRE(p);
        for (int mode = 0; mode < 3; mode++) {  // kept maps; one buffer per thread; a single buffer
            CAPTURE(mode);
            multiact::attention_args a = x.args(scale);
            std::vector<float> scores((size_t)(mode == 0 ? S * H * TQ * TK : 3 * (TQ * TK + 3)), NAN);
            std::vector<float> avg((size_t)(S * TQ * TK), NAN);
            a.scores = scores.data();
            a.keep = mode == 0;
            a.n_slots = mode == 1 ? nth : 1;
            a.slot_floats = TQ * TK + 3;
            a.avg = avg.data();
            std::fill(x.o.begin(), x.o.end(), -1.0f);
            multiact::attention(p, a);
            double e_o = 0, e_p = 0, e_a = 0;
            for (size_t i = 0; i < O.size(); i++) e_o = std::fmax(e_o, std::fabs(x.o[i] - O[i]));
            for (int64_t s = 0; s < S; s++)
                for (int64_t r = 0; r < TQ * TK; r++) {
                    double m = 0;
                    for (int64_t h = 0; h < H; h++) m += P[(size_t)((s * H + h) * TQ * TK + r)] / H;
                    e_a = std::fmax(e_a, std::fabs(avg[(size_t)(s * TQ * TK + r)] - m));
                }
            CHECK(e_o < 1e-6);
            CHECK(e_a < 1e-6);
            CHECK(avg[(size_t)(2 * TQ * TK + 1)] == 0.0f);  // a padded key gets exactly 0
            if (mode == 0) {
                for (size_t i = 0; i < P.size(); i++) e_p = std::fmax(e_p, std::fabs(scores[i] - P[i]));
                CHECK(e_p < 1e-6);
                if (kept_ref.empty()) kept_ref = scores;
                CHECK(scores == kept_ref);
            }
            if (mode == 2) {  // a single buffer: no other thread wrote past it
                bool untouched = true;
                for (size_t i = (size_t)a.slot_floats; i < scores.size(); i++) untouched = untouched && std::isnan(scores[i]);
                CHECK(untouched);
            }
            if (o_ref.empty()) { o_ref = x.o; avg_ref = avg; }
            CHECK(x.o == o_ref);  // bit-identical across modes and thread counts
            CHECK(avg == avg_ref);
        }
        // Probabilities only (no V): the same kept maps, the output untouched.
        multiact::attention_args a = x.args(scale);
        std::vector<float> scores((size_t)(S * H * TQ * TK));
        a.v = nullptr;
        a.scores = scores.data();
        a.keep = true;
        std::fill(x.o.begin(), x.o.end(), -1.0f);
        multiact::attention(p, a);
        CHECK(scores == kept_ref);
        CHECK(x.o == std::vector<float>(x.o.size(), -1.0f));
        multiact::pool_free(p);
    }
}
