// cmd_model.cpp — model loading shared by the commands, and `multiact tokens`
// and `multiact info`.
#include <cstdarg>
#include <cstdio>
#include <string>
#include <vector>

#include "args.h"
#include "commands.h"
#include "paths.h"

namespace cli {

int complain(int code, const char* fmt, ...) {
    std::fprintf(stderr, "multiact: ");
    va_list ap;
    va_start(ap, fmt);
    std::vfprintf(stderr, fmt, ap);
    va_end(ap);
    std::fprintf(stderr, "\n");
    return code;
}

multiact_model* load_model(const char* path, int compute) {
    std::string p = path ? path : "";
    if (p.empty()) {
        p = find_default_model();
        if (p.empty()) {
            std::string where;
            for (const auto& c : default_model_candidates()) where += "\n  " + c;
            complain(1, "no model found; looked for:%s\npass one with --model PATH (a .mact file from weights_converter/convert.py)",
                     where.c_str());
            return nullptr;
        }
    } else if (!file_exists(p)) {
        complain(1, "model file '%s' not found", p.c_str());
        return nullptr;
    }
    multiact_error err{};
    multiact_model_params mp = multiact_model_default_params();
    mp.compute = compute;
    multiact_model* m = multiact_model_load(p.c_str(), &mp, &err);
    if (!m) complain(1, "cannot load model '%s': %s", p.c_str(), err.message);
    return m;
}

int cmd_tokens(int argc, char** argv, int first) {
    std::string model;
    const std::vector<option> opts = {
        {"--model", "PATH", "model file (.mact); default models/demo.mact",
         [&](const char* v, std::string*) { model = v; return true; }},
    };
    parsed a;
    std::string why;
    if (!parse(argc, argv, first, opts, &a, &why)) return complain(2, "tokens: %s", why.c_str());
    if (a.help) {
        print_help(stdout, "multiact tokens [--model PATH] \"text\"",
                   "Prints the WordPiece ids of \"[CLS] text [SEP]\", their pieces, the word each came from and its\n"
                   "action-detail class, then the candidate tokens ParamGate chooses from (word, position, class).", opts);
        return 0;
    }
    if (a.positional.empty()) return complain(2, "tokens: give the text to tokenize (see --help)");
    std::string text;
    for (const auto& s : a.positional) text += (text.empty() ? "" : " ") + s;
    multiact_model* m = load_model(model.c_str());
    if (!m) return 1;
    multiact_error err{};
    int32_t n = 0;
    multiact_tokenize(m, text.c_str(), nullptr, nullptr, 0, &n, &err);
    if (n <= 0) {
        multiact_model_free(m);
        return complain(1, "tokens: %s", err.message);
    }
    std::vector<int32_t> ids((size_t)n), words((size_t)n);
    if (multiact_tokenize(m, text.c_str(), ids.data(), words.data(), n, &n, &err) != MULTIACT_OK) {
        multiact_model_free(m);
        return complain(1, "tokens: %s", err.message);
    }
    // Action-detail class of each word (at its first piece) and the candidate order.
    std::vector<multiact_action_token> cls((size_t)n), cand(MULTIACT_MAX_CANDIDATES * 4);
    int32_t n_cls = 0, n_cand = 0;
    multiact_prompt_word_classes(m, text.c_str(), cls.data(), n, &n_cls, nullptr);
    multiact_action_tokens(m, text.c_str(), cand.data(), (int32_t)cand.size(), &n_cand, nullptr);
    std::printf("%d tokens\n%5s %7s %5s  %-14s %s\n", (int)n, "pos", "id", "word", "piece", "class");
    for (int32_t i = 0; i < n; i++) {
        const char* piece = multiact_token_text(m, ids[i]);
        const char* c = "";
        for (int32_t k = 0; k < n_cls && k < n; k++)
            if (cls[(size_t)k].index == i) c = multiact_token_class_name(cls[(size_t)k].cls);
        std::printf("%5d %7d %5d  %-14s %s\n", (int)i, (int)ids[i], (int)words[i], piece ? piece : "?", c);
    }
    std::printf("action-detail candidates (ParamGate's token choices, in order):");
    for (int32_t k = 0; k < n_cand && k < (int32_t)cand.size(); k++)
        std::printf(" %s(pos %d, %s)", cand[(size_t)k].word, (int)cand[(size_t)k].index, multiact_token_class_name(cand[(size_t)k].cls));
    std::printf("%s\n", n_cand ? "" : " none");
    multiact_model_free(m);
    return 0;
}

int cmd_info(int argc, char** argv, int first) {
    std::string model;
    int compute = MULTIACT_COMPUTE_STORAGE;
    const std::vector<option> opts = {
        {"--model", "PATH", "model file (.mact); default models/demo.mact",
         [&](const char* v, std::string*) { model = v; return true; }},
        {"--compute", "MODE", CLI_COMPUTE_HELP,
         [&](const char* v, std::string* w) { return to_compute("--compute", v, &compute, w); }},
    };
    parsed a;
    std::string why;
    if (!parse(argc, argv, first, opts, &a, &why)) return complain(2, "info: %s", why.c_str());
    if (a.help) {
        print_help(stdout, "multiact info [--model PATH] [--compute storage|bf16]", "Prints the architecture and sizes of a model file.", opts);
        return 0;
    }
    if (!a.positional.empty()) return complain(2, "info: unexpected argument '%s'", a.positional[0].c_str());
    multiact_model* m = load_model(model.c_str(), compute);
    if (!m) return 1;
    multiact_model_info info{};
    multiact_status st = multiact_model_get_info(m, &info);
    multiact_model_free(m);
    if (st != MULTIACT_OK) return complain(1, "info: %s", multiact_status_string(st));
    std::printf("architecture     %s\n", info.architecture);
    std::printf("weight type      %s\n", info.weight_type);
    std::printf("compute          %s\n", info.compute == MULTIACT_COMPUTE_BF16 ? "bf16 dot products" : "storage type");
    std::printf("MDM decoder      latent %d, %d layers, %d heads, ff %d\n", (int)info.latent_dim, (int)info.n_layers,
                (int)info.n_heads, (int)info.ff_size);
    std::printf("text encoder     dim %d, %d layers, %d heads, ff %d\n", (int)info.text_dim, (int)info.text_layers,
                (int)info.text_heads, (int)info.text_ff);
    std::printf("vocabulary       %d ids, %d positions\n", (int)info.vocab_size, (int)info.max_positions);
    std::printf("diffusion steps  %d\n", (int)info.diffusion_steps);
    std::printf("weights          %.1f MiB\n", (double)info.weights_bytes / (1024.0 * 1024.0));
    std::printf("file hash        %016llx\n", (unsigned long long)info.file_hash);
    std::printf("library          %s, kernels %s\n", multiact_version_string(), multiact_kernel_name());
    return 0;
}

}  // namespace cli
