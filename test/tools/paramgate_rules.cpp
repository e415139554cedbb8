// paramgate_rules.cpp — writes and reads ParamGate rules files with the
// library so that test/py/test_paramgate_file.py can check them against
// weights_converter/mact.py.
//   paramgate_rules write PATH   deterministic rules (below), via paramgate_write_file
//   paramgate_rules write2 PATH  the same with step_rule 1 (normalized): a version-2 file
//   paramgate_rules dump PATH    paramgate_read_file, every field as one JSON object on stdout
// The rules written (every value exact in its storage type, so Python recomputes them):
//   model_hash 0x8000000000000001, token_mode 1, keep_backbone true, eta 0.375, iters 18,
//   layers {2, 5, 7}, steps {48, 47, 46, -1}, kappa {-1.5, 0.25, 0.25}, dim 24,
//   5 references: prompts PROMPTS[r], layer layers[r % 3],
//   emb[r][i] = ((r * dim + i) * 37 % 201 - 100) / 64
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "paramgate/paramgate.h"

using namespace multiact;

namespace {

const char* const PROMPTS[5] = {
    "a person walks backward while waving his right hand",
    "une personne saute \xc2\xab vite \xc2\xbb \xf0\x9f\xa6\x98",
    "",
    "\xd1\x87\xd0\xb5\xd0\xbb\xd0\xbe\xd0\xb2\xd0\xb5\xd0\xba says \"hi\" \\ back",
    "someone jumps",
};

paramgate_rules sample() {
    paramgate_rules g;
    g.model_hash = 0x8000000000000001ull;
    g.token_mode = 1;
    g.keep_backbone = true;
    g.eta = 0.375f;
    g.iters = 18;
    g.layers = {2, 5, 7};
    g.steps = {48, 47, 46, -1};
    g.kappa = {-1.5f, 0.25f, 0.25f};
    g.dim = 24;
    std::vector<float> e((size_t)g.dim);
    for (int r = 0; r < 5; r++) {
        for (int i = 0; i < g.dim; i++) e[(size_t)i] = (float)((r * g.dim + i) * 37 % 201 - 100) / 64.0f;
        g.add_reference(PROMPTS[r], g.layers[(size_t)(r % 3)], e.data());
    }
    return g;
}

uint32_t bits(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

void ints(const char* key, const std::vector<int32_t>& v) {
    std::printf("\"%s\": [", key);
    for (size_t i = 0; i < v.size(); i++) std::printf(i ? ", %d" : "%d", (int)v[i]);
    std::printf("], ");
}

void dump(const paramgate_rules& g) {
    std::printf("{\"model_hash\": \"%016llx\", \"token_mode\": %u, \"keep_backbone\": %s, \"eta_bits\": %u, \"iters\": %d, ",
                (unsigned long long)g.model_hash, g.token_mode, g.keep_backbone ? "true" : "false", bits(g.eta), (int)g.iters);
    std::printf("\"step_rule\": %u, ", g.step_rule);
    ints("layers", g.layers);
    ints("steps", g.steps);
    std::printf("\"kappa_bits\": [");
    for (size_t i = 0; i < g.kappa.size(); i++) std::printf(i ? ", %u" : "%u", bits(g.kappa[i]));
    std::printf("], \"dim\": %d, ", (int)g.dim);
    ints("ref_layers", g.ref_layer);
    std::printf("\"ref_prompts_hex\": [");  // bytes as hex: no escaping question
    for (size_t r = 0; r < g.ref_prompts.size(); r++) {
        std::printf(r ? ", \"" : "\"");
        for (unsigned char c : g.ref_prompts[r]) std::printf("%02x", c);
        std::printf("\"");
    }
    std::printf("], \"ref_emb_f16\": [");
    for (size_t i = 0; i < g.ref_emb.size(); i++) std::printf(i ? ", %u" : "%u", (unsigned)g.ref_emb[i]);
    std::printf("]}\n");
}

}  // namespace

int main(int argc, char** argv) {
    const bool write1 = argc == 3 && std::strcmp(argv[1], "write") == 0;
    const bool write2 = argc == 3 && std::strcmp(argv[1], "write2") == 0;
    if (argc != 3 || (!write1 && !write2 && std::strcmp(argv[1], "dump") != 0)) {
        std::fprintf(stderr, "usage: paramgate_rules write|write2|dump PATH\n");
        return 2;
    }
    multiact_error err{};
    if (write1 || write2) {
        paramgate_rules g = sample();
        if (write2) g.step_rule = 1;
        if (paramgate_write_file(argv[2], g, &err) != MULTIACT_OK) {
            std::fprintf(stderr, "%s\n", err.message);
            return 1;
        }
        return 0;
    }
    paramgate_rules g;
    if (paramgate_read_file(argv[2], &g, &err) != MULTIACT_OK) {
        std::fprintf(stderr, "status %d: %s\n", (int)err.status, err.message);
        return 1;
    }
    dump(g);
    return 0;
}
