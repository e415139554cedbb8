// npy.h — files the library writes: atomic file output, plain .npy arrays,
// and MDM's results.npy (a pickled dict, byte layout in docs/backbone.md §9.2).
#pragma once

#include <string>

#include "core/common.h"

namespace multiact {

// A file that appears whole or not at all: bytes go to a temporary file in the
// same folder, commit() fsyncs and renames it over path; an error or
// destruction without commit() removes the temporary file.
class atomic_file {
public:
    atomic_file() = default;
    ~atomic_file();
    atomic_file(const atomic_file&) = delete;
    atomic_file& operator=(const atomic_file&) = delete;

    multiact_status open(const char* path, multiact_error* err);
    multiact_status write(const void* data, size_t n, multiact_error* err);
    multiact_status commit(multiact_error* err);
    void      abort();

private:
    int         fd_ = -1;
    std::string path_, tmp_;
};

multiact_status write_file_atomic(const char* path, const void* data, size_t n, multiact_error* err);

// .npy v1.0 preamble (magic, version, header padded to a multiple of 64).
// descr is a numpy type string such as "<f4", "<i8" or "|O".
std::string npy_preamble(const char* descr, const int64_t* shape, int ndim);

// Plain C-order arrays.
multiact_status npy_write_f32(const char* path, const float* data, const int64_t* shape, int ndim, multiact_error* err);
multiact_status npy_write_i64(const char* path, const int64_t* data, const int64_t* shape, int ndim, multiact_error* err);

// What sample/generate.py saves. joints is in the library's layout
// [n_rows][n_frames][22][3]; results.npy stores 'motion' as [n_rows][22][3][n_frames].
// Row r*num_samples + s is repetition r of sample s.
struct results_data {
    const float*       joints = nullptr;
    int32_t            n_rows = 0;
    int32_t            n_frames = 0;
    const char* const* texts = nullptr;     // n_rows UTF-8 strings
    const int64_t*     lengths = nullptr;   // n_rows; null means n_frames for every row
    int32_t            num_samples = 0;
    int32_t            num_repetitions = 1;
};

// The bytes of results.npy (checks the arguments first).
multiact_status results_npy_bytes(const results_data& r, std::string* out, multiact_error* err);
// Writes dir/results.npy, dir/results.txt and dir/results_len.txt, each atomically.
multiact_status results_write(const char* dir, const results_data& r, multiact_error* err);

}  // namespace multiact
