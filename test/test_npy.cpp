// test_npy.cpp — .npy/results.npy bytes against numpy's documented layout
// (docs/backbone.md §9.2), atomic writes, and the joints JSON text.
#include <doctest/doctest.h>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "io/json_out.h"
#include "io/npy.h"
#include "test_util.h"

namespace {

std::string make_tmpdir() {
    char tmpl[] = "/tmp/multiact_test_npy_XXXXXX";
    const char* d = mkdtemp(tmpl);
    REQUIRE(d != nullptr);
    return d;
}

std::vector<std::string> list_dir(const std::string& dir) {
    std::vector<std::string> names;
    if (DIR* d = opendir(dir.c_str())) {
        while (dirent* e = readdir(d)) {
            std::string n = e->d_name;
            if (n != "." && n != "..") names.push_back(n);
        }
        closedir(d);
    }
    return names;
}

// Removes dir and what the tests put in it (files and empty folders).
void remove_tree(const std::string& dir) {
    for (const auto& n : list_dir(dir)) {
        const std::string p = dir + "/" + n;
        if (unlink(p.c_str()) != 0) remove_tree(p);
    }
    rmdir(dir.c_str());
}

bool has_temp(const std::string& dir) {
    for (const auto& n : list_dir(dir))
        if (n.find(".tmp.") != std::string::npos) return true;
    return false;
}

std::string slurp(const std::string& path) {
    std::string s;
    if (FILE* f = std::fopen(path.c_str(), "rb")) {
        char buf[4096];
        size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) s.append(buf, n);
        std::fclose(f);
    }
    return s;
}

}  // namespace

TEST_CASE("npy: preamble text and 64-byte alignment as numpy writes it") {
    const int64_t s2[2] = {2, 3}, s1[1] = {5};
    const std::string a = multiact::npy_preamble("<f4", s2, 2);
    const std::string b = multiact::npy_preamble("<i8", s1, 1);
    const std::string c = multiact::npy_preamble("|O", nullptr, 0);
    CHECK(a.size() % 64 == 0);
    CHECK(b.size() % 64 == 0);
    CHECK(a.compare(0, 8, std::string("\x93NUMPY\x01\x00", 8)) == 0);
    CHECK(a.find("{'descr': '<f4', 'fortran_order': False, 'shape': (2, 3), }") == 10);
    CHECK(b.find("'shape': (5,), }") != std::string::npos);
    // docs/backbone.md §9.2: 128-byte preamble, header length field 118
    CHECK(c.size() == 128);
    CHECK((unsigned char)c[8] == 118);
    CHECK(c[9] == 0);
    CHECK(c.back() == '\n');
    CHECK(c.find("{'descr': '|O', 'fortran_order': False, 'shape': (), }") == 10);
}

TEST_CASE("npy: f32 and i64 arrays read back through the fixture reader") {
    const std::string dir = make_tmpdir();
    const int64_t shape[3] = {2, 3, 4};
    std::vector<float> v(24);
    for (int i = 0; i < 24; i++) v[i] = 0.25f * i - 3.0f;
    multiact_error err{};
    REQUIRE(multiact::npy_write_f32((dir + "/a.npy").c_str(), v.data(), shape, 3, &err) == MULTIACT_OK);
    const auto a = multiact_test::must_load_npy(dir + "/a.npy");
    CHECK(a.descr == "<f4");
    CHECK(a.shape == std::vector<int64_t>{2, 3, 4});
    CHECK(a.f32() == v);
    const int64_t n[1] = {3};
    const int64_t iv[3] = {-1, 196, int64_t(1) << 40};
    REQUIRE(multiact::npy_write_i64((dir + "/b.npy").c_str(), iv, n, 1, &err) == MULTIACT_OK);
    const auto b = multiact_test::must_load_npy(dir + "/b.npy");
    CHECK(b.descr == "<i8");
    CHECK(b.i64() == std::vector<int64_t>{-1, 196, int64_t(1) << 40});
    CHECK_FALSE(has_temp(dir));
    remove_tree(dir);
}

TEST_CASE("npy: results.npy pickle stream holds the transposed motion and the texts") {
    const int N = 2, T = 3;
    std::vector<float> j((size_t)N * T * 66);
    for (size_t i = 0; i < j.size(); i++) j[i] = (float)i;
    const char* texts[2] = {"a person waves", "ein Mensch läuft rückwärts"};
    multiact::results_data r;
    r.joints = j.data();
    r.n_rows = N;
    r.n_frames = T;
    r.texts = texts;
    r.num_samples = 2;
    std::string bytes;
    multiact_error err{};
    REQUIRE(multiact::results_npy_bytes(r, &bytes, &err) == MULTIACT_OK);
    REQUIRE(bytes.size() > 130);
    CHECK((unsigned char)bytes[128] == 0x80);  // PROTO
    CHECK(bytes[129] == 3);
    CHECK(bytes.back() == '.');                // STOP
    CHECK(bytes.find("cnumpy.core.multiarray\n_reconstruct\n") == 130);
    // motion payload: BINBYTES with N*22*3*T*4 bytes, laid out [N][22][3][T]
    const uint32_t nb = N * 22 * 3 * T * 4;
    std::string tag = "B";
    for (int k = 0; k < 4; k++) tag += (char)((nb >> (8 * k)) & 0xff);
    const size_t at = bytes.find(tag);
    REQUIRE(at != std::string::npos);
    std::vector<float> m(nb / 4);
    std::memcpy(m.data(), bytes.data() + at + 5, nb);
    // motion[n][jj][c][t] == joints[n][t][jj][c]
    CHECK(m[((1 * 22 + 5) * 3 + 2) * T + 1] == j[((1 * T + 1) * 22 + 5) * 3 + 2]);
    CHECK(m[((0 * 22 + 21) * 3 + 0) * T + 2] == j[((0 * T + 2) * 22 + 21) * 3 + 0]);
    // BINUNICODE of the UTF-8 text, keys present in order
    CHECK(bytes.find(texts[1]) != std::string::npos);
    const size_t km = bytes.find("motion"), kt = bytes.find("text"), kl = bytes.find("lengths");
    const size_t ks = bytes.find("num_samples"), kr = bytes.find("num_repetitions");
    CHECK(km < kt);
    CHECK(kt < kl);
    CHECK(kl < ks);
    CHECK(ks < kr);
}

TEST_CASE("npy: results arguments are checked") {
    std::vector<float> j(66);
    const char* bad[1] = {"caf\xc3"};
    const char* good[1] = {"ok"};
    multiact::results_data r;
    r.joints = j.data();
    r.n_rows = 1;
    r.n_frames = 1;
    r.texts = bad;
    r.num_samples = 1;
    std::string out;
    multiact_error err{};
    CHECK(multiact::results_npy_bytes(r, &out, &err) == MULTIACT_ERR_TEXT);
    CHECK(std::string(err.message).find("UTF-8") != std::string::npos);
    r.texts = good;
    r.num_samples = 2;
    CHECK(multiact::results_npy_bytes(r, &out, &err) == MULTIACT_ERR_INVALID_ARG);
    r.num_samples = 1;
    const int64_t len[1] = {5};
    r.lengths = len;
    CHECK(multiact::results_npy_bytes(r, &out, &err) == MULTIACT_ERR_INVALID_ARG);
    r.lengths = nullptr;
    r.joints = nullptr;
    CHECK(multiact::results_npy_bytes(r, &out, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("npy: failed writes name the path and leave no partial file") {
    const std::string dir = make_tmpdir();
    std::vector<float> j(66, 1.0f);
    const char* texts[1] = {"x"};
    multiact::results_data r;
    r.joints = j.data();
    r.n_rows = 1;
    r.n_frames = 1;
    r.texts = texts;
    r.num_samples = 1;
    multiact_error err{};
    // missing folder
    CHECK(multiact::results_write((dir + "/nope").c_str(), r, &err) == MULTIACT_ERR_IO);
    CHECK(std::string(err.message).find(dir + "/nope/results.npy") != std::string::npos);
    // rename onto a directory fails after the bytes were written: temp removed
    REQUIRE(mkdir((dir + "/results.npy").c_str(), 0755) == 0);
    CHECK(multiact::results_write(dir.c_str(), r, &err) == MULTIACT_ERR_IO);
    CHECK(std::string(err.message).find("results.npy") != std::string::npos);
    CHECK_FALSE(has_temp(dir));
    CHECK(list_dir(dir).size() == 1);
    // an existing file is replaced whole; an abandoned atomic_file leaves the old one
    const std::string p = dir + "/keep.txt";
    REQUIRE(multiact::write_file_atomic(p.c_str(), "old", 3, &err) == MULTIACT_OK);
    {
        multiact::atomic_file f;
        REQUIRE(f.open(p.c_str(), &err) == MULTIACT_OK);
        REQUIRE(f.write("new contents", 12, &err) == MULTIACT_OK);
    }
    CHECK(slurp(p) == "old");
    CHECK_FALSE(has_temp(dir));
    REQUIRE(multiact::write_file_atomic(p.c_str(), "new", 3, &err) == MULTIACT_OK);
    CHECK(slurp(p) == "new");
    remove_tree(dir);
}

TEST_CASE("json: joints document text, escaping and exact floats") {
    std::vector<float> j(66, 0.0f);
    j[0] = 0.5f;
    j[1] = -1.0f;
    j[2] = 2.25f;
    j[3] = 0.1f;
    j[65] = 1e-7f;
    const char* prompts[1] = {"say \"hi\"\nthen wave \xc3\xa9"};
    const uint64_t seeds[1] = {18446744073709551615ull};
    std::string doc;
    multiact_error err{};
    REQUIRE(multiact::joints_json(j.data(), 1, 1, prompts, seeds, &doc, &err) == MULTIACT_OK);
    CHECK(doc.rfind("{\"fps\":20,\"n_frames\":1,\"joint_names\":[\"pelvis\",\"left_hip\",", 0) == 0);
    CHECK(doc.find("\"right_wrist\"],\"samples\":[{\"prompt\":\"say \\\"hi\\\"\\nthen wave \xc3\xa9\","
                   "\"seed\":18446744073709551615,\"joints\":[[[0.5,-1,2.25],[0.1,0,0],") != std::string::npos);
    CHECK(doc.find(",[0,0,1e-07]]]}]}") != std::string::npos);
    j[7] = NAN;
    CHECK(multiact::joints_json(j.data(), 1, 1, prompts, seeds, &doc, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(std::string(err.message).find("joint 2") != std::string::npos);
}
