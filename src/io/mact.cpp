// mact.cpp — reader and validator of the .mact container (layout in mact.h).
// Nothing in a file is trusted before it is checked: every count, length,
// offset and shape is bounded by the bytes that are really there.
#include "core/util.h"
#include "io/mact.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <new>

#if defined(__unix__) || defined(__APPLE__)
#define MULTIACT_HAVE_MMAP 1
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#endif

namespace multiact {

namespace {

constexpr uint32_t kVersion = 1;
constexpr uint64_t kHeaderBytes = MACT_HEADER_BYTES;
constexpr uint32_t kMaxKeyLen = 255;
constexpr uint32_t kMaxNameLen = 127;
constexpr uint64_t kMinKvBytes = 4 + 1 + 4 + 1;                  // key_len, key, type, u8 value
constexpr uint64_t kMinTensorBytes = 4 + 1 + 4 + 4 + 8 + 8 + 8;  // one-dim tensor info

// ---------------------------------------------------------------- CRC-32
// Reflected polynomial 0xEDB88320 (zlib); t[k][i] advances byte i by k more zero bytes.
struct crc_tables {
    uint32_t t[8][256];
    constexpr crc_tables() : t() {
        for (uint32_t i = 0; i < 256; i++) {
            uint32_t c = i;
            for (int k = 0; k < 8; k++) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : (c >> 1);
            t[0][i] = c;
        }
        for (int k = 1; k < 8; k++)
            for (uint32_t i = 0; i < 256; i++) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xffu];
    }
};
constexpr crc_tables kCrc{};

inline uint32_t rd32(const uint8_t* p) {
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}
inline uint64_t rd64(const uint8_t* p) { return (uint64_t)rd32(p) | ((uint64_t)rd32(p + 4) << 32); }

const char* kv_type_name(uint32_t t) {
    static const char* const names[] = {"u8", "i32", "u32", "f32", "u64", "f64", "bool", "str", "array"};
    return t < KV_COUNT ? names[t] : "unknown";
}
// Bytes of one scalar of this type; 0 for KV_STR/KV_ARR.
uint64_t kv_scalar_bytes(uint32_t t) {
    switch (t) {
        case KV_U8: case KV_BOOL: return 1;
        case KV_I32: case KV_U32: case KV_F32: return 4;
        case KV_U64: case KV_F64: return 8;
        default: return 0;
    }
}


// Bounded reader over the table region [pos, end).
struct cursor {
    const uint8_t* base;
    uint64_t pos;
    uint64_t end;
    uint64_t left() const { return end - pos; }
    bool u32(uint32_t* v) {
        if (left() < 4) return false;
        *v = rd32(base + pos);
        pos += 4;
        return true;
    }
    bool u64(uint64_t* v) {
        if (left() < 8) return false;
        *v = rd64(base + pos);
        pos += 8;
        return true;
    }
    bool skip(uint64_t n) {
        if (left() < n) return false;
        pos += n;
        return true;
    }
};

void shape_str(const int64_t* s, int n, char* buf, size_t cap) {
    size_t o = 0;
    o += (size_t)std::snprintf(buf + o, cap - o, "[");
    for (int i = 0; i < n && o < cap; i++)
        o += (size_t)std::snprintf(buf + o, cap - o, i ? ", %lld" : "%lld", (long long)s[i]);
    if (o < cap) std::snprintf(buf + o, cap - o, "]");
}

void types_str(uint32_t mask, char* buf, size_t cap) {
    size_t o = 0;
    buf[0] = 0;
    for (uint32_t t = 0; t < TYPE_COUNT && o < cap; t++)
        if (mask & (1u << t)) o += (size_t)std::snprintf(buf + o, cap - o, o ? "|%s" : "%s", type_name((type)t));
}

}  // namespace

uint32_t crc32_update(uint32_t crc, const void* data, size_t n) {
    const uint8_t* p = static_cast<const uint8_t*>(data);
    uint32_t c = ~crc;
    while (n >= 8) {
        const uint32_t lo = rd32(p) ^ c;
        const uint32_t hi = rd32(p + 4);
        c = kCrc.t[7][lo & 0xff] ^ kCrc.t[6][(lo >> 8) & 0xff] ^ kCrc.t[5][(lo >> 16) & 0xff] ^
            kCrc.t[4][lo >> 24] ^ kCrc.t[3][hi & 0xff] ^ kCrc.t[2][(hi >> 8) & 0xff] ^
            kCrc.t[1][(hi >> 16) & 0xff] ^ kCrc.t[0][hi >> 24];
        p += 8;
        n -= 8;
    }
    while (n--) c = kCrc.t[0][(c ^ *p++) & 0xff] ^ (c >> 8);
    return ~c;
}

mact_file::~mact_file() { close(); }

void mact_file::close() {
#ifdef MULTIACT_HAVE_MMAP
    if (map_) munmap(map_, (size_t)size_);
#endif
    std::free(owned_);
    map_ = nullptr;
    owned_ = nullptr;
    base_ = nullptr;
    size_ = data_size_ = 0;
    checksum_ = 0;
    tensors_.clear();
    kv_.clear();
}

size_t mact_file::release_pages(const void* p, size_t n) const {
#if defined(MULTIACT_HAVE_MMAP) && defined(MADV_DONTNEED)
    if (!map_ || !p || !n) return 0;
    static const uintptr_t page = (uintptr_t)sysconf(_SC_PAGESIZE);
    const uintptr_t lo = (uintptr_t)map_, hi = lo + (uintptr_t)size_;
    const uintptr_t a = (uintptr_t)p, e = a + n;
    if (page == 0 || (page & (page - 1)) || a < lo || e > hi || e < a) return 0;
    const uintptr_t b = (a + page - 1) & ~(page - 1), f = e & ~(page - 1);  // whole pages inside
    if (f <= b) return 0;
    // A private read-only mapping: the pages were never written, so dropping them loses nothing.
    if (madvise(reinterpret_cast<void*>(b), (size_t)(f - b), MADV_DONTNEED) != 0) return 0;
    return (size_t)(f - b);
#else
    (void)p;
    (void)n;
    return 0;
#endif
}

// Prefixes the file name to a parse message, keeping the status.
static multiact_status with_path(multiact_error* err, multiact_status st, const char* path) {
    if (err && st != MULTIACT_OK) {
        char tmp[sizeof(err->message)];
        std::memcpy(tmp, err->message, sizeof(tmp));
        tmp[sizeof(tmp) - 1] = 0;
        fail(err, st, "%s: %s", path, tmp);
    }
    return st;
}

multiact_status mact_file::open(const char* path, bool use_mmap, bool verify_checksum, multiact_error* err) {
    close();
    if (!path) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact: null path");
    uint64_t size = 0;
#ifdef MULTIACT_HAVE_MMAP
    int flags = O_RDONLY;
#ifdef O_CLOEXEC
    flags |= O_CLOEXEC;
#endif
    const int fd = ::open(path, flags);
    if (fd < 0) return fail(err, MULTIACT_ERR_IO, "cannot open '%s': %s", path, std::strerror(errno));
    struct stat sb;
    if (fstat(fd, &sb) != 0 || !S_ISREG(sb.st_mode)) {
        ::close(fd);
        return fail(err, MULTIACT_ERR_IO, "'%s' is not a regular file", path);
    }
    size = (uint64_t)sb.st_size;
    if (size < kHeaderBytes) {
        ::close(fd);
        return fail(err, MULTIACT_ERR_FORMAT, "%s: truncated: %llu bytes, smaller than the 64-byte header", path,
                    (unsigned long long)size);
    }
    if ((uint64_t)(size_t)size != size) {
        ::close(fd);
        return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "'%s' is too large for this address space", path);
    }
    if (use_mmap) {
        void* m = mmap(nullptr, (size_t)size, PROT_READ, MAP_PRIVATE, fd, 0);
        if (m != MAP_FAILED) {
            map_ = m;
            base_ = static_cast<const uint8_t*>(m);
        }  // else fall back to one read below
    }
    if (!base_) {
        void* raw = nullptr;
        if (posix_memalign(&raw, 64, (size_t)size) != 0 || !raw) {
            ::close(fd);
            return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "cannot allocate %llu bytes to read '%s'",
                        (unsigned long long)size, path);
        }
        owned_ = static_cast<uint8_t*>(raw);
        uint64_t got = 0;
        while (got < size) {
            const ssize_t r = ::read(fd, owned_ + got, (size_t)std::min<uint64_t>(size - got, 1u << 30));
            if (r < 0 && errno == EINTR) continue;
            if (r <= 0) break;
            got += (uint64_t)r;
        }
        if (got != size) {
            ::close(fd);
            close();
            return fail(err, MULTIACT_ERR_IO, "short read of '%s': %llu of %llu bytes", path, (unsigned long long)got,
                        (unsigned long long)size);
        }
        base_ = owned_;
    }
    ::close(fd);
#else
    (void)use_mmap;
    FILE* f = std::fopen(path, "rb");
    if (!f) return fail(err, MULTIACT_ERR_IO, "cannot open '%s': %s", path, std::strerror(errno));
    if (std::fseek(f, 0, SEEK_END) != 0) { std::fclose(f); return fail(err, MULTIACT_ERR_IO, "cannot seek '%s'", path); }
    const long end = std::ftell(f);
    std::fseek(f, 0, SEEK_SET);
    size = end < 0 ? 0 : (uint64_t)end;
    if (size < kHeaderBytes) {
        std::fclose(f);
        return fail(err, MULTIACT_ERR_FORMAT, "%s: truncated: %llu bytes, smaller than the 64-byte header", path,
                    (unsigned long long)size);
    }
    uint8_t* raw = static_cast<uint8_t*>(std::malloc((size_t)size + 64));
    if (!raw) { std::fclose(f); return fail(err, MULTIACT_ERR_OUT_OF_MEMORY, "cannot allocate %llu bytes", (unsigned long long)size); }
    owned_ = raw;
    uint8_t* aligned = raw + ((64 - ((uintptr_t)raw & 63)) & 63);
    const size_t got = std::fread(aligned, 1, (size_t)size, f);
    std::fclose(f);
    if (got != size) { close(); return fail(err, MULTIACT_ERR_IO, "short read of '%s'", path); }
    base_ = aligned;
#endif
    size_ = size;
    const multiact_status st = parse(verify_checksum, err);
    if (st != MULTIACT_OK) {
        close();
        return with_path(err, st, path);
    }
    return MULTIACT_OK;
}

multiact_status mact_file::open_memory(const void* data, size_t size, bool verify_checksum, multiact_error* err) {
    close();
    if (!data) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact: null buffer");
    if ((uintptr_t)data % 8 != 0) return fail(err, MULTIACT_ERR_INVALID_ARG, "mact: buffer must be 8-byte aligned");
    base_ = static_cast<const uint8_t*>(data);
    size_ = size;
    const multiact_status st = parse(verify_checksum, err);
    if (st != MULTIACT_OK) close();
    return st;
}

multiact_status mact_file::parse(bool verify_checksum, multiact_error* err) {
    const uint8_t* b = base_;
    const uint64_t size = size_;
    if (size < kHeaderBytes)
        return fail(err, MULTIACT_ERR_FORMAT, "truncated: %llu bytes, smaller than the 64-byte header",
                    (unsigned long long)size);
    if (std::memcmp(b, "MACT", 4) != 0)
        return fail(err, MULTIACT_ERR_FORMAT, "bad magic %02x %02x %02x %02x (expected \"MACT\"): not a .mact file",
                    b[0], b[1], b[2], b[3]);
    const uint32_t version = rd32(b + 4);
    if (version > kVersion)
        return fail(err, MULTIACT_ERR_VERSION, "format version %u is newer than this build reads (version %u)", version,
                    kVersion);
    if (version == 0) return fail(err, MULTIACT_ERR_FORMAT, "format version 0 is invalid");
    const uint32_t align = rd32(b + 8);
    if (align < 8 || (align & (align - 1)) != 0 || align > (1u << 20))
        return fail(err, MULTIACT_ERR_FORMAT, "alignment %u is not a power of two in [8, 2^20]", align);
    if (rd32(b + 12) != 0 || rd32(b + 60) != 0) return fail(err, MULTIACT_ERR_FORMAT, "reserved header fields are not zero");
    const uint64_t n_kv = rd64(b + 16), n_tensors = rd64(b + 24);
    const uint64_t data_offset = rd64(b + 32), data_size = rd64(b + 40), file_size = rd64(b + 48);
    const uint32_t stored_crc = rd32(b + 56);
    if (file_size != size)
        return fail(err, MULTIACT_ERR_FORMAT, "%s: header says file_size %llu but there are %llu bytes",
                    size < file_size ? "truncated" : "trailing bytes", (unsigned long long)file_size,
                    (unsigned long long)size);
    uint64_t data_end;
    if (data_offset < kHeaderBytes || data_offset % align != 0 || !add_ok(data_offset, data_size, &data_end) ||
        data_end != file_size)
        return fail(err, MULTIACT_ERR_FORMAT,
                    "data section [offset %llu, size %llu] does not end the %llu-byte file on a %u-byte boundary",
                    (unsigned long long)data_offset, (unsigned long long)data_size, (unsigned long long)file_size,
                    align);
    // Absurd counts are rejected before anything is allocated for them.
    const uint64_t table_bytes = data_offset - kHeaderBytes;
    if (n_kv > table_bytes / kMinKvBytes)
        return fail(err, MULTIACT_ERR_FORMAT, "n_kv %llu is impossible: the tables hold only %llu bytes",
                    (unsigned long long)n_kv, (unsigned long long)table_bytes);
    if (n_tensors > (table_bytes - n_kv * kMinKvBytes) / kMinTensorBytes)
        return fail(err, MULTIACT_ERR_FORMAT, "n_tensors %llu is impossible: the tables hold only %llu bytes",
                    (unsigned long long)n_tensors, (unsigned long long)table_bytes);

    cursor c{b, kHeaderBytes, data_offset};
    kv_.reserve((size_t)n_kv);
    for (uint64_t i = 0; i < n_kv; i++) {
        const unsigned long long ii = (unsigned long long)i;
        uint32_t klen;
        if (!c.u32(&klen)) return fail(err, MULTIACT_ERR_FORMAT, "metadata entry %llu: key length runs past the tables", ii);
        if (klen == 0 || klen > kMaxKeyLen)
            return fail(err, MULTIACT_ERR_FORMAT, "metadata entry %llu: key length %u not in 1..%u", ii, klen, kMaxKeyLen);
        if (c.left() < klen) return fail(err, MULTIACT_ERR_FORMAT, "metadata entry %llu: key runs past the tables", ii);
        mact_kv kv;
        kv.key.assign(reinterpret_cast<const char*>(b + c.pos), klen);
        if (!utf8_valid(b + c.pos, (size_t)klen, false)) return fail(err, MULTIACT_ERR_FORMAT, "metadata entry %llu: key is not UTF-8 without NUL", ii);
        c.pos += klen;
        const char* key = kv.key.c_str();
        uint32_t t;
        if (!c.u32(&t)) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': value type runs past the tables", key);
        if (t >= KV_COUNT) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': unknown value type %u", key, t);
        kv.typ = (kv_type)t;
        if (t == KV_STR) {
            uint32_t len;
            if (!c.u32(&len) || c.left() < len)
                return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': string runs past the tables", key);
            kv.count = len;
            kv.value = b + c.pos;
            c.pos += len;
        } else if (t == KV_ARR) {
            uint32_t et;
            uint64_t count;
            if (!c.u32(&et) || !c.u64(&count))
                return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': array header runs past the tables", key);
            if (et >= KV_COUNT || et == KV_ARR)
                return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': unknown array element type %u", key, et);
            const uint64_t pad = align_up(c.pos, 8) - c.pos;
            if (c.left() < pad) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': array runs past the tables", key);
            for (uint64_t k = 0; k < pad; k++)
                if (b[c.pos + k] != 0) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': nonzero array padding", key);
            c.pos += pad;
            kv.elem = (kv_type)et;
            kv.count = count;
            kv.value = b + c.pos;
            if (et == KV_STR) {
                if (count > c.left() / 4)
                    return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': %llu strings cannot fit in %llu bytes", key,
                                (unsigned long long)count, (unsigned long long)c.left());
                for (uint64_t k = 0; k < count; k++) {
                    uint32_t len;
                    if (!c.u32(&len) || !c.skip(len))
                        return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': string %llu of %llu runs past the tables", key,
                                    (unsigned long long)k, (unsigned long long)count);
                }
            } else {
                const uint64_t es = kv_scalar_bytes(et);
                if (count > c.left() / es)
                    return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': %llu %s elements cannot fit in %llu bytes", key,
                                (unsigned long long)count, kv_type_name(et), (unsigned long long)c.left());
                if (et == KV_BOOL)
                    for (uint64_t k = 0; k < count; k++)
                        if (b[c.pos + k] > 1) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': bool element is %u", key, b[c.pos + k]);
                c.pos += count * es;
            }
        } else {
            const uint64_t es = kv_scalar_bytes(t);
            if (c.left() < es) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': value runs past the tables", key);
            if (t == KV_BOOL && b[c.pos] > 1) return fail(err, MULTIACT_ERR_FORMAT, "metadata '%s': bool value is %u", key, b[c.pos]);
            kv.count = 1;
            kv.value = b + c.pos;
            c.pos += es;
        }
        kv_.push_back(std::move(kv));
    }

    tensors_.reserve((size_t)n_tensors);
    for (uint64_t i = 0; i < n_tensors; i++) {
        const unsigned long long ii = (unsigned long long)i;
        uint32_t nlen;
        if (!c.u32(&nlen)) return fail(err, MULTIACT_ERR_FORMAT, "tensor entry %llu: name length runs past the tables", ii);
        if (nlen == 0 || nlen > kMaxNameLen)
            return fail(err, MULTIACT_ERR_FORMAT, "tensor entry %llu: name length %u not in 1..%u", ii, nlen, kMaxNameLen);
        if (c.left() < nlen) return fail(err, MULTIACT_ERR_FORMAT, "tensor entry %llu: name runs past the tables", ii);
        mact_tensor tt;
        tt.name.assign(reinterpret_cast<const char*>(b + c.pos), nlen);
        if (!utf8_valid(b + c.pos, (size_t)nlen, false)) return fail(err, MULTIACT_ERR_FORMAT, "tensor entry %llu: name is not UTF-8 without NUL", ii);
        c.pos += nlen;
        const char* name = tt.name.c_str();
        uint32_t t, ndim;
        if (!c.u32(&t) || !c.u32(&ndim)) return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': info runs past the tables", name);
        if (t >= TYPE_COUNT) return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': unknown type %u", name, t);
        if (ndim < 1 || ndim > 4) return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': ndim %u not in 1..4", name, ndim);
        tt.typ = (type)t;
        tt.ndim = (int)ndim;
        uint64_t numel = 1;
        for (uint32_t d = 0; d < ndim; d++) {
            uint64_t dim;
            if (!c.u64(&dim)) return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': shape runs past the tables", name);
            if (dim == 0 || dim > (uint64_t)INT64_MAX)
                return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': dim %u is %llu, not a positive size", name, d,
                            (unsigned long long)dim);
            if (!mul_ok(numel, dim, &numel) || numel > (uint64_t)INT64_MAX)
                return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': element count overflows", name);
            tt.shape[d] = (int64_t)dim;
        }
        uint64_t rel, nbytes, expected;
        if (!c.u64(&rel) || !c.u64(&nbytes))
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': offset/nbytes run past the tables", name);
        const uint64_t bs = (uint64_t)type_block_size(tt.typ);
        if ((uint64_t)tt.shape[ndim - 1] % bs != 0)
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': %s needs the last dim (%lld) to be a multiple of %llu", name,
                        type_name(tt.typ), (long long)tt.shape[ndim - 1], (unsigned long long)bs);
        if (!mul_ok(numel / bs, (uint64_t)type_block_bytes(tt.typ), &expected))
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': byte count overflows", name);
        if (nbytes != expected) {
            char s[96];
            shape_str(tt.shape, tt.ndim, s, sizeof(s));
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': nbytes %llu but %s %s needs %llu", name,
                        (unsigned long long)nbytes, type_name(tt.typ), s, (unsigned long long)expected);
        }
        uint64_t rel_end;
        if (rel % align != 0)
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': offset %llu is not a multiple of the alignment %u", name,
                        (unsigned long long)rel, align);
        if (!add_ok(rel, nbytes, &rel_end) || rel_end > data_size)
            return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': bytes [%llu, %llu) leave the %llu-byte data section", name,
                        (unsigned long long)rel, (unsigned long long)(rel + nbytes), (unsigned long long)data_size);
        tt.offset = data_offset + rel;
        tt.nbytes = nbytes;
        tt.data = b + tt.offset;
        tensors_.push_back(std::move(tt));
    }
    for (uint64_t p = c.pos; p < data_offset; p++)
        if (b[p] != 0)
            return fail(err, MULTIACT_ERR_FORMAT, "%llu bytes after the tables before the data section are not zero padding",
                        (unsigned long long)(data_offset - c.pos));

    // Duplicates and overlaps: sort views, never the tables themselves.
    {
        std::vector<const mact_kv*> ks;
        ks.reserve(kv_.size());
        for (const auto& k : kv_) ks.push_back(&k);
        std::sort(ks.begin(), ks.end(), [](const mact_kv* x, const mact_kv* y) { return x->key < y->key; });
        for (size_t i = 1; i < ks.size(); i++)
            if (ks[i]->key == ks[i - 1]->key) return fail(err, MULTIACT_ERR_FORMAT, "duplicate metadata key '%s'", ks[i]->key.c_str());
    }
    {
        std::vector<const mact_tensor*> ts;
        ts.reserve(tensors_.size());
        for (const auto& t : tensors_) ts.push_back(&t);
        std::sort(ts.begin(), ts.end(), [](const mact_tensor* x, const mact_tensor* y) { return x->name < y->name; });
        for (size_t i = 1; i < ts.size(); i++)
            if (ts[i]->name == ts[i - 1]->name) return fail(err, MULTIACT_ERR_FORMAT, "duplicate tensor name '%s'", ts[i]->name.c_str());
        for (size_t i = 0; i < ts.size(); i++) ts[i] = &tensors_[i];  // table order breaks offset ties
        std::stable_sort(ts.begin(), ts.end(), [](const mact_tensor* x, const mact_tensor* y) { return x->offset < y->offset; });
        for (size_t i = 1; i < ts.size(); i++)
            if (ts[i - 1]->offset + ts[i - 1]->nbytes > ts[i]->offset)
                return fail(err, MULTIACT_ERR_FORMAT, "tensors '%s' [%llu, +%llu) and '%s' [%llu, +%llu) overlap",
                            ts[i - 1]->name.c_str(), (unsigned long long)(ts[i - 1]->offset - data_offset),
                            (unsigned long long)ts[i - 1]->nbytes, ts[i]->name.c_str(),
                            (unsigned long long)(ts[i]->offset - data_offset), (unsigned long long)ts[i]->nbytes);
    }

#ifdef MULTIACT_FUZZ_NO_CHECKSUM
    // Fuzzing builds only (docs/fuzzing.md): mutated files get past the CRC to the checks after it.
    verify_checksum = false;
#endif
    // Both passes below read every page once; a mapping gives each chunk back as
    // soon as it is read, so opening never holds the whole file (docs/memory.md).
    constexpr uint64_t kChunk = (uint64_t)4 << 20;
    if (verify_checksum) {
        uint32_t crc = 0;
        for (uint64_t at = kHeaderBytes; at < size;) {
            const uint64_t end = std::min<uint64_t>((at / kChunk + 1) * kChunk, size);  // chunks end on page boundaries
            crc = crc32_update(crc, b + at, (size_t)(end - at));
            release_pages(at == kHeaderBytes ? b : b + at, (size_t)(end - (at == kHeaderBytes ? 0 : at)));
            at = end;
        }
        if (crc != stored_crc)
            return fail(err, MULTIACT_ERR_CHECKSUM, "checksum mismatch: stored crc32 %08x, computed %08x (file corrupted)",
                        stored_crc, crc);
    }
    for (const auto& t : tensors_) {
        if (t.typ != TYPE_Q8_0) continue;
        const uint8_t* p = static_cast<const uint8_t*>(t.data);
        const uint64_t nblk = t.nbytes / sizeof(block_q8_0);
        constexpr uint64_t kChunkBlocks = kChunk / sizeof(block_q8_0);
        for (uint64_t k = 0; k < nblk; k++) {
            const uint16_t d = (uint16_t)(p[k * sizeof(block_q8_0)] | (p[k * sizeof(block_q8_0) + 1] << 8));
            if ((d & 0x7c00u) == 0x7c00u)
                return fail(err, MULTIACT_ERR_FORMAT, "tensor '%s': q8_0 block %llu has a %s scale (0x%04x)", t.name.c_str(),
                            (unsigned long long)k, (d & 0x3ffu) ? "NaN" : "Inf", d);
            if ((k + 1) % kChunkBlocks == 0)
                release_pages(p + (k + 1 - kChunkBlocks) * sizeof(block_q8_0), (size_t)(kChunkBlocks * sizeof(block_q8_0)));
        }
        release_pages(t.data, (size_t)t.nbytes);  // with the pages the chunks' ends left
    }
    checksum_ = stored_crc;
    data_size_ = data_size;
    return MULTIACT_OK;
}

const mact_tensor* mact_file::find(const char* name) const {
    if (!name) return nullptr;
    for (const auto& t : tensors_)
        if (t.name == name) return &t;
    return nullptr;
}

const mact_kv* mact_file::find_kv(const char* key) const {
    if (!key) return nullptr;
    for (const auto& k : kv_)
        if (k.key == key) return &k;
    return nullptr;
}

static multiact_status kv_wrong(multiact_error* err, const char* key, const mact_kv* kv, const char* want) {
    if (!kv) return fail(err, MULTIACT_ERR_MODEL, "missing metadata key '%s'", key);
    if (kv->typ == KV_ARR)
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' is an array of %s, expected %s", key, kv_type_name(kv->elem), want);
    return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' is %s, expected %s", key, kv_type_name(kv->typ), want);
}

multiact_status mact_file::get_u32(const char* key, uint32_t* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (kv && kv->typ == KV_U32) { *v = rd32(kv->value); return MULTIACT_OK; }
    if (kv && kv->typ == KV_U8) { *v = kv->value[0]; return MULTIACT_OK; }
    if (kv && kv->typ == KV_I32) {
        const int32_t x = (int32_t)rd32(kv->value);
        if (x < 0) return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' is %d, expected a non-negative integer", key, x);
        *v = (uint32_t)x;
        return MULTIACT_OK;
    }
    if (kv && kv->typ == KV_U64) {
        const uint64_t x = rd64(kv->value);
        if (x > UINT32_MAX) return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' is %llu, too large for u32", key, (unsigned long long)x);
        *v = (uint32_t)x;
        return MULTIACT_OK;
    }
    return kv_wrong(err, key, kv, "an unsigned integer");
}

multiact_status mact_file::get_u64(const char* key, uint64_t* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (kv && kv->typ == KV_U64) { *v = rd64(kv->value); return MULTIACT_OK; }
    if (kv && (kv->typ == KV_U32 || kv->typ == KV_U8 || kv->typ == KV_I32)) {
        uint32_t x;
        const multiact_status st = get_u32(key, &x, err);
        if (st == MULTIACT_OK) *v = x;
        return st;
    }
    return kv_wrong(err, key, kv, "an unsigned integer");
}

multiact_status mact_file::get_bool(const char* key, bool* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (!kv || kv->typ != KV_BOOL) return kv_wrong(err, key, kv, "a bool");
    *v = kv->value[0] != 0;
    return MULTIACT_OK;
}

multiact_status mact_file::get_f32(const char* key, float* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (kv && kv->typ == KV_F32) { std::memcpy(v, kv->value, 4); return MULTIACT_OK; }
    if (kv && kv->typ == KV_F64) {
        double d;
        std::memcpy(&d, kv->value, 8);
        *v = (float)d;
        return MULTIACT_OK;
    }
    return kv_wrong(err, key, kv, "f32");
}

multiact_status mact_file::get_str(const char* key, std::string* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (!kv || kv->typ != KV_STR) return kv_wrong(err, key, kv, "a string");
    v->assign(reinterpret_cast<const char*>(kv->value), (size_t)kv->count);
    return MULTIACT_OK;
}

multiact_status mact_file::get_f32_array(const char* key, uint64_t expected_count, const float** v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (!kv || kv->typ != KV_ARR || kv->elem != KV_F32) return kv_wrong(err, key, kv, "an array of f32");
    if (kv->count != expected_count)
        return fail(err, MULTIACT_ERR_MODEL, "metadata '%s' has %llu values but the model needs %llu", key,
                    (unsigned long long)kv->count, (unsigned long long)expected_count);
    *v = reinterpret_cast<const float*>(kv->value);  // 8-byte aligned by the layout
    return MULTIACT_OK;
}

multiact_status mact_file::get_i32_array(const char* key, std::vector<int32_t>* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (!kv || kv->typ != KV_ARR || kv->elem != KV_I32) return kv_wrong(err, key, kv, "an array of i32");
    v->resize((size_t)kv->count);  // the count was bounded by the table bytes in parse()
    for (uint64_t i = 0; i < kv->count; i++) (*v)[(size_t)i] = (int32_t)rd32(kv->value + 4 * i);
    return MULTIACT_OK;
}

multiact_status mact_file::get_str_array(const char* key, std::vector<std::string>* v, multiact_error* err) const {
    const mact_kv* kv = find_kv(key);
    if (!kv || kv->typ != KV_ARR || kv->elem != KV_STR) return kv_wrong(err, key, kv, "an array of strings");
    v->clear();
    v->reserve((size_t)kv->count);
    const uint8_t* p = kv->value;  // lengths were checked by parse()
    for (uint64_t i = 0; i < kv->count; i++) {
        const uint32_t len = rd32(p);
        v->emplace_back(reinterpret_cast<const char*>(p + 4), (size_t)len);
        p += 4 + (size_t)len;
    }
    return MULTIACT_OK;
}

multiact_status mact_file::expect(const char* name, std::initializer_list<int64_t> shape, uint32_t allowed_mask,
                            const mact_tensor** out, multiact_error* err) const {
    const mact_tensor* t = find(name);
    if (!t) return fail(err, MULTIACT_ERR_MODEL, "missing tensor '%s'", name ? name : "(null)");
    bool same = (size_t)t->ndim == shape.size();
    int i = 0;
    for (int64_t s : shape) {
        if (!same || i >= 4) { same = false; break; }
        same = t->shape[i++] == s;
    }
    if (!same) {
        int64_t want[8] = {0};
        int n = 0;
        for (int64_t s : shape) { if (n < 8) want[n] = s; n++; }
        char have_s[96], want_s[160];
        shape_str(t->shape, t->ndim, have_s, sizeof(have_s));
        shape_str(want, n < 8 ? n : 8, want_s, sizeof(want_s));
        return fail(err, MULTIACT_ERR_MODEL, "tensor '%s': shape %s but the model needs %s", name, have_s, want_s);
    }
    if (!(allowed_mask & (1u << t->typ))) {
        char ts[64];
        types_str(allowed_mask, ts, sizeof(ts));
        return fail(err, MULTIACT_ERR_MODEL, "tensor '%s': stored as %s but the model accepts %s", name, type_name(t->typ), ts);
    }
    if (out) *out = t;
    return MULTIACT_OK;
}

multiact_status mact_file::expect_weight(const char* name, int64_t rows, int64_t cols, weight* out, multiact_error* err) const {
    const mact_tensor* t = nullptr;
    const multiact_status st = expect(name, {rows, cols}, TYPES_ALL, &t, err);
    if (st != MULTIACT_OK) return st;
    out->typ = t->typ;
    out->rows = rows;
    out->cols = cols;
    out->data = t->data;
    return MULTIACT_OK;
}

multiact_status mact_file::expect_f32(const char* name, std::initializer_list<int64_t> shape, const float** out,
                                multiact_error* err) const {
    const mact_tensor* t = nullptr;
    const multiact_status st = expect(name, shape, TYPES_F32, &t, err);
    if (st != MULTIACT_OK) return st;
    *out = static_cast<const float*>(t->data);
    return MULTIACT_OK;
}

}  // namespace multiact
