// test_render.cpp — rasterizer pixels derived by hand, the stick figure's
// layout on screen, and the GIF writer decoded by an independent decoder here.
#include <doctest/doctest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "../examples/cli/draw/gif.h"
#include "../examples/cli/draw/render.h"

namespace {

// A standing T-pose facing +Z (the person's left is +X), metres.
std::vector<float> t_pose() {
    const float p[22][3] = {
        {0, 0.95f, 0},       {0.09f, 0.88f, 0},   {-0.09f, 0.88f, 0},  {0, 1.05f, 0},      {0.10f, 0.50f, 0.02f},
        {-0.10f, 0.50f, 0.02f}, {0, 1.18f, 0},    {0.10f, 0.08f, -0.02f}, {-0.10f, 0.08f, -0.02f}, {0, 1.25f, 0},
        {0.11f, 0.02f, 0.10f}, {-0.11f, 0.02f, 0.10f}, {0, 1.45f, 0}, {0.08f, 1.38f, 0}, {-0.08f, 1.38f, 0},
        {0, 1.62f, 0.02f},   {0.18f, 1.40f, 0},   {-0.18f, 1.40f, 0},  {0.45f, 1.40f, 0},  {-0.45f, 1.40f, 0},
        {0.70f, 1.40f, 0},   {-0.70f, 1.40f, 0},
    };
    return std::vector<float>(&p[0][0], &p[0][0] + 66);
}

bool near_color(cli::rgb8 a, cli::rgb8 b, int tol) {
    return std::abs(a.r - b.r) <= tol && std::abs(a.g - b.g) <= tol && std::abs(a.b - b.b) <= tol;
}

// ---- independent GIF decoder (GIF89a spec, appendix F) ----
struct gif_frame {
    int w = 0, h = 0, delay = -1;
    std::vector<uint8_t> rgb;
};
struct gif_file {
    int w = 0, h = 0;
    bool loops = false;
    std::vector<gif_frame> frames;
};

bool lzw_decode(const std::vector<uint8_t>& data, int mcs, size_t n_out, std::vector<uint8_t>* out) {
    const int clear = 1 << mcs, eoi = clear + 1;
    std::vector<int> prefix(4096, -1), suffix(4096, 0), length(4096, 0);
    for (int i = 0; i < clear; i++) { suffix[i] = i; length[i] = 1; }
    int width = mcs + 1, avail = eoi + 1, old = -1;
    size_t bitpos = 0;
    std::vector<uint8_t> tmp;
    out->clear();
    for (;;) {
        if (bitpos + width > data.size() * 8) return false;
        int code = 0;
        for (int b = 0; b < width; b++, bitpos++) code |= ((data[bitpos >> 3] >> (bitpos & 7)) & 1) << b;
        if (code == clear) { width = mcs + 1; avail = eoi + 1; old = -1; continue; }
        if (code == eoi) break;
        if (code > avail || (old < 0 && code >= clear)) return false;
        int cur = code == avail ? old : code;
        tmp.clear();
        for (int c = cur; c >= 0; c = prefix[c]) tmp.push_back((uint8_t)suffix[c]);
        const uint8_t first = tmp.back();
        out->insert(out->end(), tmp.rbegin(), tmp.rend());
        if (code == avail) out->push_back(first);
        if (old >= 0 && avail < 4096) {
            prefix[avail] = old;
            suffix[avail] = first;
            length[avail] = length[old] + 1;
            avail++;
            if (avail == (1 << width) && width < 12) width++;
        }
        old = code;
    }
    return out->size() == n_out;
}

bool decode_gif(const std::string& path, gif_file* g, std::string* why) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) { *why = "cannot open"; return false; }
    std::vector<uint8_t> b;
    int ch;
    while ((ch = std::fgetc(f)) != EOF) b.push_back((uint8_t)ch);
    std::fclose(f);
    size_t p = 0;
    auto u8 = [&]() -> int { return p < b.size() ? b[p++] : -1; };
    auto u16 = [&]() { int lo = u8(); int hi = u8(); return lo | hi << 8; };
    if (b.size() < 13 || std::string(b.begin(), b.begin() + 6) != "GIF89a") { *why = "no GIF89a header"; return false; }
    p = 6;
    g->w = u16();
    g->h = u16();
    const int flags = u8();
    u8(); u8();
    std::vector<uint8_t> gct;
    if (flags & 0x80) { const int n = 3 << ((flags & 7) + 1); gct.assign(b.begin() + p, b.begin() + p + n); p += n; }
    int delay = -1;
    for (;;) {
        const int intro = u8();
        if (intro == 0x3b) return true;
        if (intro == 0x21) {
            const int label = u8();
            std::vector<uint8_t> body;
            for (int n = u8(); n > 0; n = u8()) { body.insert(body.end(), b.begin() + p, b.begin() + p + n); p += n; }
            if (label == 0xf9 && body.size() == 4) delay = body[1] | body[2] << 8;
            if (label == 0xff && body.size() >= 14 && std::string(body.begin(), body.begin() + 11) == "NETSCAPE2.0")
                g->loops = body[11] == 1 && body[12] == 0 && body[13] == 0;
            continue;
        }
        if (intro != 0x2c) { *why = "unexpected block"; return false; }
        const int x = u16(), y = u16(), w = u16(), h = u16(), fl = u8();
        if (x != 0 || y != 0 || w != g->w || h != g->h || (fl & 0x40)) { *why = "unexpected frame geometry"; return false; }
        std::vector<uint8_t> pal = gct;
        if (fl & 0x80) { const int n = 3 << ((fl & 7) + 1); pal.assign(b.begin() + p, b.begin() + p + n); p += n; }
        const int mcs = u8();
        std::vector<uint8_t> data;
        for (int n = u8(); n > 0; n = u8()) { data.insert(data.end(), b.begin() + p, b.begin() + p + n); p += n; }
        std::vector<uint8_t> idx;
        if (!lzw_decode(data, mcs, (size_t)w * h, &idx)) { *why = "LZW stream is invalid"; return false; }
        gif_frame fr;
        fr.w = w; fr.h = h; fr.delay = delay;
        for (uint8_t i : idx) {
            if ((size_t)i * 3 + 2 >= pal.size()) { *why = "index outside palette"; return false; }
            fr.rgb.insert(fr.rgb.end(), pal.begin() + i * 3, pal.begin() + i * 3 + 3);
        }
        g->frames.push_back(fr);
        if (p > b.size()) { *why = "truncated"; return false; }
    }
}

}  // namespace

TEST_CASE("render: an anti-aliased horizontal line covers exactly its pixels") {
    cli::image img;
    img.init(20, 12, cli::rgb8{0, 0, 0});
    // Width 1 along the centres of row 5, x from 2 to 12: row 5 pixels 2..11 are
    // fully covered, the round caps half-cover pixels 1 and 12, nothing else.
    cli::draw_line(&img, 2.0f, 5.5f, 12.0f, 5.5f, 1.0f, cli::rgb8{200, 100, 50});
    for (int y = 0; y < 12; y++) {
        for (int x = 0; x < 20; x++) {
            CAPTURE(x);
            CAPTURE(y);
            const cli::rgb8 c = img.at(x, y);
            if (y == 5 && x >= 2 && x <= 11) CHECK((c.r == 200 && c.g == 100 && c.b == 50));
            else if (y == 5 && (x == 1 || x == 12)) CHECK((c.r == 100 && c.g == 50 && c.b == 25));
            else CHECK((c.r == 0 && c.g == 0 && c.b == 0));
        }
    }
}

TEST_CASE("render: discs, clipping and alpha") {
    cli::image img;
    img.init(16, 16, cli::rgb8{100, 100, 100});
    cli::draw_disc(&img, 8.0f, 8.0f, 3.0f, cli::rgb8{0, 0, 0});
    CHECK(img.at(7, 7).r == 0);   // centre pixels
    CHECK(img.at(8, 8).r == 0);
    CHECK(img.at(8, 6).r == 0);   // centre (8.5, 6.5): distance 1.58 from (8, 8)
    CHECK(img.at(4, 4).r == 100); // centre (4.5, 4.5): distance 4.95
    CHECK(img.at(0, 0).r == 100);
    CHECK(img.at(12, 8).r == 100);  // centre 12.5: distance 4.5
    // A line far outside the image and a non-finite one change nothing.
    const auto before = img.px;
    cli::draw_line(&img, -1e9f, -1e9f, -1e8f, -5e8f, 3.0f, cli::rgb8{255, 0, 0});
    cli::draw_line(&img, NAN, 2.0f, 5.0f, 5.0f, 3.0f, cli::rgb8{255, 0, 0});
    CHECK(img.px == before);
    // Half alpha over grey 100 with white gives 178 (100 + 155 * 0.5 rounded).
    cli::draw_disc(&img, 2.5f, 13.5f, 1.0f, cli::rgb8{255, 255, 255}, 0.5f);
    CHECK(img.at(2, 13).r == 178);
}

TEST_CASE("render: camera puts the look-at point at the image centre, up is up") {
    const float target[3] = {1.0f, 0.8f, -2.0f};
    const cli::camera cam = cli::camera_look(target, 35.0f, 14.0f, 4.0f, 40.0f, 200, 100);
    float x, y, d;
    REQUIRE(cam.project(target, &x, &y, &d));
    CHECK(x == doctest::Approx(100.0f));
    CHECK(y == doctest::Approx(50.0f));
    CHECK(d == doctest::Approx(4.0f));
    const float above[3] = {1.0f, 1.8f, -2.0f};
    REQUIRE(cam.project(above, &x, &y, &d));
    CHECK(y < 50.0f);
    // focal = 50 / tan(20 deg); a point 1 m up at 4 m depth (nearly) rises by about focal/4 px
    CHECK(50.0f - y == doctest::Approx(50.0f / std::tan(20.0f * 3.14159265f / 180) / 4).epsilon(0.1));
    const float behind[3] = {cam.eye[0] - cam.fwd[0], cam.eye[1] - cam.fwd[1], cam.eye[2] - cam.fwd[2]};
    CHECK_FALSE(cam.project(behind, &x, &y, &d));
}

TEST_CASE("render: T-pose stick figure has the head above the pelvis and coloured sides") {
    const auto J = t_pose();
    cli::image img;
    multiact_error err{};
    REQUIRE(cli::render_frame(J.data(), 1, 0, 240, 300, &img, &err) == MULTIACT_OK);
    const cli::camera cam = cli::figure_camera(J.data(), 1, 0, 240, 300);
    float hx, hy, px, py, lx, ly, rx, ry, d;
    REQUIRE(cam.project(&J[3 * 15], &hx, &hy, &d));
    REQUIRE(cam.project(&J[0], &px, &py, &d));
    REQUIRE(cam.project(&J[3 * 20], &lx, &ly, &d));
    REQUIRE(cam.project(&J[3 * 21], &rx, &ry, &d));
    CHECK(hy < py - 60);                   // head well above the pelvis on screen
    CHECK(lx > rx + 60);                   // facing the camera: the left hand is on the right
    // the midpoint of each forearm is painted in its side's colour
    float mx, my;
    const float lm[3] = {0.575f, 1.40f, 0}, rm[3] = {-0.575f, 1.40f, 0};
    REQUIRE(cam.project(lm, &mx, &my, &d));
    CHECK(near_color(img.at((int)mx, (int)my), cli::color_left, 12));
    REQUIRE(cam.project(rm, &mx, &my, &d));
    CHECK(near_color(img.at((int)mx, (int)my), cli::color_right, 12));
    // the head disc is the centre colour; a corner stays background
    CHECK(near_color(img.at((int)hx, (int)hy), cli::color_centre, 12));
    CHECK(near_color(img.at(2, 2), cli::color_background, 0));
}

TEST_CASE("render: filmstrip size and argument errors") {
    std::vector<float> J;
    for (int t = 0; t < 30; t++) {
        auto p = t_pose();
        for (int j = 0; j < 22; j++) p[3 * j + 2] += 0.05f * t;
        J.insert(J.end(), p.begin(), p.end());
    }
    cli::image img;
    multiact_error err{};
    REQUIRE(cli::render_filmstrip(J.data(), 1, 30, 6, 100, 120, &img, &err) == MULTIACT_OK);
    CHECK(img.w == 600);
    CHECK(img.h == 120);
    REQUIRE(cli::render_filmstrip(J.data(), 1, 3, 6, 100, 120, &img, &err) == MULTIACT_OK);
    CHECK(img.w == 300);  // never more keys than frames
    CHECK(cli::render_filmstrip(J.data(), 1, 30, 0, 100, 120, &img, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(cli::render_filmstrip(nullptr, 1, 30, 6, 100, 120, &img, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(cli::render_frame(J.data(), 30, 30, 100, 100, &img, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("frame 30") != std::string::npos);
    CHECK(cli::render_frame(J.data(), 30, 0, 8, 100, &img, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("gif: frames decode pixel-exact with an independent LZW decoder") {
    const int W = 97, H = 61;
    // frame 0: 256 colours of pseudo-random noise (fills the LZW table, forces clears)
    // frame 1: two colours (the smallest code size); frame 2: one flat colour.
    std::vector<std::vector<uint8_t>> frames(3, std::vector<uint8_t>((size_t)W * H * 3));
    uint32_t s = 12345;
    for (int i = 0; i < W * H; i++) {
        s = s * 1103515245u + 12345u;
        const int c = (s >> 16) & 0xff;
        frames[0][3 * i] = (uint8_t)c;
        frames[0][3 * i + 1] = (uint8_t)(255 - c);
        frames[0][3 * i + 2] = (uint8_t)(c * 7);
        const bool on = ((i % W) / 5 + (i / W) / 3) % 2;
        frames[1][3 * i] = on ? 250 : 10;
        frames[1][3 * i + 1] = on ? 20 : 30;
        frames[1][3 * i + 2] = on ? 40 : 200;
        frames[2][3 * i] = 7;
        frames[2][3 * i + 1] = 8;
        frames[2][3 * i + 2] = 9;
    }
    char dir[] = "/tmp/multiact_test_gif_XXXXXX";
    REQUIRE(mkdtemp(dir) != nullptr);
    const std::string path = std::string(dir) + "/a.gif";
    cli::gif_writer gw;
    multiact_error err{};
    REQUIRE(gw.open(path.c_str(), W, H, 5, &err) == MULTIACT_OK);
    for (const auto& f : frames) REQUIRE(gw.add_frame(f.data(), &err) == MULTIACT_OK);
    REQUIRE(gw.close(&err) == MULTIACT_OK);
    gif_file g;
    std::string why;
    REQUIRE_MESSAGE(decode_gif(path, &g, &why), why);
    CHECK(g.w == W);
    CHECK(g.h == H);
    CHECK(g.loops);
    REQUIRE(g.frames.size() == 3);
    for (int k = 0; k < 3; k++) {
        CAPTURE(k);
        CHECK(g.frames[k].delay == 5);
        CHECK(g.frames[k].rgb == frames[k]);
    }
    std::remove(path.c_str());
    rmdir(dir);
}

TEST_CASE("gif: LZW round trip across code widths, and more than 256 colours") {
    // Long runs and random data at every minimum code size.
    for (int mcs = 2; mcs <= 8; mcs++) {
        CAPTURE(mcs);
        std::vector<uint8_t> idx(20000);
        uint32_t s = 99u + (uint32_t)mcs;
        for (size_t i = 0; i < idx.size(); i++) {
            s = s * 1664525u + 1013904223u;
            idx[i] = (uint8_t)(i < 8000 ? (i / 700) % (1 << mcs) : (s >> 24) % (1 << mcs));
        }
        std::string blocks;
        cli::gif_lzw(idx.data(), idx.size(), mcs, &blocks);
        std::vector<uint8_t> data;
        size_t p = 0;
        while (p < blocks.size() && blocks[p] != 0) {
            const size_t n = (uint8_t)blocks[p];
            REQUIRE(p + 1 + n <= blocks.size());
            data.insert(data.end(), blocks.begin() + p + 1, blocks.begin() + p + 1 + n);
            p += 1 + n;
        }
        CHECK(p == blocks.size() - 1);  // ends with the zero-length block
        std::vector<uint8_t> back;
        REQUIRE(lzw_decode(data, mcs, idx.size(), &back));
        CHECK(back == idx);
    }
    // A smooth gradient of 4096 colours maps each pixel to a colour within one 5-bit bin.
    std::vector<uint8_t> rgb(64 * 64 * 3), idx(64 * 64);
    for (int i = 0; i < 64 * 64; i++) {
        rgb[3 * i] = (uint8_t)(i % 64 * 4);
        rgb[3 * i + 1] = (uint8_t)(i / 64 * 4);
        rgb[3 * i + 2] = 128;
    }
    uint8_t pal[768];
    const int n = cli::gif_palette(rgb.data(), 64 * 64, pal, idx.data());
    CHECK(n == 256);
    int worst = 0;
    for (int i = 0; i < 64 * 64; i++)
        for (int k = 0; k < 3; k++) worst = std::max(worst, std::abs(pal[3 * idx[i] + k] - rgb[3 * i + k]));
    MESSAGE("worst channel error with 4096 colours: ", worst);
    CHECK(worst <= 8);  // 16 colours per box of a 4x4 grid of step 4
}
