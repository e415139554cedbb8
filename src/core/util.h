// util.h — the small helpers several parts share: FNV-1a 64 hashing, the
// splitmix64 generator, and strict UTF-8 (as Rust's str: no overlongs, no
// surrogates, nothing above U+10FFFF).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

namespace multiact {

// ---------------------------------------------------------------- FNV-1a 64
constexpr uint64_t FNV1A64_BASIS = 0xcbf29ce484222325ull;  // 14695981039346656037
constexpr uint64_t FNV1A64_PRIME = 0x100000001b3ull;       // 1099511628211

// Continues the hash h over n bytes (start with h = FNV1A64_BASIS).
inline uint64_t fnv1a64(uint64_t h, const void* data, size_t n) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * FNV1A64_PRIME;
    return h;
}

// ---------------------------------------------------------------- splitmix64
// One step of Vigna's splitmix64: advances *state by the golden-ratio gamma
// and returns the finalised value.
inline uint64_t splitmix64_next(uint64_t* state) {
    uint64_t z = (*state += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

// ---------------------------------------------------------------- UTF-8
// Length (1..4) of the sequence at s[i] (i < n) and its scalar value in *cp,
// or 0 if the bytes there are not valid UTF-8.
inline int utf8_decode(const unsigned char* s, size_t n, size_t i, uint32_t* cp) {
    const unsigned char b = s[i];
    if (b < 0x80) { *cp = b; return 1; }
    int len;
    uint32_t c, min;
    if (b >= 0xC2 && b <= 0xDF) { len = 2; c = b & 0x1Fu; min = 0x80; }
    else if (b >= 0xE0 && b <= 0xEF) { len = 3; c = b & 0x0Fu; min = 0x800; }
    else if (b >= 0xF0 && b <= 0xF4) { len = 4; c = b & 0x07u; min = 0x10000; }
    else return 0;
    if (n - i < (size_t)len) return 0;
    for (int k = 1; k < len; k++) {
        if ((s[i + k] & 0xC0) != 0x80) return 0;
        c = (c << 6) | (s[i + k] & 0x3Fu);
    }
    if (c < min || c > 0x10FFFF || (c >= 0xD800 && c <= 0xDFFF)) return 0;
    *cp = c;
    return len;
}

// Whole-buffer check; with allow_nul false a U+0000 also fails it.
inline bool utf8_valid(const void* data, size_t n, bool allow_nul = true) {
    const unsigned char* s = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n;) {
        uint32_t cp;
        const int len = utf8_decode(s, n, i, &cp);
        if (len == 0 || (cp == 0 && !allow_nul)) return false;
        i += (size_t)len;
    }
    return true;
}

// Writes the 1..4 byte encoding of the scalar value c (< 0x110000) to out.
inline int utf8_encode(uint32_t c, char* out) {
    if (c < 0x80) { out[0] = (char)c; return 1; }
    if (c < 0x800) {
        out[0] = (char)(0xC0 | (c >> 6));
        out[1] = (char)(0x80 | (c & 0x3F));
        return 2;
    }
    if (c < 0x10000) {
        out[0] = (char)(0xE0 | (c >> 12));
        out[1] = (char)(0x80 | ((c >> 6) & 0x3F));
        out[2] = (char)(0x80 | (c & 0x3F));
        return 3;
    }
    out[0] = (char)(0xF0 | (c >> 18));
    out[1] = (char)(0x80 | ((c >> 12) & 0x3F));
    out[2] = (char)(0x80 | ((c >> 6) & 0x3F));
    out[3] = (char)(0x80 | (c & 0x3F));
    return 4;
}

// ---------------------------------------------------------------- strings
inline bool ends_with(const std::string& s, const char* suffix) {
    const size_t n = std::strlen(suffix);
    return s.size() >= n && s.compare(s.size() - n, n, suffix) == 0;
}

}  // namespace multiact
