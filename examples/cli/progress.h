// progress.h — the progress bar on stderr and Ctrl-C as a cancel request,
// wired to multiact_generate's progress callback.
#pragma once

#include <chrono>
#include <cstdint>

namespace cli {

struct progress {
    const char* label = "denoising";
    bool tty = false;
    std::chrono::steady_clock::time_point start;
    int32_t last = -1;
};

// Starts timing, checks whether stderr is a terminal, installs the SIGINT handler.
void progress_begin(progress* p, const char* label);
// multiact_progress_fn: draws the bar for step of n_steps completed; returns 1 once
// Ctrl-C was pressed.
int progress_step(int32_t step, int32_t n_steps, void* user);
// Ends the bar line; returns the elapsed seconds. Restores SIGINT.
double progress_end(progress* p);

}  // namespace cli
