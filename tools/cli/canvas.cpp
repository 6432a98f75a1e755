// Canvas: cairo drawing and PNG encoding (see canvas.hpp).
#include "canvas.hpp"

#include <algorithm>
#include <cstring>
#include <numbers>
#include <stdexcept>
#include <string>

namespace bmm::cli {
namespace {

// cairo's image surfaces are limited to 32767 pixels a side.
constexpr std::size_t kMaxCairoSide = 32767;

void check_status(cairo_status_t status, const char* what) {
  if (status != CAIRO_STATUS_SUCCESS) throw std::runtime_error(std::string(what) + ": " + cairo_status_to_string(status));
}

// The length of the UTF-8 sequence that starts `s` (not empty) if it is valid (no overlong form, no
// surrogate, at most U+10FFFF) and printable (no C0 or C1 control, no DEL), else 0.
std::size_t printable_utf8_length(std::string_view s) {
  const auto byte = [s](std::size_t i) { return static_cast<unsigned char>(s[i]); };
  const unsigned char lead = byte(0);
  if (lead < 0x80) return lead >= 0x20 && lead != 0x7f ? 1 : 0;
  std::size_t length = 0;
  unsigned char lo = 0x80, hi = 0xbf;  // the range of the second byte
  if (lead >= 0xc2 && lead <= 0xdf) {
    length = 2;
    if (lead == 0xc2) lo = 0xa0;  // U+0080..U+009F: C1 controls
  } else if (lead >= 0xe0 && lead <= 0xef) {
    length = 3;
    if (lead == 0xe0) lo = 0xa0;  // overlong
    if (lead == 0xed) hi = 0x9f;  // surrogates
  } else if (lead >= 0xf0 && lead <= 0xf4) {
    length = 4;
    if (lead == 0xf0) lo = 0x90;  // overlong
    if (lead == 0xf4) hi = 0x8f;  // above U+10FFFF
  } else {
    return 0;
  }
  if (s.size() < length || byte(1) < lo || byte(1) > hi) return 0;
  for (std::size_t i = 2; i < length; ++i)
    if (byte(i) < 0x80 || byte(i) > 0xbf) return 0;
  return length;
}

// What cairo's toy text API can take: valid UTF-8 (anything else puts the context into an error
// state that ends all drawing), no NUL, at most Canvas::kMaxTextCharacters characters.
std::string drawable_text(std::string_view text) {
  std::string out;
  out.reserve(std::min(text.size(), Canvas::kMaxTextCharacters));
  for (std::size_t characters = 0; !text.empty() && characters < Canvas::kMaxTextCharacters; ++characters) {
    const std::size_t length = printable_utf8_length(text);
    if (length == 0) {
      out += '?';
      text.remove_prefix(1);
    } else {
      out.append(text.substr(0, length));
      text.remove_prefix(length);
    }
  }
  return out;
}

// The cells as a columns x rows image, one pixel per cell.
std::unique_ptr<cairo_surface_t, CairoDeleter> cell_image(
    std::size_t columns, std::size_t rows, const std::function<Rgb(std::size_t, std::size_t)>& colour) {
  if (columns < 1 || rows < 1 || columns > kMaxCairoSide || rows > kMaxCairoSide)
    throw std::invalid_argument("cells " + std::to_string(columns) + " x " + std::to_string(rows) + " (expected 1 to " +
                                std::to_string(kMaxCairoSide) + " a side)");
  std::unique_ptr<cairo_surface_t, CairoDeleter> image(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, static_cast<int>(columns), static_cast<int>(rows)));
  check_status(cairo_surface_status(image.get()), "cannot create the cell image");
  cairo_surface_flush(image.get());
  unsigned char* data = cairo_image_surface_get_data(image.get());
  const auto stride = static_cast<std::size_t>(cairo_image_surface_get_stride(image.get()));
  for (std::size_t row = 0; row < rows; ++row)
    for (std::size_t column = 0; column < columns; ++column) {
      const Rgb c = colour(row, column);
      const std::uint32_t pixel = std::uint32_t{c.r} << 16 | std::uint32_t{c.g} << 8 | c.b;  // CAIRO_FORMAT_RGB24
      std::memcpy(data + row * stride + column * sizeof pixel, &pixel, sizeof pixel);
    }
  cairo_surface_mark_dirty(image.get());
  return image;
}

// cairo_write_func_t: no exception may cross cairo's C frames.
cairo_status_t append_bytes(void* closure, const unsigned char* data, unsigned int length) noexcept {
  try {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
    return CAIRO_STATUS_SUCCESS;
  } catch (...) {  // bad_alloc, length_error
    return CAIRO_STATUS_NO_MEMORY;
  }
}

}  // namespace

Canvas::Canvas(int width, int height) : width_(width), height_(height) {
  if (width < 1 || height < 1 || width > kMaxImageSide || height > kMaxImageSide)
    throw std::invalid_argument("image size " + std::to_string(width) + " x " + std::to_string(height) +
                                " (expected 1 to " + std::to_string(kMaxImageSide) + " pixels per side)");
  surface_.reset(cairo_image_surface_create(CAIRO_FORMAT_RGB24, width, height));
  check_status(cairo_surface_status(surface_.get()), "cannot create the image");
  cr_.reset(cairo_create(surface_.get()));
  check_status(cairo_status(cr_.get()), "cannot create the drawing context");
  cairo_select_font_face(cr_.get(), "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  set_colour({255, 255, 255});
  cairo_paint(cr_.get());
}

void Canvas::set_colour(Rgb colour) {
  cairo_set_source_rgb(cr_.get(), colour.r / 255.0, colour.g / 255.0, colour.b / 255.0);
}

void Canvas::set_font(double size) { cairo_set_font_size(cr_.get(), size); }

void Canvas::fill_rect(const Rect& r, Rgb colour) {
  set_colour(colour);
  cairo_rectangle(cr_.get(), r.x, r.y, r.width, r.height);
  cairo_fill(cr_.get());
}

void Canvas::stroke_rect(const Rect& r, double line_width, Rgb colour) {
  set_colour(colour);
  cairo_set_line_width(cr_.get(), line_width);
  cairo_set_line_join(cr_.get(), CAIRO_LINE_JOIN_MITER);
  cairo_rectangle(cr_.get(), r.x, r.y, r.width, r.height);
  cairo_stroke(cr_.get());
}

void Canvas::line(Point a, Point b, double line_width, Rgb colour) {
  set_colour(colour);
  cairo_set_line_width(cr_.get(), line_width);
  cairo_set_line_cap(cr_.get(), CAIRO_LINE_CAP_BUTT);
  cairo_move_to(cr_.get(), a.x, a.y);
  cairo_line_to(cr_.get(), b.x, b.y);
  cairo_stroke(cr_.get());
}

void Canvas::polyline(std::span<const Point> points, double line_width, Rgb colour) {
  if (points.size() < 2) return;
  set_colour(colour);
  cairo_set_line_width(cr_.get(), line_width);
  cairo_set_line_cap(cr_.get(), CAIRO_LINE_CAP_ROUND);
  cairo_set_line_join(cr_.get(), CAIRO_LINE_JOIN_ROUND);
  cairo_move_to(cr_.get(), points[0].x, points[0].y);
  for (const Point& p : points.subspan(1)) cairo_line_to(cr_.get(), p.x, p.y);
  cairo_stroke(cr_.get());
}

void Canvas::fill_circle(Point centre, double radius, Rgb colour) {
  set_colour(colour);
  cairo_new_sub_path(cr_.get());
  cairo_arc(cr_.get(), centre.x, centre.y, radius, 0, 2 * std::numbers::pi);
  cairo_fill(cr_.get());
}

void Canvas::fill_cells(const Rect& area, std::size_t columns, std::size_t rows,
                        const std::function<Rgb(std::size_t, std::size_t)>& colour) {
  const auto image = cell_image(columns, rows, colour);
  cairo_t* cr = cr_.get();
  cairo_save(cr);
  cairo_rectangle(cr, area.x, area.y, area.width, area.height);
  cairo_clip(cr);
  cairo_translate(cr, area.x, area.y);
  cairo_scale(cr, area.width / static_cast<double>(columns), area.height / static_cast<double>(rows));
  cairo_set_source_surface(cr, image.get(), 0, 0);
  cairo_pattern_set_filter(cairo_get_source(cr), CAIRO_FILTER_NEAREST);
  cairo_pattern_set_extend(cairo_get_source(cr), CAIRO_EXTEND_PAD);
  cairo_paint(cr);
  cairo_restore(cr);
}

void Canvas::fill_vertical_gradient(const Rect& area, std::span<const Rgb> stops) {
  if (stops.size() < 2) throw std::invalid_argument("a gradient needs at least two colours");
  const std::unique_ptr<cairo_pattern_t, CairoDeleter> gradient(
      cairo_pattern_create_linear(0, area.y + area.height, 0, area.y));
  for (std::size_t i = 0; i < stops.size(); ++i)
    cairo_pattern_add_color_stop_rgb(gradient.get(), static_cast<double>(i) / static_cast<double>(stops.size() - 1),
                                     stops[i].r / 255.0, stops[i].g / 255.0, stops[i].b / 255.0);
  cairo_set_source(cr_.get(), gradient.get());
  cairo_rectangle(cr_.get(), area.x, area.y, area.width, area.height);
  cairo_fill(cr_.get());
}

void Canvas::text(std::string_view text, Point anchor, Align align, double size, Rgb colour) {
  const std::string drawable = drawable_text(text);
  set_font(size);
  cairo_text_extents_t extents, capital;
  cairo_text_extents(cr_.get(), drawable.c_str(), &extents);
  cairo_text_extents(cr_.get(), "H", &capital);
  const double shift = align == Align::left ? 0 : align == Align::centre ? extents.x_advance / 2 : extents.x_advance;
  // y_bearing is minus the capital height: the baseline lies half of it below the middle.
  cairo_move_to(cr_.get(), anchor.x - shift, anchor.y - capital.y_bearing / 2);
  set_colour(colour);
  cairo_show_text(cr_.get(), drawable.c_str());
}

double Canvas::text_width(std::string_view text, double size) {
  const std::string drawable = drawable_text(text);
  set_font(size);
  cairo_text_extents_t extents;
  cairo_text_extents(cr_.get(), drawable.c_str(), &extents);
  return extents.x_advance;
}

std::string Canvas::encode_png() const {
  check_status(cairo_status(cr_.get()), "drawing failed");
  cairo_surface_flush(surface_.get());
  std::string bytes;
  check_status(cairo_surface_write_to_png_stream(surface_.get(), append_bytes, &bytes), "PNG encoding failed");
  return bytes;
}

}  // namespace bmm::cli
