// write_outputs.cpp — writes every output file from deterministic data so that
// test/py/test_outputs.py can check them with numpy and json.
//   write_outputs OUTDIR
// Data (all exactly representable in float32, so Python recomputes them):
//   joints[n][t][j][c]  = ((i * 7919) % 2001 - 1000) / 256,  i = flat index
//   features[n][t][k]   = ((i * 104729) % 4001 - 2000) / 512
//   lengths[r]          = T - (r % 3)
// Files: results.npy/.txt/_len.txt, features.npy [N,T,263], joints.json,
// joints_plain.npy [N,T,22,3] (the library layout, for comparison).
#include <cstdio>
#include <vector>

#include "multiact.hpp"

int main(int argc, char** argv) {
    if (argc != 2) {
        std::fprintf(stderr, "usage: write_outputs OUTDIR\n");
        return 2;
    }
    const std::string dir = argv[1];
    const int S = 3, R = 2, N = S * R, T = 7;
    std::vector<float> joints((size_t)N * T * 66), feat((size_t)N * T * 263);
    for (size_t i = 0; i < joints.size(); i++) joints[i] = (float)((long long)((i * 7919) % 2001) - 1000) / 256.0f;
    for (size_t i = 0; i < feat.size(); i++) feat[i] = (float)((long long)((i * 104729) % 4001) - 2000) / 512.0f;
    const char* prompts[S] = {
        "a person walks backward while waving his right hand",
        "une personne saute \xc2\xab vite \xc2\xbb \xf0\x9f\xa6\x98",
        "\xd1\x87\xd0\xb5\xd0\xbb\xd0\xbe\xd0\xb2\xd0\xb5\xd0\xba says \"hi\" \\ back",
    };
    std::vector<const char*> texts(N);
    std::vector<int64_t> lengths(N);
    std::vector<uint64_t> seeds(N);
    for (int r = 0; r < N; r++) {
        texts[r] = prompts[r % S];
        lengths[r] = T - (r % 3);
        seeds[r] = 10 + (uint64_t)r;
    }
    multiact_results res{};
    res.joints = joints.data();
    res.n_rows = N;
    res.n_frames = T;
    res.texts = texts.data();
    res.lengths = lengths.data();
    res.num_samples = S;
    res.num_repetitions = R;

    multiact_error err{};
    const int64_t jshape[4] = {N, T, 22, 3};
    multiact_status st = multiact_write_results_npy(dir.c_str(), &res, &err);
    if (st == MULTIACT_OK) st = multiact_write_features_npy((dir + "/features.npy").c_str(), feat.data(), N, T, &err);
    if (st == MULTIACT_OK)
        st = multiact_write_joints_json((dir + "/joints.json").c_str(), joints.data(), N, T, texts.data(), seeds.data(), &err);
    if (st == MULTIACT_OK) st = multiact_write_npy_f32((dir + "/joints_plain.npy").c_str(), joints.data(), jshape, 4, &err);
    if (st != MULTIACT_OK) {
        std::fprintf(stderr, "write_outputs: %s\n", err.message);
        return 1;
    }
    return 0;
}
