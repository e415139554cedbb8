// test_timeline.cpp — STMC timelines (docs/timeline.md): parsing and its
// errors, the plan and the DiffCollage weights, the whole-timeline sample
// against the PyTorch reference (test/ref/gen_timeline.py, injected noise),
// single-interval == multiact_generate bit for bit, thread counts, allocation.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"
#include "timeline/timeline.h"

namespace multiact_test {
uint64_t heap_allocations();  // test/alloc_hooks.cpp
}

using multiact_test::fixture;
using multiact_test::must_load_npy;

namespace {

struct tl_guard {
    multiact_timeline* t = nullptr;
    explicit tl_guard(multiact_timeline* p) : t(p) {}
    ~tl_guard() { multiact_timeline_free(t); }
};

struct twin {
    multiact_model* m = nullptr;
    multiact_session* s = nullptr;
    explicit twin(int threads) {
        multiact_error err{};
        m = multiact_model_load(fixture("timeline/small_f32.mact").c_str(), nullptr, &err);
        REQUIRE_MESSAGE(m != nullptr, err.message);
        multiact_session_params p = multiact_session_default_params();
        p.n_threads = threads;
        s = multiact_session_create(m, &p, &err);
        REQUIRE_MESSAGE(s != nullptr, err.message);
    }
    ~twin() {
        multiact_session_free(s);
        multiact_model_free(m);
    }
};

std::string slurp(const std::string& path) {
    std::ifstream f(path);
    REQUIRE_MESSAGE(f.good(), "missing fixture " << path);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
}

// Parses text; returns the status and the message.
multiact_status parse(const char* text, std::string* msg) {
    multiact_error err{};
    multiact_timeline* t = multiact_timeline_parse(text, &err);
    multiact_timeline_free(t);
    *msg = err.message;
    return t ? MULTIACT_OK : err.status;
}

multiact_timeline_plan_info plan_info(const multiact_timeline* t, const multiact_timeline_params* p = nullptr) {
    multiact_error err{};
    multiact_timeline_plan* pl = multiact_timeline_plan_create(t, p, &err);
    REQUIRE_MESSAGE(pl != nullptr, err.message);
    multiact_timeline_plan_info info{};
    REQUIRE(multiact_timeline_plan_get_info(pl, &info) == MULTIACT_OK);
    multiact_timeline_plan_free(pl);
    return info;
}

std::vector<float> run(multiact_session* s, const multiact_timeline* t, uint64_t seed, const multiact_timeline_params* p,
                       int32_t n_frames) {
    std::vector<float> f((size_t)n_frames * MULTIACT_N_FEATURES);
    multiact_error err{};
    REQUIRE_MESSAGE(multiact_generate_timeline(s, t, seed, p, f.data(), nullptr, &err) == MULTIACT_OK, err.message);
    return f;
}

}  // namespace

TEST_CASE("timeline: STMC lines, aliases, the CLI form and guessed parts") {
    multiact_error err{};
    tl_guard g(multiact_timeline_parse("pick something with the right hand # 0.0 # 8.64 # legs # right arm # spine\n"
                                       "\n"
                                       "walk backwards # 8.64 # 14.76 # right leg\n"
                                       "wave with the left hand # 0.47 # 4.91 # left hand\n"
                                       "look around # 9 # 12 # neck # torso\n",
                                       &err));
    REQUIRE_MESSAGE(g.t != nullptr, err.message);
    REQUIRE(multiact_timeline_count(g.t) == 4);
    multiact_timeline_interval v;
    REQUIRE(multiact_timeline_get_interval(g.t, 0, &v, &err) == MULTIACT_OK);
    CHECK(std::string(v.text) == "pick something with the right hand");
    // int(20 * 8.64) = 172 (truncation, as STMC's read_timelines)
    CHECK(v.start == 0);
    CHECK(v.end == 172);
    CHECK(v.parts == (MULTIACT_BODY_LEGS | MULTIACT_BODY_RIGHT_ARM | MULTIACT_BODY_SPINE));
    REQUIRE(multiact_timeline_get_interval(g.t, 1, &v, &err) == MULTIACT_OK);
    CHECK(v.end == 295);  // 20 * 14.76 = 295.2
    CHECK(v.parts == MULTIACT_BODY_LEGS);
    REQUIRE(multiact_timeline_get_interval(g.t, 2, &v, &err) == MULTIACT_OK);
    CHECK(v.start == 9);  // 20 * 0.47 = 9.4
    CHECK(v.parts == MULTIACT_BODY_LEFT_ARM);
    REQUIRE(multiact_timeline_get_interval(g.t, 3, &v, &err) == MULTIACT_OK);
    CHECK(v.parts == (MULTIACT_BODY_HEAD | MULTIACT_BODY_SPINE));
    CHECK(multiact_timeline_get_interval(g.t, 4, &v, &err) == MULTIACT_ERR_INVALID_ARG);

    tl_guard c(multiact_timeline_create(&err));
    REQUIRE(c.t != nullptr);
    REQUIRE(multiact_timeline_add_spec(c.t, "0:4 a person walks forward", &err) == MULTIACT_OK);
    REQUIRE(multiact_timeline_add_spec(c.t, "3:8 a person waves his right hand", &err) == MULTIACT_OK);
    REQUIRE(multiact_timeline_add_spec(c.t, "4:6.5 a person raises both arms # left arm # right arm", &err) ==
            MULTIACT_ERR_INVALID_ARG);  // right arm is waving 3-8
    CHECK(std::string(err.message).find("right arm") != std::string::npos);
    REQUIRE(multiact_timeline_add_spec(c.t, "4:8 a person nods his head", &err) == MULTIACT_OK);
    CHECK(multiact_timeline_count(c.t) == 3);
    REQUIRE(multiact_timeline_get_interval(c.t, 0, &v, &err) == MULTIACT_OK);
    CHECK(v.parts == MULTIACT_BODY_LEGS);
    REQUIRE(multiact_timeline_get_interval(c.t, 1, &v, &err) == MULTIACT_OK);
    CHECK(v.parts == MULTIACT_BODY_RIGHT_ARM);
    CHECK(v.start == 60);
    CHECK(v.end == 160);
    REQUIRE(multiact_timeline_get_interval(c.t, 2, &v, &err) == MULTIACT_OK);
    CHECK(v.parts == MULTIACT_BODY_HEAD);
    CHECK(std::string(multiact_body_part_name(2)) == "legs");
    CHECK(multiact_body_part_name(5) == nullptr);
}

TEST_CASE("timeline: bad input gives a status and a message naming the problem") {
    std::string m;
    CHECK(parse("walk # 0 # 4 # legs\nwave # 3 # 6 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("both drive the legs from 3.00 s to 4.00 s") != std::string::npos);
    CHECK(m.find("line 2") != std::string::npos);
    CHECK(parse("walk # 2 # 2 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("empty") != std::string::npos);
    CHECK(parse("walk # 1.00 # 1.04 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);  // frames 20 and 20
    CHECK(m.find("frames 20 to 20") != std::string::npos);
    CHECK(parse("walk # 0 # 4 # tail\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("unknown body part 'tail'") != std::string::npos);
    CHECK(parse("walk # 0 # 4\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("expected 'text # start # end # body part") != std::string::npos);
    CHECK(parse("walk # zero # 4 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("not numbers") != std::string::npos);
    CHECK(parse(" # 0 # 4 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("text is empty") != std::string::npos);
    CHECK(parse("walk # -1 # 4 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(m.find("negative") != std::string::npos);
    CHECK(parse("walk # 0 # 700 # legs\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(parse("\n\n", &m) == MULTIACT_ERR_INVALID_ARG);
    CHECK(parse(nullptr, &m) == MULTIACT_ERR_INVALID_ARG);

    multiact_error err{};
    // A gap and an interval too long for one crop are errors of the plan.
    tl_guard gap(multiact_timeline_parse("walk # 0 # 4 # legs\njump # 5 # 8 # legs\n", &err));
    REQUIRE(gap.t != nullptr);
    CHECK(multiact_timeline_plan_create(gap.t, nullptr, &err) == nullptr);
    CHECK(err.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("no interval covers 4.00 s to 5.00 s") != std::string::npos);
    tl_guard lng(multiact_timeline_parse("walk # 0 # 4 # legs\nrun # 4 # 14 # legs\n", &err));
    REQUIRE(lng.t != nullptr);
    CHECK(multiact_timeline_plan_create(lng.t, nullptr, &err) == nullptr);
    CHECK(std::string(err.message).find("crop of 205 frames") != std::string::npos);  // [75, 280)
    // The same 10 s at the end of the timeline but alone: 200 frames.
    tl_guard one(multiact_timeline_parse("run # 0 # 10 # legs\n", &err));
    CHECK(multiact_timeline_plan_create(one.t, nullptr, &err) == nullptr);
    multiact_timeline_params p = multiact_timeline_default_params();
    p.mode = (multiact_timeline_mode)7;
    CHECK(multiact_timeline_plan_create(gap.t, &p, &err) == nullptr);
    CHECK(std::string(err.message).find("mode 7") != std::string::npos);
    p = multiact_timeline_default_params();
    p.overlap_s = -1;
    CHECK(multiact_timeline_plan_create(gap.t, &p, &err) == nullptr);
    tl_guard e(multiact_timeline_create(&err));
    CHECK(multiact_timeline_plan_create(e.t, nullptr, &err) == nullptr);
    CHECK(multiact_timeline_add(e.t, "walk", 0, 1, 64, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_timeline_add(e.t, "walk", NAN, 1, 0, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_timeline_add_spec(e.t, "walk forward", &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_timeline_add_spec(e.t, "0:x walk", &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_timeline_count(e.t) == 0);
    CHECK(multiact_generate_timeline(nullptr, e.t, 1, nullptr, nullptr, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("timeline: plan of STMC's MTT example (cut, SINC, overlap, transitions, baselines)") {
    multiact_error err{};
    // mtt/MTT/0000.txt of nv-tlabs/stmc
    tl_guard g(multiact_timeline_parse("pick something with the right hand # 0.0 # 8.64 # legs # right arm # spine\n"
                                       "walk backwards # 8.64 # 14.76 # legs\n"
                                       "wave with the left hand # 0.47 # 4.91 # left arm\n",
                                       &err));
    REQUIRE(g.t != nullptr);
    multiact_timeline_plan* pl = multiact_timeline_plan_create(g.t, nullptr, &err);
    REQUIRE_MESSAGE(pl != nullptr, err.message);
    multiact_timeline_plan_info info{};
    REQUIRE(multiact_timeline_plan_get_info(pl, &info) == MULTIACT_OK);
    // Frames 0, 9, 98, 172, 295: transitions at 9 (left arm), 98 (left arm), 172 (every part).
    CHECK(info.n_frames == 295);
    CHECK(info.n_transitions == 3);
    CHECK(info.n_crops == 6);
    int32_t s, n, i;
    const int32_t want[6][3] = {{0, 177, 0}, {167, 128, 1}, {4, 99, 2}, {4, 10, -1}, {93, 10, -1}, {167, 10, -1}};
    for (int k = 0; k < 6; k++) {
        REQUIRE(multiact_timeline_plan_get_crop(pl, k, &s, &n, &i, &err) == MULTIACT_OK);
        CHECK(s == want[k][0]);
        CHECK(n == want[k][1]);
        CHECK(i == want[k][2]);
    }
    CHECK(info.window == 177);
    CHECK(info.buffer_frames == 167 + 177);
    {
        multiact_timeline_params ex = multiact_timeline_default_params();
        ex.window = -1;  // each crop on its own frames: no tail
        const multiact_timeline_plan_info ei = plan_info(g.t, &ex);
        CHECK(ei.window == 177);
        CHECK(ei.buffer_frames == 295);
        ex.window = -2;
        CHECK(multiact_timeline_plan_create(g.t, &ex, &err) == nullptr);
    }
    std::vector<int32_t> own((size_t)info.n_frames * MULTIACT_BODY_PARTS);
    REQUIRE(multiact_timeline_plan_owners(pl, own.data(), &err) == MULTIACT_OK);
    auto at = [&](int f, int p) { return own[(size_t)f * MULTIACT_BODY_PARTS + p]; };
    CHECK(at(0, 0) == 0);    // left arm: the base (with legs) before the wave
    CHECK(at(9, 0) == 2);    // the wave from frame 9
    CHECK(at(97, 0) == 2);
    CHECK(at(98, 0) == 0);
    CHECK(at(50, 3) == 0);   // head: nobody names it, the base has it
    CHECK(at(172, 2) == 1);  // legs: walk backwards
    CHECK(at(294, 0) == 1);  // the only interval there has the whole body
    multiact_timeline_plan_free(pl);

    // STMC's baselines (mtt/create_baselines.py and mtt/baselines/*/0000.txt).
    multiact_timeline_params p = multiact_timeline_default_params();
    p.mode = MULTIACT_TIMELINE_ONETEXT;
    pl = multiact_timeline_plan_create(g.t, &p, &err);
    REQUIRE(pl != nullptr);
    REQUIRE(multiact_timeline_plan_get_info(pl, &info) == MULTIACT_OK);
    CHECK(info.n_frames == 196);
    CHECK(info.n_crops == 1);
    multiact_timeline_interval v;
    REQUIRE(multiact_timeline_plan_get_interval(pl, 0, &v, &err) == MULTIACT_OK);
    CHECK(std::string(v.text) ==
          "pick something with the right hand and then walk backwards while wave with the left hand");
    multiact_timeline_plan_free(pl);
    p.mode = MULTIACT_TIMELINE_SINGLETRACK;
    pl = multiact_timeline_plan_create(g.t, &p, &err);
    REQUIRE(pl != nullptr);
    REQUIRE(multiact_timeline_plan_get_info(pl, &info) == MULTIACT_OK);
    CHECK(info.n_intervals == 4);
    CHECK(info.n_transitions == 3);
    REQUIRE(multiact_timeline_plan_get_interval(pl, 1, &v, &err) == MULTIACT_OK);
    CHECK(std::string(v.text) == "pick something with the right hand while wave with the left hand");
    CHECK(v.start == 9);
    CHECK(v.end == 98);
    CHECK(v.parts == (MULTIACT_BODY_LEFT_ARM | MULTIACT_BODY_LEGS | MULTIACT_BODY_RIGHT_ARM | MULTIACT_BODY_SPINE));
    multiact_timeline_plan_free(pl);
}

TEST_CASE("timeline: feature map and DiffCollage weights (every frame and feature sums to one crop)") {
    const uint8_t* part = multiact::tl_feature_parts();
    int count[5] = {0, 0, 0, 0, 0};
    for (int j = 0; j < MULTIACT_N_FEATURES; j++) count[part[j]]++;
    // Joints per part (left arm 4, right arm 4, legs 9 incl. the pelvis, head 2, spine 3):
    // ric 3 + rot 6 per non-pelvis joint, velocity 3 per joint, legs also root 4 + contacts 4.
    CHECK(count[multiact::TL_LEFT_ARM] == 4 * 12);
    CHECK(count[multiact::TL_RIGHT_ARM] == 4 * 12);
    CHECK(count[multiact::TL_LEGS] == 8 * 9 + 9 * 3 + 8);
    CHECK(count[multiact::TL_HEAD] == 2 * 12);
    CHECK(count[multiact::TL_SPINE] == 3 * 12);
    CHECK(part[259] == multiact::TL_LEGS);
    CHECK(part[4 + 3 * 20] == multiact::TL_RIGHT_ARM);   // ric of joint 21 (right wrist)
    CHECK(part[67 + 6 * 14] == multiact::TL_HEAD);       // rot of joint 15 (head)
    CHECK(part[193 + 3 * 9] == multiact::TL_SPINE);      // velocity of joint 9 (spine3)

    multiact_error err{};
    const char* cases[] = {
        "a # 0 # 4 # legs\nb # 4 # 8 # legs\nc # 2 # 6 # left arm\nd # 1 # 1.2 # head\n",
        "a # 0 # 0.3 # legs\nb # 0.3 # 0.6 # legs\nc # 0.6 # 3 # legs # left arm\n",  // transitions closer than the overlap
        "a # 0 # 3 # left arm\nb # 1 # 2 # right arm\n",                                 // no legs: SINC ties
    };
    for (const char* text : cases) {
        multiact::tl_timeline tl;
        REQUIRE_MESSAGE(multiact::tl_parse_lines(&tl, text, &err) == MULTIACT_OK, err.message);
      for (int32_t window : {0, -1}) {
        multiact::tl_plan plan;
        REQUIRE_MESSAGE(multiact::tl_make_plan(tl, multiact::TL_STMC, 10, window, 196, &plan, &err) == MULTIACT_OK, err.message);
        const size_t F = MULTIACT_N_FEATURES;
        // Text crops predict 1 + 1/8 (exact in float), transitions 1/8: the stitch is their sum minus the transitions.
        std::vector<float> pred((size_t)plan.batch_rows * F), x0((size_t)plan.buffer_frames * F, -7.0f);
        for (size_t c = 0; c < plan.crops.size(); c++)
            for (size_t i = 0; i < (size_t)plan.win[c] * F; i++)
                pred[(size_t)plan.off[c] * F + i] = plan.crops[c].text >= 0 ? 1.125f : 0.125f;
        multiact::tl_stitch(plan, pred.data(), x0.data());
        double worst = 0, tail = 0;
        for (int32_t f = 0; f < plan.n_frames; f++)
            for (int j = 0; j < MULTIACT_N_FEATURES; j++) {
                // n text crops and n - 1 transitions cover it: n * 1.125 - (n - 1) * 0.125 = 1 + n / 8
                const float v = x0[(size_t)f * MULTIACT_N_FEATURES + j];
                const double n = (v - 1.0) * 8.0;
                worst = std::fmax(worst, std::fabs(n - std::round(n)));
                REQUIRE(n >= 1.0 - 1e-6);
            }
        for (int32_t f = plan.n_frames; f < plan.buffer_frames; f++)
            for (int j = 0; j < MULTIACT_N_FEATURES; j++) tail = std::fmax(tail, std::fabs(x0[(size_t)f * MULTIACT_N_FEATURES + j]));
        CHECK(worst == 0.0);
        CHECK(tail == 0.0);
        // With equal predictions everywhere (1 for every crop, transitions too) DiffCollage gives exactly 1.
        for (float& v : pred) v = 1.0f;
        multiact::tl_stitch(plan, pred.data(), x0.data());
        for (int32_t f = 0; f < plan.n_frames; f++)
            for (int j = 0; j < MULTIACT_N_FEATURES; j++) REQUIRE(x0[(size_t)f * MULTIACT_N_FEATURES + j] == 1.0f);
      }
    }
}

TEST_CASE("timeline: whole-timeline sample matches the PyTorch reference (injected noise)") {
    twin tw(2);
    for (const char* name : {"two", "long", "long_exact"}) {
        const std::string base = fixture(std::string("timeline/") + name);
        const bool exact = std::string(name) == "long_exact";
        multiact_error err{};
        tl_guard g(multiact_timeline_parse(slurp(base + ".txt").c_str(), &err));
        REQUIRE_MESSAGE(g.t != nullptr, err.message);
        const std::vector<int64_t> shape = must_load_npy(base + "_shape.npy").i64();
        const std::vector<int64_t> plan = must_load_npy(base + "_plan.npy").i64();
        multiact_timeline_params p = multiact_timeline_default_params();
        p.window = exact ? -1 : 0;
        const multiact_timeline_plan_info info = plan_info(g.t, &p);
        REQUIRE(info.n_frames == shape[0]);
        REQUIRE(info.window == shape[1]);
        REQUIRE(info.buffer_frames == shape[2]);
        REQUIRE((size_t)info.n_crops * 3 == plan.size());
        multiact_timeline_plan* pl = multiact_timeline_plan_create(g.t, &p, &err);
        for (int k = 0; k < info.n_crops; k++) {
            int32_t s, n, i;
            REQUIRE(multiact_timeline_plan_get_crop(pl, k, &s, &n, &i, &err) == MULTIACT_OK);
            CHECK(s == plan[3 * k]);
            CHECK(n == plan[3 * k + 1]);
            CHECK(i == plan[3 * k + 2]);
        }
        multiact_timeline_plan_free(pl);
        const std::vector<float> noise = must_load_npy(base + "_noise.npy").f32();
        const std::vector<float> ref = must_load_npy(base + "_features.npy").f32();
        REQUIRE(noise.size() == (size_t)51 * info.buffer_frames * MULTIACT_N_FEATURES);
        p.noise = noise.data();
        const std::vector<float> got = run(tw.s, g.t, 0, &p, info.n_frames);
        REQUIRE(got.size() == ref.size());
        const double e = multiact_test::max_abs_diff(got.data(), ref.data(), ref.size());
        std::printf("[timeline] %s: %d frames, %d crops of %d frames: features max abs vs PyTorch %.3g (max |ref| %.3g)\n", name,
                    (int)info.n_frames, (int)info.n_crops, (int)info.window, e, multiact_test::max_abs(ref.data(), ref.size()));
        CHECK(e <= 1e-4);
    }
}

TEST_CASE("timeline: one interval is multiact_generate bit for bit; 1 and 2 threads agree") {
    const char* prompt = "a person walks forward";
    std::vector<float> plain[2], onetext[2], single[2], longer[2], exact[2];
    for (int th = 0; th < 2; th++) {
        twin tw(th + 1);
        multiact_error err{};
        multiact_generate_params gp = multiact_generate_default_params();
        gp.n_frames = 70;
        std::vector<float> f((size_t)70 * MULTIACT_N_FEATURES), j((size_t)70 * 66), jt((size_t)70 * 66);
        const uint64_t seed = 31;
        REQUIRE(multiact_generate(tw.s, &prompt, &seed, 1, &gp, f.data(), j.data(), &err) == MULTIACT_OK);
        plain[th] = f;
        tl_guard g(multiact_timeline_create(&err));
        REQUIRE(multiact_timeline_add(g.t, prompt, 0.0, 3.5, MULTIACT_BODY_LEGS, &err) == MULTIACT_OK);
        std::vector<float> ft((size_t)70 * MULTIACT_N_FEATURES);
        REQUIRE(multiact_generate_timeline(tw.s, g.t, seed, nullptr, ft.data(), jt.data(), &err) == MULTIACT_OK);
        single[th] = ft;
        CHECK(std::memcmp(jt.data(), j.data(), j.size() * sizeof(float)) == 0);
        multiact_timeline_params p = multiact_timeline_default_params();
        p.mode = MULTIACT_TIMELINE_ONETEXT;
        onetext[th] = run(tw.s, g.t, seed, &p, 70);
        tl_guard l(multiact_timeline_parse(slurp(fixture("timeline/long.txt")).c_str(), &err));
        REQUIRE(l.t != nullptr);
        longer[th] = run(tw.s, l.t, 5, nullptr, 210);
        multiact_timeline_params ex = multiact_timeline_default_params();
        ex.window = -1;
        exact[th] = run(tw.s, l.t, 5, &ex, 210);
    }
    CHECK(std::memcmp(single[0].data(), plain[0].data(), plain[0].size() * sizeof(float)) == 0);
    CHECK(std::memcmp(onetext[0].data(), plain[0].data(), plain[0].size() * sizeof(float)) == 0);
    CHECK(std::memcmp(single[1].data(), plain[1].data(), plain[1].size() * sizeof(float)) == 0);
    CHECK(std::memcmp(longer[0].data(), longer[1].data(), longer[0].size() * sizeof(float)) == 0);
    CHECK(std::memcmp(exact[0].data(), exact[1].data(), exact[0].size() * sizeof(float)) == 0);
    CHECK(std::memcmp(plain[0].data(), plain[1].data(), plain[0].size() * sizeof(float)) == 0);
}

namespace {
struct alloc_log {
    std::vector<uint64_t> allocs;
    int cancel_at = -1;
};
int log_step(int32_t step, int32_t, void* u) {
    alloc_log& l = *static_cast<alloc_log*>(u);
    l.allocs.push_back(multiact_test::heap_allocations());
    return step == l.cancel_at ? 1 : 0;
}
}  // namespace

TEST_CASE("timeline: the 50-step loop allocates nothing; cancelling stops it") {
    twin tw(2);
    multiact_error err{};
    tl_guard l(multiact_timeline_parse(slurp(fixture("timeline/long.txt")).c_str(), &err));
    REQUIRE(l.t != nullptr);
    alloc_log log;
    log.allocs.reserve(64);
    multiact_timeline_params p = multiact_timeline_default_params();
    p.progress = log_step;
    p.progress_user = &log;
    std::vector<float> f((size_t)210 * MULTIACT_N_FEATURES), j((size_t)210 * 66);
    REQUIRE(multiact_generate_timeline(tw.s, l.t, 3, &p, f.data(), j.data(), &err) == MULTIACT_OK);
    REQUIRE(log.allocs.size() == 50);
    CHECK(log.allocs.front() == log.allocs.back());
    std::printf("[timeline] heap allocations between the first and the last step: %llu\n",
                (unsigned long long)(log.allocs.back() - log.allocs.front()));
    for (float v : f) REQUIRE(std::isfinite(v));
    alloc_log stop;
    stop.allocs.reserve(64);
    stop.cancel_at = 4;
    p.progress_user = &stop;
    std::vector<float> g(f.size(), 9.0f);
    CHECK(multiact_generate_timeline(tw.s, l.t, 3, &p, g.data(), nullptr, &err) == MULTIACT_ERR_CANCELLED);
    CHECK(stop.allocs.size() == 4);
    CHECK(g[0] == 9.0f);
}
