// test_mact_write.cpp — the C++ .mact writer: it rewrites the files of the
// Python writer (test/ref/gen_mact.py) byte for byte, the reader reads back
// what it writes, it refuses what the format cannot hold, and write_file
// leaves the whole file or none.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstring>
#include <dirent.h>
#include <fstream>
#include <iterator>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

#include "io/mact.h"
#include "io/mact_write.h"
#include "test_util.h"

using namespace multiact;

namespace {

std::vector<uint8_t> slurp(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

uint64_t scalar_size(kv_type t) { return t == KV_U8 || t == KV_BOOL ? 1 : (t == KV_U64 || t == KV_F64) ? 8 : 4; }

// A writer holding every entry of f, in its order, from the reader's view of it.
void copy_into(const mact_file& f, mact_writer* w) {
    for (const mact_kv& kv : f.metadata()) {
        const char* k = kv.key.c_str();
        uint64_t u = 0;
        std::memcpy(&u, kv.value, kv.typ == KV_STR || kv.typ == KV_ARR ? 0 : scalar_size(kv.typ));
        switch (kv.typ) {
            case KV_U8: w->add_u8(k, (uint8_t)u); break;
            case KV_I32: w->add_i32(k, (int32_t)(uint32_t)u); break;
            case KV_U32: w->add_u32(k, (uint32_t)u); break;
            case KV_F32: { float x; std::memcpy(&x, kv.value, 4); w->add_f32(k, x); break; }
            case KV_U64: w->add_u64(k, u); break;
            case KV_F64: { double x; std::memcpy(&x, kv.value, 8); w->add_f64(k, x); break; }
            case KV_BOOL: w->add_bool(k, u != 0); break;
            case KV_STR: { std::string s; REQUIRE(f.get_str(k, &s, nullptr) == MULTIACT_OK); w->add_str(k, s); break; }
            case KV_ARR:
                if (kv.elem == KV_STR) {
                    std::vector<std::string> v;
                    REQUIRE(f.get_str_array(k, &v, nullptr) == MULTIACT_OK);
                    w->add_str_array(k, v);
                } else {
                    w->add_array(k, kv.elem, kv.count, kv.value, (size_t)(kv.count * scalar_size(kv.elem)));
                }
                break;
            default: FAIL("unexpected kv type");
        }
    }
    for (const mact_tensor& t : f.tensors())
        w->add_tensor(t.name.c_str(), t.typ, std::vector<int64_t>(t.shape, t.shape + t.ndim), t.data, (size_t)t.nbytes);
}

bool has(const multiact_error& e, const char* s) { return std::string(e.message).find(s) != std::string::npos; }

std::vector<std::string> leftovers(const std::string& dir) {
    std::vector<std::string> v;
    DIR* d = opendir(dir.c_str());
    if (!d) return v;
    while (dirent* e = readdir(d))
        if (std::strstr(e->d_name, ".tmp.")) v.push_back(e->d_name);
    closedir(d);
    return v;
}

}  // namespace

TEST_CASE("mact writer: rewrites the Python writer's files byte for byte") {
    for (const char* name : {"mact/valid.mact", "mact/empty.mact", "mact/align16.mact"}) {
        CAPTURE(name);
        const std::vector<uint8_t> py = slurp(multiact_test::fixture(name));
        REQUIRE(py.size() >= 64);
        mact_file f;
        multiact_error err{};
        REQUIRE_MESSAGE(f.open(multiact_test::fixture(name).c_str(), false, true, &err) == MULTIACT_OK, err.message);
        uint32_t align = 0;
        std::memcpy(&align, py.data() + 8, 4);
        mact_writer w(align);
        copy_into(f, &w);
        std::vector<uint8_t> cpp;
        REQUIRE_MESSAGE(w.serialize(&cpp, &err) == MULTIACT_OK, err.message);
        CHECK(cpp.size() == py.size());
        CHECK(cpp == py);
    }
}

TEST_CASE("mact writer: the reader reads back every type it writes") {
    mact_writer w(32);
    w.add_str("general.architecture", "writer_test");
    w.add_u8("k.u8", 250);
    w.add_i32("k.i32", -7);
    w.add_u32("k.u32", 4000000000u);
    w.add_f32("k.f32", -0.375f);
    w.add_u64("k.u64", 0xfedcba9876543210ull);
    w.add_f64("k.f64", 1.0 / 3.0);
    w.add_bool("k.bool", true);
    w.add_str("k.str", "h\xc3\xa9llo");
    w.add_str("k.str_empty", "");
    w.add_i32_array("k.ai32", {-1, 0, 2147483647});
    w.add_u32_array("k.au32", {7});
    w.add_f32_array("k.af32", {1.5f, -2.25f, 1e-38f});
    w.add_f32_array("k.af32_empty", {});
    w.add_str_array("k.astr", {"a", "", "\xe6\x97\xa5"});
    const float f32[6] = {1, -2, 3.5f, 0, 1e30f, -1e-30f};
    const uint16_t f16[3] = {0x3c00, 0xc000, 0x0001};
    const uint16_t bf16[2] = {0x3f80, 0x4049};
    block_q8_0 q[2];
    std::memset(q, 0, sizeof q);
    q[0].d = 0x3c00;
    q[1].d = 0x3800;
    for (int i = 0; i < 32; i++) q[0].qs[i] = (int8_t)(i - 16), q[1].qs[i] = (int8_t)(3 * i - 50);
    w.add_tensor("t.f32", TYPE_F32, {2, 3}, f32, sizeof f32);
    w.add_tensor("t.f16", TYPE_F16, {3}, f16, sizeof f16);
    w.add_tensor("t.bf16", TYPE_BF16, {1, 1, 2}, bf16, sizeof bf16);
    w.add_tensor("t.q8", TYPE_Q8_0, {1, 1, 1, 64}, q, sizeof q);
    std::vector<uint8_t> b;
    multiact_error err{};
    REQUIRE(w.serialize(&b, &err) == MULTIACT_OK);

    mact_file f;
    REQUIRE_MESSAGE(f.open_memory(b.data(), b.size(), true, &err) == MULTIACT_OK, err.message);
    uint32_t u32 = 0;
    uint64_t u64 = 0;
    float x = 0;
    bool bl = false;
    std::string s;
    CHECK(f.metadata().size() == 15);
    CHECK(f.get_u32("k.u8", &u32, &err) == MULTIACT_OK);
    CHECK(u32 == 250);
    CHECK(f.find_kv("k.i32")->typ == KV_I32);
    CHECK(f.get_u32("k.i32", &u32, &err) == MULTIACT_ERR_MODEL);  // -7 is not unsigned
    CHECK(f.get_u32("k.u32", &u32, &err) == MULTIACT_OK);
    CHECK(u32 == 4000000000u);
    CHECK(f.get_f32("k.f32", &x, &err) == MULTIACT_OK);
    CHECK(x == -0.375f);
    CHECK(f.get_u64("k.u64", &u64, &err) == MULTIACT_OK);
    CHECK(u64 == 0xfedcba9876543210ull);
    CHECK(f.get_u64("k.u32", &u64, &err) == MULTIACT_OK);
    CHECK(u64 == 4000000000u);
    CHECK(f.get_u64("k.i32", &u64, &err) == MULTIACT_ERR_MODEL);
    CHECK(f.get_u64("k.str", &u64, &err) == MULTIACT_ERR_MODEL);
    double d = 0;
    std::memcpy(&d, f.find_kv("k.f64")->value, 8);
    CHECK(d == 1.0 / 3.0);
    CHECK(f.get_bool("k.bool", &bl, &err) == MULTIACT_OK);
    CHECK(bl);
    CHECK(f.get_bool("k.u8", &bl, &err) == MULTIACT_ERR_MODEL);
    CHECK(has(err, "expected a bool"));
    CHECK(f.get_str("k.str", &s, &err) == MULTIACT_OK);
    CHECK(s == "h\xc3\xa9llo");
    CHECK(f.get_str("k.str_empty", &s, &err) == MULTIACT_OK);
    CHECK(s.empty());
    std::vector<int32_t> ai;
    CHECK(f.get_i32_array("k.ai32", &ai, &err) == MULTIACT_OK);
    CHECK(ai == std::vector<int32_t>{-1, 0, 2147483647});
    CHECK(f.get_i32_array("k.au32", &ai, &err) == MULTIACT_ERR_MODEL);
    CHECK(has(err, "array of u32, expected an array of i32"));
    const float* af = nullptr;
    CHECK(f.get_f32_array("k.af32", 3, &af, &err) == MULTIACT_OK);
    CHECK(af[0] == 1.5f);
    CHECK(af[1] == -2.25f);
    CHECK(af[2] == 1e-38f);
    CHECK(f.get_f32_array("k.af32_empty", 0, &af, &err) == MULTIACT_OK);
    std::vector<std::string> as;
    CHECK(f.get_str_array("k.astr", &as, &err) == MULTIACT_OK);
    CHECK(as == std::vector<std::string>{"a", "", "\xe6\x97\xa5"});
    for (const mact_kv& kv : f.metadata())
        if (kv.typ == KV_ARR) CHECK((uintptr_t)kv.value % 8 == 0);  // array payloads 8-aligned

    REQUIRE(f.tensors().size() == 4);
    uint64_t prev_end = 0;
    for (const mact_tensor& t : f.tensors()) {
        CAPTURE(t.name);
        CHECK((t.offset - (uint64_t)(f.file_size() - f.data_size())) % 32 == 0);
        CHECK(t.offset >= prev_end);
        prev_end = t.offset + t.nbytes;
    }
    CHECK(f.file_size() == b.size());
    CHECK((f.file_size() - f.data_size()) % 32 == 0);
    CHECK(f.data_size() % 32 == 0);
    const float* tf = nullptr;
    REQUIRE(f.expect_f32("t.f32", {2, 3}, &tf, &err) == MULTIACT_OK);
    CHECK(std::memcmp(tf, f32, sizeof f32) == 0);
    const mact_tensor* t = nullptr;
    REQUIRE(f.expect("t.f16", {3}, 1u << TYPE_F16, &t, &err) == MULTIACT_OK);
    CHECK(std::memcmp(t->data, f16, sizeof f16) == 0);
    REQUIRE(f.expect("t.bf16", {1, 1, 2}, 1u << TYPE_BF16, &t, &err) == MULTIACT_OK);
    CHECK(std::memcmp(t->data, bf16, sizeof bf16) == 0);
    REQUIRE(f.expect("t.q8", {1, 1, 1, 64}, 1u << TYPE_Q8_0, &t, &err) == MULTIACT_OK);
    CHECK(t->nbytes == 68);
    CHECK(std::memcmp(t->data, q, sizeof q) == 0);
    CHECK(f.checksum() == crc32_update(0, b.data() + 64, b.size() - 64));
}

TEST_CASE("mact writer: refuses what the format cannot hold") {
    const float one[32] = {1};
    struct bad { const char* what; void (*add)(mact_writer*, const float*); const char* msg; };
    const bad cases[] = {
        {"empty key", [](mact_writer* w, const float*) { w->add_u32("", 1); }, "metadata key 1"},
        {"long key", [](mact_writer* w, const float*) { w->add_u32(std::string(256, 'k').c_str(), 1); }, "1..255 bytes"},
        {"key not UTF-8", [](mact_writer* w, const float*) { w->add_u32("k\xff", 1); }, "UTF-8"},
        {"duplicate key", [](mact_writer* w, const float*) { w->add_u32("k", 1); w->add_f32("k", 1); }, "duplicate metadata key 'k'"},
        {"array bytes", [](mact_writer* w, const float* p) { w->add_array("k", KV_F32, 3, p, 8); }, "are not 3 elements"},
        {"array of arrays", [](mact_writer* w, const float* p) { w->add_array("k", KV_ARR, 1, p, 4); }, "type 8"},
        {"bool element", [](mact_writer* w, const float*) { const uint8_t b[2] = {1, 2}; w->add_array("k", KV_BOOL, 2, b, 2); },
         "bool element 2"},
        {"empty name", [](mact_writer* w, const float* p) { w->add_tensor("", TYPE_F32, {1}, p, 4); }, "tensor 0"},
        {"long name", [](mact_writer* w, const float* p) { w->add_tensor(std::string(128, 't').c_str(), TYPE_F32, {1}, p, 4); },
         "1..127 bytes"},
        {"duplicate tensor", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_F32, {1}, p, 4); w->add_tensor("t", TYPE_F32, {1}, p, 4); },
         "duplicate tensor 't'"},
        {"no dims", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_F32, std::vector<int64_t>{}, p, 4); }, "0 dims"},
        {"5 dims", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_F32, {1, 1, 1, 1, 1}, p, 4); }, "5 dims"},
        {"zero dim", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_F32, {2, 0}, p, 0); }, "positive"},
        {"nbytes", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_F16, {3}, p, 4); }, "4 bytes given, f16 of this shape needs 6"},
        {"q8_0 row", [](mact_writer* w, const float* p) { w->add_tensor("t", TYPE_Q8_0, {31}, p, 34); }, "multiple of 32"},
        {"type", [](mact_writer* w, const float* p) { w->add_tensor("t", (type)TYPE_COUNT, {1}, p, 4); }, "unknown type"},
    };
    for (const bad& c : cases) {
        CAPTURE(c.what);
        mact_writer w;
        w.add_str("general.architecture", "x");
        c.add(&w, one);
        std::vector<uint8_t> b{1, 2, 3};
        multiact_error err{};
        CHECK(w.serialize(&b, &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK_MESSAGE(has(err, c.msg), err.message);
        CHECK(b == std::vector<uint8_t>{1, 2, 3});  // output untouched on failure
    }
    for (uint32_t a : {0u, 4u, 12u, 1u << 21}) {
        mact_writer w(a);
        std::vector<uint8_t> b;
        multiact_error err{};
        CHECK(w.serialize(&b, &err) == MULTIACT_ERR_INVALID_ARG);
        CHECK(has(err, "alignment"));
    }
}

TEST_CASE("mact writer: write_file leaves the whole file or none, and a mapped old file intact") {
    char tmpl[] = "/tmp/test_mact_write_XXXXXX";
    REQUIRE(mkdtemp(tmpl));
    const std::string dir = tmpl, path = dir + "/out.mact";
    multiact_error err{};
    mact_writer w1;
    w1.add_str("general.architecture", "first");
    const float v[4] = {1, 2, 3, 4};
    w1.add_tensor("t", TYPE_F32, {4}, v, sizeof v);
    REQUIRE(w1.write_file(path.c_str(), &err) == MULTIACT_OK);
    std::vector<uint8_t> want;
    REQUIRE(w1.serialize(&want, &err) == MULTIACT_OK);
    CHECK(slurp(path) == want);

    mact_file mapped;
    REQUIRE(mapped.open(path.c_str(), true, true, &err) == MULTIACT_OK);
    mact_writer w2;
    w2.add_str("general.architecture", "second");
    REQUIRE(w2.write_file(path.c_str(), &err) == MULTIACT_OK);
    std::string arch;
    CHECK(mapped.get_str("general.architecture", &arch, &err) == MULTIACT_OK);
    CHECK(arch == "first");  // the old mapping still reads the old file
    const float* t = nullptr;
    CHECK(mapped.expect_f32("t", {4}, &t, &err) == MULTIACT_OK);
    CHECK(t[3] == 4.0f);
    mapped.close();
    mact_file now;
    REQUIRE(now.open(path.c_str(), false, true, &err) == MULTIACT_OK);
    CHECK(now.get_str("general.architecture", &arch, &err) == MULTIACT_OK);
    CHECK(arch == "second");
    now.close();

    // An invalid writer and an unwritable path leave the file as it was, and no temporaries.
    const std::vector<uint8_t> before = slurp(path);
    mact_writer bad;
    bad.add_u32("", 1);
    CHECK(bad.write_file(path.c_str(), &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(slurp(path) == before);
    CHECK(w1.write_file((dir + "/no/such/dir/x.mact").c_str(), &err) == MULTIACT_ERR_IO);
    CHECK(leftovers(dir).empty());
    std::remove(path.c_str());
    rmdir(dir.c_str());
}
