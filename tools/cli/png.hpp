#pragma once
// PNG output for the picture commands (egi, plot-errors): an 8-bit RGB raster, encoded in memory by
// libpng (Debian libpng-dev) and written atomically. Only the CLI links libpng, not the library.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace bmm::cli {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

/// A width x height RGB raster, row-major from the top-left pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<Rgb> pixels;

  Image(int w, int h, Rgb background);
  bool contains(int x, int y) const { return x >= 0 && y >= 0 && x < width && y < height; }
  /// Pixels outside the raster are ignored (clipping).
  void set(int x, int y, Rgb c) {
    if (contains(x, y)) pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)] = c;
  }
  Rgb get(int x, int y) const { return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)]; }
};

/// Largest width or height accepted by the picture commands.
inline constexpr int kMaxImageSide = 8192;

/// The PNG file bytes of `image` (8-bit RGB, no interlace, zlib level 9). Throws std::runtime_error
/// with libpng's message if encoding fails.
std::string encode_png(const Image& image);

/// Writes `bytes` to `path` atomically: into a temporary file beside it, then renamed onto it, so a
/// failure leaves no partial file (and an existing file unchanged). Throws std::runtime_error
/// "PATH: cannot write (reason)".
void write_file_atomically(const std::string& path, const std::string& bytes);

}  // namespace bmm::cli
