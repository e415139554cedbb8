// test_heatmap.cpp — attention heatmaps: the colour scale at viridis' published
// values, a single hot cell lighting exactly its rectangle, panel placement,
// the label font drawn pixel by pixel from hand-drawn glyphs, and bad input.
#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../examples/cli/draw/heatmap.h"

namespace {

bool same(cli::rgb8 a, cli::rgb8 b) { return a.r == b.r && a.g == b.g && a.b == b.b; }
const cli::rgb8 kLow = {68, 1, 84};      // viridis(0)   #440154
const cli::rgb8 kHigh = {253, 231, 37};  // viridis(1)   #fde725
const cli::rgb8 kMid = {33, 145, 140};   // viridis(0.5) #21918c
const cli::rgb8 kWhite = {255, 255, 255};
const cli::rgb8 kBlack = {0, 0, 0};

struct box {
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -1, y1 = -1, n = 0;  // inclusive bounds
};
// Pixels of colour c in columns [0, x_end).
box find(const cli::image& img, cli::rgb8 c, int x_end) {
    box b;
    for (int y = 0; y < img.h; y++)
        for (int x = 0; x < x_end; x++)
            if (same(img.at(x, y), c)) {
                b.x0 = std::min(b.x0, x);
                b.y0 = std::min(b.y0, y);
                b.x1 = std::max(b.x1, x);
                b.y1 = std::max(b.y1, y);
                b.n++;
            }
    return b;
}

bool ink_in(const cli::image& img, int x0, int y0, int x1, int y1) {  // any non-white pixel in [x0,x1) x [y0,y1)
    for (int y = std::max(y0, 0); y < std::min(y1, img.h); y++)
        for (int x = std::max(x0, 0); x < std::min(x1, img.w); x++)
            if (!same(img.at(x, y), kWhite)) return true;
    return false;
}

const char* kTokens[4] = {"[CLS]", "walk", "", "[SEP]"};

}  // namespace

TEST_CASE("heatmap: colour scale at viridis' endpoints and midpoint, clamped, brighter with value") {
    CHECK(same(cli::heat_color(0.0f), kLow));
    CHECK(same(cli::heat_color(1.0f), kHigh));
    CHECK(same(cli::heat_color(0.5f), kMid));
    CHECK(same(cli::heat_color(-3.0f), kLow));
    CHECK(same(cli::heat_color(7.0f), kHigh));
    CHECK(same(cli::heat_color(std::nanf("")), kLow));
    double prev = -1;
    for (int k = 0; k <= 32; k++) {
        const cli::rgb8 c = cli::heat_color(k / 32.0f);
        const double lum = 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
        CHECK(lum > prev);
        prev = lum;
    }
}

TEST_CASE("heatmap: one hot cell lights exactly its frame x token rectangle") {
    const int T = 10, M = 4;
    cli::heatmap_params hp;
    hp.frame_px = 3;
    hp.token_px = 11;
    for (int hot_i : {0, 6, 9})
        for (int hot_j : {0, 2, 3}) {
            std::vector<float> a((size_t)T * M, 0.0f);
            a[(size_t)hot_i * M + hot_j] = 0.25f;  // the automatic scale tops out at the hot value
            const int32_t step = 49;
            cli::image img;
            cli::heatmap_layout L;
            multiact_error err{};
            REQUIRE(cli::render_heatmaps(a.data(), 1, &step, T, M, kTokens, hp, &img, &L, &err) == MULTIACT_OK);
            CHECK(L.vmin == 0.0f);
            CHECK(L.vmax == 0.25f);
            CHECK(L.panel_w == T * 3);
            CHECK(L.panel_h == M * 11);
            const box hot = find(img, kHigh, L.bar_x - 1);  // the colour bar's top is hot too
            CHECK(hot.n == 3 * 11);
            CHECK(hot.x0 == L.x0 + hot_i * 3);
            CHECK(hot.x1 == L.x0 + hot_i * 3 + 2);
            CHECK(hot.y0 == L.y0 + hot_j * 11);
            CHECK(hot.y1 == L.y0 + hot_j * 11 + 10);
            const box cold = find(img, kLow, L.bar_x - 1);
            CHECK(cold.n == (T * M - 1) * 3 * 11);
            CHECK(cold.x0 == L.x0);
            CHECK(cold.y0 == L.y0);
            CHECK(cold.x1 == L.x0 + T * 3 - 1);
            CHECK(cold.y1 == L.y0 + M * 11 - 1);
        }
}

TEST_CASE("heatmap: several steps become a grid of panels with a shared scale") {
    const int T = 8, M = 3, K = 5;
    std::vector<float> a((size_t)K * T * M, 0.1f);
    a[(size_t)3 * T * M + 5 * M + 1] = 0.8f;  // map 3, frame 5, token 1
    const int32_t steps[K] = {49, 48, 47, 10, 0};
    cli::heatmap_params hp;
    hp.max_cols = 2;
    hp.auto_scale = false;
    hp.vmin = 0.0f;
    hp.vmax = 0.8f;
    cli::image img;
    cli::heatmap_layout L;
    multiact_error err{};
    REQUIRE(cli::render_heatmaps(a.data(), K, steps, T, M, kTokens, hp, &img, &L, &err) == MULTIACT_OK);
    CHECK(L.cols == 2);
    CHECK(L.rows == 3);
    CHECK(L.panel_x(3) == L.panel_x(1));
    CHECK(L.panel_y(3) == L.panel_y(2));
    CHECK(L.panel_y(2) > L.panel_y(0) + L.panel_h);
    CHECK(L.panel_x(1) > L.panel_x(0) + L.panel_w);
    const box hot = find(img, kHigh, L.bar_x - 1);
    CHECK(hot.n == hp.frame_px * hp.token_px);
    CHECK(hot.x0 == L.panel_x(3) + 5 * hp.frame_px);
    CHECK(hot.y0 == L.panel_y(3) + 1 * hp.token_px);
    // 0.1 of 0.8 everywhere else, in every panel.
    const cli::rgb8 low = cli::heat_color(0.125f);
    CHECK(same(low, cli::rgb8{71, 45, 123}));  // viridis(1/8) #472d7b
    for (int k = 0; k < K; k++) {
        CHECK(same(img.at(L.panel_x(k), L.panel_y(k)), low));
        CHECK(same(img.at(L.panel_x(k) + L.panel_w - 1, L.panel_y(k) + L.panel_h - 1), low));
        CHECK(!same(img.at(L.panel_x(k) - 1, L.panel_y(k)), low));  // framed
    }
    // The colour bar runs from the top of the scale down to 0.
    CHECK(same(img.at(L.bar_x + 2, L.bar_y), cli::heat_color(1.0f - 0.5f / L.bar_h)));
    CHECK(same(img.at(L.bar_x + 2, L.bar_y + L.bar_h - 1), cli::heat_color(0.5f / L.bar_h)));
    CHECK(L.bar_x + L.bar_w < L.width);
}

TEST_CASE("heatmap: the automatic scale spans the maps' smallest to largest value") {
    // Near-uniform rows (a random model's attention): 0.09 and 0.11 must still be the scale's ends.
    const int T = 4, M = 2;
    std::vector<float> a = {0.10f, 0.10f, 0.09f, 0.11f, 0.10f, 0.10f, 0.10f, 0.10f};
    cli::image img;
    cli::heatmap_layout L;
    multiact_error err{};
    REQUIRE(cli::render_heatmaps(a.data(), 1, nullptr, T, M, nullptr, cli::heatmap_params(), &img, &L, &err) == MULTIACT_OK);
    CHECK(L.vmin == 0.09f);
    CHECK(L.vmax == 0.11f);
    const int fp = cli::heatmap_params().frame_px, tp = cli::heatmap_params().token_px;
    CHECK(same(img.at(L.x0 + 1 * fp, L.y0 + 0 * tp), kLow));   // frame 1, token 0 = 0.09
    CHECK(same(img.at(L.x0 + 1 * fp, L.y0 + 1 * tp), kHigh));  // frame 1, token 1 = 0.11
    CHECK(same(img.at(L.x0, L.y0), cli::heat_color(0.5f)));     // 0.10 is the middle (within rounding)
    // A fixed scale clamps what lies outside it.
    cli::heatmap_params hp;
    hp.auto_scale = false;
    hp.vmin = 0.095f;
    hp.vmax = 0.105f;
    REQUIRE(cli::render_heatmaps(a.data(), 1, nullptr, T, M, nullptr, hp, &img, &L, &err) == MULTIACT_OK);
    CHECK(same(img.at(L.x0 + 1 * fp, L.y0 + 0 * tp), kLow));
    CHECK(same(img.at(L.x0 + 1 * fp, L.y0 + 1 * tp), kHigh));
    hp.vmax = std::nanf("");
    CHECK(cli::render_heatmaps(a.data(), 1, nullptr, T, M, nullptr, hp, &img, &L, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("heatmap: labels — glyphs pixel by pixel, token names per row, step titles") {
    cli::image img;
    img.init(16, 8, kWhite);
    cli::draw_label(&img, 1, 1, "a", 1, kBlack);  // capital A: .#. / #.# / ### / #.# / #.#
    const char* want[5] = {".#.", "#.#", "###", "#.#", "#.#"};
    int ink = 0;
    for (int y = 0; y < 8; y++)
        for (int x = 0; x < 16; x++) {
            const bool on = same(img.at(x, y), kBlack);
            ink += on;
            if (y >= 1 && y < 6 && x >= 1 && x < 4) CHECK(on == (want[y - 1][x - 1] == '#'));
        }
    CHECK(ink == 10);
    cli::image upper, digits, ref;
    upper.init(40, 12, kWhite);
    img.init(40, 12, kWhite);
    cli::draw_label(&img, 0, 0, "clap", 2, kBlack);
    cli::draw_label(&upper, 0, 0, "CLAP", 2, kBlack);
    CHECK(img.px == upper.px);
    digits.init(40, 12, kWhite);
    ref.init(40, 12, kWhite);
    cli::draw_label(&digits, 0, 0, "49.5", 2, kBlack);  // digits come from render.h's font
    cli::draw_text(&ref, 0, 0, "49.5", 2, kBlack);
    CHECK(digits.px == ref.px);
    CHECK(cli::label_width("[CLS]", 2) == 5 * 8 - 2);
    CHECK(cli::label_width("é", 1) == 3);  // one code point
    CHECK(cli::label_width("", 3) == 0);

    const int T = 12, M = 4;
    std::vector<float> a((size_t)T * M, 0.25f);
    const int32_t step = 37;
    cli::heatmap_layout L;
    multiact_error err{};
    REQUIRE(cli::render_heatmaps(a.data(), 1, &step, T, M, kTokens, cli::heatmap_params(), &img, &L, &err) == MULTIACT_OK);
    const int tp = cli::heatmap_params().token_px;
    for (int j = 0; j < M; j++) {
        const bool has = ink_in(img, 0, L.y0 + j * tp, L.x0 - 2, L.y0 + (j + 1) * tp);
        CHECK_MESSAGE(has == (kTokens[j][0] != '\0'), "token row ", j);
    }
    CHECK(ink_in(img, L.x0, 0, L.x0 + L.panel_w, L.y0 - 2));            // "t=37" above the panel
    CHECK(ink_in(img, L.x0, L.y0 + L.panel_h + 2, L.x0 + 8, L.height));  // frame 0 under it
    // The same figure without labels has no ink left of the panel.
    REQUIRE(cli::render_heatmaps(a.data(), 1, nullptr, T, M, nullptr, cli::heatmap_params(), &img, &L, &err) == MULTIACT_OK);
    CHECK(!ink_in(img, 0, L.y0, L.x0 - 2, L.y0 + L.panel_h));
    CHECK(!ink_in(img, L.x0, 0, L.width, L.y0 - 2));
}

TEST_CASE("heatmap: bad input is an error, not a crash") {
    std::vector<float> a(12, 0.0f);
    cli::image img;
    multiact_error err{};
    cli::heatmap_params hp;
    CHECK(cli::render_heatmaps(nullptr, 1, nullptr, 3, 4, nullptr, hp, &img, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(cli::render_heatmaps(a.data(), 1, nullptr, 3, 0, nullptr, hp, &img, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("tokens") != std::string::npos);
    CHECK(cli::render_heatmaps(a.data(), 0, nullptr, 3, 4, nullptr, hp, &img, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    hp.frame_px = 0;
    CHECK(cli::render_heatmaps(a.data(), 1, nullptr, 3, 4, nullptr, hp, &img, nullptr, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("frame_px") != std::string::npos);
    hp = cli::heatmap_params();
    hp.frame_px = 64;
    hp.token_px = 256;
    hp.max_cols = 4096;
    std::vector<float> big((size_t)64 * 4096, 0.0f);
    CHECK(cli::render_heatmaps(big.data(), 64, nullptr, 4096, 1, nullptr, hp, &img, nullptr, &err) ==
          MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("too large") != std::string::npos);
    // All-zero or NaN maps still draw (the scale falls back to 0..1).
    std::vector<float> z(12, std::nanf(""));
    cli::heatmap_layout L;
    REQUIRE(cli::render_heatmaps(z.data(), 1, nullptr, 3, 4, nullptr, cli::heatmap_params(), &img, &L, &err) == MULTIACT_OK);
    CHECK(L.vmin == 0.0f);
    CHECK(L.vmax == 1.0f);
    CHECK(same(img.at(L.x0, L.y0), kLow));
}
