// png.cpp — the one translation unit that compiles stb_image_write.
#include "png.h"

#include <string>


#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wsign-compare"
#pragma GCC diagnostic ignored "-Wshadow"
#pragma GCC diagnostic ignored "-Wunused-parameter"
#pragma GCC diagnostic ignored "-Wpedantic"
#endif
#define STB_IMAGE_WRITE_IMPLEMENTATION
#define STBI_WRITE_NO_STDIO
#include <stb/stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

namespace cli {

namespace {
void append(void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), (size_t)size); }
}  // namespace

multiact_status write_png(const char* path, const cli::image& img, multiact_error* err) {
    if (img.w < 1 || img.h < 1) return fail(err, MULTIACT_ERR_INVALID_ARG, "png '%s': empty image", path);
    std::string bytes;
    if (!stbi_write_png_to_func(append, &bytes, img.w, img.h, 3, img.px.data(), img.w * 3))
        return fail(err, MULTIACT_ERR_IO, "png '%s': encoding failed", path);
    return multiact_write_file(path, bytes.data(), bytes.size(), err);
}

}  // namespace cli
