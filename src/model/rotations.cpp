// rotations.cpp — hierarchical IK from joint positions and its FK (see rotations.h,
// docs/motion_export.md §3). All arithmetic in double; no heap, no globals written.
#include "model/rotations.h"

#include <cmath>
#include <initializer_list>

#include "model/motion.h"

namespace multiact {

const float standard_offsets[N_JOINTS][3] = {
    {0.0f, 0.0f, 0.0f},       // pelvis
    {0.085f, -0.07f, 0.0f},   // left_hip
    {-0.085f, -0.07f, 0.0f},  // right_hip
    {0.0f, 0.11f, -0.01f},    // spine1
    {0.0f, -0.40f, 0.0f},     // left_knee
    {0.0f, -0.40f, 0.0f},     // right_knee
    {0.0f, 0.13f, 0.01f},     // spine2
    {0.0f, -0.40f, 0.0f},     // left_ankle
    {0.0f, -0.40f, 0.0f},     // right_ankle
    {0.0f, 0.06f, 0.0f},      // spine3
    {0.0f, -0.065f, 0.13f},   // left_foot
    {0.0f, -0.065f, 0.13f},   // right_foot
    {0.0f, 0.20f, -0.01f},    // neck
    {0.07f, 0.11f, -0.01f},   // left_collar
    {-0.07f, 0.11f, -0.01f},  // right_collar
    {0.0f, 0.11f, 0.04f},     // head
    {0.12f, -0.01f, 0.0f},    // left_shoulder
    {-0.12f, -0.01f, 0.0f},   // right_shoulder
    {0.27f, 0.0f, 0.0f},      // left_elbow
    {-0.27f, 0.0f, 0.0f},     // right_elbow
    {0.25f, 0.0f, 0.0f},      // left_wrist
    {-0.25f, 0.0f, 0.0f},     // right_wrist
};

namespace {

// Joints whose rotation is a full frame from two child directions: the
// pelvis (hip line, spine1) and spine3 (collar line, neck).
struct frame_joint {
    int joint, left, right, up;
};
constexpr frame_joint FRAME_JOINTS[2] = {{0, 1, 2, 3}, {9, 13, 14, 12}};

// Single-child joints whose twist follows the bend of the next joint: the
// hips (knee bend) and shoulders (elbow bend). pole = where the distal bone
// leans in the rest frame when that joint flexes.
struct pole_joint {
    int joint;
    double pole[3];
};
constexpr pole_joint POLE_JOINTS[4] = {
    {1, {0, 0, -1}}, {2, {0, 0, -1}}, {16, {0, 0, 1}}, {17, {0, 0, 1}}};
// Bend (sine of the angle) below which the twist holds its previous value,
// and above which it follows the bend plane fully.
constexpr double BEND_LO = 0.087, BEND_HI = 0.26;  // about 5 and 15 degrees
// Largest twist change per frame (20 degrees at 20 fps): a noisy bend plane
// cannot turn a limb over between two frames.
constexpr double MAX_TWIST_STEP = 0.349;
constexpr double MIN_BONE = 1e-6;                  // metres

inline double dot(const double* a, const double* b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void cross(const double* a, const double* b, double* o) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
inline double norm(const double* a) { return std::sqrt(dot(a, a)); }
inline void sub(const float* a, const float* b, double* o) {
    for (int k = 0; k < 3; k++) o[k] = (double)a[k] - (double)b[k];
}
inline void conj(const double q[4], double o[4]) {
    o[0] = q[0];
    o[1] = -q[1];
    o[2] = -q[2];
    o[3] = -q[3];
}

int child_count(int j, int* first) {
    int n = 0;
    for (int c = 1; c < N_JOINTS; c++)
        if (joint_parent[c] == j) {
            if (n == 0) *first = c;
            n++;
        }
    return n;
}

// Rotation matrix (columns x, y, z) -> unit quaternion (Shepperd's method).
void mat_to_quat(const double x[3], const double y[3], const double z[3], double q[4]) {
    const double m00 = x[0], m11 = y[1], m22 = z[2];
    const double tr = m00 + m11 + m22;
    if (tr > 0) {
        const double s = std::sqrt(tr + 1.0) * 2;
        q[0] = 0.25 * s;
        q[1] = (y[2] - z[1]) / s;
        q[2] = (z[0] - x[2]) / s;
        q[3] = (x[1] - y[0]) / s;
    } else if (m00 > m11 && m00 > m22) {
        const double s = std::sqrt(1.0 + m00 - m11 - m22) * 2;
        q[0] = (y[2] - z[1]) / s;
        q[1] = 0.25 * s;
        q[2] = (y[0] + x[1]) / s;
        q[3] = (z[0] + x[2]) / s;
    } else if (m11 > m22) {
        const double s = std::sqrt(1.0 + m11 - m00 - m22) * 2;
        q[0] = (z[0] - x[2]) / s;
        q[1] = (y[0] + x[1]) / s;
        q[2] = 0.25 * s;
        q[3] = (z[1] + y[2]) / s;
    } else {
        const double s = std::sqrt(1.0 + m22 - m00 - m11) * 2;
        q[0] = (x[1] - y[0]) / s;
        q[1] = (z[0] + x[2]) / s;
        q[2] = (z[1] + y[2]) / s;
        q[3] = 0.25 * s;
    }
    const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
    for (int k = 0; k < 4; k++) q[k] /= n;
}

// Orthonormal frame from a left-right vector (x) and an up vector (y made
// orthogonal to x); false when degenerate.
bool make_frame(const double* lr, const double* up, double q[4]) {
    const double nl = norm(lr);
    if (!(nl > MIN_BONE)) return false;
    double x[3] = {lr[0] / nl, lr[1] / nl, lr[2] / nl};
    const double d = dot(up, x);
    double y[3] = {up[0] - d * x[0], up[1] - d * x[1], up[2] - d * x[2]};
    const double ny = norm(y);
    if (!(ny > 1e-3 * norm(up)) || !(ny > MIN_BONE)) return false;
    for (int k = 0; k < 3; k++) y[k] /= ny;
    double z[3];
    cross(x, y, z);
    mat_to_quat(x, y, z, q);
    return true;
}

// Shortest rotation taking unit a onto unit b.
void swing(const double* a, const double* b, double q[4]) {
    const double c = dot(a, b);
    double ax[3];
    cross(a, b, ax);
    if (1.0 + c < 1e-12) {  // opposite: half turn about any axis normal to a
        const double e[3] = {std::fabs(a[0]) < 0.9 ? 1.0 : 0.0, std::fabs(a[0]) < 0.9 ? 0.0 : 1.0, 0.0};
        cross(a, e, ax);
        const double n = norm(ax);
        q[0] = 0;
        for (int k = 0; k < 3; k++) q[k + 1] = ax[k] / n;
        return;
    }
    q[0] = 1.0 + c;
    q[1] = ax[0];
    q[2] = ax[1];
    q[3] = ax[2];
    const double n = std::sqrt(q[0] * q[0] + dot(ax, ax));
    for (int k = 0; k < 4; k++) q[k] /= n;
}

// The rotation q minimizing sum |q a_i - b_i|^2 over unit a_i, b_i (Horn 1987,
// "Closed-form solution of absolute orientation using unit quaternions"): the
// eigenvector of the largest eigenvalue of his 4x4 matrix N, by Jacobi rotations.
void fit_rotation(const double a_in[3][3], const double b_in[3][3], double q[4]) {
    double S[3][3] = {};
    for (int i = 0; i < 3; i++) {
        const double na = norm(a_in[i]), nb = norm(b_in[i]);
        for (int r = 0; r < 3; r++)
            for (int c = 0; c < 3; c++) S[r][c] += a_in[i][r] / na * b_in[i][c] / nb;
    }
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
    double V[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 64; sweep++) {
        double off_diag = 0;
        for (int p = 0; p < 4; p++)
            for (int r = p + 1; r < 4; r++) off_diag += N[p][r] * N[p][r];
        if (off_diag < 1e-30) break;
        for (int p = 0; p < 4; p++)
            for (int r = p + 1; r < 4; r++) {
                if (std::fabs(N[p][r]) < 1e-300) continue;
                const double th = (N[r][r] - N[p][p]) / (2 * N[p][r]);
                const double t = (th >= 0 ? 1.0 : -1.0) / (std::fabs(th) + std::sqrt(th * th + 1));
                const double c = 1 / std::sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 4; k++) {  // columns p, r
                    const double kp = N[k][p], kr = N[k][r];
                    N[k][p] = c * kp - s * kr;
                    N[k][r] = s * kp + c * kr;
                }
                for (int k = 0; k < 4; k++) {  // rows p, r
                    const double pk = N[p][k], rk = N[r][k];
                    N[p][k] = c * pk - s * rk;
                    N[r][k] = s * pk + c * rk;
                }
                for (int k = 0; k < 4; k++) {
                    const double kp = V[k][p], kr = V[k][r];
                    V[k][p] = c * kp - s * kr;
                    V[k][r] = s * kp + c * kr;
                }
            }
    }
    int best = 0;
    for (int i = 1; i < 4; i++)
        if (N[i][i] > N[best][best]) best = i;
    const double n = std::sqrt(V[0][best] * V[0][best] + V[1][best] * V[1][best] + V[2][best] * V[2][best] + V[3][best] * V[3][best]);
    for (int k = 0; k < 4; k++) q[k] = V[k][best] / n;
}

double wrap_pi(double a) {
    const double two_pi = 6.283185307179586;
    a = std::fmod(a, two_pi);
    if (a > 3.141592653589793) a -= two_pi;
    if (a < -3.141592653589793) a += two_pi;
    return a;
}

}  // namespace

void quat_mul(const double a[4], const double b[4], double o[4]) {
    const double w = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3];
    const double x = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2];
    const double y = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1];
    const double z = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0];
    o[0] = w;
    o[1] = x;
    o[2] = y;
    o[3] = z;
}

void quat_rotate(const double q[4], const double v[3], double out[3]) {
    const double u[3] = {q[1], q[2], q[3]};
    double uv[3], uuv[3];
    cross(u, v, uv);
    cross(u, uv, uuv);
    for (int k = 0; k < 3; k++) out[k] = v[k] + 2.0 * (q[0] * uv[k] + uuv[k]);
}

multiact_status joints_to_rotations(const float* joints, int32_t T, multiact_skeleton skeleton, float* offsets_out,
                                    float* quats, float* root, multiact_error* err) {
    const char* fn = "multiact_joints_to_rotations";
    if (!joints || !offsets_out || !quats || !root)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: joints, offsets, rotations or root is null", fn);
    if (T < 1 || T > (1 << 24)) return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: n_frames %d is outside 1..%d", fn, (int)T, 1 << 24);
    if (skeleton != MULTIACT_SKELETON_MOTION && skeleton != MULTIACT_SKELETON_STANDARD)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: skeleton %d is not MOTION (0) or STANDARD (1)", fn, (int)skeleton);
    const size_t stride = (size_t)N_JOINTS * 3;
    // Inputs: finite, of a plausible size, no bone of zero length.
    for (int32_t t = 0; t < T; t++) {
        const float* P = joints + (size_t)t * stride;
        for (int j = 0; j < N_JOINTS; j++) {
            for (int k = 0; k < 3; k++)
                if (!std::isfinite(P[j * 3 + k]) || std::fabs(P[j * 3 + k]) > 1e5f)
                    return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: frame %d, joint %s: coordinate %d is %g (not finite or beyond 1e5 m)",
                                fn, (int)t, joint_names[j], k, (double)P[j * 3 + k]);
            if (j == 0) continue;
            double d[3];
            sub(P + j * 3, P + joint_parent[j] * 3, d);
            if (!(norm(d) > MIN_BONE))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: frame %d: %s coincides with its parent %s", fn, (int)t,
                            joint_names[j], joint_names[joint_parent[j]]);
        }
    }

    // Rest pose. Standard: the table. Motion: bone lengths averaged over the
    // frames along the standard directions; the children of the two frame
    // joints averaged as vectors in that joint's frame (so that frame is the
    // identity at rest).
    double off[N_JOINTS][3];
    for (int j = 0; j < N_JOINTS; j++)
        for (int k = 0; k < 3; k++) off[j][k] = standard_offsets[j][k];
    for (int32_t t = 0; t < T; t++) {  // the frame joints must be well defined on every frame
        const float* P = joints + (size_t)t * stride;
        for (const frame_joint& f : FRAME_JOINTS) {
            double lr[3], up[3], q[4];
            sub(P + f.left * 3, P + f.right * 3, lr);
            sub(P + f.up * 3, P + f.joint * 3, up);
            if (!make_frame(lr, up, q))
                return fail(err, MULTIACT_ERR_INVALID_ARG, "%s: frame %d: the %s frame is degenerate (%s, %s and %s in a line)",
                            fn, (int)t, joint_names[f.joint], joint_names[f.left], joint_names[f.right], joint_names[f.up]);
        }
    }
    if (skeleton == MULTIACT_SKELETON_MOTION) {
        double len[N_JOINTS] = {}, vec[N_JOINTS][3] = {};
        for (int32_t t = 0; t < T; t++) {
            const float* P = joints + (size_t)t * stride;
            for (int j = 1; j < N_JOINTS; j++) {
                double d[3];
                sub(P + j * 3, P + joint_parent[j] * 3, d);
                len[j] += norm(d);
            }
            for (const frame_joint& f : FRAME_JOINTS) {
                double lr[3], up[3], q[4], qi[4];
                sub(P + f.left * 3, P + f.right * 3, lr);
                sub(P + f.up * 3, P + f.joint * 3, up);
                make_frame(lr, up, q);
                conj(q, qi);
                for (int c : {f.left, f.right, f.up}) {
                    double d[3], l[3];
                    sub(P + c * 3, P + f.joint * 3, d);
                    quat_rotate(qi, d, l);
                    for (int k = 0; k < 3; k++) vec[c][k] += l[k];
                }
            }
        }
        for (int j = 1; j < N_JOINTS; j++) {
            const double s = len[j] / T / norm(off[j]);
            for (int k = 0; k < 3; k++) off[j][k] *= s;
        }
        for (const frame_joint& f : FRAME_JOINTS)
            for (int c : {f.left, f.right, f.up})
                for (int k = 0; k < 3; k++) off[c][k] = vec[c][k] / T;
    }
    for (int j = 0; j < N_JOINTS; j++)
        for (int k = 0; k < 3; k++) offsets_out[j * 3 + k] = (float)off[j][k];

    // Per frame, parents before children (joint_parent[j] < j).
    double twist[N_JOINTS] = {};   // pole joints' twist about their bone, carried across frames
    double prev[N_JOINTS][4] = {};
    for (int32_t t = 0; t < T; t++) {
        const float* P = joints + (size_t)t * stride;
        float* Q = quats + (size_t)t * N_JOINTS * 4;
        double G[N_JOINTS][4];
        for (int k = 0; k < 3; k++) root[(size_t)t * 3 + k] = P[k];
        for (int j = 0; j < N_JOINTS; j++) {
            const int par = joint_parent[j];
            double Gp[4] = {1, 0, 0, 0}, Gpi[4];
            if (par >= 0)
                for (int k = 0; k < 4; k++) Gp[k] = G[par][k];
            conj(Gp, Gpi);
            double L[4] = {1, 0, 0, 0};
            int first = -1;
            const int nc = child_count(j, &first);
            const int fi = j == FRAME_JOINTS[0].joint ? 0 : j == FRAME_JOINTS[1].joint ? 1 : -1;
            if (fi >= 0) {  // G: the best fit of the rest child directions onto the children; L = Gp^-1 * G
                const frame_joint& f = FRAME_JOINTS[fi];
                const int cs[3] = {f.left, f.right, f.up};
                double rest[3][3], cur[3][3], Gj[4];
                for (int i = 0; i < 3; i++) {
                    sub(P + cs[i] * 3, P + f.joint * 3, cur[i]);
                    for (int k = 0; k < 3; k++) rest[i][k] = off[cs[i]][k];
                }
                fit_rotation(rest, cur, Gj);
                quat_mul(Gpi, Gj, L);
            } else if (nc == 1) {  // swing of the rest bone onto the bone, in the parent's frame
                const int c = first;
                double d[3], a[3], a0[3], S[4];
                sub(P + c * 3, P + j * 3, d);
                quat_rotate(Gpi, d, a);
                const double na = norm(a), n0 = norm(off[c]);
                for (int k = 0; k < 3; k++) {
                    a[k] /= na;
                    a0[k] = off[c][k] / n0;
                }
                swing(a0, a, S);
                for (int k = 0; k < 4; k++) L[k] = S[k];
                int pi = -1;
                for (int i = 0; i < 4; i++)
                    if (POLE_JOINTS[i].joint == j) pi = i;
                if (pi >= 0) {  // twist about the bone: the distal bend plane onto the rest pole
                    int g = -1;
                    child_count(c, &g);
                    double e[3], b[3], h[3], h0[3], hc[3];
                    sub(P + g * 3, P + c * 3, e);
                    quat_rotate(Gpi, e, b);
                    const double nb = norm(b);
                    for (int k = 0; k < 3; k++) b[k] /= nb;
                    const double ab = dot(a, b);
                    for (int k = 0; k < 3; k++) h[k] = b[k] - ab * a[k];
                    const double w = norm(h);
                    double phi = twist[j];
                    if (w > BEND_LO) {
                        quat_rotate(S, POLE_JOINTS[pi].pole, h0);
                        cross(h0, h, hc);
                        const double target = std::atan2(dot(hc, a), dot(h0, h));
                        const double alpha = w >= BEND_HI ? 1.0 : (w - BEND_LO) / (BEND_HI - BEND_LO);
                        double step = alpha * wrap_pi(target - phi);
                        if (t > 0) step = std::fmax(-MAX_TWIST_STEP, std::fmin(MAX_TWIST_STEP, step));
                        phi = wrap_pi(phi + step);
                    }
                    twist[j] = phi;
                    const double sh = std::sin(0.5 * phi);
                    const double Tq[4] = {std::cos(0.5 * phi), sh * a[0], sh * a[1], sh * a[2]};
                    quat_mul(Tq, S, L);
                }
            }
            // Leaves keep the identity. Same hemisphere as the previous frame.
            const double n = std::sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2] + L[3] * L[3]);
            for (int k = 0; k < 4; k++) L[k] /= n;
            const double s = t == 0 ? (L[0] < 0 ? -1.0 : 1.0)
                                    : (L[0] * prev[j][0] + L[1] * prev[j][1] + L[2] * prev[j][2] + L[3] * prev[j][3] < 0 ? -1.0 : 1.0);
            for (int k = 0; k < 4; k++) {
                L[k] *= s;
                prev[j][k] = L[k];
                Q[j * 4 + k] = (float)L[k];
            }
            quat_mul(Gp, L, G[j]);
        }
    }
    return MULTIACT_OK;
}

void rotations_to_joints(const float* offsets, const float* quats, const float* root, int32_t T, float* joints) {
    for (int32_t t = 0; t < T; t++) {
        const float* Q = quats + (size_t)t * N_JOINTS * 4;
        float* P = joints + (size_t)t * N_JOINTS * 3;
        double G[N_JOINTS][4], pos[N_JOINTS][3];
        for (int j = 0; j < N_JOINTS; j++) {
            double L[4] = {Q[j * 4], Q[j * 4 + 1], Q[j * 4 + 2], Q[j * 4 + 3]};
            const double n = std::sqrt(L[0] * L[0] + L[1] * L[1] + L[2] * L[2] + L[3] * L[3]);
            for (int k = 0; k < 4; k++) L[k] = n > 0 ? L[k] / n : (k == 0 ? 1.0 : 0.0);
            const int par = joint_parent[j];
            if (par < 0) {
                for (int k = 0; k < 4; k++) G[j][k] = L[k];
                for (int k = 0; k < 3; k++) pos[j][k] = root[(size_t)t * 3 + k];
            } else {
                quat_mul(G[par], L, G[j]);
                const double o[3] = {offsets[j * 3], offsets[j * 3 + 1], offsets[j * 3 + 2]};
                double r[3];
                quat_rotate(G[par], o, r);
                for (int k = 0; k < 3; k++) pos[j][k] = pos[par][k] + r[k];
            }
            for (int k = 0; k < 3; k++) P[j * 3 + k] = (float)pos[j][k];
        }
    }
}

}  // namespace multiact
