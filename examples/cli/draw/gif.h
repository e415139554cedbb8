// gif.h — an animated GIF89a writer: per-frame colour table (exact when a
// frame has at most 256 colours, else a popularity palette over 5-bit bins),
// variable-width LZW, the NETSCAPE2.0 loop extension. Built in memory and
// written atomically at close (multiact_write_file).
#pragma once

#include <string>
#include <vector>

#include "render.h"

namespace cli {

// Palette of an RGB frame: fills palette (n*3 bytes) and indices (one per
// pixel); returns n (1..256).
int gif_palette(const uint8_t* rgb, size_t n_px, uint8_t palette[256 * 3], uint8_t* indices);

// GIF LZW of indices (each < 2^min_code_size), as data sub-blocks ending with
// the zero-length block; min_code_size is 2..8.
void gif_lzw(const uint8_t* indices, size_t n, int min_code_size, std::string* out);

class gif_writer {
public:
    // delay_cs: frame delay in 1/100 s (5 = 20 fps); loops forever.
    multiact_status open(const char* path, int w, int h, int delay_cs, multiact_error* err);
    multiact_status add_frame(const uint8_t* rgb, multiact_error* err);  // w*h*3 bytes
    multiact_status close(multiact_error* err);                          // trailer, then the file appears
    int frames() const { return n_frames_; }

private:
    std::string          path_, file_;  // the whole file, written at close
    int                  w_ = 0, h_ = 0, delay_ = 5, n_frames_ = 0;
    bool                 open_ = false;
    std::vector<uint8_t> idx_;
    std::string          buf_;
};

}  // namespace cli
