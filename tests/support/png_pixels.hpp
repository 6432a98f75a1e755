#pragma once
// The pixels of a PNG the bmm tool wrote, decoded with cairo, for the CLI tests that check what a
// figure shows where. Only the tests that link cairo include it (tests/CMakeLists.txt).
#include <cairo.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>
#include <vector>

namespace bmm::test {

struct Colour {
  int r = 0, g = 0, b = 0;
  friend bool operator==(const Colour&, const Colour&) = default;
};

/// Every channel of `a` within `tolerance` of `b`'s.
inline bool close(Colour a, Colour b, int tolerance) {
  return std::abs(a.r - b.r) <= tolerance && std::abs(a.g - b.g) <= tolerance && std::abs(a.b - b.b) <= tolerance;
}
/// Black text or rules, antialiased edges included: every channel below 128.
inline bool dark(Colour c) { return c.r < 128 && c.g < 128 && c.b < 128; }

struct PngPixels {
  int width = 0, height = 0;
  std::vector<Colour> pixels;  ///< row-major from the top-left pixel

  Colour at(int x, int y) const {
    if (x < 0 || y < 0 || x >= width || y >= height)
      throw std::out_of_range("pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") outside the image");
    return pixels[static_cast<std::size_t>(y) * static_cast<std::size_t>(width) + static_cast<std::size_t>(x)];
  }
  /// The pixels of the rectangle (x0, y0)..(x1, y1), corners included, for which `predicate` holds.
  template <class Predicate>
  int count(int x0, int y0, int x1, int y1, Predicate predicate) const {
    int n = 0;
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) n += predicate(at(x, y)) ? 1 : 0;
    return n;
  }
  /// Some pixel within `radius` (a square) of (x, y) within `tolerance` of `colour`.
  bool near(int x, int y, int radius, Colour colour, int tolerance) const {
    return count(x - radius, y - radius, x + radius, y + radius, [&](Colour c) { return close(c, colour, tolerance); }) > 0;
  }
};

/// The PNG at `path`, which must be 8-bit RGB (what bmm writes); throws std::runtime_error otherwise.
inline PngPixels read_png_pixels(const std::string& path) {
  cairo_surface_t* surface = cairo_image_surface_create_from_png(path.c_str());
  const cairo_status_t status = cairo_surface_status(surface);
  if (status != CAIRO_STATUS_SUCCESS || cairo_image_surface_get_format(surface) != CAIRO_FORMAT_RGB24) {
    cairo_surface_destroy(surface);
    throw std::runtime_error(path + ": not an RGB PNG (" + cairo_status_to_string(status) + ")");
  }
  PngPixels image;
  image.width = cairo_image_surface_get_width(surface);
  image.height = cairo_image_surface_get_height(surface);
  const unsigned char* data = cairo_image_surface_get_data(surface);
  const auto stride = static_cast<std::size_t>(cairo_image_surface_get_stride(surface));
  image.pixels.reserve(static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height));
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      std::uint32_t pixel = 0;  // CAIRO_FORMAT_RGB24: 0x00RRGGBB in native byte order
      std::memcpy(&pixel, data + static_cast<std::size_t>(y) * stride + static_cast<std::size_t>(x) * sizeof pixel, sizeof pixel);
      image.pixels.push_back({static_cast<int>(pixel >> 16 & 0xff), static_cast<int>(pixel >> 8 & 0xff),
                              static_cast<int>(pixel & 0xff)});
    }
  cairo_surface_destroy(surface);
  return image;
}

}  // namespace bmm::test
