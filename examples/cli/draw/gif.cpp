// gif.cpp — GIF89a encoder (see gif.h; format: the GIF89a specification,
// W3C/CompuServe 1990, sections 17-26 and appendix F on LZW).
#include "gif.h"

#include <algorithm>

namespace cli {

// ---------------------------------------------------------------- palette
int gif_palette(const uint8_t* rgb, size_t n_px, uint8_t palette[256 * 3], uint8_t* indices) {
    // Exact colours first: open-addressing table of up to 257 distinct colours.
    constexpr int HS = 1024;
    uint32_t keys[HS];
    int16_t slot[HS];
    std::fill(slot, slot + HS, (int16_t)-1);
    int n = 0;
    bool exact = true;
    for (size_t i = 0; i < n_px && exact; i++) {
        const uint32_t key = (uint32_t)rgb[3 * i] << 16 | (uint32_t)rgb[3 * i + 1] << 8 | rgb[3 * i + 2];
        uint32_t hsh = (key * 2654435761u) >> 22;
        while (slot[hsh] >= 0 && keys[hsh] != key) hsh = (hsh + 1) & (HS - 1);
        if (slot[hsh] < 0) {
            if (n == 256) { exact = false; break; }
            keys[hsh] = key;
            slot[hsh] = (int16_t)n;
            palette[3 * n] = rgb[3 * i];
            palette[3 * n + 1] = rgb[3 * i + 1];
            palette[3 * n + 2] = rgb[3 * i + 2];
            n++;
        }
        indices[i] = (uint8_t)slot[hsh];
    }
    if (exact && n == 0) palette[0] = palette[1] = palette[2] = 0;
    if (exact) return n == 0 ? 1 : n;

    // Median cut over 15-bit bins: split the box with the widest channel
    // range at its pixel-weighted median until there are 256 boxes; each box's
    // colour is the mean of its pixels.
    std::vector<uint32_t> count(32768, 0), sum(32768 * 3, 0);
    auto bin = [&](size_t i) { return (rgb[3 * i] >> 3) << 10 | (rgb[3 * i + 1] >> 3) << 5 | (rgb[3 * i + 2] >> 3); };
    for (size_t i = 0; i < n_px; i++) {
        const int b = bin(i);
        count[b]++;
        for (int k = 0; k < 3; k++) sum[3 * b + k] += rgb[3 * i + k];
    }
    std::vector<int> bins;
    for (int b = 0; b < 32768; b++)
        if (count[b]) bins.push_back(b);
    auto chan = [](int b, int k) { return (b >> (10 - 5 * k)) & 31; };
    struct box { int lo, hi, axis, range; };
    auto make_box = [&](int lo, int hi) {
        box bx{lo, hi, 0, -1};
        for (int k = 0; k < 3; k++) {
            int mn = 31, mx = 0;
            for (int i = lo; i < hi; i++) { mn = std::min(mn, chan(bins[i], k)); mx = std::max(mx, chan(bins[i], k)); }
            if (mx - mn > bx.range) { bx.range = mx - mn; bx.axis = k; }
        }
        return bx;
    };
    std::vector<box> boxes{make_box(0, (int)bins.size())};
    while (boxes.size() < 256) {
        int pick = -1;
        for (int i = 0; i < (int)boxes.size(); i++)
            if (boxes[i].hi - boxes[i].lo > 1 && (pick < 0 || boxes[i].range > boxes[pick].range)) pick = i;
        if (pick < 0) break;
        const box bx = boxes[pick];
        std::sort(bins.begin() + bx.lo, bins.begin() + bx.hi,
                  [&](int a, int b) { return chan(a, bx.axis) != chan(b, bx.axis) ? chan(a, bx.axis) < chan(b, bx.axis) : a < b; });
        uint64_t total = 0, run = 0;
        for (int i = bx.lo; i < bx.hi; i++) total += count[bins[i]];
        int cut = bx.lo + 1;
        for (int i = bx.lo; i < bx.hi - 1; i++) {
            run += count[bins[i]];
            cut = i + 1;
            if (2 * run >= total) break;
        }
        boxes[pick] = make_box(bx.lo, cut);
        boxes.push_back(make_box(cut, bx.hi));
    }
    std::vector<uint8_t> map(32768, 0);
    n = (int)boxes.size();
    for (int p = 0; p < n; p++) {
        uint64_t c = 0, sm[3] = {0, 0, 0};
        for (int i = boxes[p].lo; i < boxes[p].hi; i++) {
            const int b = bins[i];
            c += count[b];
            for (int k = 0; k < 3; k++) sm[k] += sum[3 * b + k];
            map[b] = (uint8_t)p;
        }
        for (int k = 0; k < 3; k++) palette[3 * p + k] = (uint8_t)((sm[k] + c / 2) / c);
    }
    for (size_t i = 0; i < n_px; i++) indices[i] = map[bin(i)];
    return n;
}

// ---------------------------------------------------------------- LZW
namespace {

struct bit_sink {
    std::string* out;
    std::string  block;
    uint32_t     acc = 0;
    int          nbits = 0;
    void put(int code, int width) {
        acc |= (uint32_t)code << nbits;
        nbits += width;
        while (nbits >= 8) {
            byte((uint8_t)(acc & 0xff));
            acc >>= 8;
            nbits -= 8;
        }
    }
    void byte(uint8_t b) {
        block += (char)b;
        if (block.size() == 255) flush_block();
    }
    void flush_block() {
        if (block.empty()) return;
        *out += (char)block.size();
        *out += block;
        block.clear();
    }
    void finish() {
        if (nbits > 0) byte((uint8_t)(acc & 0xff));
        acc = 0;
        nbits = 0;
        flush_block();
        *out += '\0';
    }
};

}  // namespace

void gif_lzw(const uint8_t* idx, size_t n, int mcs, std::string* out) {
    const int clear = 1 << mcs, eoi = clear + 1;
    // (prefix code, next index) -> code, open addressing; a generation stamp
    // empties the table at each clear without touching it.
    constexpr int HS = 8192;
    static_assert(HS > 4096 * 3 / 2, "hash table must stay sparse");
    std::vector<uint32_t> key(HS), gen(HS, 0);
    std::vector<uint16_t> val(HS);
    uint32_t g = 1;
    bit_sink s{out, {}, 0, 0};
    int width = mcs + 1, next = eoi + 1;
    s.put(clear, width);
    if (n == 0) {
        s.put(eoi, width);
        s.finish();
        return;
    }
    int prefix = idx[0];
    for (size_t i = 1; i < n; i++) {
        const int c = idx[i];
        const uint32_t k = (uint32_t)prefix << 8 | (uint32_t)c;
        uint32_t h = (k * 2654435761u) >> 19;
        while (gen[h] == g && key[h] != k) h = (h + 1) & (HS - 1);
        if (gen[h] == g) {
            prefix = val[h];
            continue;
        }
        s.put(prefix, width);
        gen[h] = g;
        key[h] = k;
        val[h] = (uint16_t)next++;
        // The decoder builds its table one code later, so it needs the wider
        // code once next passes 2^width.
        if (next > (1 << width) && width < 12) width++;
        if (next == 4096) {
            s.put(clear, width);
            g++;
            width = mcs + 1;
            next = eoi + 1;
        }
        prefix = c;
    }
    s.put(prefix, width);
    s.put(eoi, next + 1 > (1 << width) && width < 12 ? width + 1 : width);
    s.finish();
}

// ---------------------------------------------------------------- file
namespace {
void put16(std::string* b, int v) {
    *b += (char)(v & 0xff);
    *b += (char)((v >> 8) & 0xff);
}
}  // namespace

multiact_status gif_writer::open(const char* path, int w, int h, int delay_cs, multiact_error* err) {
    if (w < 1 || h < 1 || w > 65535 || h > 65535) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: size %dx%d is out of range", w, h);
    if (delay_cs < 0 || delay_cs > 65535) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: delay %d is out of range", delay_cs);
    if (!path || !*path) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: no path");
    path_ = path;
    w_ = w;
    h_ = h;
    delay_ = delay_cs;
    n_frames_ = 0;
    std::string b = "GIF89a";
    put16(&b, w);
    put16(&b, h);
    b += '\0';  // no global colour table
    b += '\0';  // background index
    b += '\0';  // aspect ratio
    // NETSCAPE2.0 application extension: loop count 0 = forever.
    b += "\x21\xff\x0bNETSCAPE2.0";
    b += std::string("\x03\x01\x00\x00\x00", 5);
    file_ = b;
    open_ = true;
    return MULTIACT_OK;
}

multiact_status gif_writer::add_frame(const uint8_t* rgb, multiact_error* err) {
    if (!open_) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: add_frame before open");
    if (!rgb) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: frame pixels are null");
    const size_t npx = (size_t)w_ * h_;
    idx_.resize(npx);
    uint8_t pal[256 * 3];
    const int n = gif_palette(rgb, npx, pal, idx_.data());
    int bits = 1;
    while ((1 << bits) < n) bits++;
    buf_.clear();
    // Graphic control extension: disposal 1 (keep), no transparency.
    buf_ += "\x21\xf9\x04";
    buf_ += (char)(1 << 2);
    put16(&buf_, delay_);
    buf_ += '\0';
    buf_ += '\0';
    // Image descriptor with a local colour table of 2^bits entries.
    buf_ += '\x2c';
    put16(&buf_, 0);
    put16(&buf_, 0);
    put16(&buf_, w_);
    put16(&buf_, h_);
    buf_ += (char)(0x80 | (bits - 1));
    buf_.append(reinterpret_cast<const char*>(pal), (size_t)n * 3);
    buf_.append((size_t)((1 << bits) - n) * 3, '\0');
    const int mcs = std::max(2, bits);
    buf_ += (char)mcs;
    gif_lzw(idx_.data(), npx, mcs, &buf_);
    file_ += buf_;
    n_frames_++;
    return MULTIACT_OK;
}

multiact_status gif_writer::close(multiact_error* err) {
    if (!open_) return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: close before open");
    open_ = false;
    if (n_frames_ == 0) {
        file_.clear();
        return fail(err, MULTIACT_ERR_INVALID_ARG, "gif: no frames were added");
    }
    file_ += ';';
    const multiact_status st = multiact_write_file(path_.c_str(), file_.data(), file_.size(), err);
    file_.clear();
    return st;
}

}  // namespace cli
