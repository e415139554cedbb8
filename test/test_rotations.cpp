// test_rotations.cpp — joint positions -> local rotations (model/rotations):
// hand-derived poses, FK of the IK on rigid motions, continuity, bad input,
// no heap, two threads.
#include <doctest/doctest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "model/motion.h"
#include "model/rotations.h"
#include "test_util.h"

namespace multiact_test {
uint64_t heap_allocations();  // test/alloc_hooks.cpp
}

namespace {

const int PAR[22] = {-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19};
const double PI = 3.141592653589793;

struct qd {
    double w, x, y, z;
};
qd axis_angle(double ax, double ay, double az, double deg) {
    const double n = std::sqrt(ax * ax + ay * ay + az * az), h = deg * PI / 360.0;
    return {std::cos(h), std::sin(h) * ax / n, std::sin(h) * ay / n, std::sin(h) * az / n};
}
qd mul(qd a, qd b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
// v' = q v q* written out as a rotation matrix.
void rot(qd q, const double v[3], double o[3]) {
    const double w = q.w, x = q.x, y = q.y, z = q.z;
    const double m[3][3] = {{1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)},
                            {2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)},
                            {2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)}};
    for (int i = 0; i < 3; i++) o[i] = m[i][0] * v[0] + m[i][1] * v[1] + m[i][2] * v[2];
}

// The test's own FK: positions of one frame from local rotations L and offsets (scaled).
void fk(const qd L[22], const double root[3], double scale, float* P) {
    qd G[22];
    double pos[22][3];
    for (int j = 0; j < 22; j++) {
        if (PAR[j] < 0) {
            G[j] = L[j];
            for (int k = 0; k < 3; k++) pos[j][k] = root[k];
        } else {
            G[j] = mul(G[PAR[j]], L[j]);
            const double o[3] = {multiact::standard_offsets[j][0] * scale, multiact::standard_offsets[j][1] * scale,
                                 multiact::standard_offsets[j][2] * scale};
            double r[3];
            rot(G[PAR[j]], o, r);
            for (int k = 0; k < 3; k++) pos[j][k] = pos[PAR[j]][k] + r[k];
        }
        for (int k = 0; k < 3; k++) P[j * 3 + k] = (float)pos[j][k];
    }
}

void identity(qd L[22]) {
    for (int j = 0; j < 22; j++) L[j] = {1, 0, 0, 0};
}

struct ik_out {
    std::vector<float> off, q, root;
    multiact_status st;
    std::string msg;
};
ik_out run_ik(const std::vector<float>& J, multiact_skeleton sk) {
    const int T = (int)(J.size() / 66);
    ik_out o;
    o.off.assign(66, 0);
    o.q.assign((size_t)T * 88, 0);
    o.root.assign((size_t)T * 3, 0);
    multiact_error e{};
    o.st = multiact_joints_to_rotations(J.data(), T, sk, o.off.data(), o.q.data(), o.root.data(), &e);
    o.msg = e.message;
    return o;
}

// |angle| of the rotation between two unit quaternions, degrees.
double qangle(const float* a, const float* b) {
    double d = 0;
    for (int k = 0; k < 4; k++) d += (double)a[k] * b[k];
    return 2 * std::acos(std::fmin(1.0, std::fabs(d))) * 180 / PI;
}

void check_quat(const float* got, qd want, double tol) {
    const double s = (got[0] * want.w + got[1] * want.x + got[2] * want.y + got[3] * want.z) < 0 ? -1 : 1;
    CHECK(std::fabs(got[0] - s * want.w) <= tol);
    CHECK(std::fabs(got[1] - s * want.x) <= tol);
    CHECK(std::fabs(got[2] - s * want.y) <= tol);
    CHECK(std::fabs(got[3] - s * want.z) <= tol);
}

}  // namespace

TEST_CASE("rotations: the rest pose gives identities; MOTION recovers the standard offsets") {
    qd L[22];
    identity(L);
    const double root[3] = {0.3, 0.93, -1.0};
    std::vector<float> J(66 * 3);
    for (int t = 0; t < 3; t++) fk(L, root, 1.0, J.data() + t * 66);
    const ik_out o = run_ik(J, MULTIACT_SKELETON_STANDARD);
    REQUIRE(o.st == MULTIACT_OK);
    for (int t = 0; t < 3; t++)
        for (int j = 0; j < 22; j++) check_quat(o.q.data() + (t * 22 + j) * 4, {1, 0, 0, 0}, 1e-6);
    for (int j = 0; j < 22; j++)
        for (int k = 0; k < 3; k++) CHECK(o.off[j * 3 + k] == multiact::standard_offsets[j][k]);
    CHECK(o.root[3] == doctest::Approx(0.3).epsilon(1e-6));
    CHECK(o.root[4] == doctest::Approx(0.93).epsilon(1e-6));
    // MOTION: the same bone lengths; the pelvis/spine3 children are expressed in
    // those joints' own frames (so the standard skeleton's 5-degree spine tilt
    // moves into the pelvis rotation), every other offset is the standard one.
    const ik_out m = run_ik(J, MULTIACT_SKELETON_MOTION);
    REQUIRE(m.st == MULTIACT_OK);
    for (int j = 1; j < 22; j++) {
        CAPTURE(j);
        const float* a = m.off.data() + j * 3;
        const float* b = multiact::standard_offsets[j];
        CHECK(std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) ==
              doctest::Approx(std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])).epsilon(1e-6));
        if (PAR[j] != 0 && PAR[j] != 9)
            for (int k = 0; k < 3; k++) CHECK(std::fabs(a[k] - b[k]) <= 1e-6);
    }
    for (int j : {1, 2, 3, 12, 13, 14}) CHECK(std::fabs(m.off[j * 3 + 2] - multiact::standard_offsets[j][2]) > 1e-4);
    check_quat(m.q.data() + 4 * 4, {1, 0, 0, 0}, 1e-6);  // left knee
}

TEST_CASE("rotations: hand-derived poses (yaw, knee flexion, arm forward, elbow bend)") {
    // Body turned 90 degrees to its left (about +Y), left knee flexed 90 degrees
    // (shin from -Y to -Z: about +X by +90), left upper arm from +X to +Z (about
    // +Y by -90, arm straight: no twist), right elbow bent 90 degrees forward
    // (forearm from -X to +Z in the shoulder's frame: about +Y by +90).
    qd L[22];
    identity(L);
    L[0] = axis_angle(0, 1, 0, 90);
    L[4] = axis_angle(1, 0, 0, 90);
    L[16] = axis_angle(0, 1, 0, -90);
    L[19] = axis_angle(0, 1, 0, 90);
    const double root[3] = {0, 0.9, 0};
    std::vector<float> J(66);
    fk(L, root, 1.0, J.data());
    // Hand check of the FK itself: the left ankle is 0.4 m behind the knee in the body
    // frame (-Z), which faces +X after the turn: world -X.
    CHECK(J[7 * 3 + 0] - J[4 * 3 + 0] == doctest::Approx(-0.4).epsilon(1e-6));
    CHECK(std::fabs(J[7 * 3 + 1] - J[4 * 3 + 1]) <= 1e-6);
    const ik_out o = run_ik(J, MULTIACT_SKELETON_STANDARD);
    REQUIRE(o.st == MULTIACT_OK);
    for (int j = 0; j < 22; j++) {
        CAPTURE(j);
        check_quat(o.q.data() + j * 4, L[j], 1e-5);
    }
}

TEST_CASE("rotations: FK of the IK reproduces rigid motions within 1e-4 m (MOTION lengths)") {
    // A rigid skeleton at 0.93 x the standard size, every joint turning smoothly.
    const int T = 80;
    std::vector<float> J((size_t)T * 66);
    for (int t = 0; t < T; t++) {
        qd L[22];
        for (int j = 0; j < 22; j++) {
            const double a = 0.7 * std::sin(0.05 * t * (1 + j % 5) + j), b = 0.5 * std::cos(0.07 * t + 2.0 * j);
            L[j] = mul(axis_angle(std::sin(j + 1.0), std::cos(3.0 * j), 0.5, a * 57.3), axis_angle(0.2, 1, -0.4, b * 40));
        }
        L[0] = mul(axis_angle(0, 1, 0, 4.5 * t), L[0]);  // a full turn and more
        const double root[3] = {0.01 * t, 0.9 + 0.05 * std::sin(0.3 * t), -0.02 * t};
        fk(L, root, 0.93, J.data() + (size_t)t * 66);
    }
    const ik_out o = run_ik(J, MULTIACT_SKELETON_MOTION);
    REQUIRE(o.st == MULTIACT_OK);
    for (int j = 1; j < 22; j++)
        if (PAR[j] != 0 && PAR[j] != 9)
            for (int k = 0; k < 3; k++) CHECK(std::fabs(o.off[j * 3 + k] - 0.93f * multiact::standard_offsets[j][k]) <= 1e-5);
    std::vector<float> P((size_t)T * 66);
    multiact_error e{};
    REQUIRE(multiact_rotations_to_joints(o.off.data(), o.q.data(), o.root.data(), T, P.data(), &e) == MULTIACT_OK);
    const double err = multiact_test::max_abs_diff(P.data(), J.data(), P.size());
    MESSAGE("FK(IK) max abs error: ", err, " m");
    CHECK(err <= 1e-4);
    // Same with the standard skeleton: every bone direction is reproduced.
    const ik_out s = run_ik(J, MULTIACT_SKELETON_STANDARD);
    REQUIRE(s.st == MULTIACT_OK);
    REQUIRE(multiact_rotations_to_joints(s.off.data(), s.q.data(), s.root.data(), T, P.data(), &e) == MULTIACT_OK);
    double worst = 0;
    for (int t = 0; t < T; t++)
        for (int j = 1; j < 22; j++) {
            double a[3], b[3], na = 0, nb = 0, d = 0;
            for (int k = 0; k < 3; k++) {
                a[k] = J[t * 66 + j * 3 + k] - J[t * 66 + PAR[j] * 3 + k];
                b[k] = P[t * 66 + j * 3 + k] - P[t * 66 + PAR[j] * 3 + k];
                na += a[k] * a[k];
                nb += b[k] * b[k];
                d += a[k] * b[k];
            }
            worst = std::fmax(worst, std::acos(std::fmin(1.0, d / std::sqrt(na * nb))) * 180 / PI);
        }
    MESSAGE("standard skeleton: worst bone direction error ", worst, " deg");
    CHECK(worst <= 0.01);
}

TEST_CASE("rotations: continuity (no sign flips, no twist flips on a straightening arm)") {
    // The left arm swings through straight while the whole body turns 720 degrees:
    // each frame's rotations must stay near the previous frame's.
    const int T = 200;
    std::vector<float> J((size_t)T * 66);
    for (int t = 0; t < T; t++) {
        qd L[22];
        identity(L);
        L[0] = axis_angle(0, 1, 0, 3.6 * t);
        L[16] = axis_angle(0, 0, 1, -80 + 0.5 * t);           // arm from down toward up
        L[18] = axis_angle(0, 1, 0, -30 * (1 - std::cos(0.05 * t)));  // elbow: straight, 60 forward, straight, ...
        L[4] = axis_angle(1, 0, 0, 30 + 30 * std::sin(0.1 * t));
        const double root[3] = {0, 0.9, 0};
        fk(L, root, 1.0, J.data() + (size_t)t * 66);
    }
    const ik_out o = run_ik(J, MULTIACT_SKELETON_MOTION);
    REQUIRE(o.st == MULTIACT_OK);
    int sign_flips = 0;
    double worst = 0;
    for (int t = 1; t < T; t++)
        for (int j = 0; j < 22; j++) {
            const float* a = o.q.data() + ((size_t)t * 22 + j) * 4;
            const float* b = a - 88;
            if (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] < 0) sign_flips++;
            worst = std::fmax(worst, qangle(a, b));
        }
    MESSAGE("sign flips ", sign_flips, ", largest step ", worst, " deg (inputs move <= 3.6 deg per frame)");
    CHECK(sign_flips == 0);
    CHECK(worst <= 25.0);  // a 20-degree twist step at most, plus the input's own motion
}

TEST_CASE("rotations: bad input gives INVALID_ARG with a message") {
    qd L[22];
    identity(L);
    const double root[3] = {0, 0.9, 0};
    std::vector<float> J(66 * 2);
    fk(L, root, 1.0, J.data());
    fk(L, root, 1.0, J.data() + 66);
    std::vector<float> off(66), q(2 * 88), r(6);
    multiact_error e{};
    CHECK(multiact_joints_to_rotations(nullptr, 2, MULTIACT_SKELETON_MOTION, off.data(), q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("null") != std::string::npos);
    CHECK(multiact_joints_to_rotations(J.data(), 0, MULTIACT_SKELETON_MOTION, off.data(), q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);
    // An out-of-range skeleton passed by value is checked from C (test/c_api.c):
    // in C++ the call itself would load an invalid enum value.
    CHECK(multiact_joints_to_rotations(J.data(), 2, MULTIACT_SKELETON_MOTION, J.data() + 66, q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);  // offsets inside joints
    std::vector<float> nan = J;
    nan[66 + 5 * 3 + 1] = std::nanf("");
    CHECK(multiact_joints_to_rotations(nan.data(), 2, MULTIACT_SKELETON_MOTION, off.data(), q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("frame 1, joint right_knee") != std::string::npos);
    std::vector<float> zero = J;
    for (int k = 0; k < 3; k++) zero[66 + 20 * 3 + k] = zero[66 + 18 * 3 + k];
    CHECK(multiact_joints_to_rotations(zero.data(), 2, MULTIACT_SKELETON_STANDARD, off.data(), q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("frame 1: left_wrist coincides with its parent left_elbow") != std::string::npos);
    std::vector<float> line = J;  // spine1 on the hip line: no pelvis frame
    for (int k = 0; k < 3; k++) line[3 * 3 + k] = line[k] + 0.5f * (line[1 * 3 + k] - line[2 * 3 + k]);
    CHECK(multiact_joints_to_rotations(line.data(), 2, MULTIACT_SKELETON_MOTION, off.data(), q.data(), r.data(), &e) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("pelvis frame is degenerate") != std::string::npos);
    std::vector<float> zq(q.size(), 0.0f), P(J.size());
    CHECK(multiact_rotations_to_joints(off.data(), zq.data(), r.data(), 2, P.data(), &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_rotations_to_joints(off.data(), q.data(), r.data(), 2, nullptr, &e) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("rotations: no heap allocation, and two threads agree with one") {
    const int T = 120;
    std::vector<float> J((size_t)T * 66);
    for (int t = 0; t < T; t++) {
        qd L[22];
        for (int j = 0; j < 22; j++) L[j] = axis_angle(1, std::sin(j + 0.0), 0.3, 20 * std::sin(0.1 * t + j));
        const double root[3] = {0, 0.9, 0.01 * t};
        fk(L, root, 1.0, J.data() + (size_t)t * 66);
    }
    std::vector<float> off(66), q((size_t)T * 88), r((size_t)T * 3);
    multiact_error e{};
    const uint64_t before = multiact_test::heap_allocations();
    REQUIRE(multiact_joints_to_rotations(J.data(), T, MULTIACT_SKELETON_MOTION, off.data(), q.data(), r.data(), &e) ==
            MULTIACT_OK);
    CHECK(multiact_test::heap_allocations() == before);
    std::vector<float> q1((size_t)T * 88), q2((size_t)T * 88), o1(66), o2(66), r1((size_t)T * 3), r2((size_t)T * 3);
    std::thread a([&] { multiact_joints_to_rotations(J.data(), T, MULTIACT_SKELETON_MOTION, o1.data(), q1.data(), r1.data(), nullptr); });
    std::thread b([&] { multiact_joints_to_rotations(J.data(), T, MULTIACT_SKELETON_MOTION, o2.data(), q2.data(), r2.data(), nullptr); });
    a.join();
    b.join();
    CHECK(q1 == q);
    CHECK(q2 == q);
}
