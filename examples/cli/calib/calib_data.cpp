// calib_data.cpp — dataset CSV, pruning table and scatter plot (see calib_data.h).
#include "calib_data.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <set>
#include <unistd.h>

#include "paramgate_fit.h"
#include "../draw/render.h"
#include "../draw/png.h"

namespace cli {

namespace {

const char* const HEADER = "prompt,kind,token,word,cand,class,layer,tstop,seed,prefix,suffix,dual";

void put_quoted(FILE* f, const std::string& s) {
    std::fputc('"', f);
    for (char c : s) {
        if (c == '"') std::fputc('"', f);
        std::fputc(c, f);
    }
    std::fputc('"', f);
}

// Splits one CSV line; false when a quote is unterminated.
bool split(const std::string& line, std::vector<std::string>* out) {
    out->clear();
    std::string cur;
    bool q = false;
    for (size_t i = 0; i < line.size(); i++) {
        const char c = line[i];
        if (q) {
            if (c == '"' && i + 1 < line.size() && line[i + 1] == '"') cur += '"', i++;
            else if (c == '"') q = false;
            else cur += c;
        } else if (c == '"') {
            q = true;
        } else if (c == ',') {
            out->push_back(cur);
            cur.clear();
        } else {
            cur += c;
        }
    }
    out->push_back(cur);
    return !q;
}

bool to_i(const std::string& s, int32_t* v) {
    char* e = nullptr;
    const long x = std::strtol(s.c_str(), &e, 10);
    if (s.empty() || *e) return false;
    *v = (int32_t)x;
    return true;
}
bool to_f(const std::string& s, float* v) {
    char* e = nullptr;
    *v = std::strtof(s.c_str(), &e);
    return !s.empty() && !*e && std::isfinite(*v);
}

}  // namespace

bool read_dataset(const std::string& path, std::map<calib_key, calib_row>* rows, std::string* why) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return true;
    std::string text;
    char buf[65536];
    size_t k;
    while ((k = std::fread(buf, 1, sizeof buf, f)) > 0) text.append(buf, k);
    std::fclose(f);
    size_t at = 0;
    int line_no = 0;
    std::vector<std::string> c;
    while (at < text.size()) {
        const size_t nl = text.find('\n', at);
        if (nl == std::string::npos) break;  // torn last line: recomputed
        std::string line = text.substr(at, nl - at);
        at = nl + 1;
        line_no++;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line_no == 1) {
            if (line != HEADER) {
                *why = path + ": not a calibration dataset (unexpected header)";
                return false;
            }
            continue;
        }
        if (line.empty()) continue;
        calib_row r;
        if (!split(line, &c) || c.size() != 12 || !to_i(c[2], &r.token) || !to_i(c[4], &r.cand) ||
            !to_i(c[6], &r.layer) || !to_i(c[7], &r.tstop) || !to_f(c[9], &r.prefix) || !to_f(c[10], &r.suffix) ||
            !to_f(c[11], &r.dual) || (c[1] != "backbone" && c[1] != "guided")) {
            *why = path + ": line " + std::to_string(line_no) + " is malformed";
            return false;
        }
        r.prompt = c[0];
        r.kind = c[1];
        r.word = c[3];
        r.cls = c[5];
        r.seed = std::strtoull(c[8].c_str(), nullptr, 10);
        (*rows)[key_of(r)] = r;
    }
    return true;
}

FILE* open_dataset(const std::string& path, std::string* why) {
    // A torn last line (an interrupted write) is cut off before appending.
    if (FILE* r = std::fopen(path.c_str(), "rb")) {
        std::string text;
        char buf[65536];
        size_t k;
        while ((k = std::fread(buf, 1, sizeof buf, r)) > 0) text.append(buf, k);
        std::fclose(r);
        if (!text.empty() && text.back() != '\n') {
            const size_t nl = text.rfind('\n');
            if (truncate(path.c_str(), nl == std::string::npos ? 0 : (off_t)(nl + 1)) != 0) {
                *why = "cannot cut the torn last line of " + path;
                return nullptr;
            }
        }
    }
    FILE* f = std::fopen(path.c_str(), "ab");
    if (!f) {
        *why = "cannot open " + path + " for appending";
        return nullptr;
    }
    std::fseek(f, 0, SEEK_END);
    if (std::ftell(f) == 0) std::fprintf(f, "%s\n", HEADER);
    return f;
}

void write_row(FILE* f, const calib_row& r) {
    put_quoted(f, r.prompt);
    std::fprintf(f, ",%s,%d,", r.kind.c_str(), (int)r.token);
    put_quoted(f, r.word);
    std::fprintf(f, ",%d,%s,%d,%d,%llu,%.9g,%.9g,%.9g\n", (int)r.cand, r.cls.c_str(), (int)r.layer, (int)r.tstop,
                 (unsigned long long)r.seed, (double)r.prefix, (double)r.suffix, (double)r.dual);
}

void print_prune_table(FILE* out, const std::vector<calib_row>& rows, double conf) {
    std::vector<float> d;
    std::vector<const calib_row*> g;
    for (const auto& r : rows)
        if (r.kind == "guided") d.push_back(r.dual), g.push_back(&r);
    std::vector<int32_t> cl;
    float c0 = 0, c1 = 0;
    cli::kmeans2(d, &cl, &c0, &c1);
    std::fprintf(out, "k-means (k = 2) on the dual err of %zu guided samples: near centre %.4f, far centre %.4f\n",
                 d.size(), (double)c0, (double)c1);
    std::fprintf(out, "near when >= %.0f%% of a group's samples are in the near cluster, far when <= %.0f%%\n",
                 100 * conf, 100 * (1 - conf));
    auto table = [&](const char* what, auto group_of) {
        std::map<std::string, std::pair<int, int>> acc;  // group -> (near, total)
        for (size_t i = 0; i < g.size(); i++) {
            auto& a = acc[group_of(*g[i])];
            a.first += cl[i] == 0;
            a.second++;
        }
        std::fprintf(out, "\n%-10s %8s %8s  %s\n", what, "samples", "near", "verdict");
        for (const auto& kv : acc) {
            const double f = (double)kv.second.first / kv.second.second;
            std::fprintf(out, "%-10s %8d %7.0f%%  %s\n", kv.first.c_str(), kv.second.second, 100 * f,
                         f >= conf ? "near" : f <= 1 - conf ? "far" : "ambiguous");
        }
    };
    auto pad = [](int32_t v) {  // numeric groups sort as numbers
        char b[16];
        std::snprintf(b, sizeof b, "%3d", (int)v);
        return std::string(b);
    };
    table("layer", [&](const calib_row& r) { return pad(r.layer); });
    table("class", [](const calib_row& r) { return r.cls; });
    table("t̂", [&](const calib_row& r) { return pad(r.tstop); });
}

multiact_status write_scatter_png(const std::string& path, const std::vector<calib_row>& rows, multiact_error* err) {
    // Plot box [X0, X1] x [Y0, Y1] in pixels; the legend sits to the right of it.
    const int W = 720, H = 640, X0 = 70, X1 = 600, Y0 = 20, Y1 = 580;
    cli::image img;
    img.init(W, H, cli::color_background);
    // Each axis spans its data with a 5% margin (the cloud of one prompt is small).
    float lx = INFINITY, hx = -INFINITY, ly = INFINITY, hy = -INFINITY;
    for (const auto& r : rows) {
        lx = std::min(lx, r.prefix), hx = std::max(hx, r.prefix);
        ly = std::min(ly, r.suffix), hy = std::max(hy, r.suffix);
    }
    auto widen = [](float* lo, float* hi) {
        if (!(*lo <= *hi)) *lo = 0, *hi = 1;
        const float span = std::max(*hi - *lo, 1e-6f * std::max(1.0f, std::fabs(*hi)));
        *lo -= 0.05f * span;
        *hi += 0.05f * span;
    };
    widen(&lx, &hx);
    widen(&ly, &hy);
    const float sx = (float)(X1 - X0) / (hx - lx), sy = (float)(Y1 - Y0) / (hy - ly);
    auto px = [&](float v) { return X0 + (v - lx) * sx; };
    auto py = [&](float v) { return Y1 - (v - ly) * sy; };
    draw_line(&img, X0, Y1, X1, Y1, 1.5f, cli::color_centre);
    draw_line(&img, X0, Y1, X0, Y0, 1.5f, cli::color_centre);
    auto label = [](float v, float range, char* lab, size_t n) {  // the 3x5 font: digits, '.', '-'
        std::snprintf(lab, n, range < 0.1f ? "%.4f" : range < 1 ? "%.3f" : range < 10 ? "%.2f" : "%.1f", (double)v);
    };
    for (int k = 0; k <= 4; k++) {
        const float vx = lx + (hx - lx) * (0.1f + 0.2f * k), vy = ly + (hy - ly) * (0.1f + 0.2f * k);
        char lab[32];
        draw_line(&img, px(vx), Y1, px(vx), Y1 + 6, 1.0f, cli::color_centre);
        draw_line(&img, X0 - 6, py(vy), X0, py(vy), 1.0f, cli::color_centre);
        draw_line(&img, px(vx), Y1, px(vx), Y0, 1.0f, cli::color_grid, 0.4f);
        draw_line(&img, X0, py(vy), X1, py(vy), 1.0f, cli::color_grid, 0.4f);
        label(vx, hx - lx, lab, sizeof lab);
        draw_text(&img, (int)px(vx) - 24, Y1 + 12, lab, 2, cli::color_centre);
        label(vy, hy - ly, lab, sizeof lab);
        draw_text(&img, 2, (int)py(vy) - 5, lab, 2, cli::color_centre);
    }
    static const cli::rgb8 pal[] = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40}, {148, 103, 189},
                                   {140, 86, 75},  {227, 119, 194}, {127, 127, 127}, {188, 189, 34}, {23, 190, 207}};
    std::set<int32_t> layers;
    for (const auto& r : rows)
        if (r.kind == "guided") layers.insert(r.layer);
    for (const auto& r : rows) {
        const bool bb = r.kind != "guided";
        const cli::rgb8 c = bb ? cli::color_centre : pal[(size_t)std::max(0, r.layer) % 10];
        draw_disc(&img, px(r.prefix), py(r.suffix), bb ? 4.5f : 3.0f, c, bb ? 1.0f : 0.6f);
    }
    // Legend: a disc per layer with its number; the backbone is the dark disc ("-").
    int y = Y0 + 10;
    for (int32_t l : layers) {
        draw_disc(&img, X1 + 40, (float)y, 5.0f, pal[(size_t)std::max(0, l) % 10]);
        draw_text(&img, X1 + 52, y - 5, std::to_string(l).c_str(), 2, cli::color_centre);
        y += 20;
    }
    draw_disc(&img, X1 + 40, (float)y, 5.0f, cli::color_centre);
    draw_text(&img, X1 + 52, y - 5, "-", 2, cli::color_centre);
    return write_png(path.c_str(), img, err);
}

}  // namespace cli
