// test_api_guided.cpp — multiact_generate_guided through the public API on the
// small twin: determinism across threads, no heap in the loop, token by word,
// the attention export, the backbone path, and errors.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"

namespace multiact_test {
uint64_t heap_allocations();
}

namespace {

struct guided_env {
    multiact_model* m = nullptr;
    multiact_session* s = nullptr;
    guided_env(int threads, int batch, int max_layer, int guided_batch = 0) {
        multiact_error err{};
        m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m != nullptr, err.message);
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = threads;
        sp.max_batch = batch;
        sp.max_frames = 64;
        sp.max_guided_layer = max_layer;
        sp.max_guided_batch = guided_batch;
        s = multiact_session_create(m, &sp, &err);
        REQUIRE_MESSAGE(s != nullptr, err.message);
    }
    ~guided_env() {
        multiact_session_free(s);
        multiact_model_free(m);
    }
};

struct run_out {
    std::vector<float> feats;
    multiact_status st;
    std::string msg;
};

run_out run(guided_env& e, const multiact_guidance_params& g, int n = 2, multiact_generate_params* gpp = nullptr) {
    static const char* prompts[2] = {"a person walks backward while waving his right hand", "someone jumps and claps"};
    static const uint64_t seeds[2] = {10, 11};
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    if (gpp) gp = *gpp;
    run_out r;
    r.feats.assign((size_t)n * gp.n_frames * MULTIACT_N_FEATURES, 0.0f);
    multiact_error err{};
    r.st = multiact_generate_guided(e.s, prompts, seeds, n, &gp, &g, r.feats.data(), nullptr, &err);
    r.msg = r.st == MULTIACT_OK ? "" : err.message;
    return r;
}

multiact_guidance_params fixed_params() {
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_FIXED;
    g.layer = 4;
    g.tstop = 46;
    g.tokens[0] = 4;
    g.eta = 50.0f;  // the random twin's attention gradients are tiny (see gen_guidance.py)
    return g;
}

struct attn_log {
    std::vector<int32_t> steps, samples, tokens;
    std::vector<std::vector<float>> maps;
};
void log_attn(void* u, int32_t t, int32_t sample, const float* map, int32_t T, int32_t N) {
    attn_log* l = static_cast<attn_log*>(u);
    l->steps.push_back(t);
    l->samples.push_back(sample);
    l->tokens.push_back(N);
    l->maps.emplace_back(map, map + (size_t)T * N);
}

}  // namespace

TEST_CASE("guided api: backbone mode equals multiact_generate; fixed mode moves the motion") {
    guided_env e(1, 2, 5);
    multiact_guidance_params g = multiact_guidance_default_params();
    run_out b = run(e, g);
    REQUIRE_MESSAGE(b.st == MULTIACT_OK, b.msg);
    const char* prompts[2] = {"a person walks backward while waving his right hand", "someone jumps and claps"};
    const uint64_t seeds[2] = {10, 11};
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    std::vector<float> plain(b.feats.size());
    multiact_error err{};
    REQUIRE(multiact_generate(e.s, prompts, seeds, 2, &gp, plain.data(), nullptr, &err) == MULTIACT_OK);
    CHECK(plain == b.feats);
    run_out f = run(e, fixed_params());
    REQUIRE_MESSAGE(f.st == MULTIACT_OK, f.msg);
    CHECK(multiact_test::max_abs_diff(f.feats.data(), b.feats.data(), f.feats.size()) > 1e-5);
}

TEST_CASE("guided api: bit-identical for 1 and 2 threads (MultiAct and A&E*)") {
    guided_env e1(1, 2, 7), e2(2, 2, 7);
    multiact_guidance_params g = fixed_params();
    run_out a = run(e1, g), b = run(e2, g);
    REQUIRE_MESSAGE(a.st == MULTIACT_OK, a.msg);
    REQUIRE_MESSAGE(b.st == MULTIACT_OK, b.msg);
    CHECK(a.feats == b.feats);
    g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_AANDE;
    g.tokens[0] = 4;
    g.aande_scale = 2.0f;
    g.aande_steps = 3;
    g.aande_refine = 3;
    a = run(e1, g);
    b = run(e2, g);
    REQUIRE_MESSAGE(a.st == MULTIACT_OK, a.msg);
    CHECK(a.feats == b.feats);
}

TEST_CASE("guided api: one tape for the batch or a tape per sample give the same bits; memory follows max_guided_batch") {
    guided_env shared(2, 2, 5), apart(2, 2, 5, 1);
    run_out a = run(shared, fixed_params()), b = run(apart, fixed_params());
    REQUIRE_MESSAGE(a.st == MULTIACT_OK, a.msg);
    REQUIRE_MESSAGE(b.st == MULTIACT_OK, b.msg);
    CHECK(a.feats == b.feats);
    multiact_memory_report ra, rb;
    REQUIRE(multiact_session_memory(shared.s, &ra) == MULTIACT_OK);
    REQUIRE(multiact_session_memory(apart.s, &rb) == MULTIACT_OK);
    MESSAGE("guide arena for 2 samples per tape ", ra.guide_bytes / 1048576.0, " MiB (peak ", ra.guide_peak / 1048576.0,
            "), for 1 ", rb.guide_bytes / 1048576.0, " MiB (peak ", rb.guide_peak / 1048576.0, ")");
    CHECK(ra.guide_bytes > rb.guide_bytes);
    CHECK(ra.guide_peak > rb.guide_peak);
    CHECK(ra.guide_peak <= ra.guide_bytes);
    multiact_session_params sp = multiact_session_default_params();
    multiact_error err{};
    for (int32_t bad : {-1, 5}) {
        sp.max_guided_batch = bad;
        CHECK(multiact_session_create(shared.m, &sp, &err) == nullptr);
        CHECK(std::string(err.message).find("max_guided_batch " + std::to_string(bad)) != std::string::npos);
    }
}

TEST_CASE("guided api: guiding a word equals guiding the index of its first WordPiece") {
    guided_env e(1, 2, 5);
    // "backward" is one piece at index 4 of "[CLS] a person walks backward ..." and
    // "claps" in prompt 2 ("[CLS] someone jumps and clap ##s") starts at index 4 too.
    int32_t ids[64], widx[64], n = 0;
    multiact_error err{};
    REQUIRE(multiact_tokenize(e.m, "someone jumps and claps", ids, widx, 64, &n, &err) == MULTIACT_OK);
    REQUIRE(n >= 6);
    CHECK(std::string(multiact_token_text(e.m, ids[4])) == "clap");
    CHECK(std::string(multiact_token_text(e.m, ids[5])) == "##s");
    multiact_guidance_params g = fixed_params();
    const int32_t per_sample[2] = {4, 4};
    g.sample_tokens = per_sample;
    run_out by_index = run(e, g);
    REQUIRE_MESSAGE(by_index.st == MULTIACT_OK, by_index.msg);

    multiact_guidance_params w = fixed_params();
    w.word = "backward";
    run_out one = run(e, w, 1);  // prompt 1 only
    REQUIRE_MESSAGE(one.st == MULTIACT_OK, one.msg);
    CHECK(std::equal(one.feats.begin(), one.feats.end(), by_index.feats.begin()));

    w.word = "claps";  // not in prompt 1: an error naming the word
    run_out bad = run(e, w);
    CHECK(bad.st == MULTIACT_ERR_INVALID_ARG);
    CHECK(bad.msg.find("claps") != std::string::npos);
}

TEST_CASE("guided api: attention export rows are distributions; guidance raises the guided token's share") {
    guided_env e(1, 2, 5);
    attn_log base, guided;
    // The backbone's maps through plain multiact_generate: the observer lives in the generate params.
    static const char* prompts[2] = {"a person walks backward while waving his right hand", "someone jumps and claps"};
    static const uint64_t seeds[2] = {10, 11};
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    std::vector<float> plain((size_t)2 * 48 * MULTIACT_N_FEATURES), observed(plain.size());
    multiact_error err{};
    REQUIRE(multiact_generate(e.s, prompts, seeds, 2, &gp, plain.data(), nullptr, &err) == MULTIACT_OK);
    gp.attention_layer = 4;
    gp.attention = log_attn;
    gp.attention_user = &base;
    REQUIRE(multiact_generate(e.s, prompts, seeds, 2, &gp, observed.data(), nullptr, &err) == MULTIACT_OK);
    CHECK(plain == observed);  // observing changes nothing
    REQUIRE(base.maps.size() == 100);  // 50 steps x 2 samples
    int32_t ids[64], n0 = 0, n1 = 0;
    REQUIRE(multiact_tokenize(e.m, "a person walks backward while waving his right hand", ids, nullptr, 64, &n0, &err) == MULTIACT_OK);
    REQUIRE(multiact_tokenize(e.m, "someone jumps and claps", ids, nullptr, 64, &n1, &err) == MULTIACT_OK);
    CHECK(n0 != n1);  // the batch is padded: the export must drop the padding per sample
    CHECK(base.steps.front() == 49);
    CHECK(base.steps.back() == 0);
    for (size_t k = 0; k < base.maps.size(); k++) {
        const int32_t N = base.tokens[k];
        CHECK(N == (base.samples[k] == 0 ? n0 : n1));  // real tokens only, no padding
        for (int32_t i = 0; i < 48; i++) {
            double sum = 0;
            for (int32_t j = 0; j < N; j++) sum += base.maps[k][(size_t)i * N + j];
            REQUIRE(sum == doctest::Approx(1.0).epsilon(1e-5));
        }
    }
    gp.attention_user = &guided;
    REQUIRE(run(e, fixed_params(), 2, &gp).st == MULTIACT_OK);
    gp.attention_layer = 8;  // outside the model's layers: an error naming it
    const multiact_status bad = multiact_generate(e.s, prompts, seeds, 2, &gp, plain.data(), nullptr, &err);
    CHECK(bad == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("attention_layer 8") != std::string::npos);
    // At t = 49 both runs start from the same x_T; the guided map is taken after guidance.
    auto share = [](const attn_log& l, int k, int m) {
        const int32_t N = l.tokens[k];
        double s = 0;
        for (int32_t i = 0; i < 48; i++) s += l.maps[k][(size_t)i * N + m];
        return s / 48;
    };
    MESSAGE("token 4 share at t=49, layer 4: backbone ", share(base, 0, 4), ", guided ", share(guided, 0, 4));
    CHECK(share(guided, 0, 4) > share(base, 0, 4));
}

TEST_CASE("guided api: the guided loop allocates nothing on the heap; guidance memory is reported") {
    guided_env e(2, 2, 5);
    struct counter {
        std::vector<uint64_t> at;
    } c;
    c.at.reserve(64);
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 48;
    gp.progress = [](int32_t, int32_t, void* u) {
        static_cast<counter*>(u)->at.push_back(multiact_test::heap_allocations());
        return 0;
    };
    gp.progress_user = &c;
    run_out r = run(e, fixed_params(), 2, &gp);
    REQUIRE_MESSAGE(r.st == MULTIACT_OK, r.msg);
    REQUIRE(c.at.size() == 50);
    CHECK(c.at.front() == c.at.back());  // steps 49..47 are guided, all within this window
    multiact_memory_report rep;
    REQUIRE(multiact_session_memory(e.s, &rep) == MULTIACT_OK);
    CHECK(rep.guide_bytes > 0);
    CHECK(rep.guide_peak > 0);
    CHECK(rep.guide_peak <= rep.guide_bytes);
    MESSAGE("guide arena ", rep.guide_bytes / 1048576.0, " MiB, peak ", rep.guide_peak / 1048576.0, " MiB");
}

TEST_CASE("guided api: invalid guidance is an error that names the value") {
    guided_env e(1, 2, 5);
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_AANDE;  // needs all 8 layers; the session reserved 0..5
    run_out r = run(e, g);
    CHECK(r.st == MULTIACT_ERR_INVALID_ARG);
    CHECK(r.msg.find("max_guided_layer") != std::string::npos);
    g = fixed_params();
    g.layer = 9;
    r = run(e, g);
    CHECK(r.st == MULTIACT_ERR_INVALID_ARG);
    CHECK(r.msg.find("layer 9") != std::string::npos);
    g = fixed_params();
    g.tokens[0] = 40;
    r = run(e, g);
    CHECK(r.st == MULTIACT_ERR_INVALID_ARG);
    CHECK(r.msg.find("40") != std::string::npos);
    g = fixed_params();
    g.tstop = 50;
    CHECK(run(e, g).st == MULTIACT_ERR_INVALID_ARG);
    g = fixed_params();
    const int32_t junk = 17;  // what a C caller could pass; stored without an enum conversion
    std::memcpy(&g.mode, &junk, sizeof junk);
    CHECK(run(e, g).st == MULTIACT_ERR_INVALID_ARG);
    multiact_session_params sp = multiact_session_default_params();
    sp.max_guided_layer = 8;
    multiact_error err{};
    CHECK(multiact_session_create(e.m, &sp, &err) == nullptr);
    CHECK(std::string(err.message).find("max_guided_layer 8") != std::string::npos);
}
