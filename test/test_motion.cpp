// test_motion.cpp — recover_from_ric against MDM's torch code (gen_motion.py)
// and hand-derived rotations; skeleton tables against the kinematic chain.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "model/motion.h"
#include "test_util.h"

TEST_CASE("motion: recover_from_ric matches MDM's torch code (f32, T = 1, 2, 120, 196)") {
    for (int T : {1, 2, 120, 196}) {
        CAPTURE(T);
        const auto feat = multiact_test::must_load_npy(multiact_test::fixture("motion/features_T" + std::to_string(T) + ".npy"));
        const auto ref = multiact_test::must_load_npy(multiact_test::fixture("motion/joints_T" + std::to_string(T) + ".npy"));
        REQUIRE(feat.shape == std::vector<int64_t>{T, 263});
        REQUIRE(ref.shape == std::vector<int64_t>{T, 22, 3});
        const auto f = feat.f32();
        const auto r = ref.f32();
        std::vector<float> j((size_t)T * 66, -999.0f);
        multiact_error err{};
        REQUIRE(multiact_features_to_joints(f.data(), T, j.data(), &err) == MULTIACT_OK);
        const double e = multiact_test::max_abs_diff(j.data(), r.data(), j.size());
        MESSAGE("T=", T, " max abs error vs torch: ", e, " (max |joint| ", multiact_test::max_abs(r.data(), r.size()), ")");
        CHECK(e <= 1e-5);
    }
}

TEST_CASE("motion: recover_from_ric hand-derived yaw and root integration") {
    // Frame 0: yaw 0, root at (0, h, 0), joints = ric + root xz.
    // Frame 1: accumulated half-angle pi/4 = yaw of 90 degrees, so
    // x' = cos(2a) x - sin(2a) z = -z and z' = sin(2a) x + cos(2a) z = x.
    const float PI = 3.14159265358979f;
    std::vector<float> f(2 * 263, 0.0f);
    f[0] = PI / 4;   // rot vel of frame 0 -> angle of frame 1
    f[1] = 0.10f;    // root velocity (x, z) of frame 0, facing frame
    f[2] = 0.20f;
    f[3] = 0.90f;
    f[263 + 3] = 0.80f;
    // joint 1 (left hip) ric = (1, 0.5, 0), joint 21 ric = (0, 1.2, 2)
    for (int t = 0; t < 2; t++) {
        f[t * 263 + 4 + 0] = 1.0f;
        f[t * 263 + 4 + 1] = 0.5f;
        f[t * 263 + 4 + 60 + 1] = 1.2f;
        f[t * 263 + 4 + 60 + 2] = 2.0f;
    }
    std::vector<float> j(2 * 66);
    REQUIRE(multiact_features_to_joints(f.data(), 2, j.data(), nullptr) == MULTIACT_OK);
    // frame 0
    CHECK(j[0] == 0.0f);
    CHECK(j[1] == doctest::Approx(0.90f));
    CHECK(j[2] == 0.0f);
    CHECK(j[3] == doctest::Approx(1.0f));
    CHECK(j[4] == doctest::Approx(0.5f));
    CHECK(j[5] == doctest::Approx(0.0f));
    CHECK(j[63 + 2] == doctest::Approx(2.0f));
    // frame 1: root = rotate(0.1, 0, 0.2) = (-0.2, 0, 0.1), height from frame 1
    const float* r = &j[66];
    CHECK(r[0] == doctest::Approx(-0.20f).epsilon(1e-6));
    CHECK(r[1] == doctest::Approx(0.80f));
    CHECK(r[2] == doctest::Approx(0.10f).epsilon(1e-6));
    // left hip: (1, .5, 0) -> (0, .5, 1) + root xz
    CHECK(r[3] == doctest::Approx(-0.20f).epsilon(1e-6));
    CHECK(r[4] == doctest::Approx(0.5f));
    CHECK(r[5] == doctest::Approx(1.10f).epsilon(1e-6));
    // right wrist: (0, 1.2, 2) -> (-2, 1.2, 0) + root xz
    CHECK(r[63] == doctest::Approx(-2.20f).epsilon(1e-6));
    CHECK(r[64] == doctest::Approx(1.2f));
    CHECK(r[65] == doctest::Approx(0.10f).epsilon(1e-5));
}

TEST_CASE("motion: multiact_features_to_joints rejects bad arguments with a message") {
    std::vector<float> f(3 * 263, 0.0f), j(3 * 66);
    multiact_error err{};
    CHECK(multiact_features_to_joints(nullptr, 3, j.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("features") != std::string::npos);
    CHECK(multiact_features_to_joints(f.data(), 3, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("joints") != std::string::npos);
    CHECK(multiact_features_to_joints(f.data(), 0, j.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("n_frames") != std::string::npos);
    CHECK(multiact_features_to_joints(f.data(), -5, j.data(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_features_to_joints(f.data(), 2, f.data() + 10, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("overlap") != std::string::npos);
}

TEST_CASE("motion: skeleton tables follow t2m_kinematic_chain") {
    // Every consecutive pair in a chain is (parent, child); every joint but the
    // pelvis appears as a child exactly once.
    int seen[multiact::N_JOINTS] = {};
    for (const auto& c : multiact::kinematic_chain) {
        for (int i = 1; i < c.n; i++) {
            CHECK(multiact::joint_parent[c.joints[i]] == c.joints[i - 1]);
            seen[c.joints[i]]++;
        }
    }
    CHECK(multiact::joint_parent[0] == -1);
    for (int j = 1; j < multiact::N_JOINTS; j++) CHECK(seen[j] == 1);
    CHECK(std::string(multiact::joint_names[15]) == "head");
    CHECK(std::string(multiact::joint_names[21]) == "right_wrist");
    CHECK(multiact::joint_side(20) == -1);
    CHECK(multiact::joint_side(21) == 1);
    CHECK(multiact::joint_side(12) == 0);
}
