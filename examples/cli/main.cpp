// main.cpp — `multiact COMMAND ...`: dispatches to the commands.
#include <cstdio>
#include <cstring>

#include "commands.h"

namespace cli {
int cmd_eval(int argc, char** argv, int first);  // cmd_eval.cpp
int cmd_calibrate(int argc, char** argv, int first);  // cmd_calibrate.cpp
}

static void usage(FILE* f) {
    std::fprintf(f,
                 "multiact %s — text to human motion (MDM + DistilBERT, MultiAct guidance) on the CPU\n\n"
                 "usage: multiact COMMAND [options]\n\n"
                 "commands:\n"
                 "  generate   make motions from a prompt; writes results.npy, features.npy,\n"
                 "             joints.json, filmstrip.png and one GIF per sample\n"
                 "  tokens     show how a prompt is tokenized\n"
                 "  info       describe a model file\n"
                 "  eval       score motions against their prompt with the T2M evaluator (dual MM-dist)\n"
                 "  calibrate  build the ParamGate rules (dataset, fitted blob, ablation table)\n\n"
                 "`multiact COMMAND --help` lists the options of a command.\n",
                 multiact_version_string());
}

int main(int argc, char** argv) {
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    const char* cmd = argv[1];
    if (!std::strcmp(cmd, "-h") || !std::strcmp(cmd, "--help") || !std::strcmp(cmd, "help")) {
        usage(stdout);
        return 0;
    }
    if (!std::strcmp(cmd, "--version")) {
        std::printf("multiact %s (%s)\n", multiact_version_string(), multiact_kernel_name());
        return 0;
    }
    if (!std::strcmp(cmd, "generate")) return cli::cmd_generate(argc, argv, 2);
    if (!std::strcmp(cmd, "tokens")) return cli::cmd_tokens(argc, argv, 2);
    if (!std::strcmp(cmd, "info")) return cli::cmd_info(argc, argv, 2);
    if (!std::strcmp(cmd, "calibrate")) return cli::cmd_calibrate(argc, argv, 2);
    if (!std::strcmp(cmd, "eval")) return cli::cmd_eval(argc, argv, 2);
    return cli::complain(2, "unknown command '%s' (try multiact --help)", cmd);
}
