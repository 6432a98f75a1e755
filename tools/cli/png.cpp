// libpng encoding into memory and atomic file writing (see png.hpp).
#include "png.hpp"

#include <png.h>
#include <unistd.h>

#include <csetjmp>
#include <exception>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace bmm::cli {
namespace {

struct PngSink {
  std::string bytes;
  char message[256] = "";
};

// No C++ exception may cross libpng's C frames: an allocation failure becomes a libpng error (its
// longjmp leaves from here only after the catch block has ended).
void append_bytes(png_structp png, png_bytep data, png_size_t length) {
  auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
  bool out_of_memory = false;
  try {
    sink->bytes.append(reinterpret_cast<const char*>(data), length);
  } catch (const std::exception&) {  // bad_alloc, length_error
    out_of_memory = true;
  }
  if (out_of_memory) png_error(png, "out of memory for the encoded image");
}
void flush_nothing(png_structp) {}

// libpng reports errors by longjmp; the message is kept so the C++ side can throw after the jump.
void on_error(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", message);
  png_longjmp(png, 1);
}
void on_warning(png_structp, png_const_charp) {}

// Only trivially destructible locals live across setjmp here (rows point into `image`): a longjmp
// out of libpng skips no destructor.
bool encode(const Image& image, const png_bytep* rows, PngSink& sink) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_error, on_warning);
  if (png == nullptr) {
    std::snprintf(sink.message, sizeof sink.message, "cannot create the libpng write structure");
    return false;
  }
  png_infop info = png_create_info_struct(png);
  if (info == nullptr) {
    png_destroy_write_struct(&png, nullptr);
    std::snprintf(sink.message, sizeof sink.message, "cannot create the libpng info structure");
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &sink, append_bytes, flush_nothing);
  png_set_compression_level(png, 9);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  png_write_image(png, const_cast<png_bytepp>(rows));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

Image::Image(int w, int h, Rgb background) : width(w), height(h) {
  if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide)
    throw std::invalid_argument("image size " + std::to_string(w) + " x " + std::to_string(h) +
                                " (expected 1 to " + std::to_string(kMaxImageSide) + " pixels per side)");
  pixels.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), background);
}

std::string encode_png(const Image& image) {
  static_assert(sizeof(Rgb) == 3, "Rgb must be three packed bytes: rows are handed to libpng as is");
  std::vector<png_bytep> rows(static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y)
    rows[static_cast<std::size_t>(y)] = reinterpret_cast<png_bytep>(
        const_cast<Rgb*>(image.pixels.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(image.width)));
  PngSink sink;
  if (!encode(image, rows.data(), sink)) throw std::runtime_error(std::string("PNG encoding failed: ") + sink.message);
  return std::move(sink.bytes);
}

void write_file_atomically(const std::string& path, const std::string& bytes) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  std::error_code ec;
  if (fs::is_directory(target, ec)) throw std::runtime_error(path + ": is a directory (cannot replace it)");
  // Built by appends: GCC 12 warns (-Wrestrict, a false positive) on "." + std::string.
  std::string name = ".";
  name += target.filename().string();
  name += ".tmp-";
  name += std::to_string(::getpid());
  const fs::path temporary = target.parent_path() / name;
  {
    std::ofstream out(temporary, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot write (cannot create a file in its directory)");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      fs::remove(temporary, ec);
      throw std::runtime_error(path + ": cannot write (write failed)");
    }
  }
  fs::rename(temporary, target, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(temporary, ignored);
    throw std::runtime_error(path + ": cannot write (" + ec.message() + ")");
  }
}

}  // namespace bmm::cli
