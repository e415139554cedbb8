// render.cpp — stick-figure rasterizer (see render.h).
#include "render.h"

#include <algorithm>
#include <cmath>


namespace cli {

const rgb8 color_background = {246, 245, 240};
const rgb8 color_grid = {178, 180, 186};
const rgb8 color_left = {38, 104, 214};
const rgb8 color_right = {214, 56, 44};
const rgb8 color_centre = {52, 54, 64};
const rgb8 color_path = {232, 146, 20};

void image::init(int width, int height, rgb8 fill) {
    w = width;
    h = height;
    px.resize((size_t)w * h * 3);
    for (size_t i = 0; i < px.size(); i += 3) {
        px[i] = fill.r;
        px[i + 1] = fill.g;
        px[i + 2] = fill.b;
    }
}

namespace {

inline void blend(image* img, int x, int y, rgb8 c, float a) {
    uint8_t* p = &img->px[((size_t)y * img->w + x) * 3];
    const float cc[3] = {(float)c.r, (float)c.g, (float)c.b};
    for (int k = 0; k < 3; k++) p[k] = (uint8_t)std::lround(p[k] + (cc[k] - p[k]) * a);
}

inline float clamp01(float v) { return v < 0 ? 0 : (v > 1 ? 1 : v); }

// Pixel range [lo, hi) of a float interval clipped to [0, n).
inline void span(float a, float b, int n, int* lo, int* hi) {
    a = std::max(a, 0.0f);
    b = std::min(b, (float)n);
    *lo = (int)std::floor(a);
    *hi = b > a ? (int)std::ceil(b) : *lo;
}

}  // namespace

void draw_line(image* img, float x0, float y0, float x1, float y1, float width, rgb8 c, float alpha) {
    if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1))) return;
    const float hw = 0.5f * width;
    int xa, xb, ya, yb;
    span(std::min(x0, x1) - hw - 1, std::max(x0, x1) + hw + 1, img->w, &xa, &xb);
    span(std::min(y0, y1) - hw - 1, std::max(y0, y1) + hw + 1, img->h, &ya, &yb);
    const float dx = x1 - x0, dy = y1 - y0;
    const float len2 = dx * dx + dy * dy;
    for (int y = ya; y < yb; y++) {
        for (int x = xa; x < xb; x++) {
            const float px = x + 0.5f - x0, py = y + 0.5f - y0;
            float u = len2 > 0 ? (px * dx + py * dy) / len2 : 0.0f;
            u = clamp01(u);
            const float ex = px - u * dx, ey = py - u * dy;
            const float cov = clamp01(hw + 0.5f - std::sqrt(ex * ex + ey * ey));
            if (cov > 0) blend(img, x, y, c, cov * alpha);
        }
    }
}

void draw_disc(image* img, float cx, float cy, float radius, rgb8 c, float alpha) {
    if (!(std::isfinite(cx) && std::isfinite(cy) && std::isfinite(radius))) return;
    int xa, xb, ya, yb;
    span(cx - radius - 1, cx + radius + 1, img->w, &xa, &xb);
    span(cy - radius - 1, cy + radius + 1, img->h, &ya, &yb);
    for (int y = ya; y < yb; y++) {
        for (int x = xa; x < xb; x++) {
            const float ex = x + 0.5f - cx, ey = y + 0.5f - cy;
            const float cov = clamp01(radius + 0.5f - std::sqrt(ex * ex + ey * ey));
            if (cov > 0) blend(img, x, y, c, cov * alpha);
        }
    }
}

void draw_text(image* img, int x, int y, const char* text, int scale, rgb8 c) {
    static const char chars[] = "0123456789.st=#- ";
    static const char* const glyph[] = {  // 3x5, rows top to bottom
        "111101101101111", "010110010010111", "111001111100111", "111001111001111", "101101111001001",
        "111100111001111", "111100111101111", "111001001001001", "111101111101111", "111101111001111",
        "000000000000010", "011100010001110", "010111010010011", "000111000111000", "101111101111101",
        "000000111000000", "000000000000000",
    };
    for (const char* p = text; *p; p++, x += 4 * scale) {
        const char* f = std::strchr(chars, *p);
        if (!f) continue;
        const char* g = glyph[f - chars];
        for (int r = 0; r < 5; r++)
            for (int col = 0; col < 3; col++) {
                if (g[3 * r + col] != '1') continue;
                for (int sy = 0; sy < scale; sy++)
                    for (int sx = 0; sx < scale; sx++) {
                        const int X = x + col * scale + sx, Y = y + r * scale + sy;
                        if (X >= 0 && Y >= 0 && X < img->w && Y < img->h) blend(img, X, Y, c, 1.0f);
                    }
            }
    }
}

void blit(image* dst, const image& src, int x, int y) {
    for (int r = 0; r < src.h; r++) {
        const int Y = y + r;
        if (Y < 0 || Y >= dst->h) continue;
        for (int col = 0; col < src.w; col++) {
            const int X = x + col;
            if (X < 0 || X >= dst->w) continue;
            std::memcpy(&dst->px[((size_t)Y * dst->w + X) * 3], &src.px[((size_t)r * src.w + col) * 3], 3);
        }
    }
}

// ---------------------------------------------------------------- camera
namespace {
inline float dot3(const float a[3], const float b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline void cross3(const float a[3], const float b[3], float o[3]) {
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}
inline void normalize3(float v[3]) {
    const float n = std::sqrt(dot3(v, v));
    if (n > 0) for (int k = 0; k < 3; k++) v[k] /= n;
}
constexpr float NEAR = 0.05f;
constexpr float CAM_DIST = 4.2f;
}  // namespace

bool camera::project(const float p[3], float* x, float* y, float* depth) const {
    const float d[3] = {p[0] - eye[0], p[1] - eye[1], p[2] - eye[2]};
    const float z = dot3(d, fwd);
    *depth = z;
    if (!(z >= NEAR)) return false;
    *x = cx + focal * dot3(d, right) / z;
    *y = cy - focal * dot3(d, up) / z;
    return true;
}

camera camera_look(const float target[3], float yaw_deg, float pitch_deg, float dist, float fov_y_deg, int w, int h) {
    const float D2R = 3.14159265f / 180.0f;
    const float yaw = yaw_deg * D2R, pitch = pitch_deg * D2R;
    camera c;
    c.eye[0] = target[0] + dist * std::sin(yaw) * std::cos(pitch);
    c.eye[1] = target[1] + dist * std::sin(pitch);
    c.eye[2] = target[2] + dist * std::cos(yaw) * std::cos(pitch);
    for (int k = 0; k < 3; k++) c.fwd[k] = target[k] - c.eye[k];
    normalize3(c.fwd);
    const float world_up[3] = {0, 1, 0};
    cross3(c.fwd, world_up, c.right);
    normalize3(c.right);
    cross3(c.right, c.fwd, c.up);
    c.focal = 0.5f * h / std::tan(0.5f * fov_y_deg * D2R);
    c.cx = 0.5f * w;
    c.cy = 0.5f * h;
    return c;
}

camera figure_camera(const float* joints, int32_t n_frames, int32_t t, int w, int h) {
    // Mean root ground position over +-10 frames keeps the camera steady.
    const int a = std::max(0, t - 10), b = std::min(n_frames - 1, t + 10);
    double sx = 0, sy = 0, sz = 0;
    int n = 0;
    for (int i = a; i <= b; i++) {
        const float* r = joints + (size_t)i * N_JOINTS * 3;
        double my = 0;
        for (int j = 0; j < N_JOINTS; j++) my += r[3 * j + 1];
        if (!std::isfinite(r[0]) || !std::isfinite(r[2]) || !std::isfinite(my)) continue;
        sx += r[0];
        sy += my / N_JOINTS;
        sz += r[2];
        n++;
    }
    // Look at the body's mean height (about 0.9 m standing), within -1..2 m.
    const float ty = n ? std::min(2.0f, std::max(-1.0f, (float)(sy / n))) : 0.85f;
    float tx = n ? (float)(sx / n) : 0.0f, tz = n ? (float)(sz / n) : 0.0f;
    // ...but never more than 0.5 m from the current root, so fast motions stay in view.
    const float* r = joints + (size_t)t * N_JOINTS * 3;
    if (std::isfinite(r[0]) && std::isfinite(r[2])) {
        const float dx = tx - r[0], dz = tz - r[2], d = std::sqrt(dx * dx + dz * dz);
        if (d > 0.5f) {
            tx = r[0] + dx * 0.5f / d;
            tz = r[2] + dz * 0.5f / d;
        }
    }
    const float target[3] = {tx, ty, tz};
    return camera_look(target, 35.0f, 14.0f, CAM_DIST, 38.0f, w, h);
}

// ---------------------------------------------------------------- scene
namespace {

// A world-space segment clipped to the near plane, then drawn.
void world_line(image* img, const camera& cam, const float a[3], const float b[3], float width, rgb8 c, float alpha) {
    const float da[3] = {a[0] - cam.eye[0], a[1] - cam.eye[1], a[2] - cam.eye[2]};
    const float db[3] = {b[0] - cam.eye[0], b[1] - cam.eye[1], b[2] - cam.eye[2]};
    const float za = dot3(da, cam.fwd), zb = dot3(db, cam.fwd);
    const float lim = 1.01f * NEAR;
    if (za < lim && zb < lim) return;
    float p[3], q[3];
    std::memcpy(p, a, sizeof p);
    std::memcpy(q, b, sizeof q);
    if (za < lim || zb < lim) {
        const float u = (lim - za) / (zb - za);
        float* m = za < lim ? p : q;
        for (int k = 0; k < 3; k++) m[k] = a[k] + u * (b[k] - a[k]);
    }
    float x0, y0, x1, y1, d0, d1;
    if (cam.project(p, &x0, &y0, &d0) && cam.project(q, &x1, &y1, &d1)) draw_line(img, x0, y0, x1, y1, width, c, alpha);
}

void draw_grid(image* img, const camera& cam, const float centre[2]) {
    const float step = 0.5f, reach = 4.5f;
    const float gx = std::round(centre[0] / step) * step, gz = std::round(centre[1] / step) * step;
    const int n = (int)(reach / step);
    for (int axis = 0; axis < 2; axis++) {
        for (int i = -n; i <= n; i++) {
            for (int s = -n; s < n; s++) {
                float a[3], b[3];
                const float fixed = (axis == 0 ? gx : gz) + i * step;
                const float u0 = (axis == 0 ? gz : gx) + s * step, u1 = u0 + step;
                a[1] = b[1] = 0.0f;
                if (axis == 0) { a[0] = b[0] = fixed; a[2] = u0; b[2] = u1; }
                else { a[2] = b[2] = fixed; a[0] = u0; b[0] = u1; }
                const float mx = 0.5f * (a[0] + b[0]) - centre[0], mz = 0.5f * (a[2] + b[2]) - centre[1];
                const float fade = 1.0f - std::sqrt(mx * mx + mz * mz) / reach;
                if (fade <= 0) continue;
                world_line(img, cam, a, b, 1.0f, color_grid, 0.9f * fade);
            }
        }
    }
}

rgb8 side_color(int joint) {
    const int s = joint_side(joint);
    return s < 0 ? color_left : (s > 0 ? color_right : color_centre);
}

}  // namespace

void render_pose(image* img, const camera& cam, const float* joints, int32_t n_frames, int32_t t) {
    const float* J = joints + (size_t)t * N_JOINTS * 3;
    // Grid centred under the camera's look-at point.
    const float centre[2] = {cam.eye[0] + cam.fwd[0] * CAM_DIST, cam.eye[2] + cam.fwd[2] * CAM_DIST};
    draw_grid(img, cam, centre);

    // Root trajectory on the ground: travelled part solid, the rest faint.
    for (int i = 1; i < n_frames; i++) {
        const float* r0 = joints + (size_t)(i - 1) * N_JOINTS * 3;
        const float* r1 = joints + (size_t)i * N_JOINTS * 3;
        const float a[3] = {r0[0], 0.002f, r0[2]}, b[3] = {r1[0], 0.002f, r1[2]};
        world_line(img, cam, a, b, 2.5f, color_path, i <= t ? 1.0f : 0.3f);
    }

    // Bones, far first; the ground shadow of each bone goes underneath all of them.
    struct bone { int p, c; float depth; };
    bone bones[N_JOINTS];
    int nb = 0;
    for (int j = 1; j < N_JOINTS; j++) {
        const int p = multiact_joint_parent(j);
        const float m[3] = {0.5f * (J[3 * p] + J[3 * j]), 0.5f * (J[3 * p + 1] + J[3 * j + 1]),
                            0.5f * (J[3 * p + 2] + J[3 * j + 2])};
        const float d[3] = {m[0] - cam.eye[0], m[1] - cam.eye[1], m[2] - cam.eye[2]};
        bones[nb++] = bone{p, j, dot3(d, cam.fwd)};
    }
    std::sort(bones, bones + nb, [](const bone& a, const bone& b) { return a.depth > b.depth; });
    for (int i = 0; i < nb; i++) {
        const float a[3] = {J[3 * bones[i].p], 0.001f, J[3 * bones[i].p + 2]};
        const float b[3] = {J[3 * bones[i].c], 0.001f, J[3 * bones[i].c + 2]};
        world_line(img, cam, a, b, std::max(2.0f, cam.focal * 0.05f / std::max(bones[i].depth, 0.5f)),
                   rgb8{0, 0, 0}, 0.10f);
    }
    for (int i = 0; i < nb; i++) {
        const int p = bones[i].p, c = bones[i].c;
        const float w = std::min(14.0f, std::max(1.5f, cam.focal * 0.04f / std::max(bones[i].depth, 0.5f)));
        world_line(img, cam, &J[3 * p], &J[3 * c], w, side_color(c), 1.0f);
        if (c == 15) {  // head
            float x, y, d;
            if (cam.project(&J[3 * 15], &x, &y, &d)) draw_disc(img, x, y, cam.focal * 0.1f / d, color_centre, 1.0f);
        }
    }
}

static multiact_status check_view(const float* joints, int32_t n_frames, int w, int h, multiact_error* err) {
    if (!joints) return fail(err, MULTIACT_ERR_INVALID_ARG, "render: joints is null");
    if (n_frames < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "render: n_frames %d < 1", (int)n_frames);
    if (w < 16 || h < 16 || w > 4096 || h > 4096)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "render: image size %dx%d is outside 16..4096", w, h);
    return MULTIACT_OK;
}

multiact_status render_frame(const float* joints, int32_t n_frames, int32_t t, int w, int h, image* out, multiact_error* err) {
    multiact_status st = check_view(joints, n_frames, w, h, err);
    if (st != MULTIACT_OK) return st;
    if (t < 0 || t >= n_frames) return fail(err, MULTIACT_ERR_INVALID_ARG, "render: frame %d outside 0..%d", (int)t, (int)n_frames - 1);
    out->init(w, h, color_background);
    render_pose(out, figure_camera(joints, n_frames, t, w, h), joints, n_frames, t);
    return MULTIACT_OK;
}

multiact_status render_filmstrip(const float* joints, int32_t n_samples, int32_t n_frames, int32_t n_keys, int panel_w,
                           int panel_h, image* out, multiact_error* err) {
    multiact_status st = check_view(joints, n_frames, panel_w, panel_h, err);
    if (st != MULTIACT_OK) return st;
    if (n_samples < 1 || n_samples > 64) return fail(err, MULTIACT_ERR_INVALID_ARG, "filmstrip: %d samples outside 1..64", (int)n_samples);
    if (n_keys < 1 || n_keys > 64) return fail(err, MULTIACT_ERR_INVALID_ARG, "filmstrip: %d key frames outside 1..64", (int)n_keys);
    if (n_keys > n_frames) n_keys = n_frames;
    if ((int64_t)panel_w * n_keys > 16384 || (int64_t)panel_h * n_samples > 16384)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "filmstrip: image larger than 16384 pixels on a side");
    out->init(panel_w * n_keys, panel_h * n_samples, color_background);
    image panel;
    for (int s = 0; s < n_samples; s++) {
        const float* m = joints + (size_t)s * n_frames * N_JOINTS * 3;
        for (int k = 0; k < n_keys; k++) {
            const int t = n_keys == 1 ? 0 : (int)std::lround((double)k * (n_frames - 1) / (n_keys - 1));
            panel.init(panel_w, panel_h, color_background);
            render_pose(&panel, figure_camera(m, n_frames, t, panel_w, panel_h), m, n_frames, t);
            char label[32];
            std::snprintf(label, sizeof label, "t=%.2fs", (double)t / MULTIACT_FPS);
            draw_text(&panel, 6, 6, label, 2, color_centre);
            if (n_samples > 1 && k == 0) {
                std::snprintf(label, sizeof label, "#%d", s);
                draw_text(&panel, 6, panel_h - 16, label, 2, color_centre);
            }
            for (int y = 0; y < panel_h; y++) {  // separator
                const rgb8 c = color_grid;
                uint8_t* p = &panel.px[((size_t)y * panel_w + panel_w - 1) * 3];
                p[0] = c.r; p[1] = c.g; p[2] = c.b;
            }
            for (int x = 0; x < panel_w; x++) {
                uint8_t* p = &panel.px[((size_t)(panel_h - 1) * panel_w + x) * 3];
                p[0] = color_grid.r; p[1] = color_grid.g; p[2] = color_grid.b;
            }
            blit(out, panel, k * panel_w, s * panel_h);
        }
    }
    return MULTIACT_OK;
}

}  // namespace cli
