// npy.cpp — atomic file output, .npy arrays and the pickled results.npy.
#include "io/npy.h"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/util.h"

namespace multiact {

// ---------------------------------------------------------------- atomic file
atomic_file::~atomic_file() { abort(); }

void atomic_file::abort() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    if (!tmp_.empty()) ::unlink(tmp_.c_str());
    tmp_.clear();
}

multiact_status atomic_file::open(const char* path, multiact_error* err) {
    abort();
    if (!path || !*path) return fail(err, MULTIACT_ERR_INVALID_ARG, "output path is empty");
    path_ = path;
    std::string tmpl = path_ + ".tmp.XXXXXX";
    fd_ = ::mkstemp(&tmpl[0]);
    if (fd_ < 0) {
        const int e = errno;
        return fail(err, MULTIACT_ERR_IO, "cannot create '%s': %s", path, std::strerror(e));
    }
    tmp_ = tmpl;
    ::fchmod(fd_, 0644);
    return MULTIACT_OK;
}

multiact_status atomic_file::write(const void* data, size_t n, multiact_error* err) {
    if (fd_ < 0) return fail(err, MULTIACT_ERR_IO, "write to '%s': file is not open", path_.c_str());
    const uint8_t* p = static_cast<const uint8_t*>(data);
    while (n > 0) {
        const ssize_t w = ::write(fd_, p, n);
        if (w < 0 && errno == EINTR) continue;
        if (w <= 0) {
            const int e = w < 0 ? errno : ENOSPC;
            abort();
            return fail(err, MULTIACT_ERR_IO, "cannot write '%s': %s", path_.c_str(), std::strerror(e));
        }
        p += w;
        n -= (size_t)w;
    }
    return MULTIACT_OK;
}

multiact_status atomic_file::commit(multiact_error* err) {
    if (fd_ < 0) return fail(err, MULTIACT_ERR_IO, "commit of '%s': file is not open", path_.c_str());
    if (::fsync(fd_) != 0) {
        const int e = errno;
        abort();
        return fail(err, MULTIACT_ERR_IO, "cannot write '%s': %s", path_.c_str(), std::strerror(e));
    }
    const int rc = ::close(fd_);
    fd_ = -1;
    if (rc != 0) {
        const int e = errno;
        abort();
        return fail(err, MULTIACT_ERR_IO, "cannot write '%s': %s", path_.c_str(), std::strerror(e));
    }
    if (::rename(tmp_.c_str(), path_.c_str()) != 0) {
        const int e = errno;
        abort();
        return fail(err, MULTIACT_ERR_IO, "cannot replace '%s': %s", path_.c_str(), std::strerror(e));
    }
    tmp_.clear();
    // Make the rename itself durable.
    const size_t slash = path_.rfind('/');
    const std::string dir = slash == std::string::npos ? "." : (slash == 0 ? "/" : path_.substr(0, slash));
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
    return MULTIACT_OK;
}

multiact_status write_file_atomic(const char* path, const void* data, size_t n, multiact_error* err) {
    atomic_file f;
    multiact_status st = f.open(path, err);
    if (st == MULTIACT_OK) st = f.write(data, n, err);
    if (st == MULTIACT_OK) st = f.commit(err);
    return st;
}

// ---------------------------------------------------------------- .npy
std::string npy_preamble(const char* descr, const int64_t* shape, int ndim) {
    std::string h = "{'descr': '";
    h += descr;
    h += "', 'fortran_order': False, 'shape': (";
    for (int i = 0; i < ndim; i++) {
        h += std::to_string((long long)shape[i]);
        if (ndim == 1 || i + 1 < ndim) h += ndim == 1 ? "," : ", ";
    }
    h += "), }";
    // magic(6) + version(2) + length(2) + header + '\n' = multiple of 64
    size_t total = 10 + h.size() + 1;
    h.append((64 - total % 64) % 64, ' ');
    h += '\n';
    std::string out("\x93NUMPY\x01\x00", 8);
    out += (char)(h.size() & 0xff);
    out += (char)(h.size() >> 8);
    return out + h;
}

static multiact_status check_shape(const char* path, const int64_t* shape, int ndim, size_t elem, uint64_t* bytes,
                             multiact_error* err) {
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "npy: path is null");
    if (ndim < 0 || ndim > 8 || (ndim > 0 && !shape)) return fail(err, MULTIACT_ERR_INVALID_ARG, "npy '%s': bad rank %d", path, ndim);
    uint64_t n = elem;
    for (int i = 0; i < ndim; i++) {
        if (shape[i] < 0 || !mul_ok(n, (uint64_t)shape[i], &n))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "npy '%s': bad dimension %d (%lld)", path, i, (long long)shape[i]);
    }
    *bytes = n;
    return MULTIACT_OK;
}

static multiact_status npy_write(const char* path, const char* descr, const void* data, size_t elem, const int64_t* shape,
                           int ndim, multiact_error* err) {
    uint64_t bytes = 0;
    multiact_status st = check_shape(path, shape, ndim, elem, &bytes, err);
    if (st != MULTIACT_OK) return st;
    if (bytes > 0 && !data) return fail(err, MULTIACT_ERR_INVALID_ARG, "npy '%s': data is null", path);
    const std::string pre = npy_preamble(descr, shape, ndim);
    atomic_file f;
    st = f.open(path, err);
    if (st == MULTIACT_OK) st = f.write(pre.data(), pre.size(), err);
    if (st == MULTIACT_OK && bytes > 0) st = f.write(data, (size_t)bytes, err);
    if (st == MULTIACT_OK) st = f.commit(err);
    return st;
}

multiact_status npy_write_f32(const char* path, const float* data, const int64_t* shape, int ndim, multiact_error* err) {
    return npy_write(path, "<f4", data, 4, shape, ndim, err);
}
multiact_status npy_write_i64(const char* path, const int64_t* data, const int64_t* shape, int ndim, multiact_error* err) {
    return npy_write(path, "<i8", data, 8, shape, ndim, err);
}

// ---------------------------------------------------------------- pickle
namespace {

// Opcodes of pickle protocol 3 (Lib/pickle.py).
struct pickler {
    std::string b;
    void op(char c) { b += c; }
    void u32(uint32_t v) { for (int i = 0; i < 4; i++) b += (char)((v >> (8 * i)) & 0xff); }
    void global(const char* module, const char* name) {
        b += 'c';
        b += module;
        b += '\n';
        b += name;
        b += '\n';
    }
    void integer(int64_t v) {  // callers keep v in int32 range
        if (v >= 0 && v < 256) { b += 'K'; b += (char)v; }
        else if (v >= 0 && v < 65536) { b += 'M'; b += (char)(v & 0xff); b += (char)(v >> 8); }
        else { b += 'J'; u32((uint32_t)(int32_t)v); }
    }
    void str(const char* s, size_t n) { b += 'X'; u32((uint32_t)n); b.append(s, n); }
    void str(const char* s) { str(s, std::strlen(s)); }
    void bytes(const void* p, size_t n) {
        if (n < 256) { b += 'C'; b += (char)n; }
        else { b += 'B'; u32((uint32_t)n); }
        b.append(static_cast<const char*>(p), n);
    }
    void none() { b += 'N'; }
    void boolean(bool v) { b += v ? '\x88' : '\x89'; }
    void mark() { b += '('; }
    // dtype(descr, False, True) with state (3, order, None, None, None, -1, -1, flags)
    void dtype(const char* descr, const char* order, int flags) {
        global("numpy", "dtype");
        str(descr);
        boolean(false);
        boolean(true);
        op('\x87');  // TUPLE3
        op('R');     // REDUCE
        mark();
        integer(3);
        str(order);
        none(); none(); none();
        integer(-1);
        integer(-1);
        integer(flags);
        op('t');     // TUPLE
        op('b');     // BUILD
    }
    // _reconstruct(ndarray, (0,), b'b'), then the caller pushes the state and calls end_array.
    void begin_array(const int64_t* shape, int ndim, const char* descr, const char* order, int flags) {
        global("numpy.core.multiarray", "_reconstruct");
        global("numpy", "ndarray");
        integer(0);
        op('\x85');  // TUPLE1
        bytes("b", 1);
        op('\x87');
        op('R');
        mark();
        integer(1);
        if (ndim == 0) {
            op(')');
        } else if (ndim == 1) {
            integer(shape[0]);
            op('\x85');
        } else {
            mark();
            for (int i = 0; i < ndim; i++) integer(shape[i]);
            op('t');
        }
        dtype(descr, order, flags);
        boolean(false);  // fortran order
    }
    void end_array() {
        op('t');
        op('b');
    }
};

}  // namespace

static multiact_status check_results(const results_data& r, multiact_error* err) {
    if (r.n_rows < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "results: no motions to write (n_rows %d)", (int)r.n_rows);
    if (r.n_frames < 1 || r.n_frames > 1000000)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "results: n_frames %d is out of range", (int)r.n_frames);
    if (!r.joints) return fail(err, MULTIACT_ERR_INVALID_ARG, "results: joints is null");
    if (!r.texts) return fail(err, MULTIACT_ERR_INVALID_ARG, "results: texts is null");
    if (r.num_samples < 1 || r.num_repetitions < 1 || (int64_t)r.num_samples * r.num_repetitions != r.n_rows)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "results: num_samples %d x num_repetitions %d != %d rows",
                    (int)r.num_samples, (int)r.num_repetitions, (int)r.n_rows);
    if ((uint64_t)r.n_rows * MULTIACT_N_JOINTS * 3 * (uint64_t)r.n_frames * 4 > 0xffffffffull)
        return fail(err, MULTIACT_ERR_INVALID_ARG, "results: motion array exceeds 4 GiB");
    for (int32_t i = 0; i < r.n_rows; i++) {
        if (!r.texts[i]) return fail(err, MULTIACT_ERR_INVALID_ARG, "results: text %d is null", (int)i);
        if (!utf8_valid(r.texts[i], std::strlen(r.texts[i])))
            return fail(err, MULTIACT_ERR_TEXT, "results: text %d is not valid UTF-8", (int)i);
        if (r.lengths && (r.lengths[i] < 0 || r.lengths[i] > r.n_frames))
            return fail(err, MULTIACT_ERR_INVALID_ARG, "results: length %lld of row %d is outside 0..%d",
                        (long long)r.lengths[i], (int)i, (int)r.n_frames);
    }
    return MULTIACT_OK;
}

multiact_status results_npy_bytes(const results_data& r, std::string* out, multiact_error* err) {
    multiact_status st = check_results(r, err);
    if (st != MULTIACT_OK) return st;
    const int64_t N = r.n_rows, T = r.n_frames, J = MULTIACT_N_JOINTS;

    pickler p;
    p.b.reserve((size_t)(N * J * 3 * T * 4 + 1024));
    p.op('\x80');
    p.op('\x03');
    p.begin_array(nullptr, 0, "O8", "|", 63);
    p.op(']');  // EMPTY_LIST holding the one object
    p.op('}');  // EMPTY_DICT
    p.mark();

    p.str("motion");
    const int64_t mshape[4] = {N, J, 3, T};
    p.begin_array(mshape, 4, "f4", "<", 0);
    {
        // [N][T][J][3] -> [N][J][3][T]
        std::string raw((size_t)(N * J * 3 * T * 4), '\0');
        float* dst = reinterpret_cast<float*>(&raw[0]);
        for (int64_t n = 0; n < N; n++)
            for (int64_t j = 0; j < J; j++)
                for (int64_t c = 0; c < 3; c++)
                    for (int64_t t = 0; t < T; t++)
                        dst[((n * J + j) * 3 + c) * T + t] = r.joints[((n * T + t) * J + j) * 3 + c];
        p.bytes(raw.data(), raw.size());
    }
    p.end_array();

    p.str("text");
    p.op(']');
    p.mark();
    for (int64_t i = 0; i < N; i++) p.str(r.texts[i]);
    p.op('e');  // APPENDS

    p.str("lengths");
    const int64_t lshape[1] = {N};
    p.begin_array(lshape, 1, "i8", "<", 0);
    {
        std::string raw((size_t)(N * 8), '\0');
        for (int64_t i = 0; i < N; i++) {
            const int64_t v = r.lengths ? r.lengths[i] : T;
            std::memcpy(&raw[(size_t)i * 8], &v, 8);
        }
        p.bytes(raw.data(), raw.size());
    }
    p.end_array();

    p.str("num_samples");
    p.integer(r.num_samples);
    p.str("num_repetitions");
    p.integer(r.num_repetitions);
    p.op('u');  // SETITEMS

    p.op('a');  // APPEND the dict to the list
    p.end_array();
    p.op('.');

    *out = npy_preamble("|O", nullptr, 0);
    *out += p.b;
    return MULTIACT_OK;
}

multiact_status results_write(const char* dir, const results_data& r, multiact_error* err) {
    if (!dir || !*dir) return fail(err, MULTIACT_ERR_INVALID_ARG, "results: output folder is empty");
    std::string npy;
    multiact_status st = results_npy_bytes(r, &npy, err);
    if (st != MULTIACT_OK) return st;
    std::string txt, len;
    for (int32_t i = 0; i < r.n_rows; i++) {
        if (i) { txt += '\n'; len += '\n'; }
        txt += r.texts[i];
        len += std::to_string((long long)(r.lengths ? r.lengths[i] : r.n_frames));
    }
    const std::string base = std::string(dir) + "/";
    st = write_file_atomic((base + "results.npy").c_str(), npy.data(), npy.size(), err);
    if (st == MULTIACT_OK) st = write_file_atomic((base + "results.txt").c_str(), txt.data(), txt.size(), err);
    if (st == MULTIACT_OK) st = write_file_atomic((base + "results_len.txt").c_str(), len.data(), len.size(), err);
    return st;
}

}  // namespace multiact
