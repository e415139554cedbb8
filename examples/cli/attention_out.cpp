// attention_out.cpp — collecting and writing exported attention maps (see attention_out.h).
#include "attention_out.h"

#include <algorithm>
#include <cstring>
#include <functional>

#include "draw/heatmap.h"
#include "draw/png.h"

namespace cli {

void attention_capture_init(attention_capture* c, int32_t n_samples, int32_t n_frames, int32_t n_tokens,
                            const std::vector<int32_t>& steps, int32_t diffusion_steps) {
    c->n_samples = n_samples;
    c->n_frames = n_frames;
    c->n_tokens = n_tokens;
    c->steps = steps;
    std::sort(c->steps.begin(), c->steps.end(), std::greater<int32_t>());
    c->slot.assign((size_t)std::max(diffusion_steps, 0), -1);
    for (size_t k = 0; k < c->steps.size(); k++)
        if (c->steps[k] >= 0 && c->steps[k] < diffusion_steps) c->slot[(size_t)c->steps[k]] = (int32_t)k;
    c->maps.assign((size_t)n_samples * c->steps.size() * n_frames * n_tokens, 0.0f);
    c->got.assign((size_t)n_samples * c->steps.size(), 0);
    c->bad_shape = 0;
}

void attention_collect(void* user, int32_t t, int32_t sample, const float* map, int32_t n_frames, int32_t n_tokens) {
    attention_capture& c = *static_cast<attention_capture*>(user);
    if (t < 0 || t >= (int32_t)c.slot.size() || c.slot[(size_t)t] < 0) return;  // a step not asked for
    if (sample < 0 || sample >= c.n_samples || n_frames != c.n_frames || n_tokens != c.n_tokens) {
        c.bad_shape++;
        return;
    }
    const size_t k = (size_t)sample * c.steps.size() + (size_t)c.slot[(size_t)t];
    const size_t per = (size_t)n_frames * n_tokens;
    std::memcpy(c.maps.data() + k * per, map, per * sizeof(float));
    c.got[k] = 1;
}

multiact_status write_attention(const std::string& dir, const attention_capture& c, const std::vector<std::string>& tokens,
                          bool png, std::vector<std::string>* written, multiact_error* err) {
    const int32_t K = (int32_t)c.steps.size();
    if (c.bad_shape > 0)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "attention export: %d maps had an unexpected shape", (int)c.bad_shape);
    for (size_t i = 0; i < c.got.size(); i++)
        if (!c.got[i])
            return fail(err, MULTIACT_ERR_INVALID_ARG, "attention export: no map for sample %d at step %d",
                            (int)(i / (size_t)K), (int)c.steps[i % (size_t)K]);
    if ((int32_t)tokens.size() != c.n_tokens)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "attention export: %d token strings for %d tokens",
                        (int)tokens.size(), (int)c.n_tokens);

    std::string text;
    for (int32_t t : c.steps) text += std::to_string(t) + "\n";
    const std::string steps_path = dir + "/steps.txt";
    multiact_status st = multiact_write_file(steps_path.c_str(), text.data(), text.size(), err);
    if (st != MULTIACT_OK) return st;
    written->push_back(steps_path);
    text.clear();
    for (const auto& s : tokens) text += s + "\n";
    const std::string tokens_path = dir + "/tokens.txt";
    if ((st = multiact_write_file(tokens_path.c_str(), text.data(), text.size(), err)) != MULTIACT_OK) return st;
    written->push_back(tokens_path);

    std::vector<const char*> labels;
    for (const auto& s : tokens) labels.push_back(s.c_str());
    cli::heatmap_params hp;
    if (K == 1) {
        hp.frame_px = std::min(8, std::max(1, 480 / c.n_frames));
        hp.token_px = 16;
    } else {
        hp.frame_px = std::min(4, std::max(1, 240 / c.n_frames));
        hp.token_px = 12;
        hp.max_cols = 10;
    }
    const size_t per_sample = (size_t)K * c.n_frames * c.n_tokens;
    for (int32_t s = 0; s < c.n_samples; s++) {
        char name[40];
        std::snprintf(name, sizeof name, "/attention_s%02d", (int)s);
        const float* maps = c.maps.data() + (size_t)s * per_sample;
        const int64_t shape[3] = {K, c.n_frames, c.n_tokens};
        const std::string npy = dir + name + ".npy";
        if ((st = multiact_write_npy_f32(npy.c_str(), maps, shape, 3, err)) != MULTIACT_OK) return st;
        written->push_back(npy);
        if (!png) continue;
        cli::image img;
        if ((st = cli::render_heatmaps(maps, K, c.steps.data(), c.n_frames, c.n_tokens, labels.data(), hp, &img, nullptr,
                                      err)) != MULTIACT_OK)
            return st;
        const std::string pic = dir + name + ".png";
        if ((st = write_png(pic.c_str(), img, err)) != MULTIACT_OK) return st;
        written->push_back(pic);
    }
    return MULTIACT_OK;
}

}  // namespace cli
