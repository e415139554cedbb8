// timeline_mode.cpp — `multiact generate` on a timeline (see timeline_mode.h):
// read --at / --timeline, plan (checks), one multiact_generate_timeline call
// per seed, then `generate`'s files and the timeline strip.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include "commands.h"
#include "draw/heatmap.h"
#include "draw/png.h"
#include "draw/render.h"
#include "outputs.h"
#include "paths.h"
#include "progress.h"
#include "timeline_mode.h"

namespace cli {

namespace {

const char* const k_modes[3] = {"stmc", "onetext", "singletrack"};

int mode_index(const std::string& m) {
    for (int i = 0; i < 3; i++)
        if (m == k_modes[i]) return i;
    return -1;
}

const rgb8 k_track_colors[8] = {{66, 133, 244}, {234, 67, 53}, {52, 168, 83}, {251, 188, 5},
                                {171, 71, 188}, {0, 172, 193}, {255, 112, 67}, {124, 179, 66}};

// Rows: one per body part, each frame coloured by the interval driving it, the
// interval's number where its run starts; then "N: text" per interval.
image timeline_strip(const multiact_timeline_plan* plan, int width, const std::vector<int32_t>& keys) {
    multiact_timeline_plan_info info{};
    multiact_timeline_plan_get_info(plan, &info);
    const int T = info.n_frames, P = MULTIACT_BODY_PARTS, row = 22, margin = 100, top = 8, scale = 2;
    std::vector<int32_t> own((size_t)T * P);
    multiact_error err{};
    multiact_timeline_plan_owners(plan, own.data(), &err);
    const int n = info.n_intervals;
    image img;
    img.init(width, top + P * row + 10 + n * 16 + 8, color_background);
    const int bar = width - margin - 8;
    auto xof = [&](int f) { return margin + (int)((int64_t)f * bar / T); };
    for (int p = 0; p < P; p++) {
        const int y0 = top + p * row;
        draw_label(&img, 6, y0 + 5, multiact_body_part_name(p), scale, color_centre);
        for (int f = 0; f < T; f++) {
            const int32_t o = own[(size_t)f * P + p];
            const rgb8 c = o >= 0 ? k_track_colors[o % 8] : color_grid;
            for (int x = xof(f); x < xof(f + 1); x++)
                for (int y = y0 + 1; y < y0 + row - 1; y++) {
                    uint8_t* px = &img.px[((size_t)y * img.w + x) * 3];
                    px[0] = c.r, px[1] = c.g, px[2] = c.b;
                }
            if (o >= 0 && (f == 0 || own[(size_t)(f - 1) * P + p] != o)) {
                char num[16];
                std::snprintf(num, sizeof num, "%d", (int)o);
                draw_text(&img, xof(f) + 3, y0 + 6, num, scale, rgb8{255, 255, 255});
            }
        }
    }
    for (int32_t k : keys) {  // the filmstrip's key frames
        const int x = xof(k);
        for (int y = top; y < top + P * row; y++) {
            uint8_t* px = &img.px[((size_t)y * img.w + std::min(x, img.w - 1)) * 3];
            px[0] = px[1] = px[2] = 20;
        }
    }
    for (int i = 0; i < n; i++) {
        multiact_timeline_interval v{};
        multiact_timeline_plan_get_interval(plan, i, &v, &err);
        char line[160];
        std::snprintf(line, sizeof line, "%d: %.2f-%.2f %s", i, v.start / (double)MULTIACT_FPS, v.end / (double)MULTIACT_FPS,
                      v.text);
        const int y = top + P * row + 10 + i * 16;
        for (int x = margin - 14; x < margin - 4; x++)
            for (int yy = y; yy < y + 10; yy++) {
                uint8_t* px = &img.px[((size_t)yy * img.w + x) * 3];
                const rgb8 c = k_track_colors[i % 8];
                px[0] = c.r, px[1] = c.g, px[2] = c.b;
            }
        draw_label(&img, margin, y, line, scale, color_centre);
    }
    return img;
}

}  // namespace

void add_timeline_options(std::vector<option>* opts, timeline_options* t) {
    opts->push_back({"--at", "\"S:E TEXT\"", "timeline interval from S to E seconds (repeat); body parts guessed, or add '# part # part'",
                     [t](const char* v, std::string*) { t->at.push_back(v); return true; }});
    opts->push_back({"--timeline", "FILE", "timeline in STMC's format: 'text # start # end # part # ...' per line",
                     [t](const char* v, std::string* w) {
                         if (!*v) { *w = "--timeline: the file name is empty"; return false; }
                         t->file = v;
                         return true;
                     }});
    opts->push_back({"--overlap", "S", "timeline: overlap at transitions in seconds, 0..2 (default 0.5)",
                     [t](const char* v, std::string* w) { t->overlap_set = true; return to_float("--overlap", v, 0.0, 2.0, &t->overlap, w); }});
    opts->push_back({"--window", "N", "timeline: frames of every crop's pass, 0 = the longest crop (default), up to 196; -1 = each crop on its own frames",
                     [t](const char* v, std::string* w) { t->window_set = true; return to_int("--window", v, -1, MULTIACT_MAX_FRAMES, &t->window, w); }});
}

bool timeline_requested(const std::string& mode, const timeline_options& t) {
    return mode_index(mode) >= 0 || !t.at.empty() || !t.file.empty() || t.overlap_set || t.window_set;
}

int run_timeline(const timeline_common& c, const timeline_options& t) {
    std::string mode = c.mode == "backbone" ? "stmc" : c.mode;  // --at without --mode
    if (mode_index(mode) < 0)
        return complain(2, "generate: --at/--timeline need --mode stmc, onetext or singletrack (not '%s')", c.mode.c_str());
    if (!c.conflict.empty()) return complain(2, "generate: %s does not apply to a timeline (its length comes from the intervals)", c.conflict.c_str());
    if (t.at.empty() == t.file.empty())
        return complain(2, "generate: --mode %s needs the timeline: --at \"0:4 a person walks\" (repeated) or --timeline FILE",
                        mode.c_str());
    multiact_error err{};
    multiact_timeline* tl = nullptr;
    if (!t.file.empty()) {
        std::ifstream f(t.file);
        if (!f.good()) return complain(1, "generate: --timeline: cannot read '%s'", t.file.c_str());
        std::stringstream ss;
        ss << f.rdbuf();
        tl = multiact_timeline_parse(ss.str().c_str(), &err);
        if (!tl) return complain(2, "generate: --timeline %s: %s", t.file.c_str(), err.message);
    } else {
        tl = multiact_timeline_create(&err);
        if (!tl) return complain(1, "generate: %s", err.message);
        for (const std::string& a : t.at)
            if (multiact_timeline_add_spec(tl, a.c_str(), &err) != MULTIACT_OK) {
                multiact_timeline_free(tl);
                return complain(2, "generate: --at \"%s\": %s", a.c_str(), err.message);
            }
    }
    multiact_timeline_params tp = multiact_timeline_default_params();
    tp.mode = (multiact_timeline_mode)mode_index(mode);
    tp.overlap_s = (float)t.overlap;
    tp.window = (int32_t)t.window;
    tp.guidance_scale = (float)c.guidance;
    multiact_timeline_plan* plan = multiact_timeline_plan_create(tl, &tp, &err);
    if (!plan) {
        multiact_timeline_free(tl);
        return complain(2, "generate: %s", err.message);
    }
    multiact_timeline_plan_info info{};
    multiact_timeline_plan_get_info(plan, &info);
    auto done = [&](int rc) {
        multiact_timeline_plan_free(plan);
        multiact_timeline_free(tl);
        return rc;
    };
    std::string why;
    if (!dirs_creatable(c.out, &why)) return done(complain(1, "generate: --out: %s", why.c_str()));
    multiact_model* model = load_model(c.model.c_str(), c.compute);
    if (!model) return done(1);
    int32_t threads = c.threads;
    if (threads <= 0) threads = (int32_t)std::max(1u, std::min(16u, std::thread::hardware_concurrency()));
    multiact_session_params sp = multiact_session_default_params();
    sp.n_threads = threads;
    sp.max_frames = 1;  // the timeline call sizes its own arenas
    sp.max_guided_layer = -1;
    for (int32_t i = 0; i < info.n_intervals; i++) {  // room for every text's tokens
        multiact_timeline_interval v{};
        multiact_timeline_plan_get_interval(plan, i, &v, &err);
        int32_t nt = 0;
        multiact_tokenize(model, v.text, nullptr, nullptr, 0, &nt, &err);
        sp.max_tokens = std::max(sp.max_tokens, nt);
    }
    multiact_session* session = multiact_session_create(model, &sp, &err);
    if (!session) {
        multiact_model_free(model);
        return done(complain(1, "generate: %s", err.message));
    }
    generation g;
    g.n_frames = info.n_frames;
    g.bvh = c.bvh;
    for (int32_t i = 0; i < info.n_intervals; i++) {
        multiact_timeline_interval v{};
        multiact_timeline_plan_get_interval(plan, i, &v, &err);
        g.prompt += (i ? " | " : "") + std::string(v.text);
    }
    const size_t fe = (size_t)info.n_frames * MULTIACT_N_FEATURES, jo = (size_t)info.n_frames * MULTIACT_N_JOINTS * 3;
    g.features.resize(fe * c.samples);
    g.joints.resize(jo * c.samples);
    progress bar;
    tp.progress = progress_step;
    tp.progress_user = &bar;
    progress_begin(&bar, "denoising");
    multiact_status st = MULTIACT_OK;
    for (int32_t s = 0; s < c.samples && st == MULTIACT_OK; s++) {
        g.seeds.push_back(c.seed + (uint64_t)s);
        st = multiact_generate_timeline(session, tl, g.seeds.back(), &tp, g.features.data() + s * fe, g.joints.data() + s * jo, &err);
    }
    const double secs = progress_end(&bar);
    multiact_session_free(session);
    multiact_model_free(model);
    if (st == MULTIACT_ERR_CANCELLED) return done(complain(130, "generate: cancelled; nothing was written"));
    if (st != MULTIACT_OK) return done(complain(1, "generate: %s", err.message));
    if (!make_dirs(c.out, &why)) return done(complain(1, "generate: %s", why.c_str()));
    std::vector<std::string> written;
    if (write_outputs(c.out, g, c.render, &written, &err) != MULTIACT_OK) return done(complain(1, "generate: %s", err.message));
    if (c.render) {  // filmstrip.png again, with more key frames for long timelines and the strip below
        const int keys = std::max(6, std::min(12, info.n_frames / 30));
        image film;
        if (render_filmstrip(g.joints.data(), c.samples, info.n_frames, keys, 240, 320, &film, &err) != MULTIACT_OK)
            return done(complain(1, "generate: %s", err.message));
        std::vector<int32_t> kf;
        const int nk = std::min(keys, (int)info.n_frames);
        for (int k = 0; k < nk; k++)
            kf.push_back(nk == 1 ? 0 : (int32_t)std::lround((double)k * (info.n_frames - 1) / (nk - 1)));
        const image strip = timeline_strip(plan, film.w, kf);
        image out;
        out.init(film.w, film.h + strip.h, color_background);
        blit(&out, film, 0, 0);
        blit(&out, strip, 0, film.h);
        if (write_png((c.out + "/filmstrip.png").c_str(), out, &err) != MULTIACT_OK)
            return done(complain(1, "generate: %s", err.message));
    }
    std::printf("timeline %s: %d interval%s, %d frames (%.2f s at %d fps)\n", mode.c_str(), (int)info.n_intervals,
                info.n_intervals > 1 ? "s" : "", (int)info.n_frames, info.n_frames / (double)MULTIACT_FPS, MULTIACT_FPS);
    for (int32_t i = 0; i < info.n_intervals; i++) {
        multiact_timeline_interval v{};
        multiact_timeline_plan_get_interval(plan, i, &v, &err);
        std::string parts;
        for (int p = 0; p < MULTIACT_BODY_PARTS; p++)
            if (v.parts & (1u << p)) parts += (parts.empty() ? "" : ", ") + std::string(multiact_body_part_name(p));
        std::printf("  %d: %6.2f-%6.2f s  %-40s [%s]\n", (int)i, v.start / (double)MULTIACT_FPS, v.end / (double)MULTIACT_FPS,
                    v.text, parts.c_str());
    }
    std::printf("plan     %d crops (%d transitions) of %d frames per step, guidance %.2f\n", (int)info.n_crops,
                (int)info.n_transitions, (int)info.window, c.guidance);
    std::printf("time     %.2f s on %d thread%s (%.2f s per sample)\n", secs, (int)threads, threads > 1 ? "s" : "",
                secs / c.samples);
    std::printf("wrote   ");
    for (const auto& w : written) std::printf(" %s", w.c_str());
    std::printf("\n");
    return done(0);
}

}  // namespace cli
