// api_timeline.cpp — the C API of multiact.hpp for STMC timelines
// (docs/timeline.md); the algorithm is in src/timeline/. Every entry point runs
// through guarded().
#include <cmath>
#include <cstring>
#include <memory>

#include "api/guard.h"
#include "model/model.h"
#include "timeline/timeline.h"

using namespace multiact;

struct multiact_timeline {
    tl_timeline tl;
};

struct multiact_timeline_plan {
    tl_plan plan;
};

namespace {

multiact_status timeline_make_plan(const multiact_timeline* timeline, const multiact_timeline_params& p, tl_plan* out,
                          multiact_error* err) {
    if (!timeline) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline is null");
    if (!std::isfinite(p.overlap_s) || p.overlap_s < 0 || p.overlap_s > MULTIACT_MAX_FRAMES / (float)MULTIACT_FPS)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: overlap_s %g outside 0..%g s", (double)p.overlap_s,
                    MULTIACT_MAX_FRAMES / (double)MULTIACT_FPS);
    // int(fps * interval_overlap) as STMC's generate.py.
    const int32_t overlap = (int32_t)(MULTIACT_FPS * (double)p.overlap_s);
    int32_t mode;  // read as an int: a caller's out-of-range enum is an error, not UB
    std::memcpy(&mode, &p.mode, sizeof mode);
    if (mode < TL_STMC || mode > TL_SINGLETRACK) return fail(err, MULTIACT_ERR_INVALID_ARG, "timeline: mode %d unknown", (int)mode);
    return tl_make_plan(timeline->tl, (tl_mode)mode, overlap, p.window, MULTIACT_MAX_FRAMES, out, err);
}

void timeline_fill_interval(const tl_interval& v, multiact_timeline_interval* out) {
    out->text = v.text.c_str();
    out->start_s = v.start_s;
    out->end_s = v.end_s;
    out->start = v.start;
    out->end = v.end;
    out->parts = v.parts;
}

}  // namespace

extern "C" const char* multiact_body_part_name(int32_t index) { return tl_part_name(index); }

extern "C" multiact_timeline* multiact_timeline_create(multiact_error* err) {
    return guarded_new<multiact_timeline>(err, "multiact_timeline_create", [&](multiact_timeline** out) {
        *out = new multiact_timeline();
        return MULTIACT_OK;
    });
}

extern "C" multiact_timeline* multiact_timeline_parse(const char* text, multiact_error* err) {
    return guarded_new<multiact_timeline>(err, "multiact_timeline_parse", [&](multiact_timeline** out) {
        std::unique_ptr<multiact_timeline> t(new multiact_timeline());
        const multiact_status st = tl_parse_lines(&t->tl, text, err);
        if (st != MULTIACT_OK) return st;
        *out = t.release();
        return MULTIACT_OK;
    });
}

extern "C" void multiact_timeline_free(multiact_timeline* timeline) { delete timeline; }

extern "C" multiact_status multiact_timeline_add(multiact_timeline* timeline, const char* text, double start_s, double end_s,
                                                 uint32_t parts, multiact_error* err) {
    return guarded(err, "multiact_timeline_add", [&]() {
        if (!timeline || !text) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_add: null timeline or text");
        return tl_add(&timeline->tl, text, start_s, end_s, parts ? parts : tl_guess_parts(text), err);
    });
}

extern "C" multiact_status multiact_timeline_add_spec(multiact_timeline* timeline, const char* spec, multiact_error* err) {
    return guarded(err, "multiact_timeline_add_spec", [&]() {
        if (!timeline) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_add_spec: timeline is null");
        return tl_parse_spec(&timeline->tl, spec, err);
    });
}

extern "C" int32_t multiact_timeline_count(const multiact_timeline* timeline) {
    return timeline ? (int32_t)timeline->tl.iv.size() : 0;
}

extern "C" multiact_status multiact_timeline_get_interval(const multiact_timeline* timeline, int32_t index,
                                                          multiact_timeline_interval* out, multiact_error* err) {
    if (!timeline || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_get_interval: null timeline or out");
    if (index < 0 || index >= (int32_t)timeline->tl.iv.size())
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_get_interval: index %d outside 0..%d", (int)index,
                    (int)timeline->tl.iv.size() - 1);
    timeline_fill_interval(timeline->tl.iv[index], out);
    return MULTIACT_OK;
}

extern "C" multiact_timeline_params multiact_timeline_default_params(void) {
    multiact_timeline_params p{};
    p.mode = MULTIACT_TIMELINE_STMC;
    p.overlap_s = 0.5f;
    p.window = 0;
    p.guidance_scale = 2.5f;
    p.noise = nullptr;
    p.progress = nullptr;
    p.progress_user = nullptr;
    return p;
}

extern "C" multiact_timeline_plan* multiact_timeline_plan_create(const multiact_timeline* timeline,
                                                                 const multiact_timeline_params* params, multiact_error* err) {
    return guarded_new<multiact_timeline_plan>(err, "multiact_timeline_plan_create", [&](multiact_timeline_plan** out) {
        const multiact_timeline_params p = params ? *params : multiact_timeline_default_params();
        std::unique_ptr<multiact_timeline_plan> pl(new multiact_timeline_plan());
        const multiact_status st = timeline_make_plan(timeline, p, &pl->plan, err);
        if (st != MULTIACT_OK) return st;
        *out = pl.release();
        return MULTIACT_OK;
    });
}

extern "C" void multiact_timeline_plan_free(multiact_timeline_plan* plan) { delete plan; }

extern "C" multiact_status multiact_timeline_plan_get_info(const multiact_timeline_plan* plan, multiact_timeline_plan_info* info) {
    if (!plan || !info) return MULTIACT_ERR_INVALID_ARG;
    const tl_plan& p = plan->plan;
    info->n_frames = p.n_frames;
    info->window = p.window;
    info->buffer_frames = p.buffer_frames;
    info->n_crops = (int32_t)p.crops.size();
    info->n_transitions = p.n_transitions;
    info->n_intervals = (int32_t)p.planned.iv.size();
    return MULTIACT_OK;
}

extern "C" multiact_status multiact_timeline_plan_get_interval(const multiact_timeline_plan* plan, int32_t index,
                                                               multiact_timeline_interval* out, multiact_error* err) {
    if (!plan || !out) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_plan_get_interval: null plan or out");
    const tl_timeline& t = plan->plan.planned;
    if (index < 0 || index >= (int32_t)t.iv.size())
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_plan_get_interval: index %d outside 0..%d", (int)index,
                    (int)t.iv.size() - 1);
    timeline_fill_interval(t.iv[index], out);
    return MULTIACT_OK;
}

extern "C" multiact_status multiact_timeline_plan_owners(const multiact_timeline_plan* plan, int32_t* owners, multiact_error* err) {
    if (!plan || !owners) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_plan_owners: null plan or owners");
    const std::vector<int32_t>& o = plan->plan.owner;
    for (size_t i = 0; i < o.size(); i++) owners[i] = o[i];
    return MULTIACT_OK;
}

extern "C" multiact_status multiact_timeline_plan_get_crop(const multiact_timeline_plan* plan, int32_t index, int32_t* start,
                                                           int32_t* length, int32_t* interval, multiact_error* err) {
    if (!plan) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_plan_get_crop: plan is null");
    const std::vector<tl_crop>& c = plan->plan.crops;
    if (index < 0 || index >= (int32_t)c.size())
        return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_timeline_plan_get_crop: index %d outside 0..%d", (int)index,
                    (int)c.size() - 1);
    if (start) *start = c[index].start;
    if (length) *length = c[index].len;
    if (interval) *interval = c[index].text;
    return MULTIACT_OK;
}

extern "C" multiact_status multiact_generate_timeline(multiact_session* session, const multiact_timeline* timeline, uint64_t seed,
                                                      const multiact_timeline_params* params, float* features, float* joints,
                                                      multiact_error* err) {
    return guarded(err, "multiact_generate_timeline", [&]() {
        if (!session) return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_timeline: session is null");
        const multiact_timeline_params p = params ? *params : multiact_timeline_default_params();
        if (!std::isfinite(p.guidance_scale))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "multiact_generate_timeline: guidance_scale is not finite");
        tl_plan plan;
        multiact_status st = timeline_make_plan(timeline, p, &plan, err);
        if (st != MULTIACT_OK) return st;
        tl_run_params rp;
        rp.guidance = p.guidance_scale;
        rp.noise = p.noise;
        rp.progress = p.progress;
        rp.progress_user = p.progress_user;
        return tl_generate(session, plan, seed, rp, features, joints, err);
    });
}
