// bench_util.h — what every bench program reports besides its times.
#pragma once

#include <cstdio>

// Peak resident set size of this process (VmHWM) in MiB, 0 where /proc is absent.
inline double peak_rss_mb() {
    FILE* f = std::fopen("/proc/self/status", "r");
    if (!f) return 0;
    char line[256];
    double kb = 0;
    while (std::fgets(line, sizeof line, f))
        if (std::sscanf(line, "VmHWM: %lf", &kb) == 1) break;
    std::fclose(f);
    return kb / 1024.0;
}

// Resets VmHWM to the current resident set (Linux: "5" into /proc/self/clear_refs),
// so that the next peak_rss_mb() is the peak of what runs in between. False where absent.
inline bool reset_peak_rss() {
    FILE* f = std::fopen("/proc/self/clear_refs", "w");
    if (!f) return false;
    const bool ok = std::fputs("5", f) >= 0;
    return std::fclose(f) == 0 && ok;
}
