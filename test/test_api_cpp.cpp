// test_api_cpp.cpp — the C++ part of multiact.hpp as an application sees it
// (compiled without MULTIACT_INTERNAL): owners free and move, errors arrive as
// strings, and the wrappers give what the C calls give.
#include <doctest/doctest.h>

#include <cstring>
#include <string>
#include <type_traits>
#include <vector>

#include "multiact.hpp"
#include "test_util.h"

using multiact_test::fixture;

static_assert(!std::is_copy_constructible<multiact::model>::value, "owners are move-only");
static_assert(std::is_nothrow_move_constructible<multiact::session>::value, "owners move without throwing");

TEST_CASE("c++ api: load errors are strings naming the file; owners move and free") {
    multiact::model m;
    multiact::result r = m.load(fixture("mdm/no_such_file.mact").c_str());
    CHECK(!r);
    CHECK(r.status == MULTIACT_ERR_IO);
    CHECK(r.message.find("no_such_file.mact") != std::string::npos);
    CHECK(m.get() == nullptr);
    r = m.load(fixture("mdm/small_f32.mact").c_str());
    REQUIRE_MESSAGE(r.ok(), r.message);
    multiact::model moved = std::move(m);
    CHECK(m.get() == nullptr);
    CHECK(moved.get() != nullptr);
    multiact_model_info info{};
    CHECK(moved.info(&info).ok());
    CHECK(info.diffusion_steps == 50);
    multiact::session s;
    r = s.create(multiact::model{});  // no model: an error, no handle
    CHECK(r.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(!s);
}

TEST_CASE("c++ api: tokenize, find_word and generate match the C calls") {
    multiact::model m;
    REQUIRE(m.load(fixture("mdm/small_f32.mact").c_str()).ok());
    const char* prompt = "a person walks backward while waving his right hand";
    std::vector<int32_t> ids, widx;
    REQUIRE(m.tokenize(prompt, &ids, &widx).ok());
    int32_t c_ids[64], n = 0;
    multiact_error err{};
    REQUIRE(multiact_tokenize(m.get(), prompt, c_ids, nullptr, 64, &n, &err) == MULTIACT_OK);
    CHECK(ids == std::vector<int32_t>(c_ids, c_ids + n));
    CHECK(std::string(m.token_text(ids.front())) == "[CLS]");
    int32_t at = -2;
    REQUIRE(m.find_word(prompt, "waving", &at).ok());
    CHECK(at > 0);
    CHECK(widx[(size_t)at] == 5);  // a person walks backward while waving
    multiact::result r = m.find_word(prompt, "waving hand", &at);
    CHECK(r.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(r.message.find("more than one word") != std::string::npos);
    CHECK(m.tokenize("", &ids).status == MULTIACT_ERR_TEXT);

    multiact_session_params sp = multiact_session_default_params();
    sp.max_frames = 16;
    multiact::session s;
    REQUIRE(s.create(m, &sp).ok());
    multiact_generate_params gp = multiact_generate_default_params();
    gp.n_frames = 16;
    std::vector<float> joints, features;
    REQUIRE(s.generate(prompt, 3, &joints, &features, &gp).ok());
    REQUIRE(joints.size() == (size_t)16 * MULTIACT_N_JOINTS * 3);
    REQUIRE(features.size() == (size_t)16 * MULTIACT_N_FEATURES);
    std::vector<float> c_joints(joints.size());
    const uint64_t seed = 3;
    REQUIRE(multiact_generate(s.get(), &prompt, &seed, 1, &gp, nullptr, c_joints.data(), &err) == MULTIACT_OK);
    CHECK(joints == c_joints);
    gp.n_frames = 17;  // more than the session reserved
    r = s.generate(prompt, 3, &joints, nullptr, &gp);
    CHECK(r.status == MULTIACT_ERR_INVALID_ARG);
    CHECK(r.message.find("n_frames = 17") != std::string::npos);
    r = s.generate_batch({prompt, prompt}, {1}, nullptr, &joints);
    CHECK(r.status == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("c++ api: evaluator and paramgate owners report errors as strings") {
    multiact::evaluator ev;
    multiact::result r = ev.load(fixture("evaluator/missing.mact").c_str());
    CHECK(!r);
    CHECK(!r.message.empty());
    REQUIRE(ev.load(fixture("evaluator/eval_full.mact").c_str()).ok());
    CHECK(multiact_evaluator_embed_dim(ev.get()) > 0);
    multiact::model m;
    REQUIRE(m.load(fixture("mdm/small_f32.mact").c_str()).ok());
    multiact::paramgate g;
    r = g.load(fixture("mdm/no_such_gate.bin").c_str(), m);
    CHECK(r.status == MULTIACT_ERR_IO);
    CHECK(r.message.find("no_such_gate.bin") != std::string::npos);
}
