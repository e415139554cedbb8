// cmd_eval.cpp — `multiact eval`: MultiAct's deviation (dual MM-dist, docs/method.md §3)
// of generated motions against a prompt, with the T2M evaluator.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "args.h"
#include "commands.h"

namespace cli {

namespace {

// Plain .npy reader for '<f4' / '<f8' arrays [N][T][263] or [T][263], C order.
bool read_features(const std::string& path, std::vector<float>* out, int* n, int* t, std::string* why) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) { *why = "cannot open " + path; return false; }
    std::vector<unsigned char> b;
    unsigned char buf[65536];
    size_t k;
    while ((k = std::fread(buf, 1, sizeof buf, f)) > 0) b.insert(b.end(), buf, buf + k);
    std::fclose(f);
    if (b.size() < 10 || std::memcmp(b.data(), "\x93NUMPY", 6) != 0) { *why = path + " is not a .npy file"; return false; }
    size_t hl, off;
    if (b[6] == 1) { hl = b[8] | (b[9] << 8); off = 10; }
    else if (b.size() >= 12) { hl = b[8] | (b[9] << 8) | ((size_t)b[10] << 16) | ((size_t)b[11] << 24); off = 12; }
    else { *why = path + ": truncated header"; return false; }
    if (off + hl > b.size()) { *why = path + ": truncated header"; return false; }
    const std::string h(reinterpret_cast<const char*>(b.data() + off), hl);
    const bool f4 = h.find("'<f4'") != std::string::npos, f8 = h.find("'<f8'") != std::string::npos;
    if (!f4 && !f8) { *why = path + ": expected float32 or float64 data (a results.npy pickle is not accepted here)"; return false; }
    if (h.find("'fortran_order': False") == std::string::npos) { *why = path + ": Fortran order not supported"; return false; }
    const size_t p = h.find("'shape': (");
    if (p == std::string::npos) { *why = path + ": no shape"; return false; }
    std::vector<long long> shape;
    const char* s = h.c_str() + p + 10;
    while (*s && *s != ')') {
        char* e;
        const long long v = std::strtoll(s, &e, 10);
        if (e == s) { s++; continue; }
        shape.push_back(v);
        s = e;
    }
    if (shape.size() == 2) shape.insert(shape.begin(), 1);
    if (shape.size() != 3 || shape[2] != MULTIACT_N_FEATURES || shape[0] < 1 || shape[1] < 1) {
        *why = path + ": expected features [N][T][263] or [T][263]";
        return false;
    }
    const size_t count = (size_t)(shape[0] * shape[1] * shape[2]), es = f4 ? 4 : 8;
    if (off + hl + count * es > b.size()) { *why = path + ": truncated data"; return false; }
    out->resize(count);
    const unsigned char* d = b.data() + off + hl;
    for (size_t i = 0; i < count; i++) {
        if (f4) std::memcpy(&(*out)[i], d + 4 * i, 4);
        else { double v; std::memcpy(&v, d + 8 * i, 8); (*out)[i] = (float)v; }
    }
    *n = (int)shape[0];
    *t = (int)shape[1];
    return true;
}

}  // namespace

int cmd_eval(int argc, char** argv, int first) {
    std::string evaluator, motion, features, prompt;
    long long frames = 0;
    const std::vector<option> opts = {
        {"--evaluator", "FILE", "T2M evaluator container (weights_converter/convert.py t2m)",
         [&](const char* v, std::string*) { evaluator = v; return true; }},
        {"--prompt", "TEXT", "the prompt the motions were generated from",
         [&](const char* v, std::string*) { prompt = v; return true; }},
        {"--features", "FILE", "un-normalized HumanML3D features, a plain .npy [N][T][263] (what generate writes as features.npy)",
         [&](const char* v, std::string*) { features = v; return true; }},
        {"--motion", "FILE", "a results.npy from generate: its joints cannot be scored, so the features.npy beside it is read",
         [&](const char* v, std::string*) { motion = v; return true; }},
        {"--frames", "N", "score only the first N frames of each motion (4..196; default all)",
         [&](const char* v, std::string* why) { return to_int("--frames", v, 4, MULTIACT_MAX_FRAMES, &frames, why); }},
    };
    parsed pa;
    std::string why;
    const char* usage_s = "multiact eval --evaluator E (--features features.npy | --motion results.npy) --prompt TEXT";
    const char* about =
        "Prints MultiAct's deviation err = sqrt(MMdist(prefix)^2 + MMdist(suffix)^2) per motion, with the\n"
        "prompt split at the first ' while ' (else ' as ', else ' and '); a prompt without one is scored whole.\n"
        "MM-dist is the T2M evaluator's Euclidean text-motion distance (HumanML3D scale, about 3-10).\n"
        "The evaluator reads 263-d features, not joints: results.npy only holds joints, so --motion uses the\n"
        "features.npy that `multiact generate` writes in the same folder.";
    if (!parse(argc, argv, first, opts, &pa, &why)) return complain(2, "%s", why.c_str());
    if (pa.help) { print_help(stdout, usage_s, about, opts); return 0; }
    if (evaluator.empty()) return complain(2, "eval: --evaluator is required");
    if (prompt.empty()) return complain(2, "eval: --prompt is required");
    if (features.empty() && motion.empty()) return complain(2, "eval: give --features FILE or --motion results.npy");
    if (features.empty()) {
        const size_t slash = motion.find_last_of('/');
        features = (slash == std::string::npos ? std::string() : motion.substr(0, slash + 1)) + "features.npy";
    }
    std::vector<float> x;
    int n = 0, T = 0;
    if (!read_features(features, &x, &n, &T, &why))
        return complain(1, "eval: %s%s", why.c_str(), motion.empty() ? "" : " (needed because results.npy holds joints only)");
    if (frames > 0 && frames > T) return complain(2, "eval: --frames %lld exceeds the %d frames in %s", frames, T, features.c_str());
    const int use = frames > 0 ? (int)frames : T;
    std::vector<float> xs((size_t)n * use * MULTIACT_N_FEATURES);
    for (int i = 0; i < n; i++)
        std::memcpy(xs.data() + (size_t)i * use * MULTIACT_N_FEATURES, x.data() + (size_t)i * T * MULTIACT_N_FEATURES,
                    (size_t)use * MULTIACT_N_FEATURES * sizeof(float));
    multiact_error err{};
    multiact_evaluator* ev = multiact_evaluator_load(evaluator.c_str(), nullptr, &err);
    if (!ev) return complain(1, "eval: %s", err.message);
    std::vector<const char*> prompts((size_t)n, prompt.c_str());
    std::vector<multiact_deviation> dev((size_t)n);
    const multiact_status st = multiact_eval_deviation(ev, prompts.data(), xs.data(), n, use, dev.data(), &err);
    multiact_evaluator_free(ev);
    if (st != MULTIACT_OK) return complain(1, "eval: %s", err.message);
    if (dev[0].n_parts == 2)
        std::printf("prompt split at \"%s\": prefix \"%.*s\" | suffix \"%s\"\n", dev[0].split, dev[0].prefix_end,
                    prompt.c_str(), prompt.c_str() + dev[0].suffix_begin);
    else
        std::printf("prompt has no while/as/and: single-part MM-dist of the whole prompt\n");
    double mean = 0;
    for (int i = 0; i < n; i++) {
        if (dev[i].n_parts == 2)
            std::printf("motion %d: dual MM-dist %.4f  (prefix %.4f, suffix %.4f)\n", i, dev[i].dual, dev[i].prefix, dev[i].suffix);
        else
            std::printf("motion %d: MM-dist %.4f (single part)\n", i, dev[i].dual);
        mean += dev[i].dual;
    }
    if (n > 1) std::printf("mean over %d motions: %.4f\n", n, mean / n);
    return 0;
}

}  // namespace cli
