// fuzz_common.h — what the fuzz targets share (docs/fuzzing.md): the entry
// functions the libFuzzer mains and test/test_fuzz_regress.cpp both call, an
// input as a file for the loaders that take a path, and the check that a
// failed call left a proper error.
//
// Each target file defines multiact_fuzz::<name>(data, size) and, unless
// MULTIACT_FUZZ_NO_MAIN is defined (the regress test includes the files),
// LLVMFuzzerTestOneInput calling it. An entry returns 0; a broken invariant
// aborts (a crash libFuzzer reports), never a silent pass.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

#if defined(__linux__)
#include <sys/mman.h>
#endif
#include <unistd.h>

#include "multiact.hpp"

namespace multiact_fuzz {

int model(const uint8_t* data, size_t size);
int evaluator(const uint8_t* data, size_t size);
int paramgate(const uint8_t* data, size_t size);
int prompt(const uint8_t* data, size_t size);
int args(const uint8_t* data, size_t size);

// A broken invariant: abort for libFuzzer; an exception the regress test reports.
[[noreturn]] inline void broken(const char* what, const char* detail = "") {
#ifdef MULTIACT_FUZZ_NO_MAIN
    throw std::runtime_error(std::string("invariant broken: ") + what + " " + detail);
#else
    std::fprintf(stderr, "multiact fuzz: invariant broken: %s %s\n", what, detail);
    std::abort();
#endif
}

// A failed call names a status other than OK and a non-empty message.
inline void expect_error(multiact_status st, const multiact_error& err, const char* call) {
    if (st == MULTIACT_OK || st >= MULTIACT_STATUS_COUNT) broken(call, "returned a bad failure status");
    if (err.status != st) broken(call, "left err.status different from the returned status");
    if (!std::memchr(err.message, 0, sizeof(err.message)) || !err.message[0]) broken(call, "left an empty or unterminated message");
}

// The bytes as a file the loaders can open by path: one memfd reused across
// runs (a temporary file where memfd_create is missing). The path stays valid
// for the process; write() replaces the contents.
class input_file {
public:
    input_file() {
#if defined(__linux__) && defined(MFD_CLOEXEC)
        fd_ = memfd_create("multiact-fuzz", MFD_CLOEXEC);
        if (fd_ >= 0) path_ = "/proc/self/fd/" + std::to_string(fd_);
#endif
        if (fd_ < 0) {
            char tmpl[] = "/tmp/multiact-fuzz-XXXXXX";
            fd_ = mkstemp(tmpl);
            if (fd_ < 0) broken("input_file", "cannot create a temporary file");
            path_ = tmpl;
            tmp_ = true;
        }
    }
    ~input_file() {
        if (tmp_) unlink(path_.c_str());
        close(fd_);
    }
    input_file(const input_file&) = delete;
    input_file& operator=(const input_file&) = delete;
    const char* write(const uint8_t* data, size_t size) {
        if (ftruncate(fd_, 0) != 0) broken("input_file", "ftruncate failed");
        size_t done = 0;
        while (done < size) {
            const ssize_t w = pwrite(fd_, data + done, size - done, (off_t)done);
            if (w <= 0) broken("input_file", "write failed");
            done += (size_t)w;
        }
        return path_.c_str();
    }

private:
    int fd_ = -1;
    bool tmp_ = false;
    std::string path_;
};

// The input as a file, loaded by load(path, params, err) as an exact-size heap
// copy (no mmap: AddressSanitizer sees any read past the end); a failed load
// must leave a proper error, a loaded object is used, then released.
template <class Load, class Use, class Release>
int load_and_use(const uint8_t* data, size_t size, const char* call, Load load, Use use, Release release) {
    static input_file file;
    const char* path = file.write(data, size);
    multiact_model_params p = multiact_model_default_params();
    p.use_mmap = 0;
    multiact_error err{};
    auto* obj = load(path, &p, &err);
    if (!obj) {
        expect_error(err.status, err, call);
        return 0;
    }
    use(obj);
    release(obj);
    return 0;
}

}  // namespace multiact_fuzz
