// mact_write.h — writer of the .mact container (layout in io/mact.h).
// For the same entries in the same order it writes the bytes that
// weights_converter/mact.py's write_mact writes: tables in insertion order,
// array payloads padded to a file offset multiple of 8, each tensor at the
// next multiple of the alignment, the data section padded to the alignment,
// the CRC-32 of everything after the header. Entries are copied when added;
// every name, shape and byte count is checked by serialize(), so a writer
// that was handed bad input fails there with a message, never later.
#pragma once

#include <initializer_list>
#include <string>
#include <vector>

#include "core/common.h"
#include "io/mact.h"

namespace multiact {

class mact_writer {
public:
    explicit mact_writer(uint32_t alignment = 64) : align_(alignment) {}

    void add_u8(const char* key, uint8_t v);
    void add_i32(const char* key, int32_t v);
    void add_u32(const char* key, uint32_t v);
    void add_f32(const char* key, float v);
    void add_u64(const char* key, uint64_t v);
    void add_f64(const char* key, double v);
    void add_bool(const char* key, bool v);
    void add_str(const char* key, const std::string& v);
    void add_i32_array(const char* key, const std::vector<int32_t>& v);
    void add_u32_array(const char* key, const std::vector<uint32_t>& v);
    void add_f32_array(const char* key, const std::vector<float>& v);
    void add_str_array(const char* key, const std::vector<std::string>& v);
    // An array of `count` elements of a scalar type from their little-endian bytes.
    void add_array(const char* key, kv_type elem, uint64_t count, const void* bytes, size_t nbytes);
    // A tensor of `typ` whose `nbytes` bytes at `data` are already in its
    // storage layout (little-endian f32/f16/bf16, or Q8_0 blocks).
    void add_tensor(const char* name, type typ, const std::vector<int64_t>& shape, const void* data, size_t nbytes);
    void add_tensor(const char* name, type typ, std::initializer_list<int64_t> shape, const void* data, size_t nbytes) {
        add_tensor(name, typ, std::vector<int64_t>(shape), data, nbytes);
    }

    // The whole file in memory.
    multiact_status serialize(std::vector<uint8_t>* out, multiact_error* err) const;
    // serialize(), then written beside `path` and renamed over it: the file is
    // whole or absent, and a program that has the old one mapped keeps it.
    multiact_status write_file(const char* path, multiact_error* err) const;

private:
    struct kv_entry {
        std::string key;
        kv_type typ, elem;
        uint64_t count;                // array elements (0 for scalars and strings)
        std::vector<uint8_t> payload;  // value bytes; for arrays the elements only
    };
    struct tensor_entry {
        std::string name;
        type typ;
        std::vector<int64_t> shape;
        std::vector<uint8_t> bytes;
    };
    void add_scalar(const char* key, kv_type t, uint64_t bits, int nbytes);
    void add_array_bytes(const char* key, kv_type elem, uint64_t count, std::vector<uint8_t> payload);
    uint32_t align_;
    std::string too_long_;  // key of the first string that does not fit its u32 length
    std::vector<kv_entry> kv_;
    std::vector<tensor_entry> tensors_;
};

}  // namespace multiact
