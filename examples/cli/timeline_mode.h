// timeline_mode.h — `multiact generate --mode stmc|onetext|singletrack` with
// --at "START:END text" (repeated) or --timeline FILE (STMC's format): one
// motion of the whole timeline per seed (docs/timeline.md), the same files as
// `generate` plus a timeline strip under the filmstrip. cmd_generate calls
// add_timeline_options() for the options and run_timeline() when
// timeline_requested().
#pragma once

#include <string>
#include <vector>

#include "multiact.hpp"
#include "args.h"

namespace cli {

struct timeline_options {
    std::vector<std::string> at;  // "START:END text [# part ...]"
    std::string file;             // STMC's "text # start # end # parts" lines
    double      overlap = 0.5;    // seconds
    long long   window = 0;       // frames; 0 = the longest crop, -1 = each crop its own
    bool        overlap_set = false, window_set = false;
};

// --at, --timeline, --overlap, --window.
void add_timeline_options(std::vector<option>* opts, timeline_options* t);
// A timeline mode, or timeline input without a mode (then stmc).
bool timeline_requested(const std::string& mode, const timeline_options& t);

// What `generate` parsed that a timeline run uses or must refuse.
struct timeline_common {
    std::string model, out, mode;
    int compute = 0;  // MULTIACT_COMPUTE_* (--compute)
    uint64_t    seed = 10;
    int32_t     samples = 1, threads = 0;
    double      guidance = 2.5;
    bool        render = true;
    multiact_bvh_params bvh = multiact_bvh_default_params();
    std::string conflict;  // non-empty: an option of `generate` that timelines do not take
};

// Returns the exit code (0, 1 failure, 2 command-line error, 130 cancelled).
int run_timeline(const timeline_common& c, const timeline_options& t);

}  // namespace cli
