// test_fuzz_regress.cpp — the fuzz targets' entry functions (test/fuzz/,
// docs/fuzzing.md) in the normal build: every input under
// test/fuzz/regress/<target>/ (inputs that once crashed or broke an invariant)
// and test/fuzz/seeds/<target>/ runs through the same code as the fuzzer and
// must end in a result or a clean error. Container inputs run twice, as
// stored and with their CRC recomputed, so that inputs a checksum-off fuzzer
// found reach the same checks here. The generated seeds must load.
#include <doctest/doctest.h>

#include <dirent.h>
#include <sys/stat.h>

#include <algorithm>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#define MULTIACT_FUZZ_NO_MAIN 1
#include "fuzz/fuzz_args.cpp"
#include "fuzz/fuzz_evaluator.cpp"
#include "fuzz/fuzz_model.cpp"
#include "fuzz/fuzz_paramgate.cpp"
#include "fuzz/fuzz_prompt.cpp"
#include "fuzz/make_seeds.cpp"
#include "io/mact.h"
#include "test_util.h"

namespace {

using entry_fn = int (*)(const uint8_t*, size_t);

std::vector<std::string> files_in(const std::string& dir) {
    std::vector<std::string> out;
    if (DIR* d = opendir(dir.c_str())) {
        while (dirent* e = readdir(d))
            if (e->d_name[0] != '.') out.push_back(dir + "/" + e->d_name);
        closedir(d);
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<uint8_t> bytes_of(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

// The stored CRC replaced by the CRC of bytes [64, end), when the input looks like a container.
bool with_fixed_crc(std::vector<uint8_t>* b) {
    if (b->size() < 64 || std::memcmp(b->data(), "MACT", 4) != 0) return false;
    const uint32_t crc = multiact::crc32_update(0, b->data() + 64, b->size() - 64);
    for (int i = 0; i < 4; i++) (*b)[56 + (size_t)i] = (uint8_t)(crc >> (8 * i));
    return true;
}

// Runs every file of the target's regress and seed folders; returns how many ran.
int run_folder(const char* target, entry_fn fn, bool container) {
    int n = 0;
    for (const char* kind : {"regress", "seeds"})
        for (const char* sfx : {"", "_nocrc"})
            for (const std::string& path : files_in(std::string("test/fuzz/") + kind + "/" + target + sfx)) {
                std::vector<uint8_t> b = bytes_of(path);
                INFO("input ", path, " (", b.size(), " bytes)");
                CHECK_NOTHROW(fn(b.data(), b.size()));
                if (container && with_fixed_crc(&b)) CHECK_NOTHROW(fn(b.data(), b.size()));
                n++;
            }
    return n;
}

struct temp_dir {
    std::string path;
    temp_dir() {
        char t[] = "/tmp/multiact-fuzz-seeds-XXXXXX";
        if (mkdtemp(t)) path = t;
        for (const char* s : {"/model", "/eval", "/paramgate"}) mkdir((path + s).c_str(), 0700);
    }
    ~temp_dir() {
        for (const char* s : {"/model", "/eval", "/paramgate"}) {
            for (const std::string& f : files_in(path + s)) std::remove(f.c_str());
            rmdir((path + s).c_str());
        }
        rmdir(path.c_str());
    }
};

}  // namespace

TEST_CASE("fuzz regress: model container inputs end in a model or a clean error") {
    run_folder("model", multiact_fuzz::model, true);
    // The small fixtures the fuzzer also starts from.
    for (const char* rel : {"mact/empty.mact", "mact/align16.mact", "mact/valid.mact", "evaluator/wrong.mact"}) {
        std::vector<uint8_t> b = bytes_of(multiact_test::fixture(rel));
        INFO(rel);
        CHECK_NOTHROW(multiact_fuzz::model(b.data(), b.size()));
    }
}

TEST_CASE("fuzz regress: evaluator container inputs end in an evaluator or a clean error") {
    run_folder("evaluator", multiact_fuzz::evaluator, true);
}

TEST_CASE("fuzz regress: ParamGate rules inputs end in rules or a clean error") {
    run_folder("paramgate", multiact_fuzz::paramgate, true);
    for (const char* path : {"models/paramgate.mact", "models/paramgate_paper_phi.mact"}) {
        std::vector<uint8_t> b = bytes_of(path);
        REQUIRE(b.size() > 64);
        CHECK_NOTHROW(multiact_fuzz::paramgate(b.data(), b.size()));
    }
}

TEST_CASE("fuzz regress: prompts and command lines") {
    CHECK(run_folder("prompt", multiact_fuzz::prompt, false) >= 9);
    CHECK(run_folder("args", multiact_fuzz::args, false) >= 6);
    const std::string edge[] = {std::string(), std::string("\0a", 2), std::string(300, 'a'), "[CLS]", "while",
                                std::string("\xf4\x90\x80\x80"), std::string(64, '-')};
    for (const std::string& s : edge) {
        CHECK_NOTHROW(multiact_fuzz::prompt(reinterpret_cast<const uint8_t*>(s.data()), s.size()));
        CHECK_NOTHROW(multiact_fuzz::args(reinterpret_cast<const uint8_t*>(s.data()), s.size()));
    }
}

TEST_CASE("fuzz seeds: the generated twins load, and every truncation of them fails cleanly") {
    temp_dir d;
    REQUIRE(!d.path.empty());
    REQUIRE(write_model(d.path + "/model/f32.mact", multiact::TYPE_F32, 4));
    REQUIRE(write_model(d.path + "/model/q8_0.mact", multiact::TYPE_Q8_0, 32));
    REQUIRE(write_evaluator(d.path + "/eval/tiny.mact"));
    REQUIRE(write_rules(d.path + "/paramgate/refs2.mact", 2, 1));
    multiact_error err{};
    for (const char* m : {"/model/f32.mact", "/model/q8_0.mact"}) {
        multiact_model* model = multiact_model_load((d.path + m).c_str(), nullptr, &err);
        INFO(m, ": ", err.message);
        REQUIRE(model != nullptr);
        multiact_model_info info{};
        multiact_model_get_info(model, &info);
        CHECK(info.vocab_size == 21);
        CHECK(info.latent_dim == 8);
        multiact_model_free(model);
    }
    multiact_evaluator* ev = multiact_evaluator_load((d.path + "/eval/tiny.mact").c_str(), nullptr, &err);
    INFO(err.message);
    REQUIRE(ev != nullptr);
    CHECK(multiact_evaluator_embed_dim(ev) == 4);
    multiact_evaluator_free(ev);
    multiact::paramgate_rules g;
    const std::vector<uint8_t> rules = bytes_of(d.path + "/paramgate/refs2.mact");
    REQUIRE(multiact::paramgate_parse(rules.data(), rules.size(), &g, &err) == MULTIACT_OK);
    CHECK(g.n_refs() == 2);
    // Cut short anywhere: a clean error every time (a few hundred cuts, from the header into the data).
    const std::vector<uint8_t> model_bytes = bytes_of(d.path + "/model/f32.mact");
    const std::vector<uint8_t> eval_bytes = bytes_of(d.path + "/eval/tiny.mact");
    for (size_t cut = 0; cut < model_bytes.size(); cut += 1 + cut / 8) {
        CHECK_NOTHROW(multiact_fuzz::model(model_bytes.data(), cut));
        if (cut < eval_bytes.size()) CHECK_NOTHROW(multiact_fuzz::evaluator(eval_bytes.data(), cut));
        if (cut < rules.size()) CHECK_NOTHROW(multiact_fuzz::paramgate(rules.data(), cut));
    }
    CHECK_NOTHROW(multiact_fuzz::model(model_bytes.data(), model_bytes.size()));
    CHECK_NOTHROW(multiact_fuzz::evaluator(eval_bytes.data(), eval_bytes.size()));
}
