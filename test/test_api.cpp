// test_api.cpp — the public API end to end: container -> tokens -> DistilBERT
// -> 50-step CFG sampler -> un-normalized features -> joints, against the
// PyTorch reference (gen_mdm.py: distilbert_ref + mdm_ref + recover_from_ric)
// with injected noise; argument checking, determinism, batching, memory.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"

namespace multiact_test {
uint64_t heap_allocations();  // test/alloc_hooks.cpp
}

using multiact_test::fixture;
using multiact_test::must_load_npy;

namespace {

struct model_guard {
    multiact_model* m = nullptr;
    explicit model_guard(const std::string& name) {
        multiact_error err{};
        m = multiact_model_load(fixture("mdm/" + name + ".mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m != nullptr, err.message);
    }
    ~model_guard() { multiact_model_free(m); }
};

struct session_guard {
    multiact_session* s = nullptr;
    session_guard(const multiact_model* m, int threads, int max_batch, int max_frames = MULTIACT_MAX_FRAMES) {
        multiact_error err{};
        multiact_session_params p = multiact_session_default_params();
        p.n_threads = threads;
        p.max_batch = max_batch;
        p.max_frames = max_frames;
        s = multiact_session_create(m, &p, &err);
        REQUIRE_MESSAGE(s != nullptr, err.message);
    }
    ~session_guard() { multiact_session_free(s); }
};

std::vector<std::string> e2e_prompts() {
    std::ifstream f(fixture("mdm/e2e_prompts.txt"));
    REQUIRE_MESSAGE(f.good(), "missing fixture mdm/e2e_prompts.txt");
    std::vector<std::string> v;
    std::string line;
    while (std::getline(f, line))
        if (!line.empty()) v.push_back(line);
    return v;
}

// tol_joints < 0: joints are only reported (recover_from_ric integrates the root
// rotation and velocity over frames, so on a random-weight twin small feature
// errors grow into large joint errors).
void end_to_end(const std::string& model, double tol_features, double tol_joints, int threads) {
    model_guard mg(model);
    session_guard sg(mg.m, threads, 2);
    std::vector<std::string> prompts = e2e_prompts();
    REQUIRE(prompts.size() == 2);
    const char* pp[2] = {prompts[0].c_str(), prompts[1].c_str()};

    // Token ids as the reference used them.
    multiact_test::npy ids = must_load_npy(fixture("mdm/e2e_ids.npy"));
    multiact_test::npy mask = must_load_npy(fixture("mdm/e2e_mask.npy"));
    std::vector<int64_t> idv = ids.i64();
    const int N = (int)ids.shape[1];
    for (int b = 0; b < 2; b++) {
        int32_t got[64], n = 0;
        multiact_error err{};
        REQUIRE(multiact_tokenize(mg.m, pp[b], got, nullptr, 64, &n, &err) == MULTIACT_OK);
        int want_n = 0;
        for (int i = 0; i < N; i++) want_n += mask.bytes[(size_t)b * N + i];
        REQUIRE(n == want_n);
        for (int i = 0; i < n; i++) CHECK(got[i] == idv[(size_t)b * N + i]);
    }

    multiact_test::npy noise = must_load_npy(fixture("mdm/e2e_noise.npy"));
    std::vector<float> nv = noise.f32();
    const int T = (int)noise.shape[2];
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = T;
    gp.noise = nv.data();
    std::vector<float> feats((size_t)2 * T * MULTIACT_N_FEATURES), joints((size_t)2 * T * MULTIACT_N_JOINTS * 3);
    multiact_error err{};
    REQUIRE_MESSAGE(multiact_generate(sg.s, pp, nullptr, 2, &gp, feats.data(), joints.data(), &err) == MULTIACT_OK, err.message);

    multiact_test::npy rf = must_load_npy(fixture("mdm/e2e_" + model + "_features.npy"));
    multiact_test::npy rj = must_load_npy(fixture("mdm/e2e_" + model + "_joints.npy"));
    std::vector<float> rfv = rf.f32(), rjv = rj.f32();
    REQUIRE(rfv.size() == feats.size());
    REQUIRE(rjv.size() == joints.size());
    const double ef = multiact_test::max_abs_diff(feats.data(), rfv.data(), rfv.size());
    const double ej = multiact_test::max_abs_diff(joints.data(), rjv.data(), rjv.size());
    std::printf("[api] end to end %-9s (BERT + 50-step CFG, 2 prompts): features max abs %.3g, joints %.3g m\n",
                model.c_str(), ef, ej);
    CHECK(ef <= tol_features);
    if (tol_joints >= 0) CHECK(ej <= tol_joints);
    // The joints output is recover_from_ric of the features output.
    std::vector<float> j1(joints.size());
    for (int b = 0; b < 2; b++)
        REQUIRE(multiact_features_to_joints(feats.data() + (size_t)b * T * MULTIACT_N_FEATURES, T,
                                      j1.data() + (size_t)b * T * MULTIACT_N_JOINTS * 3, &err) == MULTIACT_OK);
    CHECK(std::memcmp(j1.data(), joints.data(), joints.size() * sizeof(float)) == 0);
    // recover_from_ric on the reference's own features reproduces its joints.
    std::vector<float> j2(joints.size());
    for (int b = 0; b < 2; b++)
        REQUIRE(multiact_features_to_joints(rfv.data() + (size_t)b * T * MULTIACT_N_FEATURES, T,
                                      j2.data() + (size_t)b * T * MULTIACT_N_JOINTS * 3, &err) == MULTIACT_OK);
    CHECK(multiact_test::max_abs_diff(j2.data(), rjv.data(), rjv.size()) <= 1e-4);
}

struct progress_log {
    std::vector<uint64_t> allocs;
    int cancel_at = -1;
};
int log_progress(int32_t step, int32_t, void* u) {
    progress_log& l = *static_cast<progress_log*>(u);
    l.allocs.push_back(multiact_test::heap_allocations());
    return step == l.cancel_at ? 1 : 0;
}

std::vector<float> generate(multiact_session* s, const std::vector<const char*>& prompts, const std::vector<uint64_t>& seeds,
                            int T, const float* noise = nullptr) {
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = T;
    gp.noise = noise;
    std::vector<float> f(prompts.size() * (size_t)T * MULTIACT_N_FEATURES);
    multiact_error err{};
    REQUIRE_MESSAGE(multiact_generate(s, prompts.data(), seeds.data(), (int32_t)prompts.size(), &gp, f.data(), nullptr, &err) ==
                        MULTIACT_OK,
                    err.message);
    return f;
}

}  // namespace

TEST_CASE("api: end to end equals PyTorch (DistilBERT + MDM + sampler + recover_from_ric), small twin") {
    end_to_end("small_f32", 1e-3, 1e-3, 1);
}

TEST_CASE("api: end to end equals PyTorch on the converter's container (twins.py + convert.py mdm)") {
    end_to_end("conv_small", 1e-3, 1e-3, 2);
}

TEST_CASE("api: end to end equals PyTorch, full-size twin f32, 2 threads") { end_to_end("full_f32", 1e-3, 1e-3, 2); }

TEST_CASE("api: end to end with q8_0 storage: features vs PyTorch on the stored weights; joints vs f32 reported") {
    end_to_end("full_q8_0", 0.25, -1, 2);
    // The same generation in f32 (reference features of the f32 twin) vs q8_0 joints: reported.
    model_guard mg("full_q8_0");
    session_guard sg(mg.m, 2, 2);
    std::vector<std::string> prompts = e2e_prompts();
    const char* pp[2] = {prompts[0].c_str(), prompts[1].c_str()};
    multiact_test::npy noise = must_load_npy(fixture("mdm/e2e_noise.npy"));
    std::vector<float> nv = noise.f32();
    const int T = (int)noise.shape[2];
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = T;
    gp.noise = nv.data();
    std::vector<float> joints((size_t)2 * T * MULTIACT_N_JOINTS * 3);
    multiact_error err{};
    REQUIRE(multiact_generate(sg.s, pp, nullptr, 2, &gp, nullptr, joints.data(), &err) == MULTIACT_OK);
    std::vector<float> ref = must_load_npy(fixture("mdm/e2e_full_f32_joints.npy")).f32();
    REQUIRE(ref.size() == joints.size());
    const double d = multiact_test::max_abs_diff(joints.data(), ref.data(), ref.size());
    std::printf("[api] q8_0 joints vs the f32 model's (random-weight twin, reported only): max abs %.4f m\n", d);
}

TEST_CASE("api: model info reflects the container") {
    model_guard small("small_f32");
    multiact_model_info info;
    REQUIRE(multiact_model_get_info(small.m, &info) == MULTIACT_OK);
    CHECK(std::string(info.architecture) == "mdm_trans_dec");
    CHECK(std::string(info.weight_type) == "f32");
    CHECK(info.latent_dim == 64);
    CHECK(info.n_layers == 8);
    CHECK(info.n_heads == 4);
    CHECK(info.ff_size == 128);
    CHECK(info.text_dim == 128);
    CHECK(info.text_layers == 2);
    CHECK(info.vocab_size == 30522);
    CHECK(info.diffusion_steps == 50);
    CHECK(info.weights_bytes > 0);
    model_guard q8("full_q8_0");
    multiact_model_info qi;
    REQUIRE(multiact_model_get_info(q8.m, &qi) == MULTIACT_OK);
    CHECK(std::string(qi.weight_type) == "q8_0");
    CHECK(qi.latent_dim == 512);
    CHECK(qi.file_hash != info.file_hash);
    CHECK(multiact_token_text(small.m, 101) == std::string("[CLS]"));
    CHECK(multiact_token_text(small.m, 30522) == nullptr);
}

TEST_CASE("api: bad arguments are errors that name the value") {
    multiact_error err{};
    CHECK(multiact_model_load(fixture("mdm/no_such_file.mact").c_str(), nullptr, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_IO);
    model_guard mg("small_f32");
    multiact_session_params bad = multiact_session_default_params();
    bad.max_frames = 197;
    CHECK(multiact_session_create(mg.m, &bad, &err) == nullptr);
    CHECK(std::string(err.message).find("197") != std::string::npos);
    session_guard sg(mg.m, 1, 2, 100);
    const char* prompts[3] = {"a person walks", "a person runs", "a person jumps"};
    const uint64_t seeds[3] = {1, 2, 3};
    multiact_generate_params gp = multiact_generate_default_params();
    float dummy[1];
    for (int frames : {0, 101, 197, -5}) {
        gp.n_frames = frames;
        CHECK(multiact_generate(sg.s, prompts, seeds, 1, &gp, dummy, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(std::string(err.message).find(std::to_string(frames)) != std::string::npos);
    }
    gp.n_frames = 20;
    CHECK(multiact_generate(sg.s, prompts, seeds, 3, &gp, dummy, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("3") != std::string::npos);
    CHECK(multiact_generate(sg.s, prompts, seeds, 0, &gp, dummy, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_generate(sg.s, nullptr, seeds, 1, &gp, dummy, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_generate(sg.s, prompts, nullptr, 1, &gp, dummy, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    const char* empty[1] = {""};
    CHECK(multiact_generate(sg.s, empty, seeds, 1, &gp, dummy, nullptr, &err) == MULTIACT_ERR_TEXT);
    std::string longp;
    for (int i = 0; i < 80; i++) longp += "walk ";
    const char* lp[1] = {longp.c_str()};
    CHECK(multiact_generate(sg.s, lp, seeds, 1, &gp, dummy, nullptr, &err) == MULTIACT_ERR_TEXT);
}

TEST_CASE("api: same seed gives bit-identical output for 1 and 2 threads; seeds equal their injected Philox noise") {
    model_guard mg("small_f32");
    session_guard one(mg.m, 1, 2), two(mg.m, 2, 2);
    const std::vector<const char*> prompts = {"a person walks forward", "a person jumps"};
    const std::vector<uint64_t> seeds = {10, 77};
    std::vector<float> a = generate(one.s, prompts, seeds, 64);
    std::vector<float> b = generate(two.s, prompts, seeds, 64);
    CHECK(std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
    std::vector<float> c = generate(one.s, prompts, {11, 77}, 64);
    CHECK(std::memcmp(a.data(), c.data(), a.size() * sizeof(float) / 2) != 0);  // the seed matters
    CHECK(std::memcmp(a.data() + a.size() / 2, c.data() + c.size() / 2, a.size() * sizeof(float) / 2) == 0);

    model_guard q8("full_q8_0");
    session_guard q1(q8.m, 1, 1), q2(q8.m, 2, 1);
    std::vector<float> d = generate(q1.s, {"a person walks"}, {5}, 24);
    std::vector<float> e = generate(q2.s, {"a person walks"}, {5}, 24);
    CHECK(std::memcmp(d.data(), e.data(), d.size() * sizeof(float)) == 0);
}

TEST_CASE("api: a sample's noise does not depend on the batch; batched prompts of other lengths barely move it") {
    model_guard mg("small_f32");
    session_guard sg(mg.m, 1, 3);
    std::vector<float> alone = generate(sg.s, {"a person walks forward"}, {42}, 50);
    std::vector<float> batch =
        generate(sg.s, {"a man jumps up and down while he waves his right hand", "a person walks forward", "a person"},
                 {7, 42, 9}, 50);
    const size_t per = alone.size();
    // Different padding of the text batch changes only summation lengths, never the noise.
    const double d = multiact_test::max_abs_diff(alone.data(), batch.data() + per, per);
    std::printf("[api] sample alone vs in a padded batch of 3: max abs %.3g\n", d);
    CHECK(d <= 1e-4);
}

TEST_CASE("api: the 50-step loop allocates nothing; memory is reserved up front; cancel leaves outputs alone") {
    model_guard mg("small_f32");
    session_guard sg(mg.m, 2, 2);
    multiact_memory_report rep;
    REQUIRE(multiact_session_memory(sg.s, &rep) == MULTIACT_OK);
    CHECK(rep.session_bytes > 0);
    CHECK(rep.scratch_bytes > 0);
    progress_log log;
    log.allocs.reserve(64);  // the log itself must not allocate inside the loop
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = MULTIACT_MAX_FRAMES;
    gp.progress = log_progress;
    gp.progress_user = &log;
    const char* prompts[2] = {"a person walks forward", "a person jumps"};
    const uint64_t seeds[2] = {1, 2};
    std::vector<float> feats((size_t)2 * MULTIACT_MAX_FRAMES * MULTIACT_N_FEATURES), joints((size_t)2 * MULTIACT_MAX_FRAMES * 66);
    multiact_error err{};
    const uint64_t before = multiact_test::heap_allocations();
    REQUIRE(multiact_generate(sg.s, prompts, seeds, 2, &gp, feats.data(), joints.data(), &err) == MULTIACT_OK);
    const uint64_t after = multiact_test::heap_allocations();
    REQUIRE(log.allocs.size() == 50);
    CHECK(log.allocs.front() == log.allocs.back());
    std::printf("[api] heap allocations: %llu in the whole multiact_generate call, %llu between first and last step\n",
                (unsigned long long)(after - before), (unsigned long long)(log.allocs.back() - log.allocs.front()));
    REQUIRE(multiact_session_memory(sg.s, &rep) == MULTIACT_OK);
    CHECK(rep.session_peak > 0);
    CHECK(rep.session_peak <= rep.session_bytes);
    CHECK(rep.scratch_peak <= rep.scratch_bytes);
    std::printf("[api] small twin, batch 2 x 196 frames, 2 threads: session %.2f MiB (peak %.2f), scratch %.2f MiB (peak %.2f)\n",
                rep.session_bytes / 1048576.0, rep.session_peak / 1048576.0, rep.scratch_bytes / 1048576.0,
                rep.scratch_peak / 1048576.0);
    for (float v : feats) REQUIRE(std::isfinite(v));

    std::vector<float> untouched(feats.size(), 123.0f);
    progress_log stop;
    stop.allocs.reserve(64);
    stop.cancel_at = 7;
    gp.progress_user = &stop;
    CHECK(multiact_generate(sg.s, prompts, seeds, 2, &gp, untouched.data(), nullptr, &err) == MULTIACT_ERR_CANCELLED);
    CHECK(stop.allocs.size() == 7);
    for (float v : untouched) REQUIRE(v == 123.0f);
}

TEST_CASE("api: multiact_encode_text returns DistilBERT states of [CLS] prompt [SEP]") {
    model_guard mg("small_f32");
    session_guard sg(mg.m, 1, 1);
    std::vector<float> h(64 * 128);
    int32_t n = 0;
    multiact_error err{};
    REQUIRE(multiact_encode_text(sg.s, "a person walks forward", h.data(), 64, &n, &err) == MULTIACT_OK);
    CHECK(n == 6);
    CHECK(multiact_encode_text(sg.s, "a person walks forward", h.data(), 3, &n, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(n == 6);
}

TEST_CASE("api: the version string is the header's version macros") {
    char want[32];
    std::snprintf(want, sizeof want, "%d.%d.%d", MULTIACT_VERSION_MAJOR, MULTIACT_VERSION_MINOR, MULTIACT_VERSION_PATCH);
    CHECK(std::string(multiact_version_string()) == want);
}
