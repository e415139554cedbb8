// args.h — command-line options of the multiact tool: a table of options per
// command, parsing with range checks, and help text made from the same table.
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

namespace cli {

struct option {
    const char* name;     // "--frames"
    const char* metavar;  // "N", or nullptr for a flag
    const char* help;
    // Takes the value (nullptr for flags); returns false with *why set.
    std::function<bool(const char* value, std::string* why)> set;
};

struct parsed {
    std::vector<std::string> positional;
    bool help = false;
};

// Parses argv[first..argc): "--name value", "--name=value", flags, "-h/--help",
// "--" ends options. False with a message naming the option on error.
bool parse(int argc, char** argv, int first, const std::vector<option>& opts, parsed* out, std::string* why);
void print_help(FILE* f, const char* usage, const char* about, const std::vector<option>& opts);

// Value converters with the option name and range in their messages.
bool to_int(const char* opt, const char* s, long long lo, long long hi, long long* out, std::string* why);
bool to_u64(const char* opt, const char* s, uint64_t* out, std::string* why);
bool to_float(const char* opt, const char* s, double lo, double hi, double* out, std::string* why);
// A comma-separated list of integers in lo..hi ("49,48,10"), appended to *out.
bool to_int_list(const char* opt, const char* s, long long lo, long long hi, std::vector<long long>* out,
                 std::string* why);
// Guidance step rule by name: "raw" → 0 (MULTIACT_STEP_RAW), "normalized" → 1 (MULTIACT_STEP_NORMALIZED).
bool to_step_rule(const char* opt, const char* s, int* out, std::string* why);
// Compute mode by name: "storage" → MULTIACT_COMPUTE_STORAGE (0), "bf16" → MULTIACT_COMPUTE_BF16 (1).
bool to_compute(const char* opt, const char* s, int* out, std::string* why);

}  // namespace cli
