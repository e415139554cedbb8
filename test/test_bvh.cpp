// test_bvh.cpp — the BVH writer (io/bvh_write): Euler angles of known
// rotations, the file's structure, and the file read back by the test's own
// parser + Euler FK against the positions; atomic writes and bad input.
#include <doctest/doctest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>
#include <unistd.h>

#include "io/bvh_write.h"
#include "model/motion.h"
#include "model/rotations.h"
#include "test_util.h"

namespace {

const double PI = 3.141592653589793;

void axis_quat(int axis, double deg, double q[4]) {
    const double h = deg * PI / 360.0;
    q[0] = std::cos(h);
    q[1] = q[2] = q[3] = 0;
    q[1 + axis] = std::sin(h);
}

// 3x3 rotation about axis (0 x, 1 y, 2 z) by deg.
void axis_mat(int axis, double deg, double m[3][3]) {
    const double c = std::cos(deg * PI / 180), s = std::sin(deg * PI / 180);
    const int a = (axis + 1) % 3, b = (axis + 2) % 3;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) m[i][j] = i == j ? 1 : 0;
    m[a][a] = c;
    m[a][b] = -s;
    m[b][a] = s;
    m[b][b] = c;
}
void matmul(const double a[3][3], const double b[3][3], double o[3][3]) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) o[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
}

// A walking-like rigid motion with noise-free bones, from the library's FK.
std::vector<float> test_motion(int T) {
    std::vector<float> q((size_t)T * 88), root((size_t)T * 3), off(66), J((size_t)T * 66);
    for (int j = 0; j < 22; j++)
        for (int k = 0; k < 3; k++) off[j * 3 + k] = multiact::standard_offsets[j][k];
    for (int t = 0; t < T; t++) {
        for (int j = 0; j < 22; j++) {
            double a[4], b[4], c[4];
            axis_quat(0, 35 * std::sin(0.3 * t + j), a);
            axis_quat(j % 3, 25 * std::cos(0.2 * t + 2 * j), b);
            multiact::quat_mul(a, b, c);
            for (int k = 0; k < 4; k++) q[((size_t)t * 22 + j) * 4 + k] = (float)c[k];
        }
        double y[4], p[4], c[4];
        axis_quat(1, 6.0 * t, y);  // turning: yaw passes +-180
        for (int k = 0; k < 4; k++) p[k] = q[(size_t)t * 88 + k];
        multiact::quat_mul(y, p, c);
        for (int k = 0; k < 4; k++) q[(size_t)t * 88 + k] = (float)c[k];
        root[t * 3] = 0.02f * t;
        root[t * 3 + 1] = 0.9f;
        root[t * 3 + 2] = 0.5f;
    }
    multiact::rotations_to_joints(off.data(), q.data(), root.data(), T, J.data());
    return J;
}

struct parsed_bvh {
    std::vector<std::string> names;   // in channel order
    std::vector<int> parent;          // index into names
    std::vector<int> n_channels;
    std::vector<std::array<double, 3>> offset;
    int frames = 0;
    double frame_time = 0;
    std::vector<std::vector<double>> data;
};

// Just enough of BVH for our files: ROOT/JOINT/End Site, OFFSET, CHANNELS.
parsed_bvh parse(const std::string& text) {
    parsed_bvh b;
    std::istringstream in(text);
    std::string tok;
    std::vector<int> stack;
    int pending = -1;
    bool end_site = false;
    while (in >> tok) {
        if (tok == "ROOT" || tok == "JOINT") {
            std::string name;
            in >> name;
            b.names.push_back(name);
            b.parent.push_back(stack.empty() ? -1 : stack.back());
            b.offset.push_back({0, 0, 0});
            b.n_channels.push_back(0);
            pending = (int)b.names.size() - 1;
        } else if (tok == "End") {
            in >> tok;  // Site
            end_site = true;
        } else if (tok == "{") {
            stack.push_back(end_site ? -2 : pending);
        } else if (tok == "}") {
            stack.pop_back();
            end_site = false;
        } else if (tok == "OFFSET") {
            double x, y, z;
            in >> x >> y >> z;
            if (!stack.empty() && stack.back() >= 0) b.offset[(size_t)stack.back()] = {x, y, z};
        } else if (tok == "CHANNELS") {
            int n;
            in >> n;
            b.n_channels[(size_t)stack.back()] = n;
            for (int i = 0; i < n; i++) in >> tok;
        } else if (tok == "Frames:") {
            in >> b.frames;
        } else if (tok == "Time:") {
            in >> b.frame_time;
            for (int f = 0; f < b.frames; f++) {
                std::vector<double> row;
                for (size_t j = 0; j < b.names.size(); j++)
                    for (int c = 0; c < b.n_channels[j]; c++) {
                        double v;
                        in >> v;
                        row.push_back(v);
                    }
                b.data.push_back(row);
            }
        }
    }
    return b;
}

// World positions of frame f: R = Rz Rx Ry per joint, channel order of the file.
std::vector<std::array<double, 3>> bvh_fk(const parsed_bvh& b, int f, double scale) {
    const size_t n = b.names.size();
    std::vector<std::array<double, 3>> pos(n);
    std::vector<std::array<std::array<double, 3>, 3>> G(n);
    size_t c = 0;
    const std::vector<double>& row = b.data[(size_t)f];
    for (size_t j = 0; j < n; j++) {
        double loc[3] = {b.offset[j][0], b.offset[j][1], b.offset[j][2]};
        if (b.n_channels[j] == 6) {
            for (int k = 0; k < 3; k++) loc[k] = row[c + k];
            c += 3;
        }
        double z[3][3], x[3][3], y[3][3], zx[3][3], R[3][3];
        axis_mat(2, row[c], z);
        axis_mat(0, row[c + 1], x);
        axis_mat(1, row[c + 2], y);
        c += 3;
        matmul(z, x, zx);
        matmul(zx, y, R);
        const int p = b.parent[j];
        double g[3][3];
        if (p < 0) {
            std::memcpy(g, R, sizeof g);
            for (int k = 0; k < 3; k++) pos[j][k] = loc[k] * scale;
        } else {
            double gp[3][3];
            for (int i = 0; i < 3; i++)
                for (int k = 0; k < 3; k++) gp[i][k] = G[(size_t)p][i][k];
            matmul(gp, R, g);
            for (int i = 0; i < 3; i++)
                pos[j][i] = pos[(size_t)p][i] + scale * (gp[i][0] * loc[0] + gp[i][1] * loc[1] + gp[i][2] * loc[2]);
        }
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++) G[j][i][k] = g[i][k];
    }
    return pos;
}

}  // namespace

TEST_CASE("bvh: Euler ZXY of known rotations, and unwrapping past 180 degrees") {
    double qz[4], qx[4], qy[4], t[4], q[4], e[3];
    axis_quat(2, 30, qz);
    axis_quat(0, 20, qx);
    axis_quat(1, 10, qy);
    multiact::quat_mul(qz, qx, t);
    multiact::quat_mul(t, qy, q);
    multiact::quat_to_euler_zxy(q, nullptr, e);
    CHECK(e[0] == doctest::Approx(30).epsilon(1e-9));
    CHECK(e[1] == doctest::Approx(20).epsilon(1e-9));
    CHECK(e[2] == doctest::Approx(10).epsilon(1e-9));
    // A yaw of 170, then 190 degrees: the second comes out as 190, not -170.
    double prev[3];
    axis_quat(1, 170, q);
    multiact::quat_to_euler_zxy(q, nullptr, prev);
    CHECK(prev[2] == doctest::Approx(170).epsilon(1e-9));
    axis_quat(1, 190, q);
    multiact::quat_to_euler_zxy(q, prev, e);
    CHECK(e[2] == doctest::Approx(190).epsilon(1e-9));
    CHECK(std::fabs(e[0]) + std::fabs(e[1]) <= 1e-9);
    // Gimbal lock (x = 90): z - y is what is defined; y keeps the previous value.
    const double p2[3] = {5, 80, 12};
    axis_quat(0, 90, qx);
    multiact::quat_to_euler_zxy(qx, p2, e);
    CHECK(e[1] == doctest::Approx(90).epsilon(1e-6));
    CHECK(e[2] == doctest::Approx(12).epsilon(1e-6));
    CHECK(e[0] == doctest::Approx(-12).epsilon(1e-6));  // at x = 90 only z + y counts: Rz(-12) Rx(90) Ry(12) = Rx(90)
}

TEST_CASE("bvh: structure, and the file read back reproduces the positions (m and cm, rigid and stretch)") {
    const int T = 90;
    const std::vector<float> J = test_motion(T);
    for (int units : {0, 1})
        for (int stretch : {0, 1}) {
            CAPTURE(units);
            CAPTURE(stretch);
            multiact_bvh_params p = multiact_bvh_default_params();
            p.units = (multiact_units)units;
            p.stretch = stretch;
            std::string text;
            multiact_error e{};
            REQUIRE(multiact::bvh_text(J.data(), T, p, &text, &e) == MULTIACT_OK);
            CHECK(text.rfind("HIERARCHY\nROOT pelvis\n", 0) == 0);
            CHECK(text.find("Frames: 90\nFrame Time: 0.050000\n") != std::string::npos);
            const parsed_bvh b = parse(text);
            REQUIRE(b.names.size() == 22);
            REQUIRE(b.frames == T);
            CHECK(b.frame_time == 0.05);
            // Depth-first, children in index order, HumanML3D names and parents.
            const char* dfs[22] = {"pelvis", "left_hip", "left_knee", "left_ankle", "left_foot", "right_hip",
                                   "right_knee", "right_ankle", "right_foot", "spine1", "spine2", "spine3",
                                   "neck", "head", "left_collar", "left_shoulder", "left_elbow", "left_wrist",
                                   "right_collar", "right_shoulder", "right_elbow", "right_wrist"};
            int idx[22];
            for (int i = 0; i < 22; i++) {
                CHECK(b.names[(size_t)i] == dfs[i]);
                idx[i] = -1;
                for (int j = 0; j < 22; j++)
                    if (b.names[(size_t)i] == multiact::joint_names[j]) idx[i] = j;
                REQUIRE(idx[i] >= 0);
                const int p_bvh = b.parent[(size_t)i];
                CHECK((p_bvh < 0 ? -1 : idx[p_bvh]) == multiact::joint_parent[idx[i]]);
                CHECK(b.n_channels[(size_t)i] == (i == 0 || stretch ? 6 : 3));
            }
            CHECK(b.data[0].size() == (size_t)(stretch ? 22 * 6 : 6 + 21 * 3));
            const double scale = units ? 0.01 : 1.0;
            double worst = 0, jump = 0;
            for (int f = 0; f < T; f++) {
                const auto pos = bvh_fk(b, f, scale);
                for (int i = 0; i < 22; i++)
                    for (int k = 0; k < 3; k++)
                        worst = std::fmax(worst, std::fabs(pos[(size_t)i][k] - J[(size_t)f * 66 + idx[i] * 3 + k]));
                if (f)
                    for (size_t c = 0; c < b.data[0].size(); c++)
                        if (stretch == 0 && c >= 3) jump = std::fmax(jump, std::fabs(b.data[(size_t)f][c] - b.data[(size_t)f - 1][c]));
            }
            MESSAGE("units ", std::string(units ? "cm" : "m"), " stretch ", stretch, ": max position error ", worst, " m; largest Euler step ", jump,
                    " deg");
            CHECK(worst <= 1e-4);
            if (!stretch) CHECK(jump < 180.0);
        }
}

TEST_CASE("bvh: written whole or not at all; bad input") {
    const int T = 10;
    const std::vector<float> J = test_motion(T);
    char dir[] = "/tmp/multiact_bvh_XXXXXX";
    REQUIRE(mkdtemp(dir) != nullptr);
    const std::string path = std::string(dir) + "/a.bvh";
    multiact_error e{};
    REQUIRE(multiact_write_bvh(path.c_str(), J.data(), T, nullptr, &e) == MULTIACT_OK);
    FILE* f = std::fopen(path.c_str(), "rb");
    REQUIRE(f != nullptr);
    std::fclose(f);
    CHECK(multiact_write_bvh((std::string(dir) + "/no/such/dir.bvh").c_str(), J.data(), T, nullptr, &e) == MULTIACT_ERR_IO);
    std::vector<float> bad = J;
    bad[66 * 3 + 40] = INFINITY;
    const std::string p2 = std::string(dir) + "/b.bvh";
    CHECK(multiact_write_bvh(p2.c_str(), bad.data(), T, nullptr, &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("frame 3") != std::string::npos);
    CHECK(access(p2.c_str(), F_OK) != 0);  // nothing left behind
    multiact_bvh_params p = multiact_bvh_default_params();
    const int32_t nine = 9;
    std::memcpy(&p.units, &nine, sizeof nine);
    CHECK(multiact_write_bvh(p2.c_str(), J.data(), T, &p, &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(e.message).find("units 9") != std::string::npos);
    p = multiact_bvh_default_params();
    p.stretch = 2;
    CHECK(multiact_write_bvh(p2.c_str(), J.data(), T, &p, &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_write_bvh(nullptr, J.data(), T, nullptr, &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(multiact_write_bvh(p2.c_str(), J.data(), 0, nullptr, &e) == MULTIACT_ERR_INVALID_ARG);
    CHECK(access(p2.c_str(), F_OK) != 0);
    std::remove(path.c_str());
    rmdir(dir);
}
