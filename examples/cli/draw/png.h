// png.h — PNG files through stb_image_write, written atomically.
#pragma once

#include "render.h"

namespace cli {

multiact_status write_png(const char* path, const cli::image& img, multiact_error* err);

}  // namespace cli
