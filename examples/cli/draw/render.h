// render.h — a small software rasterizer for stick figures: anti-aliased
// lines and discs into an RGB buffer, a perspective camera, and the views the
// CLI writes (one frame, a filmstrip of key frames). No dependencies.
#pragma once

#include <vector>

#include "../tool_util.h"

namespace cli {

struct rgb8 {
    uint8_t r, g, b;
};

extern const rgb8 color_background;
extern const rgb8 color_grid;
extern const rgb8 color_left;     // left limbs
extern const rgb8 color_right;    // right limbs
extern const rgb8 color_centre;   // spine, neck, head
extern const rgb8 color_path;     // root trajectory

struct image {
    int w = 0, h = 0;
    std::vector<uint8_t> px;  // row-major RGB, h*w*3
    void init(int width, int height, rgb8 fill);
    rgb8 at(int x, int y) const {
        const uint8_t* p = &px[((size_t)y * w + x) * 3];
        return rgb8{p[0], p[1], p[2]};
    }
};

// Coverage-based anti-aliasing: a pixel centre at distance d from the shape's
// edge gets coverage clamp(0.5 - d, 0, 1), blended with alpha. Pixel (x, y)
// covers [x, x+1) x [y, y+1); its centre is (x + 0.5, y + 0.5).
void draw_line(image* img, float x0, float y0, float x1, float y1, float width, rgb8 c, float alpha = 1.0f);
void draw_disc(image* img, float cx, float cy, float radius, rgb8 c, float alpha = 1.0f);
// Digits, '.', 's', 't', '=', '#', '-' and ' ' in a 3x5 pixel font scaled by scale.
void draw_text(image* img, int x, int y, const char* text, int scale, rgb8 c);
void blit(image* dst, const image& src, int x, int y);

// Pinhole camera looking at target; yaw turns it about +Y from the +Z side,
// pitch raises it. Image y grows downwards.
struct camera {
    float eye[3], right[3], up[3], fwd[3];
    float focal = 1, cx = 0, cy = 0;
    // False when p is behind the near plane (depth < 0.05 m).
    bool project(const float p[3], float* x, float* y, float* depth) const;
};
camera camera_look(const float target[3], float yaw_deg, float pitch_deg, float dist, float fov_y_deg, int w, int h);

// The fixed 3/4 view of a motion [n_frames][22][3] at frame t: it follows the
// root's smoothed ground position, never turns.
camera figure_camera(const float* joints, int32_t n_frames, int32_t t, int w, int h);

// Ground grid, trajectory (travelled part darker), shadow and the skeleton
// drawn from the kinematic chain, far bones first.
void render_pose(image* img, const camera& cam, const float* joints, int32_t n_frames, int32_t t);

// One frame of a motion as its own image.
multiact_status render_frame(const float* joints, int32_t n_frames, int32_t t, int w, int h, image* out, multiact_error* err);

// n_keys evenly spaced frames side by side, one row per sample; joints is
// [n_samples][n_frames][22][3]. Each panel is labelled with its time.
multiact_status render_filmstrip(const float* joints, int32_t n_samples, int32_t n_frames, int32_t n_keys, int panel_w,
                           int panel_h, image* out, multiact_error* err);

}  // namespace cli
