// heatmap.cpp — attention maps as pictures (see heatmap.h).
#include "heatmap.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace cli {

namespace {

const rgb8 kPaper = {255, 255, 255};
const rgb8 kInk = {40, 42, 50};
const rgb8 kFrame = {150, 152, 158};

// Viridis sampled at 0, 1/8, …, 1; linear in between.
const rgb8 kViridis[9] = {{68, 1, 84},    {71, 45, 123},  {59, 82, 139},  {44, 114, 142}, {33, 145, 140},
                          {40, 174, 128}, {94, 201, 98},  {173, 220, 48}, {253, 231, 37}};

// 3x5 capitals and a little punctuation, rows top to bottom.
const char* letter_glyph(char ch) {
    static const char* const az[26] = {
        "010101111101101", "110101110101110", "011100100100011", "110101101101110", "111100110100111",
        "111100110100100", "011100101101011", "101101111101101", "111010010010111", "001001001101010",
        "101101110101101", "100100100100111", "101111111101101", "110101101101101", "010101101101010",
        "110101110100100", "010101101111011", "110101110101101", "011100010001110", "111010010010010",
        "101101101101111", "101101101101010", "101101111111101", "101101010101101", "101101010010010",
        "111001010100111",
    };
    if (ch >= 'a' && ch <= 'z') return az[ch - 'a'];
    if (ch >= 'A' && ch <= 'Z') return az[ch - 'A'];
    switch (ch) {
        case '[': return "110100100100110";
        case ']': return "011001001001011";
        case '\'': return "010010000000000";
        case '!': return "010010010000010";
        case '?': return "110001010000010";
        case ',': return "000000000010100";
        case ':': return "000010000010000";
        default: return nullptr;
    }
}

void fill_rect(image* img, int x, int y, int w, int h, rgb8 c) {
    const int xa = std::max(x, 0), xb = std::min(x + w, img->w);
    const int ya = std::max(y, 0), yb = std::min(y + h, img->h);
    for (int yy = ya; yy < yb; yy++)
        for (int xx = xa; xx < xb; xx++) {
            uint8_t* p = &img->px[((size_t)yy * img->w + xx) * 3];
            p[0] = c.r;
            p[1] = c.g;
            p[2] = c.b;
        }
}

void outline(image* img, int x, int y, int w, int h, rgb8 c) {
    fill_rect(img, x - 1, y - 1, w + 2, 1, c);
    fill_rect(img, x - 1, y + h, w + 2, 1, c);
    fill_rect(img, x - 1, y, 1, h, c);
    fill_rect(img, x + w, y, 1, h, c);
}

std::string step_text(int32_t t) { return "t=" + std::to_string(t); }

std::string scale_text(float v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3g", (double)v);
    return buf;
}

}  // namespace

rgb8 heat_color(float v) {
    if (!(v > 0)) v = 0;  // also NaN
    if (v > 1) v = 1;
    const float u = v * 8;
    const int k = std::min((int)u, 7);
    const float f = u - (float)k;
    const rgb8 a = kViridis[k], b = kViridis[k + 1];
    auto mix = [f](uint8_t p, uint8_t q) { return (uint8_t)std::lround(p + (q - p) * f); };
    return rgb8{mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

int label_width(const char* text, int scale) {
    int n = 0;
    for (const char* p = text; p && *p; p++)
        if (((unsigned char)*p & 0xC0) != 0x80) n++;  // count code points, not bytes
    return n > 0 ? n * 4 * scale - scale : 0;
}

void draw_label(image* img, int x, int y, const char* text, int scale, rgb8 c) {
    for (const char* p = text; p && *p; p++) {
        if (((unsigned char)*p & 0xC0) == 0x80) continue;
        if (const char* g = letter_glyph(*p)) {
            for (int r = 0; r < 5; r++)
                for (int col = 0; col < 3; col++)
                    if (g[3 * r + col] == '1') fill_rect(img, x + col * scale, y + r * scale, scale, scale, c);
        } else if ((unsigned char)*p < 0x80) {
            const char one[2] = {*p, '\0'};
            draw_text(img, x, y, one, scale, c);
        }
        x += 4 * scale;
    }
}

multiact_status heatmap_geometry(const float* maps, int32_t n_maps, int32_t n_frames, int32_t n_tokens,
                           const char* const* token_text, const heatmap_params& hp, heatmap_layout* out,
                           multiact_error* err) {
    if (!maps || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "heatmap: null maps or layout");
    if (n_maps < 1 || n_maps > 4096 || n_frames < 1 || n_frames > 4096 || n_tokens < 1 || n_tokens > 4096)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "heatmap: %d maps of %d frames x %d tokens (each 1..4096)", (int)n_maps,
                    (int)n_frames, (int)n_tokens);
    if (hp.frame_px < 1 || hp.frame_px > 64 || hp.token_px < 1 || hp.token_px > 256 || hp.max_cols < 1 ||
        hp.text_scale < 1 || hp.text_scale > 8)
        return fail(err, MULTIACT_ERR_INVALID_ARG,
                    "heatmap: frame_px %d (1..64), token_px %d (1..256), max_cols %d (>= 1), text_scale %d (1..8)",
                    hp.frame_px, hp.token_px, hp.max_cols, hp.text_scale);
    heatmap_layout L;
    const int s = hp.text_scale, glyph_h = 5 * s, pad = 6, gap = 12;
    L.vmin = hp.vmin;
    L.vmax = hp.vmax;
    if (hp.auto_scale) {
        bool any = false;
        const size_t n = (size_t)n_maps * n_frames * n_tokens;
        for (size_t i = 0; i < n; i++) {
            if (!std::isfinite(maps[i])) continue;
            L.vmin = any ? std::min(L.vmin, maps[i]) : maps[i];
            L.vmax = any ? std::max(L.vmax, maps[i]) : maps[i];
            any = true;
        }
        if (!any) L.vmin = 0, L.vmax = 1;
    }
    if (!std::isfinite(L.vmin) || !std::isfinite(L.vmax))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "heatmap: colour scale %g..%g is not finite", (double)L.vmin,
                    (double)L.vmax);
    if (!(L.vmax > L.vmin)) L.vmax = L.vmin + (L.vmin == 0 ? 1.0f : std::fabs(L.vmin));  // a flat map
    int label_w = 0;
    for (int32_t j = 0; token_text && j < n_tokens; j++) label_w = std::max(label_w, label_width(token_text[j], s));
    L.panel_w = n_frames * hp.frame_px;
    L.panel_h = n_tokens * hp.token_px;
    L.cols = std::min(n_maps, hp.max_cols);
    L.rows = (n_maps + L.cols - 1) / L.cols;
    const int title_h = glyph_h + 5, tick_h = glyph_h + 5;
    const int col_w = std::max({L.panel_w, label_width("t=9999", s), 2 * label_width("9999", s) + 4 * s});
    L.label_x = pad;
    L.x0 = pad + (label_w > 0 ? label_w + 6 : 0);
    L.y0 = pad + title_h;
    L.dx = col_w + gap;
    L.dy = title_h + L.panel_h + tick_h + gap;
    L.bar_x = L.x0 + (L.cols - 1) * L.dx + col_w + 14;
    L.bar_y = L.y0;
    L.bar_w = 10;
    L.bar_h = std::max(L.panel_h, 3 * glyph_h);
    L.width = L.bar_x + L.bar_w + 4 +
              std::max(label_width(scale_text(L.vmax).c_str(), s), label_width(scale_text(L.vmin).c_str(), s)) + pad;
    L.height = std::max(L.y0 + (L.rows - 1) * L.dy + L.panel_h + tick_h + pad, L.bar_y + L.bar_h + pad);
    if ((int64_t)L.width * L.height > (int64_t)1 << 26)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "heatmap: a %d x %d picture is too large; use fewer steps or smaller cells",
                    L.width, L.height);
    *out = L;
    return MULTIACT_OK;
}

multiact_status render_heatmaps(const float* maps, int32_t n_maps, const int32_t* steps, int32_t n_frames,
                          int32_t n_tokens, const char* const* token_text, const heatmap_params& hp, image* out,
                          heatmap_layout* layout, multiact_error* err) {
    if (!out) return fail(err, MULTIACT_ERR_INVALID_ARG, "heatmap: null image");
    heatmap_layout L;
    multiact_status st = heatmap_geometry(maps, n_maps, n_frames, n_tokens, token_text, hp, &L, err);
    if (st != MULTIACT_OK) return st;
    const int s = hp.text_scale, glyph_h = 5 * s;
    out->init(L.width, L.height, kPaper);
    const float inv = 1.0f / (L.vmax - L.vmin);
    for (int32_t k = 0; k < n_maps; k++) {
        const int px = L.panel_x(k), py = L.panel_y(k);
        const float* A = maps + (size_t)k * n_frames * n_tokens;
        for (int32_t i = 0; i < n_frames; i++)
            for (int32_t j = 0; j < n_tokens; j++)
                fill_rect(out, px + i * hp.frame_px, py + j * hp.token_px, hp.frame_px, hp.token_px,
                          heat_color((A[(size_t)i * n_tokens + j] - L.vmin) * inv));
        outline(out, px, py, L.panel_w, L.panel_h, kFrame);
        if (steps) draw_label(out, px, py - glyph_h - 4, step_text(steps[k]).c_str(), s, kInk);
        const int ty = py + L.panel_h + 4;
        draw_label(out, px, ty, "0", s, kInk);
        const std::string last = std::to_string(n_frames - 1);
        draw_label(out, px + L.panel_w - label_width(last.c_str(), s), ty, last.c_str(), s, kInk);
        if (k % L.cols == 0 && token_text)
            for (int32_t j = 0; j < n_tokens; j++) {
                const int ly = py + j * hp.token_px + (hp.token_px - glyph_h) / 2;
                draw_label(out, L.x0 - 6 - label_width(token_text[j], s), ly, token_text[j], s, kInk);
            }
    }
    for (int r = 0; r < L.bar_h; r++)
        fill_rect(out, L.bar_x, L.bar_y + r, L.bar_w, 1, heat_color(1.0f - (r + 0.5f) / (float)L.bar_h));
    outline(out, L.bar_x, L.bar_y, L.bar_w, L.bar_h, kFrame);
    draw_label(out, L.bar_x + L.bar_w + 4, L.bar_y, scale_text(L.vmax).c_str(), s, kInk);
    draw_label(out, L.bar_x + L.bar_w + 4, L.bar_y + L.bar_h - glyph_h, scale_text(L.vmin).c_str(), s, kInk);
    if (layout) *layout = L;
    return MULTIACT_OK;
}

}  // namespace cli
