// png.h — PNG files through stb_image_write, written atomically.
#pragma once

#include "../render.h"

namespace cli {

ma_status write_png(const char* path, const ma::image& img, ma_error* err);

}  // namespace cli
