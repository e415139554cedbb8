// print_joints.cpp — the smallest program that embeds multiact.
//   g++ -std=c++17 -O2 -I. examples/print_joints.cpp build/libmultiact.a -pthread -o print_joints
//   ./print_joints models/demo.mact "a person walks backward while waving his right hand"
#include <cstdio>
#include <vector>

#include "multiact.hpp"

int main(int argc, char** argv) {
    if (argc < 3) { std::fprintf(stderr, "usage: %s MODEL PROMPT\n", argv[0]); return 2; }
    multiact_error err;
    multiact_model* model = multiact_model_load(argv[1], multiact_model_default_params(), &err);
    if (!model) { std::fprintf(stderr, "%s\n", err.message); return 1; }
    multiact_session* session = multiact_session_create(model, multiact_session_default_params(), &err);
    if (!session) { std::fprintf(stderr, "%s\n", err.message); multiact_model_free(model); return 1; }

    multiact_generate_params gp = multiact_generate_default_params();
    std::vector<float> joints((size_t)gp.n_frames * MULTIACT_N_JOINTS * 3);
    const char* prompt = argv[2];
    const uint64_t seed = 10;
    int rc = 0;
    if (multiact_generate(session, &prompt, &seed, 1, &gp, nullptr, joints.data(), &err) != MULTIACT_OK) {
        std::fprintf(stderr, "%s\n", err.message);
        rc = 1;
    } else {
        for (int f = 0; f < gp.n_frames; f += 20) {  // one line per second: pelvis and head
            const float* j = &joints[(size_t)f * MULTIACT_N_JOINTS * 3];
            std::printf("t=%4.1fs pelvis (%6.3f %6.3f %6.3f) head (%6.3f %6.3f %6.3f)\n", f / 20.0, j[0], j[1],
                        j[2], j[45], j[46], j[47]);
        }
    }
    multiact_session_free(session);
    multiact_model_free(model);
    return rc;
}
