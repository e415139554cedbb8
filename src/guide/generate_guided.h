// generate_guided.h — the guided generation entry points beyond model.h's
// generate_guided: a run that stops part-way (the early decision of test-time
// scaling, docs/method.md §4).
#pragma once

#include "model/model.h"

namespace multiact {

// Runs guided generation (fixed θ) of n samples up to step t_stop (0 <= t_stop
// <= guidance->tstop, so every guided step has run) and stops before that
// step's posterior update: x_t [n][T][263] receives x_{t_stop} (normalized
// features) and x0 [n][T][263] its CFG prediction x̂0 (normalized).
multiact_status generate_guided_until(multiact_session* session, const char* const* prompts, const uint64_t* seeds, int32_t n,
                                      const multiact_generate_params* params, const multiact_guidance_params* guidance,
                                      int32_t t_stop, float* x_t, float* x0, multiact_error* err);

}  // namespace multiact
