// test_threads.cpp — the thread-safety contract of multiact.hpp: one model shared
// by sessions that generate at the same time in their own threads, each session
// with its own pool workers. Every thread's motions equal a one-thread run bit
// for bit, and the noise-injected ones equal PyTorch (the e2e fixtures of
// test/ref/gen_mdm.py). `make tsan` runs these under ThreadSanitizer.
#include <doctest/doctest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"

namespace {

constexpr int kThreads = 3;      // sessions generating at once
constexpr int kPoolThreads = 2;  // workers of each session
constexpr int kFrames = 40;

struct shared_model {
    multiact_model* m = nullptr;
    shared_model() {
        multiact_error err{};
        m = multiact_model_load(multiact_test::fixture("mdm/small_f32.mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m != nullptr, err.message);
    }
    ~shared_model() { multiact_model_free(m); }
};

// What one session produces; filled by a worker thread, checked by the test's thread
// (doctest assertions stay on the thread that runs the test case).
struct outcome {
    multiact_status st = MULTIACT_ERR_INTERNAL;
    std::string msg;
    std::vector<float> seeded, injected, guided;
};

struct job {
    const multiact_model* m;
    int pool_threads;
    std::vector<std::string> prompts;  // two
    const float* noise;                // [2][kFrames'][263] from PyTorch, or null
    int noise_frames;
};

multiact_guidance_params fixed_guidance() {
    multiact_guidance_params g = multiact_guidance_default_params();
    g.mode = MULTIACT_MODE_FIXED;
    g.layer = 4;
    g.tstop = 46;
    g.tokens[0] = 4;
    g.eta = 50.0f;  // the random twin's attention gradients are tiny (test_api_guided.cpp)
    return g;
}

// Seeded, noise-injected and guided generation of two prompts in one session.
void run_job(const job& j, outcome* out) {
    multiact_error err{};
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = j.pool_threads;
    sp.max_batch = 2;
    sp.max_frames = kFrames > j.noise_frames ? kFrames : j.noise_frames;
    sp.max_guided_layer = 5;
    multiact_session* s = multiact_session_create(j.m, &sp, &err);
    if (!s) {
        out->st = err.status;
        out->msg = err.message;
        return;
    }
    const char* pp[2] = {j.prompts[0].c_str(), j.prompts[1].c_str()};
    const uint64_t seeds[2] = {10, 11};
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = kFrames;
    out->seeded.assign((size_t)2 * kFrames * MULTIACT_N_FEATURES, 0.0f);
    multiact_status st = multiact_generate(s, pp, seeds, 2, &gp, out->seeded.data(), nullptr, &err);
    if (st == MULTIACT_OK && j.noise) {
        multiact_generate_params gn = gp;
        gn.n_frames = j.noise_frames;
        gn.noise = j.noise;
        out->injected.assign((size_t)2 * j.noise_frames * MULTIACT_N_FEATURES, 0.0f);
        st = multiact_generate(s, pp, nullptr, 2, &gn, out->injected.data(), nullptr, &err);
    }
    if (st == MULTIACT_OK) {
        const multiact_guidance_params g = fixed_guidance();
        out->guided.assign((size_t)2 * kFrames * MULTIACT_N_FEATURES, 0.0f);
        st = multiact_generate_guided(s, pp, seeds, 2, &gp, &g, out->guided.data(), nullptr, &err);
    }
    out->st = st;
    out->msg = st == MULTIACT_OK ? "" : err.message;
    multiact_session_free(s);
}

std::vector<std::string> e2e_prompts() {
    std::ifstream f(multiact_test::fixture("mdm/e2e_prompts.txt"));
    std::vector<std::string> p;
    for (std::string line; std::getline(f, line);)
        if (!line.empty()) p.push_back(line);
    return p;
}

bool same_bits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("threads: sessions on one shared model generate at once, each equal to a one-thread run and to PyTorch") {
    shared_model sm;
    const std::vector<std::string> prompts = e2e_prompts();
    REQUIRE(prompts.size() == 2);
    const multiact_test::npy noise = multiact_test::must_load_npy(multiact_test::fixture("mdm/e2e_noise.npy"));
    const std::vector<float> nv = noise.f32();
    const int T = (int)noise.shape[2];
    const job one{sm.m, 1, prompts, nv.data(), T};

    outcome ref;  // one session, no workers, no other thread
    run_job(one, &ref);
    REQUIRE_MESSAGE(ref.st == MULTIACT_OK, ref.msg);
    const multiact_test::npy rf = multiact_test::must_load_npy(multiact_test::fixture("mdm/e2e_small_f32_features.npy"));
    const std::vector<float> rfv = rf.f32();
    REQUIRE(rfv.size() == ref.injected.size());
    CHECK(multiact_test::max_abs_diff(ref.injected.data(), rfv.data(), rfv.size()) <= 1e-3);
    // Guidance changed the motion (so the guided comparison below is not of two plain runs).
    CHECK(multiact_test::max_abs_diff(ref.guided.data(), ref.seeded.data(), ref.seeded.size()) > 1e-5);

    std::vector<outcome> got(kThreads);
    std::vector<std::thread> threads;
    const job many{sm.m, kPoolThreads, prompts, nv.data(), T};
    for (int i = 0; i < kThreads; i++) threads.emplace_back(run_job, std::cref(many), &got[i]);
    for (std::thread& t : threads) t.join();
    for (int i = 0; i < kThreads; i++) {
        CAPTURE(i);
        REQUIRE_MESSAGE(got[i].st == MULTIACT_OK, got[i].msg);
        CHECK(same_bits(got[i].seeded, ref.seeded));
        CHECK(same_bits(got[i].injected, ref.injected));
        CHECK(same_bits(got[i].guided, ref.guided));
    }
}

TEST_CASE("threads: sessions of different prompts at once do not disturb each other") {
    shared_model sm;
    // Each thread its own pair of prompts; each result equals that pair's one-thread run.
    const std::vector<std::vector<std::string>> pairs = {
        {"a person walks backward while waving his right hand", "someone jumps and claps"},
        {"a man kicks with his left leg", "a person sits down slowly"},
        {"a woman turns around and raises both arms", "a person jogs in a circle"},
    };
    REQUIRE((int)pairs.size() == kThreads);
    std::vector<outcome> ref(kThreads), got(kThreads);
    std::vector<job> jobs;
    for (int i = 0; i < kThreads; i++) jobs.push_back(job{sm.m, kPoolThreads, pairs[i], nullptr, 0});
    for (int i = 0; i < kThreads; i++) {
        job single = jobs[i];
        single.pool_threads = 1;
        run_job(single, &ref[i]);
        REQUIRE_MESSAGE(ref[i].st == MULTIACT_OK, ref[i].msg);
    }
    std::vector<std::thread> threads;
    for (int i = 0; i < kThreads; i++) threads.emplace_back(run_job, std::cref(jobs[i]), &got[i]);
    for (std::thread& t : threads) t.join();
    for (int i = 0; i < kThreads; i++) {
        CAPTURE(i);
        REQUIRE_MESSAGE(got[i].st == MULTIACT_OK, got[i].msg);
        CHECK(same_bits(got[i].seeded, ref[i].seeded));
        CHECK(same_bits(got[i].guided, ref[i].guided));
        if (i > 0) CHECK(!same_bits(got[i].seeded, got[0].seeded));  // the prompts matter
    }
}
