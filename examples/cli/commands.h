// commands.h — the subcommands of the multiact tool. Each takes the whole argv
// and the index of its first argument, and returns the process exit status:
// 0 success, 1 failure while running, 2 bad command line, 130 cancelled.
#pragma once

#include "multiact.hpp"

namespace cli {

int cmd_generate(int argc, char** argv, int first);
int cmd_tokens(int argc, char** argv, int first);
int cmd_info(int argc, char** argv, int first);

// Loads --model, or the default model when path is empty, with a compute mode
// (--compute, MULTIACT_COMPUTE_*); prints what went wrong (and how to pass
// --model) and returns nullptr on failure.
multiact_model* load_model(const char* path, int compute = MULTIACT_COMPUTE_STORAGE);
// The --compute option (storage|bf16) writing *compute.
#define CLI_COMPUTE_HELP "matrix arithmetic of the denoiser: storage (default: the weight type's own) or bf16 (bf16 dot products; f32/f16/bf16 files)"

// "multiact: <message>" on stderr; returns code.
int complain(int code, const char* fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

}  // namespace cli
