// print_joints.cpp — the smallest program that embeds multiact (the C++ part of
// multiact.hpp: owners that free what they hold, errors as strings).
//   g++ -std=c++17 -O2 -I. examples/print_joints.cpp build/libmultiact.a -pthread -o print_joints
//   ./print_joints models/demo.mact "a person walks backward while waving his right hand"
#include <cstdio>
#include <vector>

#include "multiact.hpp"

int main(int argc, char** argv) {
    if (argc < 3) { std::fprintf(stderr, "usage: %s MODEL PROMPT\n", argv[0]); return 2; }
    multiact::model model;
    multiact::result r = model.load(argv[1]);
    if (!r) { std::fprintf(stderr, "%s\n", r.message.c_str()); return 1; }
    multiact::session session;  // borrows model, so it is declared after it (and freed before it)
    if (!(r = session.create(model))) { std::fprintf(stderr, "%s\n", r.message.c_str()); return 1; }

    std::vector<float> joints;  // [n_frames][22][3]
    if (!(r = session.generate(argv[2], 10, &joints))) { std::fprintf(stderr, "%s\n", r.message.c_str()); return 1; }
    const int n_frames = (int)(joints.size() / (MULTIACT_N_JOINTS * 3));
    for (int f = 0; f < n_frames; f += MULTIACT_FPS) {  // one line per second: pelvis and head
        const float* j = &joints[(size_t)f * MULTIACT_N_JOINTS * 3];
        std::printf("t=%4.1fs pelvis (%6.3f %6.3f %6.3f) head (%6.3f %6.3f %6.3f)\n", (double)f / MULTIACT_FPS, j[0], j[1],
                    j[2], j[45], j[46], j[47]);
    }
    return 0;
}
