// fuzz_args.cpp — feeds bytes as a command line to the multiact tool's option
// parser (examples/cli/args.cpp): NUL-separated arguments after
// "multiact generate", parsed against a table with every kind of option the
// commands use (integers, u64, floats, integer lists, strings, flags, and the
// real ParamGate options of multiact_mode.cpp), then each argument through the
// value converters alone. Parsed values must lie in their ranges; a refusal
// must say why. Seeds: test/fuzz/seeds/args.
#include <vector>

#include "examples/cli/args.h"
#include "examples/cli/multiact_mode.h"
#include "fuzz_common.h"

namespace multiact_fuzz {
namespace args_target {

struct values {
    long long frames = 0, samples = 1, tstop = 47;
    double seconds = 0, eta = 0.02;
    uint64_t seed = 10;
    std::vector<long long> tokens;
    std::string out, word;
    bool render = true;
};

std::vector<cli::option> table(values* v) {
    using namespace cli;
    return {
        {"--frames", "N", "frames", [v](const char* s, std::string* w) { return to_int("--frames", s, 1, 196, &v->frames, w); }},
        {"--samples", "N", "samples", [v](const char* s, std::string* w) { return to_int("--samples", s, 1, 32, &v->samples, w); }},
        {"--tstop", "T", "t stop", [v](const char* s, std::string* w) { return to_int("--tstop", s, -1, 999, &v->tstop, w); }},
        {"--seconds", "S", "seconds", [v](const char* s, std::string* w) { return to_float("--seconds", s, 0.05, 9.8, &v->seconds, w); }},
        {"--eta", "E", "eta", [v](const char* s, std::string* w) { return to_float("--eta", s, 0.0, 1000.0, &v->eta, w); }},
        {"--seed", "K", "seed", [v](const char* s, std::string* w) { return to_u64("--seed", s, &v->seed, w); }},
        {"--token", "N", "tokens", [v](const char* s, std::string* w) { return to_int_list("--token", s, 0, 511, &v->tokens, w); }},
        {"--out", "DIR", "out",
         [v](const char* s, std::string* w) {
             if (!*s) { *w = "--out: the folder name is empty"; return false; }
             v->out = s;
             return true;
         }},
        {"--word", "W", "word", [v](const char* s, std::string*) { v->word = s; return true; }},
        {"--no-render", nullptr, "flag", [v](const char*, std::string*) { v->render = false; return true; }},
    };
}

void converters(const char* s) {
    std::string why;
    long long i = 0;
    if (cli::to_int("--x", s, -5, 1000, &i, &why) ? (i < -5 || i > 1000) : why.empty()) broken("to_int");
    uint64_t u = 0;
    why.clear();
    if (!cli::to_u64("--x", s, &u, &why) && why.empty()) broken("to_u64", "no reason");
    double d = 0;
    why.clear();
    if (cli::to_float("--x", s, -1.5, 1e6, &d, &why) ? !(d >= -1.5 && d <= 1e6) : why.empty()) broken("to_float");
    std::vector<long long> list;
    why.clear();
    if (cli::to_int_list("--x", s, 0, 63, &list, &why)) {
        for (long long x : list)
            if (x < 0 || x > 63) broken("to_int_list", "item out of range");
        if (list.empty()) broken("to_int_list", "accepted an empty list");
    } else if (why.empty()) {
        broken("to_int_list", "no reason");
    }
}

}  // namespace args_target

int args(const uint8_t* data, size_t size) {
    std::vector<std::string> words = {"multiact", "generate"};
    std::string cur;
    for (size_t i = 0; i < size; i++) {
        if (data[i] == 0) { words.push_back(cur); cur.clear(); }
        else cur += (char)data[i];
    }
    if (size) words.push_back(cur);
    if (words.size() > 258) words.resize(258);
    std::vector<char*> argv;
    for (auto& w : words) argv.push_back(&w[0]);
    argv.push_back(nullptr);
    args_target::values v;
    cli::multiact_options mo;
    std::vector<cli::option> opts = args_target::table(&v);
    cli::add_multiact_options(&opts, &mo);
    cli::parsed p;
    std::string why;
    if (cli::parse((int)words.size(), argv.data(), 2, opts, &p, &why)) {
        if (v.frames != 0 && (v.frames < 1 || v.frames > 196)) broken("parse", "--frames out of range");
        if (v.samples < 1 || v.samples > 32 || v.tstop < -1 || v.tstop > 999) broken("parse", "an integer out of range");
        if (v.seconds != 0 && !(v.seconds >= 0.05 && v.seconds <= 9.8)) broken("parse", "--seconds out of range");
        for (long long t : v.tokens)
            if (t < 0 || t > 511) broken("parse", "--token out of range");
        if (mo.candidates < 1 || mo.candidates > MULTIACT_MAX_CANDIDATES) broken("parse", "--candidates out of range");
        if (p.positional.size() > words.size() - 2) broken("parse", "more positionals than arguments");
        std::string why2;
        if (!cli::check_multiact_options(mo, &why2) && why2.empty()) broken("check_multiact_options", "no reason");
        static FILE* null_out = std::fopen("/dev/null", "w");
        if (p.help && null_out) cli::print_help(null_out, "multiact generate [options] PROMPT", "fuzz", opts);
    } else if (why.empty()) {
        broken("parse", "refused without a reason");
    }
    for (size_t i = 2; i < words.size() && i < 10; i++) args_target::converters(words[i].c_str());
    return 0;
}

}  // namespace multiact_fuzz

#ifndef MULTIACT_FUZZ_NO_MAIN
extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) { return multiact_fuzz::args(data, size); }
#endif
