// bvh_write.cpp — BVH output (see bvh_write.h).
#include "io/bvh_write.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "io/npy.h"
#include "model/motion.h"
#include "model/rotations.h"

namespace multiact {

namespace {

constexpr double PI = 3.141592653589793;
constexpr double DEG = 180.0 / PI;

// End Site of each leaf: this far beyond the joint (metres) along its bone.
double end_length(int j) {
    if (j == 15) return 0.10;  // head top
    if (j == 10 || j == 11) return 0.05;  // toe tip
    return 0.08;  // hand
}

void put(std::string* o, const char* fmt, ...) __attribute__((format(printf, 2, 3)));
void put(std::string* o, const char* fmt, ...) {
    char buf[256];
    va_list ap;
    va_start(ap, fmt);
    const int n = std::vsnprintf(buf, sizeof buf, fmt, ap);
    va_end(ap);
    if (n > 0) o->append(buf, (size_t)std::min(n, (int)sizeof buf - 1));
}

void hierarchy(std::string* o, int j, int depth, const float* off, double scale, bool stretch) {
    const std::string ind((size_t)depth * 2, ' ');
    if (j == 0) {
        put(o, "ROOT %s\n{\n  OFFSET 0.000000 0.000000 0.000000\n", joint_names[j]);
        put(o, "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    } else {
        put(o, "%sJOINT %s\n%s{\n", ind.c_str(), joint_names[j], ind.c_str());
        put(o, "%s  OFFSET %.6f %.6f %.6f\n", ind.c_str(), off[j * 3] * scale, off[j * 3 + 1] * scale, off[j * 3 + 2] * scale);
        put(o, stretch ? "%s  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                       : "%s  CHANNELS 3 Zrotation Xrotation Yrotation\n",
            ind.c_str());
    }
    bool leaf = true;
    for (int c = 1; c < N_JOINTS; c++)
        if (joint_parent[c] == j) {
            leaf = false;
            hierarchy(o, c, depth + 1, off, scale, stretch);
        }
    if (leaf) {
        const double d[3] = {off[j * 3], off[j * 3 + 1], off[j * 3 + 2]};
        const double n = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        const double s = end_length(j) / n * scale;
        put(o, "%s  End Site\n%s  {\n%s    OFFSET %.6f %.6f %.6f\n%s  }\n", ind.c_str(), ind.c_str(), ind.c_str(), d[0] * s,
            d[1] * s, d[2] * s, ind.c_str());
    }
    put(o, "%s}\n", ind.c_str());
}

// Joints in the order their channels appear (depth first, children by index).
void dfs_order(int j, int* order, int* n) {
    order[(*n)++] = j;
    for (int c = 1; c < N_JOINTS; c++)
        if (joint_parent[c] == j) dfs_order(c, order, n);
}

}  // namespace

void quat_to_euler_zxy(const double q[4], const double* prev, double zxy[3]) {
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const double m01 = 2 * (x * y - w * z), m11 = 1 - 2 * (x * x + z * z);
    const double m00 = 1 - 2 * (y * y + z * z), m10 = 2 * (x * y + w * z);
    const double m20 = 2 * (x * z - w * y), m21 = 2 * (y * z + w * x), m22 = 1 - 2 * (x * x + y * y);
    const double s = std::max(-1.0, std::min(1.0, m21));
    double a[3];  // z, x, y in radians
    a[1] = std::asin(s);
    if (std::fabs(s) > 1 - 1e-12) {  // gimbal lock: only z +- y is defined; keep y
        a[2] = prev ? prev[2] / DEG : 0.0;
        const double zy = std::atan2(m10, m00);
        a[0] = s > 0 ? zy - a[2] : zy + a[2];
    } else {
        a[2] = std::atan2(-m20, m22);
        a[0] = std::atan2(-m01, m11);
    }
    if (!prev) {
        for (int k = 0; k < 3; k++) zxy[k] = a[k] * DEG;
        return;
    }
    // The other solution (z + 180, 180 - x, y + 180); each angle nearest the previous.
    const double b[3] = {a[0] + PI, PI - a[1], a[2] + PI};
    double best[3] = {0, 0, 0}, best_cost = 1e300;
    const double* cands[2] = {a, b};
    for (const double* c : cands) {
        double u[3], cost = 0;
        for (int k = 0; k < 3; k++) {
            const double p = prev[k] / DEG;
            u[k] = c[k] + 2 * PI * std::round((p - c[k]) / (2 * PI));
            cost += std::fabs(u[k] - p);
        }
        if (cost < best_cost) {
            best_cost = cost;
            for (int k = 0; k < 3; k++) best[k] = u[k];
        }
    }
    for (int k = 0; k < 3; k++) zxy[k] = best[k] * DEG;
}

multiact_status bvh_text(const float* joints, int32_t T, const multiact_bvh_params& params, std::string* out,
                         multiact_error* err) {
    // params' enums were range-checked by the C API (api_motion.cpp).
    if (!out) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_bvh: null output");
    if (!joints || T < 1 || T > (1 << 20))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_bvh: null joints or n_frames %d outside 1..%d", (int)T, 1 << 20);
    const double scale = params.units == MULTIACT_UNITS_CENTIMETRES ? 100.0 : 1.0;
    std::vector<float> off(N_JOINTS * 3), quats((size_t)T * N_JOINTS * 4), root((size_t)T * 3);
    multiact_status st = joints_to_rotations(joints, T, params.skeleton, off.data(), quats.data(), root.data(), err);
    if (st != MULTIACT_OK) return st;

    std::string& o = *out;
    o.clear();
    o.reserve((size_t)T * N_JOINTS * 3 * (params.stretch ? 24 : 12) + 8192);
    o += "HIERARCHY\n";
    const bool stretch = params.stretch != 0;
    hierarchy(&o, 0, 0, off.data(), scale, stretch);
    put(&o, "MOTION\nFrames: %d\nFrame Time: %.6f\n", (int)T, 1.0 / MULTIACT_FPS);
    int order[N_JOINTS], n = 0;
    dfs_order(0, order, &n);
    double prev[N_JOINTS][3];
    for (int32_t t = 0; t < T; t++) {
        const float* r = root.data() + (size_t)t * 3;
        put(&o, "%.6f %.6f %.6f", r[0] * scale, r[1] * scale, r[2] * scale);
        double G[N_JOINTS][4];  // global rotations, for the stretch offsets
        for (int i = 0; i < n; i++) {
            const int j = order[i];
            const float* qf = quats.data() + ((size_t)t * N_JOINTS + j) * 4;
            const double q[4] = {qf[0], qf[1], qf[2], qf[3]};
            const int par = joint_parent[j];
            if (par < 0) {
                for (int k = 0; k < 4; k++) G[j][k] = q[k];
            } else {
                quat_mul(G[par], q, G[j]);
            }
            if (stretch && par >= 0) {  // this frame's offset in the parent's frame
                const float* P = joints + (size_t)t * N_JOINTS * 3;
                const double d[3] = {(double)P[j * 3] - P[par * 3], (double)P[j * 3 + 1] - P[par * 3 + 1],
                                     (double)P[j * 3 + 2] - P[par * 3 + 2]};
                const double gi[4] = {G[par][0], -G[par][1], -G[par][2], -G[par][3]};
                double l[3];
                quat_rotate(gi, d, l);
                put(&o, " %.6f %.6f %.6f", l[0] * scale, l[1] * scale, l[2] * scale);
            }
            double e[3];
            quat_to_euler_zxy(q, t ? prev[j] : nullptr, e);
            for (int k = 0; k < 3; k++) prev[j][k] = e[k];
            put(&o, " %.6f %.6f %.6f", e[0], e[1], e[2]);
        }
        o += '\n';
    }
    return MULTIACT_OK;
}

multiact_status write_bvh(const char* path, const float* joints, int32_t T, const multiact_bvh_params& params,
                          multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_write_bvh: path is null");
    std::string doc;
    const multiact_status st = bvh_text(joints, T, params, &doc, err);
    if (st != MULTIACT_OK) return st;
    return write_file_atomic(path, doc.data(), doc.size(), err);
}

}  // namespace multiact
