// timeline.h — STMC timelines (docs/timeline.md): text intervals on body-part
// tracks, the plan of crops that one denoiser batch evaluates per step, and the
// pieces that stitch the crops' x̂0 back into one whole-timeline x̂0.
// Parsing and planning use the heap (before the first step); the per-step work
// (timeline_gather / timeline_stitch) touches only caller buffers.
#pragma once

#include <string>
#include <vector>

#include "core/common.h"

struct multiact_model;
struct multiact_session;

namespace multiact {

// STMC's five body parts, in its order (nv-tlabs/stmc src/bptools.py BODY_PARTS_LST).
enum tl_part : int32_t { TL_LEFT_ARM = 0, TL_RIGHT_ARM = 1, TL_LEGS = 2, TL_HEAD = 3, TL_SPINE = 4, TL_PARTS = 5 };
constexpr uint32_t TL_ALL_PARTS = 31;
constexpr int32_t  TL_MAX_INTERVALS = 256;
constexpr int32_t  TL_MAX_FRAMES = 12000;  // 10 minutes at 20 fps
constexpr int32_t  TL_MAX_TEXT = 1024;     // bytes of one interval's text

const char* tl_part_name(int32_t part);
// "left arm", "torso", "right hand", … (STMC's names and aliases) -> bit mask; 0 if unknown.
uint32_t tl_part_from_name(const std::string& name);
// The body parts a sentence names (docs/timeline.md §1); legs when it names none.
uint32_t tl_guess_parts(const std::string& text);

struct tl_interval {
    std::string text;
    double      start_s = 0, end_s = 0;  // as given
    int32_t     start = 0, end = 0;      // frames, int(20 * s) as STMC, [start, end)
    uint32_t    parts = 0;               // bit (1 << tl_part)
};

struct tl_timeline {
    std::vector<tl_interval> iv;  // in the order given
};

// Adds one interval after checking it alone and against the others (empty,
// negative, no or unknown part, text, overlap on a shared body part).
multiact_status tl_add(tl_timeline* tl, const std::string& text, double start_s, double end_s, uint32_t parts,
                       multiact_error* err);
// STMC's file format: one interval per line "text # start # end # part # part …";
// blank lines and lines starting with '//' are skipped (one timeline per call).
multiact_status tl_parse_lines(tl_timeline* tl, const char* text, multiact_error* err);
// The CLI form "START:END text [# part # part …]" (seconds); parts guessed when absent.
multiact_status tl_parse_spec(tl_timeline* tl, const char* spec, multiact_error* err);

enum tl_mode : int32_t { TL_STMC = 0, TL_ONETEXT = 1, TL_SINGLETRACK = 2 };

struct tl_crop {
    int32_t start = 0;  // first frame of the crop in the timeline
    int32_t len = 0;    // frames of the crop that are used (the window may be longer)
    int32_t text = -1;  // index into tl_plan::texts; -1 = unconditional (a transition)
};

// One span of one body part: out frames [out0, out1) of the timeline take crop
// frames [crop0, crop0 + out1 - out0), added (sign +1) or subtracted (-1).
struct tl_piece {
    int32_t part = 0, crop = 0, out0 = 0, out1 = 0, crop0 = 0, sign = 1;
};

// Crops of one denoiser call: batch slots [first, first + count), each on len frames.
struct tl_group {
    int32_t first = 0, count = 0, len = 0;
};

struct tl_plan {
    int32_t n_frames = 0;       // frames of the output motion
    int32_t window = 0;         // longest window a crop is evaluated on
    int32_t buffer_frames = 0;  // x_t / x̂0 frames: n_frames + the tail the last windows reach into
    int32_t n_transitions = 0;
    std::vector<std::string> texts;   // conditional crops' prompts (crop i < texts.size() has text i)
    std::vector<tl_crop>     crops;   // texts first, then one unconditional crop per transition
    std::vector<tl_piece>    pieces;  // per part: its text pieces in time order, then its transitions
    // The batch: crop k sits in slot[k], its window of win[k] frames at frame row off[k] of
    // the batch buffers; groups of equal windows are one denoiser call each (one group
    // unless every crop runs on its own length, window = -1).
    std::vector<int32_t>     slot, win;
    std::vector<int64_t>     off;
    std::vector<tl_group>    groups;
    int64_t                  batch_rows = 0;  // sum of win
    // The simplified timeline actually planned (onetext / singletrack rewrite it).
    tl_timeline              planned;
    // owner[f * TL_PARTS + p]: interval of `planned` that drives part p at frame f (before the overlap).
    std::vector<int32_t>     owner;
};

// Cut, SINC assignment, overlap extension, transitions (STMC process_timeline).
// overlap: frames of temporal overlap (STMC interval_overlap, 10 = 0.5 s);
// window: 0 = the longest crop, else at least that; -1 = every crop on its own frames
// (one call per distinct length); max_window bounds it (MDM's 196).
multiact_status tl_make_plan(const tl_timeline& tl, tl_mode mode, int32_t overlap, int32_t window, int32_t max_window,
                             tl_plan* plan, multiact_error* err);

// part of each of the 263 HumanML3D features (docs/timeline.md §3).
const uint8_t* tl_feature_parts();

// Copies each crop's window of x [buffer_frames][263] into xb [batch_rows][263].
void tl_gather(const tl_plan& plan, const float* x, float* xb);
// x0 [buffer_frames][263] from the crops' predictions pred [batch_rows][263]
// (conditional crops: CFG x̂0; unconditional crops: the unconditional branch).
void tl_stitch(const tl_plan& plan, const float* pred, float* x0);

// multiact_generate_timeline (timeline_generate.cpp).
struct tl_run_params {
    float          guidance = 2.5f;
    const float*   noise = nullptr;  // [1 + steps][buffer_frames][263]
    multiact_progress_fn progress = nullptr;
    void*          progress_user = nullptr;
};
multiact_status tl_generate(multiact_session* s, const tl_plan& plan, uint64_t seed, const tl_run_params& rp, float* features,
                            float* joints, multiact_error* err);

}  // namespace multiact
