// mact_write.cpp — the .mact writer (layout in io/mact.h, byte order of
// weights_converter/mact.py's write_mact).
#include "core/util.h"
#include "io/mact_write.h"

#include <algorithm>
#include <cstring>

#include "io/npy.h"

namespace multiact {

namespace {

void put_le(std::vector<uint8_t>* b, uint64_t v, int nbytes) {
    for (int i = 0; i < nbytes; i++) b->push_back((uint8_t)(v >> (8 * i)));
}
void set_le(uint8_t* p, uint64_t v, int nbytes) {
    for (int i = 0; i < nbytes; i++) p[i] = (uint8_t)(v >> (8 * i));
}

bool name_ok(const std::string& s, size_t limit) {
    return !s.empty() && s.size() <= limit && std::memchr(s.data(), 0, s.size()) == nullptr &&
           utf8_valid(s.data(), s.size());
}

// Bytes of one scalar of this type; 0 for KV_STR, KV_ARR and unknown types.
uint64_t scalar_bytes(kv_type t) {
    switch (t) {
        case KV_U8: case KV_BOOL: return 1;
        case KV_I32: case KV_U32: case KV_F32: return 4;
        case KV_U64: case KV_F64: return 8;
        default: return 0;
    }
}

uint32_t f32_bits(float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
}

}  // namespace

void mact_writer::add_scalar(const char* key, kv_type t, uint64_t bits, int nbytes) {
    kv_entry e{key ? key : "", t, t, 0, {}};
    put_le(&e.payload, bits, nbytes);
    kv_.push_back(std::move(e));
}

void mact_writer::add_array_bytes(const char* key, kv_type elem, uint64_t count, std::vector<uint8_t> payload) {
    kv_.push_back(kv_entry{key ? key : "", KV_ARR, elem, count, std::move(payload)});
}

void mact_writer::add_u8(const char* key, uint8_t v) { add_scalar(key, KV_U8, v, 1); }
void mact_writer::add_i32(const char* key, int32_t v) { add_scalar(key, KV_I32, (uint32_t)v, 4); }
void mact_writer::add_u32(const char* key, uint32_t v) { add_scalar(key, KV_U32, v, 4); }
void mact_writer::add_f32(const char* key, float v) { add_scalar(key, KV_F32, f32_bits(v), 4); }
void mact_writer::add_u64(const char* key, uint64_t v) { add_scalar(key, KV_U64, v, 8); }
void mact_writer::add_f64(const char* key, double v) {
    uint64_t u;
    std::memcpy(&u, &v, 8);
    add_scalar(key, KV_F64, u, 8);
}
void mact_writer::add_bool(const char* key, bool v) { add_scalar(key, KV_BOOL, v ? 1 : 0, 1); }

void mact_writer::add_str(const char* key, const std::string& v) {
    if (v.size() > UINT32_MAX && too_long_.empty()) too_long_ = key ? key : "";
    kv_entry e{key ? key : "", KV_STR, KV_STR, 0, {}};
    put_le(&e.payload, (uint64_t)v.size(), 4);
    e.payload.insert(e.payload.end(), v.begin(), v.end());
    kv_.push_back(std::move(e));
}

void mact_writer::add_i32_array(const char* key, const std::vector<int32_t>& v) {
    std::vector<uint8_t> p;
    for (int32_t x : v) put_le(&p, (uint32_t)x, 4);
    add_array_bytes(key, KV_I32, v.size(), std::move(p));
}

void mact_writer::add_u32_array(const char* key, const std::vector<uint32_t>& v) {
    std::vector<uint8_t> p;
    for (uint32_t x : v) put_le(&p, x, 4);
    add_array_bytes(key, KV_U32, v.size(), std::move(p));
}

void mact_writer::add_f32_array(const char* key, const std::vector<float>& v) {
    std::vector<uint8_t> p;
    for (float x : v) put_le(&p, f32_bits(x), 4);
    add_array_bytes(key, KV_F32, v.size(), std::move(p));
}

void mact_writer::add_str_array(const char* key, const std::vector<std::string>& v) {
    std::vector<uint8_t> p;
    for (const std::string& s : v) {
        if (s.size() > UINT32_MAX && too_long_.empty()) too_long_ = key ? key : "";
        put_le(&p, (uint64_t)s.size(), 4);
        p.insert(p.end(), s.begin(), s.end());
    }
    add_array_bytes(key, KV_STR, v.size(), std::move(p));
}

void mact_writer::add_array(const char* key, kv_type elem, uint64_t count, const void* bytes, size_t nbytes) {
    const uint8_t* p = static_cast<const uint8_t*>(bytes);
    add_array_bytes(key, elem, count, p && nbytes ? std::vector<uint8_t>(p, p + nbytes) : std::vector<uint8_t>());
}

void mact_writer::add_tensor(const char* name, type typ, const std::vector<int64_t>& shape, const void* data,
                             size_t nbytes) {
    tensor_entry t{name ? name : "", typ, shape, {}};
    if (data && nbytes) t.bytes.assign(static_cast<const uint8_t*>(data), static_cast<const uint8_t*>(data) + nbytes);
    tensors_.push_back(std::move(t));
}

multiact_status mact_writer::serialize(std::vector<uint8_t>* out, multiact_error* err) const {
    if (!out) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: null output");
    if (align_ < 8 || (align_ & (align_ - 1)) != 0 || align_ > (1u << 20))
        return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: alignment %u is not a power of two in [8, 2^20]", align_);
    if (!too_long_.empty())
        return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: metadata '%s': a string longer than 4 GiB", too_long_.c_str());
    std::vector<uint8_t> b(MACT_HEADER_BYTES, 0);
    for (size_t i = 0; i < kv_.size(); i++) {
        const kv_entry& e = kv_[i];
        if (!name_ok(e.key, 255))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: metadata key %zu '%s' is not 1..255 bytes of UTF-8 without NUL",
                        i, e.key.c_str());
        for (size_t j = 0; j < i; j++)
            if (kv_[j].key == e.key) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: duplicate metadata key '%s'", e.key.c_str());
        if (e.typ == KV_ARR && e.elem != KV_STR) {
            uint64_t want = 0;
            if (scalar_bytes(e.elem) == 0 || !mul_ok(e.count, scalar_bytes(e.elem), &want) || want != e.payload.size())
                return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: metadata '%s': %zu bytes are not %llu elements of type %u",
                            e.key.c_str(), e.payload.size(), (unsigned long long)e.count, (unsigned)e.elem);
            if (e.elem == KV_BOOL)
                for (uint8_t x : e.payload)
                    if (x > 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: metadata '%s': bool element %u", e.key.c_str(), x);
        }
        put_le(&b, e.key.size(), 4);
        b.insert(b.end(), e.key.begin(), e.key.end());
        put_le(&b, e.typ, 4);
        if (e.typ == KV_ARR) {
            put_le(&b, e.elem, 4);
            put_le(&b, e.count, 8);
            b.resize(align_up(b.size(), 8), 0);
        }
        b.insert(b.end(), e.payload.begin(), e.payload.end());
    }
    std::vector<uint64_t> rel(tensors_.size());
    uint64_t data_size = 0;
    for (size_t i = 0; i < tensors_.size(); i++) {
        const tensor_entry& t = tensors_[i];
        const char* name = t.name.c_str();
        if (!name_ok(t.name, 127))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor %zu '%s' is not named by 1..127 bytes of UTF-8 without NUL",
                        i, name);
        for (size_t j = 0; j < i; j++)
            if (tensors_[j].name == t.name) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: duplicate tensor '%s'", name);
        if ((uint32_t)t.typ >= TYPE_COUNT) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor '%s': unknown type", name);
        if (t.shape.empty() || t.shape.size() > 4)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor '%s': %zu dims (need 1..4)", name, t.shape.size());
        uint64_t numel = 1;
        for (int64_t d : t.shape)
            if (d <= 0 || !mul_ok(numel, (uint64_t)d, &numel) || numel > (uint64_t)INT64_MAX)
                return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor '%s': dims must be positive and small enough", name);
        const uint64_t bs = (uint64_t)type_block_size(t.typ);
        if ((uint64_t)t.shape.back() % bs != 0)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor '%s': %s needs the last dim to be a multiple of %llu",
                        name, type_name(t.typ), (unsigned long long)bs);
        const uint64_t want = numel / bs * (uint64_t)type_block_bytes(t.typ);
        if (t.bytes.size() != want)
            return fail(err, MULTIACT_ERR_INVALID_ARG, "mact writer: tensor '%s': %zu bytes given, %s of this shape needs %llu",
                        name, t.bytes.size(), type_name(t.typ), (unsigned long long)want);
        put_le(&b, t.name.size(), 4);
        b.insert(b.end(), t.name.begin(), t.name.end());
        put_le(&b, (uint32_t)t.typ, 4);
        put_le(&b, t.shape.size(), 4);
        for (int64_t d : t.shape) put_le(&b, (uint64_t)d, 8);
        rel[i] = data_size;
        put_le(&b, rel[i], 8);
        put_le(&b, want, 8);
        data_size = align_up(data_size + want, align_);
    }
    const uint64_t data_offset = align_up(b.size(), align_);
    const uint64_t file_size = data_offset + data_size;
    if ((uint64_t)(size_t)file_size != file_size)
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "mact writer: %llu bytes do not fit this address space",
                    (unsigned long long)file_size);
    b.resize((size_t)file_size, 0);
    for (size_t i = 0; i < tensors_.size(); i++)
        if (!tensors_[i].bytes.empty())
            std::memcpy(b.data() + data_offset + rel[i], tensors_[i].bytes.data(), tensors_[i].bytes.size());
    uint8_t* h = b.data();
    std::memcpy(h, "MACT", 4);
    set_le(h + 4, 1, 4);
    set_le(h + 8, align_, 4);
    set_le(h + 16, kv_.size(), 8);
    set_le(h + 24, tensors_.size(), 8);
    set_le(h + 32, data_offset, 8);
    set_le(h + 40, data_size, 8);
    set_le(h + 48, file_size, 8);
    set_le(h + 56, crc32_update(0, h + MACT_HEADER_BYTES, (size_t)(file_size - MACT_HEADER_BYTES)), 4);
    *out = std::move(b);
    return MULTIACT_OK;
}

multiact_status mact_writer::write_file(const char* path, multiact_error* err) const {
    std::vector<uint8_t> bytes;
    const multiact_status st = serialize(&bytes, err);
    if (st != MULTIACT_OK) return st;
    return write_file_atomic(path, bytes.data(), bytes.size(), err);
}

}  // namespace multiact
