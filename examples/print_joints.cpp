// print_joints.cpp — the smallest program that embeds multiact.
//   g++ -std=c++17 -O2 -I. examples/print_joints.cpp build/libmultiact.a -pthread -o print_joints
//   ./print_joints models/demo.mact "a person walks backward while waving his right hand"
#include <cstdio>
#include <vector>

#include "multiact.hpp"

int main(int argc, char** argv) {
    if (argc < 3) { std::fprintf(stderr, "usage: %s MODEL PROMPT\n", argv[0]); return 2; }
    ma_error err;
    ma_model* model = ma_model_load(argv[1], ma_model_default_params(), &err);
    if (!model) { std::fprintf(stderr, "%s\n", err.message); return 1; }
    ma_session* session = ma_session_create(model, ma_session_default_params(), &err);
    if (!session) { std::fprintf(stderr, "%s\n", err.message); ma_model_free(model); return 1; }

    ma_generate_params gp = ma_generate_default_params();
    std::vector<float> joints((size_t)gp.n_frames * MA_N_JOINTS * 3);
    const char* prompt = argv[2];
    const uint64_t seed = 10;
    int rc = 0;
    if (ma_generate(session, &prompt, &seed, 1, &gp, nullptr, joints.data(), &err) != MA_OK) {
        std::fprintf(stderr, "%s\n", err.message);
        rc = 1;
    } else {
        for (int f = 0; f < gp.n_frames; f += 20) {  // one line per second: pelvis and head
            const float* j = &joints[(size_t)f * MA_N_JOINTS * 3];
            std::printf("t=%4.1fs pelvis (%6.3f %6.3f %6.3f) head (%6.3f %6.3f %6.3f)\n", f / 20.0, j[0], j[1],
                        j[2], j[45], j[46], j[47]);
        }
    }
    ma_session_free(session);
    ma_model_free(model);
    return rc;
}
