// motion_rotations.cpp — multiact_joints_to_rotations on raw float32 joints, for
// test/py (continuity over many generated motions).
//   motion_rotations JOINTS.f32 N_FRAMES motion|standard OUT.f32
// JOINTS.f32: [n][N_FRAMES][22][3]; OUT.f32: [n][N_FRAMES][22][4] (w, x, y, z).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "multiact.hpp"

int main(int argc, char** argv) {
    if (argc != 5) {
        std::fprintf(stderr, "usage: motion_rotations JOINTS.f32 N_FRAMES motion|standard OUT.f32\n");
        return 2;
    }
    const int T = std::atoi(argv[2]);
    const multiact_skeleton sk = std::strcmp(argv[3], "standard") == 0 ? MULTIACT_SKELETON_STANDARD : MULTIACT_SKELETON_MOTION;
    FILE* f = std::fopen(argv[1], "rb");
    if (!f || T < 1) return 1;
    std::vector<float> all;
    float buf[4096];
    size_t got;
    while ((got = std::fread(buf, sizeof(float), 4096, f)) > 0) all.insert(all.end(), buf, buf + got);
    std::fclose(f);
    const size_t per = (size_t)T * MULTIACT_N_JOINTS * 3, n = all.size() / per;
    std::vector<float> out(n * T * MULTIACT_N_JOINTS * 4), off(MULTIACT_N_JOINTS * 3), root((size_t)T * 3);
    for (size_t s = 0; s < n; s++) {
        multiact_error err{};
        if (multiact_joints_to_rotations(all.data() + s * per, T, sk, off.data(), out.data() + s * T * MULTIACT_N_JOINTS * 4,
                                         root.data(), &err) != MULTIACT_OK) {
            std::fprintf(stderr, "motion_rotations: motion %zu: %s\n", s, err.message);
            return 1;
        }
    }
    FILE* o = std::fopen(argv[4], "wb");
    if (!o || std::fwrite(out.data(), sizeof(float), out.size(), o) != out.size()) return 1;
    return std::fclose(o) == 0 ? 0 : 1;
}
