// progress.cpp — stderr progress bar with elapsed time and ETA (see progress.h).
#include "progress.h"

#include <csignal>
#include <cstdio>
#include <unistd.h>

namespace cli {

namespace {
volatile std::sig_atomic_t g_cancel = 0;
void on_sigint(int) { g_cancel = 1; }
}  // namespace

void progress_begin(progress* p, const char* label) {
    p->label = label;
    p->tty = isatty(2) != 0;
    p->start = std::chrono::steady_clock::now();
    p->last = -1;
    g_cancel = 0;
    std::signal(SIGINT, on_sigint);
}

int progress_step(int32_t step, int32_t n_steps, void* user) {
    progress* p = static_cast<progress*>(user);
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - p->start).count();
    // step counts completed steps, 1..n_steps (as the sampler reports them).
    const int done = step < 0 ? 0 : (step > n_steps ? n_steps : step);
    if (p->tty && n_steps > 0) {
        const int width = 30;
        const int fill = (int)((long long)done * width / n_steps);
        char bar[width + 1];
        for (int i = 0; i < width; i++) bar[i] = i < fill ? '#' : '.';
        bar[width] = '\0';
        const double eta = done > 0 ? el / done * (n_steps - done) : 0.0;
        std::fprintf(stderr, "\r%s [%s] %3d/%d  %5.1fs  eta %4.1fs ", p->label, bar, done, n_steps, el, eta);
        std::fflush(stderr);
    }
    p->last = done;
    return g_cancel ? 1 : 0;
}

double progress_end(progress* p) {
    const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - p->start).count();
    if (p->tty && p->last >= 0) std::fprintf(stderr, "\n");
    std::signal(SIGINT, SIG_DFL);
    return el;
}

}  // namespace cli
