// test_util.cpp — .npy reader for fixtures.
#include "test_util.h"

#include <doctest/doctest.h>

#include <cstring>

namespace multiact_test {

static bool parse_header(const std::string& h, npy* out, std::string* why) {
    auto field = [&](const char* key) -> std::string {
        size_t p = h.find(key);
        if (p == std::string::npos) return "";
        p = h.find(':', p);
        if (p == std::string::npos) return "";
        return h.substr(p + 1);
    };
    std::string d = field("'descr'");
    size_t q1 = d.find('\''), q2 = d.find('\'', q1 + 1);
    if (q1 == std::string::npos || q2 == std::string::npos) { *why = "no descr"; return false; }
    out->descr = d.substr(q1 + 1, q2 - q1 - 1);
    std::string f = field("'fortran_order'");
    if (f.find("True") != std::string::npos && f.find("True") < f.find(',')) { *why = "fortran order"; return false; }
    std::string s = field("'shape'");
    size_t a = s.find('('), b = s.find(')');
    if (a == std::string::npos || b == std::string::npos) { *why = "no shape"; return false; }
    std::string dims = s.substr(a + 1, b - a - 1);
    out->shape.clear();
    size_t i = 0;
    while (i < dims.size()) {
        while (i < dims.size() && (dims[i] == ' ' || dims[i] == ',')) i++;
        if (i >= dims.size()) break;
        out->shape.push_back(std::strtoll(dims.c_str() + i, nullptr, 10));
        while (i < dims.size() && dims[i] != ',') i++;
    }
    return true;
}

static int elem_size(const std::string& d) {
    if (d.size() < 3) return 0;
    return std::atoi(d.c_str() + 2);
}

bool load_npy(const std::string& path, npy* out, std::string* why) {
    FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) { *why = "cannot open " + path; return false; }
    unsigned char pre[10];
    bool ok = std::fread(pre, 1, 10, f) == 10 && std::memcmp(pre, "\x93NUMPY", 6) == 0;
    uint32_t hl = 0;
    if (ok) {
        if (pre[6] == 1) {
            hl = (uint32_t)pre[8] | ((uint32_t)pre[9] << 8);
        } else {
            unsigned char ext[2];
            ok = std::fread(ext, 1, 2, f) == 2;
            hl = (uint32_t)pre[8] | ((uint32_t)pre[9] << 8) | ((uint32_t)ext[0] << 16) | ((uint32_t)ext[1] << 24);
        }
    }
    std::string h(hl, '\0');
    ok = ok && std::fread(&h[0], 1, hl, f) == hl && parse_header(h, out, why);
    if (ok) {
        const int es = elem_size(out->descr);
        out->bytes.resize((size_t)(out->numel() * es));
        ok = es > 0 && std::fread(out->bytes.data(), 1, out->bytes.size(), f) == out->bytes.size();
        if (!ok) *why = "short payload in " + path;
    } else if (why->empty()) {
        *why = "bad npy header in " + path;
    }
    std::fclose(f);
    return ok;
}

npy must_load_npy(const std::string& path) {
    npy a;
    std::string why;
    const bool ok = load_npy(path, &a, &why);
    if (!ok) FAIL("fixture missing or unreadable (run `make fixtures`): ", why);
    return a;
}

std::vector<float> npy::f32() const {
    const int64_t n = numel();
    std::vector<float> v((size_t)n);
    for (int64_t i = 0; i < n; i++) {
        const uint8_t* p = bytes.data();
        if (descr == "<f4") { float x; std::memcpy(&x, p + 4 * i, 4); v[i] = x; }
        else if (descr == "<f8") { double x; std::memcpy(&x, p + 8 * i, 8); v[i] = (float)x; }
        else if (descr == "<i4") { int32_t x; std::memcpy(&x, p + 4 * i, 4); v[i] = (float)x; }
        else if (descr == "<i8") { int64_t x; std::memcpy(&x, p + 8 * i, 8); v[i] = (float)x; }
        else if (descr == "|u1") { v[i] = p[i]; }
    }
    return v;
}

std::vector<int64_t> npy::i64() const {
    const int64_t n = numel();
    std::vector<int64_t> v((size_t)n);
    for (int64_t i = 0; i < n; i++) {
        const uint8_t* p = bytes.data();
        if (descr == "<i4") { int32_t x; std::memcpy(&x, p + 4 * i, 4); v[i] = x; }
        else if (descr == "<i8") { int64_t x; std::memcpy(&x, p + 8 * i, 8); v[i] = x; }
        else if (descr == "|u1") { v[i] = p[i]; }
        else if (descr == "<f4") { float x; std::memcpy(&x, p + 4 * i, 4); v[i] = (int64_t)x; }
    }
    return v;
}

}  // namespace multiact_test
