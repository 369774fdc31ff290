// PNG files through libpng: 8-bit RGB out (with tEXt chunks), 8-bit RGB back in.
#include <png.h>

#include <csetjmp>
#include <cstdio>
#include <filesystem>

#include "matpoint/core/errors.h"
#include "matpoint/render/splat_renderer.h"

namespace matpoint {

namespace {

/// The libpng calls, which report errors by longjmp: only trivially destructible locals here.
bool write_png_stream(std::FILE* f, const Image& img, png_text* chunks, int chunk_count) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, nullptr);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    if (!png || !info) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    if (setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, &info);
        return false;
    }
    png_init_io(png, f);
    png_set_IHDR(png, info, png_uint_32(img.width), png_uint_32(img.height), 8, PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (chunk_count > 0) png_set_text(png, info, chunks, chunk_count);
    png_write_info(png, info);
    const png_byte* rows = img.rgb.data();
    for (int y = 0; y < img.height; ++y) png_write_row(png, rows + 3 * std::size_t(y) * std::size_t(img.width));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

}  // namespace

void write_png(const Image& img, const std::string& path, const std::vector<std::pair<std::string, std::string>>& text) {
    std::vector<png_text> chunks(text.size());
    for (std::size_t k = 0; k < text.size(); ++k) {
        chunks[k].compression = PNG_TEXT_COMPRESSION_NONE;
        chunks[k].key = const_cast<char*>(text[k].first.c_str());
        chunks[k].text = const_cast<char*>(text[k].second.c_str());
    }
    const std::string tmp = path + ".tmp";
    std::FILE* f = std::fopen(tmp.c_str(), "wb");
    if (!f) throw IoError(path + ": cannot create");
    const bool ok = write_png_stream(f, img, chunks.data(), int(chunks.size()));
    const bool flushed = std::fflush(f) == 0 && !std::ferror(f);
    std::fclose(f);
    if (!ok || !flushed) {
        std::remove(tmp.c_str());
        throw IoError(path + ": cannot write (disk full?)");
    }
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw IoError(path + ": cannot replace: " + ec.message());
}

Image read_png(const std::string& path) {
    png_image im{};
    im.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_file(&im, path.c_str())) throw IoError(path + ": not a readable PNG");
    im.format = PNG_FORMAT_RGB;
    Image img;
    img.width = int(im.width);
    img.height = int(im.height);
    img.rgb.resize(PNG_IMAGE_SIZE(im));
    if (!png_image_finish_read(&im, nullptr, img.rgb.data(), 0, nullptr)) {
        png_image_free(&im);
        throw IoError(path + ": cannot read: " + im.message);
    }
    return img;
}

}  // namespace matpoint
