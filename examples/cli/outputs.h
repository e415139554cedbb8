// outputs.h — the files `multiact generate` writes into its output folder.
#pragma once

#include <string>
#include <vector>

#include "multiact.hpp"

namespace cli {

struct generation {
    std::string           prompt;
    std::vector<uint64_t> seeds;     // one per sample
    int32_t               n_frames = 0;
    std::vector<float>    features;  // [n][T][263]
    std::vector<float>    joints;    // [n][T][22][3]
    multiact_bvh_params   bvh = multiact_bvh_default_params();  // of sampleNN.bvh
};

// results.npy (+ .txt, _len.txt), features.npy, joints.json, sampleNN.bvh and,
// when render is set, filmstrip.png and sampleNN.gif. Appends each written path to *written.
multiact_status write_outputs(const std::string& dir, const generation& g, bool render, std::vector<std::string>* written,
                        multiact_error* err);

}  // namespace cli
