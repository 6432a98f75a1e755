#pragma once
// The drawing surface of the picture commands (egi, plot-errors): a cairo RGB image surface and its
// context, with the primitives the figures draw with, in pixel coordinates (origin at the top-left
// corner of the top-left pixel, y down; lines and curves antialiased), text through cairo's toy font
// API in a sans-serif face, and the PNG encoding (cairo's PNG writer, into memory). Only the CLI
// links cairo, not the library.
#include <cairo.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>

namespace bmm::cli {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;
  friend bool operator==(const Rgb&, const Rgb&) = default;
};

struct Point {
  double x = 0, y = 0;
};

struct Rect {
  double x = 0, y = 0, width = 0, height = 0;
};

/// Where a text's anchor point lies on it, horizontally.
enum class Align { left, centre, right };

/// Largest width or height accepted by the picture commands.
inline constexpr int kMaxImageSide = 8192;

/// Releases the cairo objects held by std::unique_ptr.
struct CairoDeleter {
  void operator()(cairo_surface_t* s) const { cairo_surface_destroy(s); }
  void operator()(cairo_t* c) const { cairo_destroy(c); }
  void operator()(cairo_pattern_t* p) const { cairo_pattern_destroy(p); }
};

class Canvas {
 public:
  /// A white width x height image. Throws std::invalid_argument for a side outside 1..kMaxImageSide,
  /// std::runtime_error with cairo's message if cairo cannot create it (out of memory).
  Canvas(int width, int height);

  int width() const { return width_; }
  int height() const { return height_; }

  void fill_rect(const Rect& r, Rgb colour);
  /// The outline of `r`, the stroke centred on its edges.
  void stroke_rect(const Rect& r, double line_width, Rgb colour);
  /// A straight line with flat ends at a and b.
  void line(Point a, Point b, double line_width, Rgb colour);
  /// Connected segments through `points`, round joins and ends.
  void polyline(std::span<const Point> points, double line_width, Rgb colour);
  void fill_circle(Point centre, double radius, Rgb colour);
  /// `area` divided into columns x rows equal cells, cell (row, column) (row 0 at the top) filled with
  /// colour(row, column); each pixel takes the colour of the cell under its centre (nearest neighbour).
  void fill_cells(const Rect& area, std::size_t columns, std::size_t rows,
                  const std::function<Rgb(std::size_t row, std::size_t column)>& colour);
  /// `area` shaded bottom to top through `stops` (at least two), evenly spaced, linear in between.
  void fill_vertical_gradient(const Rect& area, std::span<const Rgb> stops);

  /// `text` in the sans-serif face, `size` pixels to the em: the middle of its capitals at anchor.y,
  /// anchor.x at its left end, centre or right end. Bytes that are not printable UTF-8 (control
  /// characters, invalid sequences) draw as '?'; text beyond kMaxTextCharacters is left out.
  void text(std::string_view text, Point anchor, Align align, double size, Rgb colour);
  /// The advance width in pixels of `text` as text() draws it.
  double text_width(std::string_view text, double size);
  /// More characters than any image side can show.
  static constexpr std::size_t kMaxTextCharacters = 4096;

  /// The PNG file bytes (8-bit RGB). Throws std::runtime_error with cairo's message if drawing or
  /// encoding failed.
  std::string encode_png() const;

 private:
  void set_colour(Rgb colour);
  void set_font(double size);

  int width_ = 0, height_ = 0;
  std::unique_ptr<cairo_surface_t, CairoDeleter> surface_;
  std::unique_ptr<cairo_t, CairoDeleter> cr_;
};

}  // namespace bmm::cli
