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
