// mact.h — reader of the .mact container, the one file format of multiact:
// models (DistilBERT + MDM), the T2M evaluator, ParamGate rules, anything later.
//
// Layout (all integers little-endian):
//   header, 64 bytes:
//     char[4] magic "MACT"; u32 version (1); u32 alignment (64); u32 reserved (0)
//     u64 n_kv; u64 n_tensors; u64 data_offset; u64 data_size; u64 file_size
//     u32 checksum (CRC-32/ISO-HDLC, zlib's crc32, of bytes [64, file_size)); u32 reserved (0)
//   n_kv metadata entries:   u32 key_len, key bytes (UTF-8, 1..255, unique),
//                             u32 value type (kv_type), value:
//                               scalars: their bytes; KV_STR: u32 len + bytes;
//                               KV_ARR: u32 elem type (a scalar type or KV_STR), u64 count,
//                                       zero padding to a file offset multiple of 8, elements
//                               (KV_BOOL bytes are 0 or 1)
//   n_tensors tensor infos:  u32 name_len, name (1..127 bytes, unique), u32 type (multiact::type),
//                             u32 ndim (1..4), u64 shape[ndim] (outermost first, PyTorch order),
//                             u64 offset (from data_offset, multiple of alignment), u64 nbytes
//   zero padding to data_offset (multiple of alignment)
//   data section of data_size bytes; data_offset + data_size == file_size.
// Tensors are C-contiguous; Q8_0 requires shape[ndim-1] % 32 == 0 and is stored
// row by row as blocks. Tensors may not overlap or leave the data section.
// The CRC covers everything after the header; the header fields are checked
// structurally. A Q8_0 scale that is NaN/Inf makes the file invalid.
// Memory given to open_memory must be 8-byte aligned (f32 arrays are then aligned).
// Writers: io/mact_write.h (C++) and weights_converter/mact.py, byte-identical.
#pragma once

#include <initializer_list>
#include <string>
#include <vector>

#include "core/common.h"

namespace multiact {

enum kv_type : uint32_t {
    KV_U8 = 0, KV_I32 = 1, KV_U32 = 2, KV_F32 = 3, KV_U64 = 4, KV_F64 = 5, KV_BOOL = 6, KV_STR = 7, KV_ARR = 8,
    KV_COUNT
};

struct mact_tensor {
    std::string name;
    type        typ = TYPE_F32;
    int         ndim = 0;
    int64_t     shape[4] = {0, 0, 0, 0};
    uint64_t    offset = 0;   // absolute offset in the file
    uint64_t    nbytes = 0;
    const void* data = nullptr;
    int64_t numel() const { int64_t n = 1; for (int i = 0; i < ndim; i++) n *= shape[i]; return n; }
};

struct mact_kv {
    std::string key;
    kv_type     typ = KV_U32;
    kv_type     elem = KV_U32;  // for KV_ARR
    uint64_t    count = 0;      // elements for KV_ARR, bytes for KV_STR, 1 for scalars
    const uint8_t* value = nullptr;  // start of the value payload in the file
};

class mact_file {
public:
    mact_file() = default;
    ~mact_file();
    mact_file(const mact_file&) = delete;
    mact_file& operator=(const mact_file&) = delete;

    // Maps (or reads) and validates the whole file: header, every count, length,
    // offset and shape, and the checksum. On failure the object stays closed.
    multiact_status open(const char* path, bool use_mmap, bool verify_checksum, multiact_error* err);
    // Same over a caller buffer (must outlive the object); used by tests and fuzzers.
    multiact_status open_memory(const void* data, size_t size, bool verify_checksum, multiact_error* err);
    void close();

    bool     is_open() const { return base_ != nullptr; }
    uint32_t checksum() const { return checksum_; }
    uint64_t data_size() const { return data_size_; }
    uint64_t file_size() const { return size_; }
    const std::vector<mact_tensor>& tensors() const { return tensors_; }
    const std::vector<mact_kv>& metadata() const { return kv_; }
    // True when the file is a read-only mapping (open with use_mmap), not a heap copy.
    bool mapped() const { return map_ != nullptr; }
    const uint8_t* base() const { return base_; }
    // Hands the pages that lie wholly inside [p, p + n) back to the kernel (madvise
    // MADV_DONTNEED) when the file is mapped: the bytes stay the same, a later read
    // faults them in again from the file. A heap copy, or a range outside the
    // mapping, is left alone. Returns the bytes released. Safe while other threads
    // read the range (docs/memory.md).
    size_t release_pages(const void* p, size_t n) const;

    const mact_tensor* find(const char* name) const;
    const mact_kv* find_kv(const char* key) const;

    // Typed metadata getters: MULTIACT_ERR_MODEL naming the key when absent or of another type.
    multiact_status get_u32(const char* key, uint32_t* v, multiact_error* err) const;   // accepts U32 or I32 >= 0
    multiact_status get_u64(const char* key, uint64_t* v, multiact_error* err) const;   // accepts U64, U32, U8 or I32 >= 0
    multiact_status get_bool(const char* key, bool* v, multiact_error* err) const;
    multiact_status get_f32(const char* key, float* v, multiact_error* err) const;      // accepts F32 or F64
    multiact_status get_str(const char* key, std::string* v, multiact_error* err) const;
    multiact_status get_f32_array(const char* key, uint64_t expected_count, const float** v, multiact_error* err) const;
    multiact_status get_i32_array(const char* key, std::vector<int32_t>* v, multiact_error* err) const;
    multiact_status get_str_array(const char* key, std::vector<std::string>* v, multiact_error* err) const;

    // The tensor `name` must exist with exactly this shape and a type in
    // allowed_mask (bit t set = multiact::type t allowed); MULTIACT_ERR_MODEL names it otherwise.
    multiact_status expect(const char* name, std::initializer_list<int64_t> shape, uint32_t allowed_mask,
                     const mact_tensor** out, multiact_error* err) const;
    // A 2-D matrix [rows, cols] of any storage type, as a kernel weight.
    multiact_status expect_weight(const char* name, int64_t rows, int64_t cols, weight* out, multiact_error* err) const;
    // A tensor of this shape stored as f32 (biases, norms, embeddings, buffers).
    multiact_status expect_f32(const char* name, std::initializer_list<int64_t> shape, const float** out,
                         multiact_error* err) const;

private:
    multiact_status parse(bool verify_checksum, multiact_error* err);
    const uint8_t* base_ = nullptr;
    uint64_t size_ = 0;
    uint64_t data_size_ = 0;
    uint32_t checksum_ = 0;
    void* map_ = nullptr;       // mmap region, if mapped
    uint8_t* owned_ = nullptr;  // heap copy, if read
    std::vector<mact_tensor> tensors_;
    std::vector<mact_kv> kv_;
};

constexpr uint32_t TYPES_ALL = (1u << TYPE_F32) | (1u << TYPE_F16) | (1u << TYPE_BF16) | (1u << TYPE_Q8_0);
constexpr uint32_t TYPES_F32 = 1u << TYPE_F32;
// The fixed header before the metadata (docs/container.md §2).
constexpr uint64_t MACT_HEADER_BYTES = 64;

// CRC-32 (ISO-HDLC, as zlib.crc32): crc = crc32_update(0, data, n) for one buffer.
uint32_t crc32_update(uint32_t crc, const void* data, size_t n);

}  // namespace multiact
