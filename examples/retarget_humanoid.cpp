// retarget_humanoid.cpp — a generated motion on a Unitree H1/G1-like humanoid:
// 21 joint angles (per leg hip yaw/roll/pitch, knee, ankle pitch/roll; torso yaw;
// per arm shoulder pitch/roll/yaw, elbow) with joint limits, resampled to 50 Hz, as CSV
// with the floating base (position, heading, orientation). Uses only multiact.hpp.
//   retarget_humanoid MODEL "PROMPT" OUT.csv [SEED]
//
// Frames (docs/motion_export.md): Y up, the body faces +Z, its left is +X.
// Robot zero pose: legs straight down, arms hanging down (the human rest pose
// has the arms out, so the arms get the constant turn C below). Axes: pitch
// about X (left), roll about Z (forward), yaw about Y (up); hips Ry Rz Rx,
// shoulders Rx Rz Ry, ankles Rx Rz, knee/elbow about X (H1's ankle has no
// roll: drop that column and the foot turns with the shin). Limits are examples: put your
// URDF's values (and axes) in LIMITS.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "multiact.hpp"

namespace {

constexpr double PI = 3.14159265358979323846;

struct quat {
    double w = 1, x = 0, y = 0, z = 0;
};
quat mul(quat a, quat b) {
    return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}
quat inv(quat q) { return {q.w, -q.x, -q.y, -q.z}; }
quat about(int axis, double a) {  // axis 0 x, 1 y, 2 z
    quat q{std::cos(a / 2), 0, 0, 0};
    (axis == 0 ? q.x : axis == 1 ? q.y : q.z) = std::sin(a / 2);
    return q;
}
// Rotation matrix entry (row r, column c) of q.
double m(quat q, int r, int c) {
    const double M[3][3] = {{1 - 2 * (q.y * q.y + q.z * q.z), 2 * (q.x * q.y - q.w * q.z), 2 * (q.x * q.z + q.w * q.y)},
                            {2 * (q.x * q.y + q.w * q.z), 1 - 2 * (q.x * q.x + q.z * q.z), 2 * (q.y * q.z - q.w * q.x)},
                            {2 * (q.x * q.z - q.w * q.y), 2 * (q.y * q.z + q.w * q.x), 1 - 2 * (q.x * q.x + q.y * q.y)}};
    return M[r][c];
}
void rotate(quat q, const double v[3], double o[3]) {
    for (int r = 0; r < 3; r++) o[r] = m(q, r, 0) * v[0] + m(q, r, 1) * v[1] + m(q, r, 2) * v[2];
}
// Rotation with columns x, y, z (orthonormal) as a quaternion.
quat from_columns(const double* x, const double* y, const double* z) {
    const double t = x[0] + y[1] + z[2];
    quat q;
    if (t > 0) {
        const double s = 2 * std::sqrt(1 + t);
        q = {s / 4, (y[2] - z[1]) / s, (z[0] - x[2]) / s, (x[1] - y[0]) / s};
    } else if (x[0] > y[1] && x[0] > z[2]) {
        const double s = 2 * std::sqrt(1 + x[0] - y[1] - z[2]);
        q = {(y[2] - z[1]) / s, s / 4, (y[0] + x[1]) / s, (z[0] + x[2]) / s};
    } else if (y[1] > z[2]) {
        const double s = 2 * std::sqrt(1 + y[1] - x[0] - z[2]);
        q = {(z[0] - x[2]) / s, (y[0] + x[1]) / s, s / 4, (z[1] + y[2]) / s};
    } else {
        const double s = 2 * std::sqrt(1 + z[2] - x[0] - y[1]);
        q = {(x[1] - y[0]) / s, (z[0] + x[2]) / s, (z[1] + y[2]) / s, s / 4};
    }
    return q;
}
// Twist angle of q about one axis (swing-twist decomposition).
double twist(quat q, int axis) { return 2 * std::atan2(axis == 0 ? q.x : axis == 1 ? q.y : q.z, q.w); }
double wrap(double a) { return std::remainder(a, 2 * PI); }

// The robot's joints and their limits (radians).
struct joint_spec {
    const char* name;
    double lo, hi;
};
const joint_spec LIMITS[21] = {
    {"left_hip_yaw", -0.6, 0.6},   {"left_hip_roll", -0.4, 0.8},   {"left_hip_pitch", -2.0, 0.8},
    {"left_knee", 0.0, 2.3},       {"left_ankle_pitch", -0.8, 0.6}, {"left_ankle_roll", -0.3, 0.3},
    {"right_hip_yaw", -0.6, 0.6},  {"right_hip_roll", -0.8, 0.4},  {"right_hip_pitch", -2.0, 0.8},
    {"right_knee", 0.0, 2.3},      {"right_ankle_pitch", -0.8, 0.6}, {"right_ankle_roll", -0.3, 0.3},
    {"torso_yaw", -2.3, 2.3},      {"left_shoulder_pitch", -2.9, 1.0},
    {"left_shoulder_roll", -0.3, 3.1}, {"left_shoulder_yaw", -1.3, 1.3}, {"left_elbow", -2.6, 0.2},
    {"right_shoulder_pitch", -2.9, 1.0}, {"right_shoulder_roll", -3.1, 0.3}, {"right_shoulder_yaw", -1.3, 1.3},
    {"right_elbow", -2.6, 0.2},
};

// One frame: 21 angles from the local rotations L[22] (HumanML3D joint order).
void retarget(const quat* L, double* a) {
    for (int side = 0; side < 2; side++) {  // legs: hip = L[1 + side] = Ry(yaw) Rz(roll) Rx(pitch)
        const quat h = L[1 + side];
        double* o = a + 6 * side;
        o[1] = std::asin(std::fmax(-1.0, std::fmin(1.0, m(h, 1, 0))));
        o[0] = std::atan2(-m(h, 2, 0), m(h, 0, 0));
        o[2] = std::atan2(-m(h, 1, 2), m(h, 1, 1));
        o[3] = twist(L[4 + side], 0);  // knee: the IK puts its bend on the X axis
        // Ankle pitch then roll, Rx Rz: the foot (rest f0 = (0, fy, fz)) in the robot's shin frame.
        const double f0[3] = {0, -0.447214, 0.894427};
        double f[3], lf[3];
        rotate(mul(mul(h, L[4 + side]), L[7 + side]), f0, f);
        rotate(inv(mul(h, about(0, o[3]))), f, lf);
        const double r = std::asin(std::fmax(-1.0, std::fmin(1.0, lf[0] / -f0[1])));
        o[5] = r;
        o[4] = std::atan2(lf[2], lf[1]) - std::atan2(f0[2], f0[1] * std::cos(r));
    }
    // Torso yaw: the spine's turn about Y relative to the pelvis.
    const quat spine = mul(mul(L[3], L[6]), L[9]);
    a[12] = wrap(twist(spine, 1));
    const quat torso = about(1, a[12]);
    for (int side = 0; side < 2; side++) {  // arms: relative to the robot torso, hanging-arm zero
        const quat C = about(2, side == 0 ? PI / 2 : -PI / 2);  // -Y onto the rest arm (+-X)
        const quat Gs = mul(inv(torso), mul(spine, mul(L[13 + side], L[16 + side])));
        const double rest[3] = {side == 0 ? 1.0 : -1.0, 0, 0};
        double u[3], f[3], p[3], x[3];
        rotate(Gs, rest, u);                     // upper arm
        rotate(mul(Gs, L[18 + side]), rest, f);  // forearm
        // A 1-DOF elbow: shoulder yaw puts the forearm in the elbow plane (columns
        // x = elbow axis, y = -u, z = the bend); on a near-straight arm it follows
        // the IK's twist instead (blended between 5 and 15 degrees of bend).
        quat R = mul(Gs, C);
        const double fu = f[0] * u[0] + f[1] * u[1] + f[2] * u[2];
        for (int k = 0; k < 3; k++) p[k] = f[k] - fu * u[k];
        const double bend = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]), w = (bend - 0.087) / (0.26 - 0.087);
        if (w > 0) {
            const double y[3] = {-u[0], -u[1], -u[2]}, z[3] = {p[0] / bend, p[1] / bend, p[2] / bend};
            x[0] = y[1] * z[2] - y[2] * z[1];
            x[1] = y[2] * z[0] - y[0] * z[2];
            x[2] = y[0] * z[1] - y[1] * z[0];
            quat g = from_columns(x, y, z);
            const double wt = std::fmin(1.0, w), d = g.w * R.w + g.x * R.x + g.y * R.y + g.z * R.z < 0 ? -1 : 1;
            R = {R.w + wt * (d * g.w - R.w), R.x + wt * (d * g.x - R.x), R.y + wt * (d * g.y - R.y), R.z + wt * (d * g.z - R.z)};
            const double n = std::sqrt(R.w * R.w + R.x * R.x + R.y * R.y + R.z * R.z);
            R = {R.w / n, R.x / n, R.y / n, R.z / n};
        }
        double* o = a + 13 + 4 * side;  // R = Rx(pitch) Rz(roll) Ry(yaw)
        o[1] = std::asin(std::fmax(-1.0, std::fmin(1.0, -m(R, 0, 1))));
        o[0] = std::atan2(m(R, 2, 1), m(R, 1, 1));
        o[2] = std::atan2(m(R, 0, 2), m(R, 0, 0));
        double lf[3];  // elbow: the forearm in the robot arm frame is Rx(e) (0, -1, 0)
        rotate(inv(R), f, lf);
        o[3] = std::atan2(-lf[2], -lf[1]);
    }
}

}  // namespace

int main(int argc, char** argv) {
    if (argc < 4) {
        std::fprintf(stderr, "usage: retarget_humanoid MODEL \"PROMPT\" OUT.csv [SEED]\n");
        return 2;
    }
    const uint64_t seed = argc > 4 ? std::strtoull(argv[4], nullptr, 10) : 10;
    multiact::model model;
    multiact::session session;
    std::vector<float> joints;
    multiact::result r = model.load(argv[1]);
    if (r) r = session.create(model);
    if (r) r = session.generate(argv[2], seed, &joints);
    multiact::rotations rot;
    if (r) r = multiact::joints_to_rotations(joints, MULTIACT_SKELETON_MOTION, &rot);
    if (!r) {
        std::fprintf(stderr, "retarget_humanoid: %s\n", r.message.c_str());
        return 1;
    }
    const int T = (int)rot.root.size() / 3;
    std::vector<double> ang((size_t)T * 21), heading((size_t)T);
    std::vector<quat> base((size_t)T);
    for (int t = 0; t < T; t++) {
        quat L[22];
        for (int j = 0; j < 22; j++) {
            const float* q = &rot.quats[((size_t)t * 22 + j) * 4];
            L[j] = {q[0], q[1], q[2], q[3]};
        }
        retarget(L, &ang[(size_t)t * 21]);
        base[(size_t)t] = L[0];
        heading[(size_t)t] = std::atan2(m(L[0], 0, 2), m(L[0], 2, 2));  // body +Z in the ground plane
        if (t > 0) {  // unwrap angles and heading to the previous frame, keep the base quaternion's sign
            for (int k = 0; k < 21; k++) {
                double& v = ang[(size_t)t * 21 + k];
                v = ang[(size_t)(t - 1) * 21 + k] + wrap(v - ang[(size_t)(t - 1) * 21 + k]);
            }
            heading[(size_t)t] = heading[(size_t)t - 1] + wrap(heading[(size_t)t] - heading[(size_t)t - 1]);
            quat& b = base[(size_t)t];
            const quat& p = base[(size_t)t - 1];
            if (b.w * p.w + b.x * p.x + b.y * p.y + b.z * p.z < 0) b = {-b.w, -b.x, -b.y, -b.z};
        }
    }
    FILE* f = std::fopen(argv[3], "w");
    if (!f) {
        std::fprintf(stderr, "retarget_humanoid: cannot write %s\n", argv[3]);
        return 1;
    }
    std::fprintf(f, "# limits (rad):");
    for (const joint_spec& js : LIMITS) std::fprintf(f, " %s %g %g", js.name, js.lo, js.hi);
    std::fprintf(f, "\ntime,root_x,root_height,root_z,heading,root_qw,root_qx,root_qy,root_qz");
    for (const joint_spec& js : LIMITS) std::fprintf(f, ",%s", js.name);
    std::fprintf(f, "\n");
    const int rate = 50, n_out = (T - 1) * rate / MULTIACT_FPS + 1;
    int clamped = 0;
    for (int k = 0; k < n_out; k++) {  // linear interpolation between the 20 fps frames
        const double ft = (double)k * MULTIACT_FPS / rate;
        const int i = std::min((int)ft, T - 1), i1 = std::min(i + 1, T - 1);
        const double u = ft - i;
        auto lerp = [u](double a0, double a1) { return a0 + u * (a1 - a0); };
        const quat &b0 = base[(size_t)i], &b1 = base[(size_t)i1];
        quat b{lerp(b0.w, b1.w), lerp(b0.x, b1.x), lerp(b0.y, b1.y), lerp(b0.z, b1.z)};
        const double n = std::sqrt(b.w * b.w + b.x * b.x + b.y * b.y + b.z * b.z);
        std::fprintf(f, "%.4f", (double)k / rate);
        for (int c = 0; c < 3; c++) std::fprintf(f, ",%.5f", lerp(rot.root[(size_t)i * 3 + c], rot.root[(size_t)i1 * 3 + c]));
        std::fprintf(f, ",%.5f,%.6f,%.6f,%.6f,%.6f", lerp(heading[(size_t)i], heading[(size_t)i1]), b.w / n, b.x / n, b.y / n, b.z / n);
        for (int j = 0; j < 21; j++) {
            const double v = lerp(ang[(size_t)i * 21 + j], ang[(size_t)i1 * 21 + j]);
            const double c = std::fmax(LIMITS[j].lo, std::fmin(LIMITS[j].hi, v));
            clamped += c != v;
            std::fprintf(f, ",%.5f", c);
        }
        std::fprintf(f, "\n");
    }
    if (std::fclose(f) != 0) return 1;
    std::printf("%s: %d frames at %d fps -> %d rows at %d Hz; %d of %d angles clamped to their limits\n", argv[3], T,
                MULTIACT_FPS, n_out, rate, clamped, n_out * 21);
    return 0;
}
