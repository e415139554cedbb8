// soak.cpp — hundreds of motions in one process, through multiact.hpp only, to
// show that memory does not creep: peak and resident set size (VmHWM, VmRSS of
// /proc/self/status) after a warm-up that ran every kind of call once, against
// the same after the last motion. Fails (exit 1) if either grew by more than
// --margin-kib, if any call failed unexpectedly, or if the first motion,
// generated again at the end, differs in one bit. `make soak` runs it on the
// demo model; `make soak-asan` runs a short pass under ASan, whose
// LeakSanitizer reports anything not freed at exit (docs/distribution.md).
//   soak [--model M] [--evaluator E] [--paramgate G] [--count N] [--frames F]
//        [--threads T] [--warmup W] [--margin-kib K] [--every N] [--renew R]
// The calls, by motion index i:
//   every i          generate (prompt i % 6, seed i) and the evaluator's deviation err(y, x) of it
//   i == 0           a new session (the old one freed first)
//   i == 1           the model, evaluator and gate freed and loaded again, and a new session
//   i = 2..4         MultiAct with a fixed θ on the action word of prompt i % 3 (generate_guided)
//   i = 5..7         MultiAct end to end on prompt i % 3: ParamGate's θ, candidates scored by the evaluator
//   i % 20 == 12     MultiAct with a fixed θ again
// With --renew R, also every R motions: i % R as i above (renewals and the calls after them).
//   i % 10 == 3      error paths: an empty prompt, a missing model file, a bad seed count
// So the warm-up (--warmup, 10) renewed session and files once (glibc settles its
// mmap threshold on the first frees) and then ran every call on every prompt that
// call meets later: the session's arenas, reserved up front, count in RSS only
// as far as the largest prompt so far touched them.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(__GLIBC__) || defined(__linux__)
#include <malloc.h>
#endif

#include "multiact.hpp"

namespace {

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kAsan = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kAsan = true;
#else
constexpr bool kAsan = false;
#endif
#else
constexpr bool kAsan = false;
#endif

struct prompt_word {
    const char* prompt;
    const char* word;  // guided by the fixed-θ runs
};
const prompt_word PROMPTS[6] = {
    {"a person walks backward while waving his right hand", "waving"},
    {"someone jumps forward and claps", "claps"},
    {"a man kicks with his left leg while raising his arms", "raising"},
    {"a person sits down slowly", "sits"},
    {"a woman turns around and waves", "waves"},
    {"a person jogs in a circle while punching", "punching"},
};

struct mem {
    long hwm_kib = -1, rss_kib = -1;
    long heap_kib = -1;  // glibc: bytes in use by malloc (small chunks + mmapped blocks)
};
mem read_mem() {
    mem m;
    FILE* f = std::fopen("/proc/self/status", "r");
    if (!f) return m;
    char line[256];
    while (std::fgets(line, sizeof line, f)) {
        if (std::strncmp(line, "VmHWM:", 6) == 0) m.hwm_kib = std::strtol(line + 6, nullptr, 10);
        if (std::strncmp(line, "VmRSS:", 6) == 0) m.rss_kib = std::strtol(line + 6, nullptr, 10);
    }
    std::fclose(f);
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
    if (!kAsan) {  // ASan's allocator does not fill mallinfo
        const struct mallinfo2 mi = mallinfo2();
        m.heap_kib = (long)((mi.uordblks + mi.hblkhd) / 1024);
    }
#endif
    return m;
}

struct options {
    std::string model = "models/demo.mact", evaluator = "models/eval.mact", paramgate = "models/paramgate.mact";
    int count = 200, frames = 40, threads = 2, warmup = 10, every = 50, renew = 0;
    long margin_kib = 1024;
};

bool parse(int argc, char** argv, options* o) {
    for (int i = 1; i < argc; i++) {
        const std::string a = argv[i];
        if (i + 1 >= argc) {
            std::fprintf(stderr, "soak: %s needs a value\n", a.c_str());
            return false;
        }
        const char* v = argv[++i];
        char* end = nullptr;
        const long n = std::strtol(v, &end, 10);
        const bool num = end && *end == '\0' && end != v;
        if (a == "--model") o->model = v;
        else if (a == "--evaluator") o->evaluator = v;
        else if (a == "--paramgate") o->paramgate = v;
        else if (a == "--count" && num && n >= 1 && n <= 100000) o->count = (int)n;
        else if (a == "--frames" && num && n >= 1 && n <= MULTIACT_MAX_FRAMES) o->frames = (int)n;
        else if (a == "--threads" && num && n >= 1 && n <= 256) o->threads = (int)n;
        else if (a == "--warmup" && num && n >= 1 && n <= 100000) o->warmup = (int)n;
        else if (a == "--every" && num && n >= 1 && n <= 100000) o->every = (int)n;
        else if (a == "--renew" && num && n >= 10 && n <= 100000) o->renew = (int)n;
        else if (a == "--margin-kib" && num && n >= 0) o->margin_kib = n;
        else {
            std::fprintf(stderr, "soak: bad option %s %s\n", a.c_str(), v);
            return false;
        }
    }
    if (o->warmup > o->count) {
        std::fprintf(stderr, "soak: --warmup %d is more than --count %d\n", o->warmup, o->count);
        return false;
    }
    return true;
}

struct soak {
    options o;
    multiact::model model;
    multiact::session session;
    multiact::evaluator evaluator;
    multiact::paramgate gate;
    multiact_generate_params gp = multiact_generate_default_params();
    int failures = 0;

    bool check(const multiact::result& r, const char* what, int i) {
        if (r) return true;
        std::fprintf(stderr, "soak: motion %d: %s failed: %s\n", i, what, r.message.c_str());
        failures++;
        return false;
    }
    void expect_error(const multiact::result& r, multiact_status want, const char* what, int i) {
        if (r.status == want && !r.message.empty()) return;
        std::fprintf(stderr, "soak: motion %d: %s gave status %d (%s), expected %d\n", i, what, (int)r.status,
                     r.message.c_str(), (int)want);
        failures++;
    }
    bool open_session(int i) {
        multiact_session_params sp = multiact_session_default_params();
        sp.n_threads = o.threads;
        sp.max_frames = o.frames;
        // MultiAct end to end runs its candidate tokens as one batch, through the gate's layers.
        const multiact_multiact_params mp = multiact_multiact_default_params();
        sp.max_batch = mp.max_candidates;
        multiact_paramgate_info pi{};
        multiact_paramgate_get_info(gate.get(), &pi);
        for (int32_t k = 0; k < pi.n_layers; k++)
            if (pi.layers[k] > sp.max_guided_layer) sp.max_guided_layer = pi.layers[k];
        return check(session.create(model, &sp), "session create", i);
    }
    bool load(int i) {
        // Freed before the new ones load (a session borrows its model: first).
        session = multiact::session();
        gate = multiact::paramgate();
        evaluator = multiact::evaluator();
        model = multiact::model();
        return check(model.load(o.model.c_str()), "model load", i) &&
               check(evaluator.load(o.evaluator.c_str()), "evaluator load", i) &&
               check(gate.load(o.paramgate.c_str(), model), "paramgate load", i) && open_session(i);
    }

    // One motion and the calls scheduled with it; features out.
    void step(int i, std::vector<float>* feats) {
        const prompt_word& p = PROMPTS[i % 6];
        const prompt_word& q = PROMPTS[i % 3];  // of the guided calls
        const int r = o.renew > 0 ? i % o.renew : i;  // position in the renewal cycle
        if (r == 1) {
            if (!load(i)) return;
        } else if (r == 0) {
            session = multiact::session();
            if (!open_session(i)) return;
        }
        std::vector<float> joints;
        check(session.generate(p.prompt, (uint64_t)i, &joints, feats, &gp), "generate", i);
        multiact_deviation d{};
        if (check(evaluator.deviation(p.prompt, *feats, &d), "deviation", i) && !(d.dual > 0.0f)) {
            std::fprintf(stderr, "soak: motion %d: deviation %g is not positive\n", i, (double)d.dual);
            failures++;
        }
        if ((r >= 2 && r <= 4) || i % 20 == 12) {
            multiact_guidance_params g = multiact_guidance_default_params();
            g.mode = MULTIACT_MODE_FIXED;
            g.word = q.word;
            std::vector<float> gf;
            check(session.generate_guided(q.prompt, (uint64_t)i, &g, nullptr, &gf, &gp), "generate_guided", i);
        }
        if (r >= 5 && r <= 7) {
            multiact_multiact_report rep{};
            std::vector<float> mf;
            check(gate.generate(session, evaluator, q.prompt, (uint64_t)i, nullptr, &mf, &rep, &gp), "MultiAct", i);
        }
        if (i % 10 == 3) {
            std::vector<float> f;
            expect_error(session.generate("", (uint64_t)i, nullptr, &f, &gp), MULTIACT_ERR_TEXT, "an empty prompt", i);
            multiact::model missing;
            expect_error(missing.load("models/no-such-model.mact"), MULTIACT_ERR_IO, "a missing model", i);
            expect_error(session.generate_batch({p.prompt}, {1, 2}, nullptr, nullptr, &f, &gp), MULTIACT_ERR_INVALID_ARG,
                         "1 prompt with 2 seeds", i);
        }
    }
};

}  // namespace

int main(int argc, char** argv) {
    soak s;
    if (!parse(argc, argv, &s.o)) return 2;
    s.gp.n_frames = s.o.frames;
    if (!s.load(-1)) return 1;
    std::printf("soak: %d motions of %d frames, %d threads, model %s (kernels %s)\n", s.o.count, s.o.frames, s.o.threads,
                s.o.model.c_str(), multiact_kernel_name());
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<float> first, feats;
    mem warm, last;
    for (int i = 0; i < s.o.count; i++) {
        s.step(i, &feats);
        if (i == 0) first = feats;
        if (i + 1 == s.o.warmup) warm = read_mem();
        if ((i + 1) % s.o.every == 0 || i + 1 == s.o.count) {
            const mem m = read_mem();
            const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            char heap[32] = "-";
            if (m.heap_kib >= 0) std::snprintf(heap, sizeof heap, "%.1f MiB", m.heap_kib / 1024.0);
            std::printf("soak: %4d motions  VmRSS %7.1f MiB  VmHWM %7.1f MiB  heap in use %s  %6.1f s\n", i + 1,
                        m.rss_kib / 1024.0, m.hwm_kib / 1024.0, heap, sec);
            std::fflush(stdout);
        }
    }
    last = read_mem();
    // The first motion again: the hundreds of calls since left no state behind.
    s.step(0, &feats);
    if (feats.size() != first.size() || std::memcmp(feats.data(), first.data(), first.size() * sizeof(float)) != 0) {
        std::fprintf(stderr, "soak: motion 0 generated again differs from the first time\n");
        s.failures++;
    }
    if (warm.hwm_kib < 0 || last.hwm_kib < 0) {
        std::fprintf(stderr, "soak: no VmHWM/VmRSS in /proc/self/status\n");
        return 1;
    }
    const long dh = last.hwm_kib - warm.hwm_kib, dr = last.rss_kib - warm.rss_kib;
    std::printf("soak: after %d motions VmHWM %ld KiB, VmRSS %ld KiB; after %d: VmHWM %ld KiB (%+ld), VmRSS %ld KiB (%+ld)\n",
                s.o.warmup, warm.hwm_kib, warm.rss_kib, s.o.count, last.hwm_kib, dh, last.rss_kib, dr);
    if (kAsan) {
        std::printf("soak: memory growth not judged under AddressSanitizer (its quarantine holds freed memory)\n");
    } else if (dh > s.o.margin_kib || dr > s.o.margin_kib) {
        std::fprintf(stderr, "soak: memory grew by more than %ld KiB\n", s.o.margin_kib);
        s.failures++;
    }
    if (s.failures) {
        std::fprintf(stderr, "soak: %d failures\n", s.failures);
        return 1;
    }
    std::printf("soak: passed (margin %ld KiB)\n", s.o.margin_kib);
    return 0;
}
