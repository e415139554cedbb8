// args.cpp — option parsing for the multiact tool (see args.h).
#include "args.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

namespace cli {

bool parse(int argc, char** argv, int first, const std::vector<option>& opts, parsed* out, std::string* why) {
    bool only_positional = false;
    for (int i = first; i < argc; i++) {
        const char* a = argv[i];
        if (only_positional || a[0] != '-' || a[1] == '\0') {
            out->positional.push_back(a);
            continue;
        }
        if (std::strcmp(a, "--") == 0) { only_positional = true; continue; }
        if (std::strcmp(a, "-h") == 0 || std::strcmp(a, "--help") == 0) { out->help = true; continue; }
        std::string name = a;
        const char* value = nullptr;
        const size_t eq = name.find('=');
        if (eq != std::string::npos) {
            value = a + eq + 1;
            name.resize(eq);
        }
        const option* o = nullptr;
        for (const auto& c : opts)
            if (name == c.name) o = &c;
        if (!o) {
            *why = "unknown option '" + name + "' (see --help)";
            return false;
        }
        if (o->metavar) {
            if (!value) {
                if (i + 1 >= argc) {
                    *why = name + " needs a value (" + o->metavar + ")";
                    return false;
                }
                value = argv[++i];
            }
        } else if (value) {
            *why = name + " takes no value";
            return false;
        }
        if (!o->set(value, why)) return false;
    }
    return true;
}

void print_help(FILE* f, const char* usage, const char* about, const std::vector<option>& opts) {
    std::fprintf(f, "usage: %s\n\n%s\n", usage, about);
    if (opts.empty()) return;
    std::fprintf(f, "\noptions:\n");
    for (const auto& o : opts) {
        std::string left = std::string(o.name) + (o.metavar ? std::string(" ") + o.metavar : "");
        std::fprintf(f, "  %-22s %s\n", left.c_str(), o.help);
    }
    std::fprintf(f, "  %-22s %s\n", "-h, --help", "show this help");
}

bool to_int(const char* opt, const char* s, long long lo, long long hi, long long* out, std::string* why) {
    char* end = nullptr;
    errno = 0;
    const long long v = std::strtoll(s, &end, 10);
    if (!*s || *end || errno == ERANGE) {
        *why = std::string(opt) + ": '" + s + "' is not an integer";
        return false;
    }
    if (v < lo || v > hi) {
        *why = std::string(opt) + ": " + s + " is outside " + std::to_string(lo) + ".." + std::to_string(hi);
        return false;
    }
    *out = v;
    return true;
}

bool to_u64(const char* opt, const char* s, uint64_t* out, std::string* why) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(s, &end, 10);
    if (!*s || *end || errno == ERANGE || s[0] == '-') {
        *why = std::string(opt) + ": '" + s + "' is not an integer in 0.." + std::to_string(UINT64_MAX);
        return false;
    }
    *out = v;
    return true;
}

bool to_float(const char* opt, const char* s, double lo, double hi, double* out, std::string* why) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (!*s || *end || !std::isfinite(v)) {
        *why = std::string(opt) + ": '" + s + "' is not a finite number";
        return false;
    }
    if (v < lo || v > hi) {
        char buf[160];
        std::snprintf(buf, sizeof buf, "%s: %s is outside %g..%g", opt, s, lo, hi);
        *why = buf;
        return false;
    }
    *out = v;
    return true;
}

bool to_int_list(const char* opt, const char* s, long long lo, long long hi, std::vector<long long>* out,
                 std::string* why) {
    const std::string all = s;
    size_t begin = 0;
    for (;;) {
        const size_t end = std::min(all.find(',', begin), all.size());
        const std::string item = all.substr(begin, end - begin);
        if (item.empty()) {
            *why = std::string(opt) + ": '" + all + "' has an empty item (expected e.g. 49,48,10)";
            return false;
        }
        long long v = 0;
        if (!to_int(opt, item.c_str(), lo, hi, &v, why)) return false;
        out->push_back(v);
        if (end == all.size()) return true;
        begin = end + 1;
    }
}

bool to_step_rule(const char* opt, const char* s, int* out, std::string* why) {
    const std::string v = s;
    if (v == "raw") *out = 0;
    else if (v == "normalized") *out = 1;
    else {
        *why = std::string(opt) + ": '" + v + "' is not raw (the paper's x - eta grad) or normalized (x - eta |x| grad/|grad|)";
        return false;
    }
    return true;
}

bool to_compute(const char* opt, const char* s, int* out, std::string* why) {
    const std::string v = s;
    if (v == "storage") *out = 0;
    else if (v == "bf16") *out = 1;
    else {
        *why = std::string(opt) + ": '" + v + "' is not storage (the weight type's own arithmetic) or bf16 (bf16 dot products)";
        return false;
    }
    return true;
}

}  // namespace cli
