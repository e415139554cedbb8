// heatmap.h — cross-attention maps A_ℓ[frames][tokens] as pictures, like the
// paper's attention figure: one panel per exported step (tokens as rows with
// their strings on the left, frames as columns, time running right), panels
// in rows of at most max_cols, a shared colour scale with its bar on the right.
// Rasterization only; the CLI encodes the PNG.
#pragma once

#include "render.h"

namespace cli {

// Colour of v in [0, 1] on a viridis-like scale: 0 = (68, 1, 84) dark violet,
// 1 = (253, 231, 37) yellow. Clamped; NaN maps to 0.
rgb8 heat_color(float v);

// Text in a 3x5 pixel font scaled by scale: letters (either case, drawn as
// capitals), "[]'!?,:" here, digits and ".#-=" through render.h's draw_text.
// Every code point advances 4*scale pixels; ones without a glyph are blank.
void draw_label(image* img, int x, int y, const char* text, int scale, rgb8 c);
int  label_width(const char* text, int scale);

struct heatmap_params {
    int   frame_px = 2;     // pixels per frame, x
    int   token_px = 12;    // pixels per token, y
    int   max_cols = 10;    // panels per row
    int   text_scale = 2;   // font scale of every label
    // Colour scale: [vmin, vmax], or with auto_scale the smallest and largest
    // finite values of the maps (a random model's near-uniform maps stay readable).
    bool  auto_scale = true;
    float vmin = 0, vmax = 1;
};

// Pixel geometry of a figure: panel k sits at (panel_x(k), panel_y(k)) and is
// panel_w x panel_h; cell (frame i, token j) covers
// [x + i*frame_px, +frame_px) x [y + j*token_px, +token_px).
struct heatmap_layout {
    int   width = 0, height = 0;
    int   panel_w = 0, panel_h = 0;
    int   cols = 0, rows = 0;
    int   x0 = 0, y0 = 0, dx = 0, dy = 0;   // first panel's corner and the panel pitch
    int   label_x = 0;                      // token labels start here (left margin)
    int   bar_x = 0, bar_y = 0, bar_w = 0, bar_h = 0;
    float vmin = 0, vmax = 1;               // the colour scale used
    int panel_x(int k) const { return x0 + (k % cols) * dx; }
    int panel_y(int k) const { return y0 + (k / cols) * dy; }
};

// maps [n_maps][n_frames][n_tokens]; steps[n_maps] labels the panels "t=49"
// (null: no labels); token_text[n_tokens] (null entries are blank).
multiact_status heatmap_geometry(const float* maps, int32_t n_maps, int32_t n_frames, int32_t n_tokens,
                           const char* const* token_text, const heatmap_params& hp, heatmap_layout* out,
                           multiact_error* err);
multiact_status render_heatmaps(const float* maps, int32_t n_maps, const int32_t* steps, int32_t n_frames,
                          int32_t n_tokens, const char* const* token_text, const heatmap_params& hp, image* out,
                          heatmap_layout* layout, multiact_error* err);

}  // namespace cli
