// test_mact.cpp — the .mact reader: a round trip of a file written by the
// Python converter (test/ref/gen_mact.py), then hand-corrupted variants of its
// bytes, each rejected with its own status and message, never a crash.
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "io/mact.h"
#include "test_util.h"

namespace {

std::vector<uint8_t> read_bytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    if (!f) FAIL("fixture missing (run `make fixtures`): ", path);
    return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

uint32_t get32(const std::vector<uint8_t>& b, size_t o) {
    return (uint32_t)b[o] | ((uint32_t)b[o + 1] << 8) | ((uint32_t)b[o + 2] << 16) | ((uint32_t)b[o + 3] << 24);
}
uint64_t get64(const std::vector<uint8_t>& b, size_t o) { return get32(b, o) | ((uint64_t)get32(b, o + 4) << 32); }
void put32(std::vector<uint8_t>& b, size_t o, uint32_t v) {
    for (int i = 0; i < 4; i++) b[o + i] = (uint8_t)(v >> (8 * i));
}
void put64(std::vector<uint8_t>& b, size_t o, uint64_t v) {
    for (int i = 0; i < 8; i++) b[o + i] = (uint8_t)(v >> (8 * i));
}
void fix_crc(std::vector<uint8_t>& b) {
    put32(b, 56, multiact::crc32_update(0, b.data() + 64, b.size() - 64));
}

// Where things are in a valid file, found by walking it here (independently of the reader).
struct kv_pos { std::string key; size_t start, type_at, value_at; uint32_t typ; };
struct tensor_pos { std::string name; size_t start, type_at, ndim_at, dims_at, offset_at, nbytes_at; uint32_t ndim; };
struct layout {
    std::vector<kv_pos> kvs;
    std::vector<tensor_pos> tensors;
    size_t tables_end = 0;
    const kv_pos* kv(const std::string& k) const { for (auto& x : kvs) if (x.key == k) return &x; return nullptr; }
    const tensor_pos* t(const std::string& n) const { for (auto& x : tensors) if (x.name == n) return &x; return nullptr; }
};

layout walk(const std::vector<uint8_t>& b) {
    layout L;
    size_t p = 64;
    const uint64_t n_kv = get64(b, 16), n_t = get64(b, 24);
    auto scalar = [](uint32_t t) -> size_t { return t == 0 || t == 6 ? 1 : (t == 4 || t == 5) ? 8 : 4; };
    for (uint64_t i = 0; i < n_kv; i++) {
        kv_pos k;
        k.start = p;
        const uint32_t kl = get32(b, p);
        k.key.assign((const char*)&b[p + 4], kl);
        p += 4 + kl;
        k.type_at = p;
        k.typ = get32(b, p);
        p += 4;
        k.value_at = p;
        if (k.typ == 7) {
            p += 4 + get32(b, p);
        } else if (k.typ == 8) {
            const uint32_t et = get32(b, p);
            const uint64_t n = get64(b, p + 4);
            p += 12;
            p = (p + 7) / 8 * 8;
            for (uint64_t j = 0; j < n; j++) p += et == 7 ? 4 + get32(b, p) : scalar(et);
        } else {
            p += scalar(k.typ);
        }
        L.kvs.push_back(k);
    }
    for (uint64_t i = 0; i < n_t; i++) {
        tensor_pos t;
        t.start = p;
        const uint32_t nl = get32(b, p);
        t.name.assign((const char*)&b[p + 4], nl);
        p += 4 + nl;
        t.type_at = p;
        t.ndim_at = p + 4;
        t.ndim = get32(b, p + 4);
        t.dims_at = p + 8;
        p += 8 + 8 * t.ndim;
        t.offset_at = p;
        t.nbytes_at = p + 8;
        p += 16;
        L.tensors.push_back(t);
    }
    L.tables_end = p;
    return L;
}

struct opened {
    multiact_status st;
    std::string msg;
};
// Opens an exact-size heap copy, so the sanitizer sees any read past the end.
opened try_open(const std::vector<uint8_t>& bytes, bool verify = true) {
    std::vector<uint8_t> copy(bytes);
    multiact::mact_file f;
    multiact_error err{};
    const uint8_t dummy[8] = {0};
    opened o;
    o.st = f.open_memory(copy.empty() ? dummy : copy.data(), copy.size(), verify, &err);
    o.msg = o.st == MULTIACT_OK ? "" : err.message;
    if (o.st == MULTIACT_OK) {  // touch every tensor byte the reader hands out
        unsigned sum = 0;
        for (const auto& t : f.tensors())
            for (uint64_t i = 0; i < t.nbytes; i++) sum += static_cast<const uint8_t*>(t.data)[i];
        (void)sum;
    }
    return o;
}

#define CHECK_REJECT(bytes, status, substr)                                                        \
    do {                                                                                           \
        const opened o_ = try_open(bytes);                                                         \
        CHECK_MESSAGE(o_.st == (status), "status ", o_.st, ": ", o_.msg);                          \
        CHECK_MESSAGE(o_.msg.find(substr) != std::string::npos, "message: '", o_.msg, "' lacks '", \
                      substr, "'");                                                                \
    } while (0)

std::vector<uint8_t> valid_bytes() { return read_bytes(multiact_test::fixture("mact/valid.mact")); }

}  // namespace

TEST_CASE("mact: crc32 is zlib's CRC-32 (published check value, chaining, all tails)") {
    CHECK(multiact::crc32_update(0, "123456789", 9) == 0xCBF43926u);
    CHECK(multiact::crc32_update(0, "", 0) == 0u);
    CHECK(multiact::crc32_update(0, "The quick brown fox jumps over the lazy dog", 43) == 0x414FA339u);
    // Chaining equals one pass, for every split point and unaligned start (slice-by-8 tails).
    std::vector<uint8_t> buf(100);
    for (size_t i = 0; i < buf.size(); i++) buf[i] = (uint8_t)(i * 37 + 11);
    const uint32_t whole = multiact::crc32_update(0, buf.data(), buf.size());
    for (size_t cut = 0; cut <= buf.size(); cut++)
        REQUIRE(multiact::crc32_update(multiact::crc32_update(0, buf.data(), cut), buf.data() + cut, buf.size() - cut) == whole);
    // Bitwise CRC as an independent oracle over odd lengths and offsets.
    for (size_t off = 0; off < 9; off++)
        for (size_t n = 0; n < 40; n++) {
            uint32_t c = 0xFFFFFFFFu;
            for (size_t i = 0; i < n; i++) {
                c ^= buf[off + i];
                for (int k = 0; k < 8; k++) c = (c & 1) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
            }
            REQUIRE(multiact::crc32_update(0, buf.data() + off, n) == ~c);
        }
}

TEST_CASE("mact: valid file from the Python writer: metadata of every type") {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE_MESSAGE(f.open(multiact_test::fixture("mact/valid.mact").c_str(), true, true, &err) == MULTIACT_OK, err.message);
    const std::vector<uint8_t> bytes = valid_bytes();
    CHECK(f.file_size() == bytes.size());
    CHECK(f.checksum() == multiact::crc32_update(0, bytes.data() + 64, bytes.size() - 64));
    CHECK(f.metadata().size() == 20);

    std::string s;
    REQUIRE(f.get_str("general.architecture", &s, &err) == MULTIACT_OK);
    CHECK(s == "mact_test");
    REQUIRE(f.get_str("test.str", &s, &err) == MULTIACT_OK);
    CHECK(s == "h\xc3\xa9llo w\xc3\xb6rld \xe2\x9c\x93");
    REQUIRE(f.get_str("test.str_empty", &s, &err) == MULTIACT_OK);
    CHECK(s.empty());

    uint32_t u = 0;
    REQUIRE(f.get_u32("test.u32", &u, &err) == MULTIACT_OK);
    CHECK(u == 4000000000u);
    REQUIRE(f.get_u32("test.u8", &u, &err) == MULTIACT_OK);
    CHECK(u == 200);
    REQUIRE(f.get_u32("test.i32pos", &u, &err) == MULTIACT_OK);  // I32 >= 0 is accepted
    CHECK(u == 77);
    CHECK(f.get_u32("test.i32", &u, &err) == MULTIACT_ERR_MODEL);  // -123456
    CHECK(std::string(err.message).find("-123456") != std::string::npos);
    REQUIRE(f.get_u32("test.u64", &u, &err) == MULTIACT_ERR_MODEL);  // 2^40 + 5 does not fit
    CHECK(f.find_kv("test.u64")->typ == multiact::KV_U64);
    uint64_t u64;
    std::memcpy(&u64, f.find_kv("test.u64")->value, 8);
    CHECK(u64 == (1ull << 40) + 5);
    int32_t i32;
    std::memcpy(&i32, f.find_kv("test.i32")->value, 4);
    CHECK(f.find_kv("test.i32")->typ == multiact::KV_I32);
    CHECK(i32 == -123456);

    float x = 0;
    REQUIRE(f.get_f32("test.f32", &x, &err) == MULTIACT_OK);
    CHECK(x == 0.15625f);
    REQUIRE(f.get_f32("test.f32pi", &x, &err) == MULTIACT_OK);
    CHECK(x == 3.14159f);
    REQUIRE(f.get_f32("test.f64", &x, &err) == MULTIACT_OK);  // F64 accepted, narrowed
    CHECK(x == (float)2.718281828459045);
    double d;
    std::memcpy(&d, f.find_kv("test.f64")->value, 8);
    CHECK(d == 2.718281828459045);

    CHECK(f.find_kv("test.bool_t")->typ == multiact::KV_BOOL);
    CHECK(f.find_kv("test.bool_t")->value[0] == 1);
    CHECK(f.find_kv("test.bool_f")->value[0] == 0);

    std::vector<std::string> strs;
    REQUIRE(f.get_str_array("test.arr_str", &strs, &err) == MULTIACT_OK);
    REQUIRE(strs.size() == 5);
    CHECK(strs[0] == "[PAD]");
    CHECK(strs[1].empty());
    CHECK(strs[2] == "##ing");
    CHECK(strs[3] == "na\xc3\xafve");
    CHECK(strs[4] == "\xe6\x97\xa5\xe6\x9c\xac");
    REQUIRE(f.get_str_array("test.arr_empty", &strs, &err) == MULTIACT_OK);
    CHECK(strs.empty());

    const multiact_test::npy want = multiact_test::must_load_npy(multiact_test::fixture("mact/arr_f32.npy"));
    const float* arr = nullptr;
    REQUIRE(f.get_f32_array("test.arr_f32", 263, &arr, &err) == MULTIACT_OK);
    CHECK(reinterpret_cast<uintptr_t>(arr) % 4 == 0);
    const std::vector<float> wv = want.f32();
    CHECK(std::memcmp(arr, wv.data(), 263 * 4) == 0);
    CHECK(f.get_f32_array("test.arr_f32", 264, &arr, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("has 263 values but the model needs 264") != std::string::npos);

    const multiact::mact_kv* a64 = f.find_kv("test.arr_f64");
    REQUIRE(a64);
    CHECK(a64->typ == multiact::KV_ARR);
    CHECK(a64->elem == multiact::KV_F64);
    REQUIRE(a64->count == 5);
    const multiact_test::npy w64 = multiact_test::must_load_npy(multiact_test::fixture("mact/arr_f64.npy"));
    CHECK(std::memcmp(a64->value, w64.bytes.data(), 40) == 0);
    const multiact::mact_kv* ai = f.find_kv("test.arr_i32");
    REQUIRE(ai);
    REQUIRE(ai->count == 4);
    int32_t iv[4];
    std::memcpy(iv, ai->value, 16);
    CHECK(iv[0] == -1);
    CHECK(iv[2] == 7);
    CHECK(iv[3] == 2147483647);
    const multiact::mact_kv* au = f.find_kv("test.arr_u8");
    REQUIRE(au);
    CHECK(au->elem == multiact::KV_U8);
    CHECK(au->value[1] == 255);
    const multiact::mact_kv* ab = f.find_kv("test.arr_bool");
    REQUIRE(ab);
    CHECK(ab->elem == multiact::KV_BOOL);
    CHECK((ab->value[0] == 1 && ab->value[1] == 0 && ab->value[2] == 1));

    // Typed getters name the key and the mismatch.
    CHECK(f.get_u32("no.such.key", &u, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "missing metadata key 'no.such.key'");
    CHECK(f.get_u32("test.str", &u, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("'test.str' is str, expected an unsigned integer") != std::string::npos);
    CHECK(f.get_str("test.u32", &s, &err) == MULTIACT_ERR_MODEL);
    CHECK(f.get_f32("test.arr_f32", &x, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message).find("array of f32") != std::string::npos);
    CHECK(f.get_str_array("test.arr_f32", &strs, &err) == MULTIACT_ERR_MODEL);
}

static std::vector<float> decode(const multiact::mact_tensor& t) {
    const int64_t n = t.numel();
    std::vector<float> v((size_t)n);
    const uint8_t* p = static_cast<const uint8_t*>(t.data);
    for (int64_t i = 0; i < n && t.typ != multiact::TYPE_Q8_0; i++) {
        uint16_t h;
        if (t.typ == multiact::TYPE_F32) std::memcpy(&v[i], p + 4 * i, 4);
        if (t.typ == multiact::TYPE_F16) { std::memcpy(&h, p + 2 * i, 2); v[i] = multiact::f16_to_f32(h); }
        if (t.typ == multiact::TYPE_BF16) { std::memcpy(&h, p + 2 * i, 2); v[i] = multiact::bf16_to_f32(h); }
    }
    if (t.typ == multiact::TYPE_Q8_0)
        multiact::dequantize_row_q8_0(static_cast<const multiact::block_q8_0*>(t.data), v.data(), n);
    return v;
}

TEST_CASE("mact: valid file: every tensor type reads back the Python values; Q8_0 is bit-identical to C++") {
    for (bool use_mmap : {true, false}) {
        multiact::mact_file f;
        multiact_error err{};
        REQUIRE_MESSAGE(f.open(multiact_test::fixture("mact/valid.mact").c_str(), use_mmap, true, &err) == MULTIACT_OK,
                        err.message);
        REQUIRE(f.tensors().size() == 9);
        struct want { const char* name; multiact::type typ; std::vector<int64_t> shape; };
        const want ws[] = {
            {"t.f32", multiact::TYPE_F32, {3, 5}},        {"t.f16", multiact::TYPE_F16, {4, 6}},
            {"t.bf16", multiact::TYPE_BF16, {2, 3, 4}},   {"t.q8", multiact::TYPE_Q8_0, {3, 64}},
            {"t.1d", multiact::TYPE_F32, {7}},            {"t.4d", multiact::TYPE_Q8_0, {2, 1, 3, 32}},
            {"t.q8big", multiact::TYPE_Q8_0, {16, 256}},  {"t.f16big", multiact::TYPE_F16, {64, 96}},
            {"t.q8ties", multiact::TYPE_Q8_0, {8, 32}},
        };
        for (const want& w : ws) {
            CAPTURE(w.name);
            const multiact::mact_tensor* t = f.find(w.name);
            REQUIRE(t);
            CHECK(t->typ == w.typ);
            REQUIRE(t->ndim == (int)w.shape.size());
            for (int i = 0; i < t->ndim; i++) CHECK(t->shape[i] == w.shape[i]);
            CHECK(reinterpret_cast<uintptr_t>(t->data) % 64 == 0);
            std::string stem = w.name;
            stem[1] = '_';
            const multiact_test::npy exp = multiact_test::must_load_npy(multiact_test::fixture("mact/" + stem + "_exp.npy"));
            const multiact_test::npy src = multiact_test::must_load_npy(multiact_test::fixture("mact/" + stem + "_src.npy"));
            REQUIRE(exp.numel() == t->numel());
            const std::vector<float> got = decode(*t), e = exp.f32(), s = src.f32();
            CHECK(std::memcmp(got.data(), e.data(), got.size() * 4) == 0);
            // The C++ conversions of the source give the very bytes Python stored.
            const int64_t n = t->numel();
            if (t->typ == multiact::TYPE_Q8_0) {
                std::vector<multiact::block_q8_0> q((size_t)(n / 32));
                multiact::quantize_row_q8_0_ref(s.data(), q.data(), n);
                CHECK(std::memcmp(q.data(), t->data, (size_t)t->nbytes) == 0);
            } else if (t->typ == multiact::TYPE_F16 || t->typ == multiact::TYPE_BF16) {
                std::vector<uint16_t> h((size_t)n);
                for (int64_t i = 0; i < n; i++)
                    h[i] = t->typ == multiact::TYPE_F16 ? multiact::f32_to_f16(s[i]) : multiact::f32_to_bf16(s[i]);
                CHECK(std::memcmp(h.data(), t->data, (size_t)t->nbytes) == 0);
            }
        }
        // The round-half-away-from-zero block (d = 1): 2.5 -> 3, -2.5 -> -3, 0.5 -> 1, 126.5 -> 127.
        const multiact::block_q8_0* q = static_cast<const multiact::block_q8_0*>(f.find("t.q8")->data);
        CHECK(multiact::f16_to_f32(q[0].d) == 1.0f);
        CHECK(q[0].qs[1] == 3);
        CHECK(q[0].qs[2] == -3);
        CHECK(q[0].qs[3] == 1);
        CHECK(q[0].qs[4] == -1);
        CHECK(q[0].qs[5] == 127);
        CHECK(q[0].qs[7] == 1);
        CHECK(q[0].qs[8] == 100);
        CHECK(q[3].d == 0);  // the all-zero block of row 1
        // Exact ties at every scale 2^-4..2^3: (k + 0.5) * d -> k + 1 away from zero.
        const multiact::block_q8_0* qt = static_cast<const multiact::block_q8_0*>(f.find("t.q8ties")->data);
        for (int r = 0; r < 8; r++) {
            CHECK(multiact::f16_to_f32(qt[r].d) == std::ldexp(1.0f, r - 4));
            CHECK(qt[r].qs[1] == -58 - 1);  // k = -58: -58.5 -> -59
            CHECK(qt[r].qs[16] == 2 + 1);   // k = 2: 2.5 -> 3
        }
    }
}

TEST_CASE("mact: expect / expect_weight / expect_f32 name what does not match") {
    multiact::mact_file f;
    multiact_error err{};
    REQUIRE(f.open(multiact_test::fixture("mact/valid.mact").c_str(), true, true, &err) == MULTIACT_OK);
    const multiact::mact_tensor* t = nullptr;
    CHECK(f.expect("t.f32", {3, 5}, multiact::TYPES_ALL, &t, &err) == MULTIACT_OK);
    CHECK(t == f.find("t.f32"));
    CHECK(f.expect("t.f32", {3, 6}, multiact::TYPES_ALL, &t, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "tensor 't.f32': shape [3, 5] but the model needs [3, 6]");
    CHECK(f.expect("t.f32", {15}, multiact::TYPES_ALL, &t, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "tensor 't.f32': shape [3, 5] but the model needs [15]");
    CHECK(f.expect("t.bf16", {2, 3, 4}, multiact::TYPES_F32, &t, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "tensor 't.bf16': stored as bf16 but the model accepts f32");
    CHECK(f.expect("bert.embeddings.LayerNorm.weight", {768}, multiact::TYPES_ALL, &t, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "missing tensor 'bert.embeddings.LayerNorm.weight'");

    multiact::weight w;
    REQUIRE(f.expect_weight("t.q8", 3, 64, &w, &err) == MULTIACT_OK);
    CHECK(w.typ == multiact::TYPE_Q8_0);
    CHECK(w.rows == 3);
    CHECK(w.cols == 64);
    CHECK(w.data == f.find("t.q8")->data);
    CHECK(f.expect_weight("t.q8", 3, 32, &w, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "tensor 't.q8': shape [3, 64] but the model needs [3, 32]");
    CHECK(f.expect_weight("t.bf16", 2, 12, &w, &err) == MULTIACT_ERR_MODEL);  // 3-D is not a matrix

    const float* p = nullptr;
    REQUIRE(f.expect_f32("t.1d", {7}, &p, &err) == MULTIACT_OK);
    CHECK(p == f.find("t.1d")->data);
    CHECK(f.expect_f32("t.f16", {4, 6}, &p, &err) == MULTIACT_ERR_MODEL);
    CHECK(std::string(err.message) == "tensor 't.f16': stored as f16 but the model accepts f32");
}

TEST_CASE("mact: edge-case files open; file-level errors") {
    multiact_error err{};
    {
        multiact::mact_file f;
        REQUIRE_MESSAGE(f.open(multiact_test::fixture("mact/empty.mact").c_str(), true, true, &err) == MULTIACT_OK, err.message);
        CHECK(f.tensors().empty());
        CHECK(f.metadata().empty());
        CHECK(f.file_size() == 64);
    }
    {
        multiact::mact_file f;
        REQUIRE_MESSAGE(f.open(multiact_test::fixture("mact/align16.mact").c_str(), false, true, &err) == MULTIACT_OK, err.message);
        REQUIRE(f.find("b"));
        CHECK(f.find("b")->offset % 16 == 0);
        CHECK(f.is_open());
        f.close();
        CHECK_FALSE(f.is_open());
        CHECK(f.tensors().empty());
    }
    multiact::mact_file f;
    CHECK(f.open("/nonexistent/dir/model.mact", true, true, &err) == MULTIACT_ERR_IO);
    CHECK(std::string(err.message).find("cannot open '/nonexistent/dir/model.mact'") != std::string::npos);
    CHECK(f.open("/tmp", true, true, &err) == MULTIACT_ERR_IO);
    CHECK(std::string(err.message).find("not a regular file") != std::string::npos);
    CHECK(f.open(nullptr, true, true, &err) == MULTIACT_ERR_INVALID_ARG);
    const std::string empty = multiact_test::fixture("mact/zero_bytes.tmp");
    std::fclose(std::fopen(empty.c_str(), "wb"));
    CHECK(f.open(empty.c_str(), true, true, &err) == MULTIACT_ERR_FORMAT);
    CHECK(std::string(err.message).find("smaller than the 64-byte header") != std::string::npos);
    std::remove(empty.c_str());
    // A corrupt file on disk reports its path, and the object stays closed.
    std::vector<uint8_t> b = valid_bytes();
    b[200] ^= 0x40;
    const std::string bad = multiact_test::fixture("mact/flipped.tmp");
    {
        std::ofstream o(bad, std::ios::binary);
        o.write(reinterpret_cast<const char*>(b.data()), (std::streamsize)b.size());
    }
    CHECK(f.open(bad.c_str(), true, true, &err) == MULTIACT_ERR_CHECKSUM);
    CHECK(std::string(err.message).find(bad + ": checksum mismatch") == 0);
    CHECK_FALSE(f.is_open());
    CHECK(f.open(bad.c_str(), false, false, &err) == MULTIACT_OK);  // the same bytes pass without the checksum
    std::remove(bad.c_str());

    std::vector<uint8_t> v = valid_bytes();
    v.insert(v.begin(), 0);
    CHECK(f.open_memory(v.data() + 1, v.size() - 1, true, &err) == MULTIACT_ERR_INVALID_ARG);
    CHECK(f.open_memory(nullptr, 100, true, &err) == MULTIACT_ERR_INVALID_ARG);
}

TEST_CASE("mact: truncated at every header/table byte and inside every tensor") {
    const std::vector<uint8_t> b = valid_bytes();
    const layout L = walk(b);
    const uint64_t data_offset = get64(b, 32);
    REQUIRE(L.tables_end <= data_offset);
    // Plain truncation: the header's file_size no longer matches.
    for (size_t n = 0; n < data_offset + 8; n++) {
        CAPTURE(n);
        std::vector<uint8_t> c(b.begin(), b.begin() + (long)n);
        if (n < 64) CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "smaller than the 64-byte header");
        else CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "truncated: header says file_size");
    }
    // Truncation with the header rewritten to match (and a fresh CRC): the table
    // and offset bounds themselves must catch it.
    for (size_t n = 64; n < b.size(); n++) {
        const bool in_tables = n <= L.tables_end + 64;
        bool in_tensor = false;
        for (const auto& t : L.tensors) {
            const uint64_t off = data_offset + get64(b, t.offset_at), nb = get64(b, t.nbytes_at);
            if (n == off + nb / 2 || n == off + nb - 1 || n == off + 1) in_tensor = true;
        }
        if (!in_tables && !in_tensor) continue;
        CAPTURE(n);
        std::vector<uint8_t> c(b.begin(), b.begin() + (long)n);
        const uint64_t doff = n >= data_offset ? data_offset : std::max<uint64_t>(64, n / 64 * 64);
        put64(c, 32, doff);
        put64(c, 40, n - doff);
        put64(c, 48, n);
        fix_crc(c);
        const opened o = try_open(c);
        CHECK_MESSAGE(o.st == MULTIACT_ERR_FORMAT, o.msg);
        if (in_tensor && n > data_offset) CHECK_MESSAGE(o.msg.find("leave the") != std::string::npos, o.msg);
    }
}

TEST_CASE("mact: header corruptions") {
    const std::vector<uint8_t> b = valid_bytes();
    std::vector<uint8_t> c;
    c = b; c[0] = 'G'; c[1] = 'G'; c[2] = 'U'; c[3] = 'F';
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "bad magic 47 47 55 46");
    c = b; put32(c, 4, 2);
    CHECK_REJECT(c, MULTIACT_ERR_VERSION, "format version 2 is newer than this build reads (version 1)");
    c = b; put32(c, 4, 0);
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "format version 0");
    for (uint32_t a : {0u, 4u, 48u, 96u, 1u << 24}) {
        CAPTURE(a);
        c = b; put32(c, 8, a);
        CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "alignment " + std::to_string(a) + " is not a power of two");
    }
    c = b; c[13] = 1;
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "reserved header fields");
    c = b; c.push_back(0);
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "trailing bytes: header says file_size");
    c = b; put64(c, 48, get64(b, 48) + 64); c.resize(c.size() + 64);  // file_size ok, data_size not
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "data section [offset");
    c = b; put64(c, 32, get64(b, 32) + 8); put64(c, 40, get64(b, 40) - 8);  // misaligned data_offset
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "data section [offset");
    c = b; put64(c, 40, UINT64_MAX);  // data_offset + data_size overflows
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "data section [offset");
    c = b; put64(c, 16, 1ull << 62);
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "n_kv 4611686018427387904 is impossible");
    c = b; put64(c, 24, UINT64_MAX);
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, "n_tensors 18446744073709551615 is impossible");
    c = b; put64(c, 16, get64(b, 16) + 1);  // one entry too many: tensor infos read as metadata
    { const opened o = try_open(c); CHECK(o.st == MULTIACT_ERR_FORMAT); CHECK(!o.msg.empty()); }
    c = b; put64(c, 24, get64(b, 24) + 1);  // the zero padding is read as one more tensor
    const std::string extra = "tensor entry " + std::to_string(get64(b, 24)) + ": name length ";
    CHECK_REJECT(c, MULTIACT_ERR_FORMAT, extra + (get64(b, 32) - walk(b).tables_end >= 4 ? "0 not in 1..127" : "runs past"));
}

TEST_CASE("mact: metadata table corruptions (with a valid CRC)") {
    const std::vector<uint8_t> b = valid_bytes();
    const layout L = walk(b);
    REQUIRE(L.kvs.size() == 20);
    std::vector<uint8_t> c;
    auto rej = [&](const std::string& what, multiact_status st, const std::string& sub) {
        CAPTURE(what);
        fix_crc(c);
        CHECK_REJECT(c, st, sub);
    };
    const kv_pos& k0 = L.kvs[0];
    c = b; put32(c, k0.start, 0xFFFFFFF0u);
    rej("key length", MULTIACT_ERR_FORMAT, "metadata entry 0: key length 4294967280 not in 1..255");
    c = b; put32(c, k0.start, 0);
    rej("key length 0", MULTIACT_ERR_FORMAT, "metadata entry 0: key length 0 not in 1..255");
    c = b; c[k0.start + 4] = 0;
    rej("NUL in key", MULTIACT_ERR_FORMAT, "metadata entry 0: key is not UTF-8");
    c = b; c[k0.start + 5] = 0xff;
    rej("bad UTF-8", MULTIACT_ERR_FORMAT, "metadata entry 0: key is not UTF-8");
    c = b; put32(c, k0.type_at, 9);
    rej("kv type", MULTIACT_ERR_FORMAT, "metadata 'general.architecture': unknown value type 9");
    c = b; put32(c, k0.value_at, 0xFFFFFFFFu);
    rej("string length", MULTIACT_ERR_FORMAT, "metadata 'general.architecture': string runs past the tables");
    const kv_pos* arr = L.kv("test.arr_f32");
    REQUIRE(arr);
    c = b; put32(c, arr->value_at, 8);
    rej("array of arrays", MULTIACT_ERR_FORMAT, "metadata 'test.arr_f32': unknown array element type 8");
    c = b; put64(c, arr->value_at + 4, 1ull << 60);
    rej("array count", MULTIACT_ERR_FORMAT, "metadata 'test.arr_f32': 1152921504606846976 f32 elements cannot fit");
    const kv_pos* sarr = L.kv("test.arr_str");
    REQUIRE(sarr);
    c = b; put64(c, sarr->value_at + 4, 1ull << 40);
    rej("string array count", MULTIACT_ERR_FORMAT, "metadata 'test.arr_str': 1099511627776 strings cannot fit");
    c = b; put32(c, (sarr->value_at + 12 + 7) / 8 * 8, 0x7FFFFFFF);
    rej("string in array", MULTIACT_ERR_FORMAT, "metadata 'test.arr_str': string 0 of 5 runs past the tables");
    const kv_pos* padded = nullptr;  // an array whose elements needed padding
    for (const auto& k : L.kvs)
        if (k.typ == multiact::KV_ARR && (k.value_at + 12) % 8 != 0 && !padded) padded = &k;
    REQUIRE(padded);
    c = b; c[padded->value_at + 12] = 1;
    rej("array padding", MULTIACT_ERR_FORMAT, "metadata '" + padded->key + "': nonzero array padding");
    const kv_pos* bt = L.kv("test.bool_t");
    REQUIRE(bt);
    c = b; c[bt->value_at] = 2;
    rej("bool", MULTIACT_ERR_FORMAT, "metadata 'test.bool_t': bool value is 2");
    const kv_pos* ku = L.kv("test.u32");
    const kv_pos* ki = L.kv("test.i32");
    REQUIRE(ku);
    REQUIRE(ki);
    c = b; c[ki->start + 4 + 5] = 'u';  // "test.i32" -> "test.u32"
    rej("duplicate key", MULTIACT_ERR_FORMAT, "duplicate metadata key 'test.u32'");
}

TEST_CASE("mact: tensor table corruptions (with a valid CRC)") {
    const std::vector<uint8_t> b = valid_bytes();
    const layout L = walk(b);
    REQUIRE(L.tensors.size() == 9);
    const tensor_pos& t0 = *L.t("t.f32");  // [3, 5] f32 at offset 0
    const tensor_pos& t1 = *L.t("t.f16");  // [4, 6] f16
    const tensor_pos& tq = *L.t("t.q8");
    const uint64_t data_size = get64(b, 40);
    std::vector<uint8_t> c;
    auto rej = [&](const std::string& what, multiact_status st, const std::string& sub) {
        CAPTURE(what);
        fix_crc(c);
        CHECK_REJECT(c, st, sub);
    };
    c = b; put32(c, t0.start, 1000);
    rej("name length", MULTIACT_ERR_FORMAT, "tensor entry 0: name length 1000 not in 1..127");
    c = b; put32(c, t0.start, 0);
    rej("name length 0", MULTIACT_ERR_FORMAT, "tensor entry 0: name length 0 not in 1..127");
    c = b; put32(c, t0.type_at, 99);
    rej("tensor type", MULTIACT_ERR_FORMAT, "tensor 't.f32': unknown type 99");
    c = b; put32(c, t0.type_at, multiact::TYPE_Q8_0);
    rej("q8 with 5 columns", MULTIACT_ERR_FORMAT, "tensor 't.f32': q8_0 needs the last dim (5) to be a multiple of 32");
    c = b; put32(c, t0.ndim_at, 5);
    rej("ndim 5", MULTIACT_ERR_FORMAT, "tensor 't.f32': ndim 5 not in 1..4");
    c = b; put32(c, t0.ndim_at, 0);
    rej("ndim 0", MULTIACT_ERR_FORMAT, "tensor 't.f32': ndim 0 not in 1..4");
    c = b; put32(c, t0.ndim_at, 0xFFFFFFFFu);
    rej("ndim huge", MULTIACT_ERR_FORMAT, "tensor 't.f32': ndim 4294967295 not in 1..4");
    c = b; put64(c, t0.dims_at, 0);
    rej("dim 0", MULTIACT_ERR_FORMAT, "tensor 't.f32': dim 0 is 0, not a positive size");
    c = b; put64(c, t0.dims_at + 8, 1ull << 63);
    rej("dim 2^63", MULTIACT_ERR_FORMAT, "tensor 't.f32': dim 1 is 9223372036854775808, not a positive size");
    c = b; put64(c, t0.dims_at, 1ull << 32); put64(c, t0.dims_at + 8, 1ull << 32);
    rej("numel overflow", MULTIACT_ERR_FORMAT, "tensor 't.f32': element count overflows");
    c = b; put64(c, t0.dims_at, 1ull << 60);
    rej("byte count overflow", MULTIACT_ERR_FORMAT, "tensor 't.f32': byte count overflows");
    c = b; put64(c, t0.dims_at, 1ull << 59);
    rej("huge dims", MULTIACT_ERR_FORMAT, "tensor 't.f32': nbytes 60 but f32 [576460752303423488, 5] needs 11529215046068469760");
    c = b; put64(c, t0.dims_at, 1ull << 62);
    rej("numel > int64", MULTIACT_ERR_FORMAT, "tensor 't.f32': element count overflows");
    c = b; put64(c, t0.dims_at, 4);
    rej("wrong shape for nbytes", MULTIACT_ERR_FORMAT, "tensor 't.f32': nbytes 60 but f32 [4, 5] needs 80");
    c = b; put64(c, t0.nbytes_at, 61);
    rej("wrong nbytes", MULTIACT_ERR_FORMAT, "tensor 't.f32': nbytes 61 but f32 [3, 5] needs 60");
    c = b; put64(c, t0.offset_at, 8);
    rej("unaligned offset", MULTIACT_ERR_FORMAT, "tensor 't.f32': offset 8 is not a multiple of the alignment 64");
    c = b; put64(c, t0.offset_at, data_size);
    rej("offset at end", MULTIACT_ERR_FORMAT, "tensor 't.f32': bytes [" + std::to_string(data_size));
    c = b; put64(c, t0.offset_at, UINT64_MAX - 63);
    rej("offset wraps", MULTIACT_ERR_FORMAT, "leave the " + std::to_string(data_size) + "-byte data section");
    c = b; put64(c, t1.offset_at, get64(b, t0.offset_at));
    rej("overlap", MULTIACT_ERR_FORMAT, "tensors 't.f32' [0, +60) and 't.f16' [0, +48) overlap");
    c = b; std::memcpy(&c[t1.start + 4], "t.f32", 5);
    rej("duplicate name", MULTIACT_ERR_FORMAT, "duplicate tensor name 't.f32'");
    c = b; c[L.tables_end] = 7;
    rej("padding after tables", MULTIACT_ERR_FORMAT, "are not zero padding");

    // Data corruptions.
    const uint64_t q_off = get64(b, 32) + get64(b, tq.offset_at);
    c = b; c[q_off + 40] ^= 0x01;  // no CRC fix: the checksum catches it
    CHECK_REJECT(c, MULTIACT_ERR_CHECKSUM, "checksum mismatch: stored crc32");
    CHECK(try_open(c, false).st == MULTIACT_OK);
    c = b; c[b.size() - 1] ^= 0x80;  // the last byte is covered too
    CHECK_REJECT(c, MULTIACT_ERR_CHECKSUM, "checksum mismatch");
    c = b; c[70] ^= 0x01;  // a table byte right after the header
    CHECK(try_open(c).st != MULTIACT_OK);
    c = b; c[q_off + 34] = 0x00; c[q_off + 35] = 0x7e;  // block 1 scale = NaN
    rej("NaN scale", MULTIACT_ERR_FORMAT, "tensor 't.q8': q8_0 block 1 has a NaN scale (0x7e00)");
    c = b; c[q_off] = 0x00; c[q_off + 1] = 0xfc;  // block 0 scale = -Inf
    rej("Inf scale", MULTIACT_ERR_FORMAT, "tensor 't.q8': q8_0 block 0 has a Inf scale (0xfc00)");
}

TEST_CASE("mact: random byte corruptions of the tables never crash") {
    const std::vector<uint8_t> b = valid_bytes();
    const layout L = walk(b);
    std::mt19937 rng(42);
    int rejected = 0;
    for (int it = 0; it < 3000; it++) {
        std::vector<uint8_t> c = b;
        const int flips = 1 + (int)(rng() % 4);
        for (int k = 0; k < flips; k++) {
            const size_t p = 16 + rng() % (L.tables_end - 16);
            c[p] = (it & 1) ? (uint8_t)rng() : (uint8_t)(c[p] ^ (1u << (rng() % 8)));
        }
        if (c[56] == b[56] && c[57] == b[57] && c[58] == b[58] && c[59] == b[59]) fix_crc(c);
        const opened o = try_open(c);
        if (o.st != MULTIACT_OK) {
            rejected++;
            REQUIRE_MESSAGE(!o.msg.empty(), "status ", o.st, " without a message");
        }
    }
    MESSAGE("random table corruptions rejected: ", rejected, " of 3000");
    CHECK(rejected > 1000);
}
