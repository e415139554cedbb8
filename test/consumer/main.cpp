// consumer — a program built against an installed multiact (test/consumer/run.sh):
// prints the library's version and kernel, and with a model path loads it.
#include <multiact.hpp>

#include <cstdio>

int main(int argc, char** argv) {
    std::printf("version %s\n", multiact_version_string());
    std::printf("header %d.%d.%d\n", MULTIACT_VERSION_MAJOR, MULTIACT_VERSION_MINOR, MULTIACT_VERSION_PATCH);
    std::printf("kernel %s\n", multiact_kernel_name());
    if (argc < 2) return 0;

    multiact::model m;
    multiact::result r = m.load(argv[1]);
    if (!r) {
        std::fprintf(stderr, "consumer: cannot load model '%s': %s (%s)\n", argv[1], r.message.c_str(),
                     multiact_status_string(r.status));
        return 2;
    }
    multiact_model_info info;
    r = m.info(&info);
    if (!r) {
        std::fprintf(stderr, "consumer: %s\n", r.message.c_str());
        return 2;
    }
    std::printf("model %s %s, %d layers\n", info.architecture, info.weight_type, info.n_layers);
    return 0;
}
