// outputs.cpp — writes the results of one generation (see outputs.h).
#include "outputs.h"

#include "draw/gif.h"
#include "draw/render.h"
#include "draw/png.h"

namespace cli {

multiact_status write_outputs(const std::string& dir, const generation& g, bool render, std::vector<std::string>* written,
                        multiact_error* err) {
    const int32_t n = (int32_t)g.seeds.size(), T = g.n_frames;
    std::vector<const char*> texts((size_t)n, g.prompt.c_str());

    multiact_results r{};
    r.joints = g.joints.data();
    r.n_rows = n;
    r.n_frames = T;
    r.texts = texts.data();
    r.lengths = nullptr;
    r.num_samples = n;
    r.num_repetitions = 1;
    multiact_status st = multiact_write_results_npy(dir.c_str(), &r, err);
    if (st != MULTIACT_OK) return st;
    written->push_back(dir + "/results.npy");

    const std::string feat = dir + "/features.npy";
    if ((st = multiact_write_features_npy(feat.c_str(), g.features.data(), n, T, err)) != MULTIACT_OK) return st;
    written->push_back(feat);

    const std::string js = dir + "/joints.json";
    if ((st = multiact_write_joints_json(js.c_str(), g.joints.data(), n, T, texts.data(), g.seeds.data(), err)) != MULTIACT_OK) return st;
    written->push_back(js);

    // Rotations for rigs: sampleNN.bvh, rest pose from the motion (docs/motion_export.md).
    const size_t per = (size_t)T * MULTIACT_N_JOINTS * 3;
    for (int32_t s = 0; s < n; s++) {
        char name[32];
        std::snprintf(name, sizeof name, "/sample%02d.bvh", (int)s);
        const std::string path = dir + name;
        if ((st = multiact_write_bvh(path.c_str(), g.joints.data() + s * per, T, &g.bvh, err)) != MULTIACT_OK) return st;
        written->push_back(path);
    }
    if (!render) return MULTIACT_OK;

    cli::image img;
    if ((st = cli::render_filmstrip(g.joints.data(), n, T, 6, 240, 320, &img, err)) != MULTIACT_OK) return st;
    const std::string png = dir + "/filmstrip.png";
    if ((st = write_png(png.c_str(), img, err)) != MULTIACT_OK) return st;
    written->push_back(png);

    for (int32_t s = 0; s < n; s++) {
        char name[32];
        std::snprintf(name, sizeof name, "/sample%02d.gif", (int)s);
        const std::string path = dir + name;
        cli::gif_writer gw;
        if ((st = gw.open(path.c_str(), 256, 320, 100 / MULTIACT_FPS, err)) != MULTIACT_OK) return st;
        for (int32_t t = 0; t < T; t++) {
            if ((st = cli::render_frame(g.joints.data() + s * per, T, t, 256, 320, &img, err)) != MULTIACT_OK) return st;
            if ((st = gw.add_frame(img.px.data(), err)) != MULTIACT_OK) return st;
        }
        if ((st = gw.close(err)) != MULTIACT_OK) return st;
        written->push_back(path);
    }
    return MULTIACT_OK;
}

}  // namespace cli
