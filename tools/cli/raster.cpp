// Colour map, bitmap font, heat map and line plot (see raster.hpp).
#include "raster.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <stdexcept>

namespace bmm::cli {
namespace {

// Viridis at t = 0, 0.1, ..., 1 (R's viridis(11), from matplotlib's table).
constexpr std::array<Rgb, 11> kViridis = {{{0x44, 0x01, 0x54}, {0x48, 0x25, 0x76}, {0x41, 0x44, 0x87},
                                           {0x35, 0x60, 0x8D}, {0x2A, 0x78, 0x8E}, {0x21, 0x90, 0x8C},
                                           {0x22, 0xA8, 0x84}, {0x43, 0xBF, 0x71}, {0x7A, 0xD1, 0x51},
                                           {0xBB, 0xDF, 0x27}, {0xFD, 0xE7, 0x25}}};

// The classic 5 x 7 font, ASCII 0x20..0x7e: five column bytes per glyph, bit 0 the top row.
constexpr std::uint8_t kFont[95][5] = {
    {0x00, 0x00, 0x00, 0x00, 0x00}, {0x00, 0x00, 0x5F, 0x00, 0x00}, {0x00, 0x07, 0x00, 0x07, 0x00},
    {0x14, 0x7F, 0x14, 0x7F, 0x14}, {0x24, 0x2A, 0x7F, 0x2A, 0x12}, {0x23, 0x13, 0x08, 0x64, 0x62},
    {0x36, 0x49, 0x55, 0x22, 0x50}, {0x00, 0x05, 0x03, 0x00, 0x00}, {0x00, 0x1C, 0x22, 0x41, 0x00},
    {0x00, 0x41, 0x22, 0x1C, 0x00}, {0x08, 0x2A, 0x1C, 0x2A, 0x08}, {0x08, 0x08, 0x3E, 0x08, 0x08},
    {0x00, 0x50, 0x30, 0x00, 0x00}, {0x08, 0x08, 0x08, 0x08, 0x08}, {0x00, 0x60, 0x60, 0x00, 0x00},
    {0x20, 0x10, 0x08, 0x04, 0x02}, {0x3E, 0x51, 0x49, 0x45, 0x3E}, {0x00, 0x42, 0x7F, 0x40, 0x00},
    {0x42, 0x61, 0x51, 0x49, 0x46}, {0x21, 0x41, 0x45, 0x4B, 0x31}, {0x18, 0x14, 0x12, 0x7F, 0x10},
    {0x27, 0x45, 0x45, 0x45, 0x39}, {0x3C, 0x4A, 0x49, 0x49, 0x30}, {0x01, 0x71, 0x09, 0x05, 0x03},
    {0x36, 0x49, 0x49, 0x49, 0x36}, {0x06, 0x49, 0x49, 0x29, 0x1E}, {0x00, 0x36, 0x36, 0x00, 0x00},
    {0x00, 0x56, 0x36, 0x00, 0x00}, {0x08, 0x14, 0x22, 0x41, 0x00}, {0x14, 0x14, 0x14, 0x14, 0x14},
    {0x00, 0x41, 0x22, 0x14, 0x08}, {0x02, 0x01, 0x51, 0x09, 0x06}, {0x32, 0x49, 0x79, 0x41, 0x3E},
    {0x7E, 0x11, 0x11, 0x11, 0x7E}, {0x7F, 0x49, 0x49, 0x49, 0x36}, {0x3E, 0x41, 0x41, 0x41, 0x22},
    {0x7F, 0x41, 0x41, 0x22, 0x1C}, {0x7F, 0x49, 0x49, 0x49, 0x41}, {0x7F, 0x09, 0x09, 0x09, 0x01},
    {0x3E, 0x41, 0x49, 0x49, 0x7A}, {0x7F, 0x08, 0x08, 0x08, 0x7F}, {0x00, 0x41, 0x7F, 0x41, 0x00},
    {0x20, 0x40, 0x41, 0x3F, 0x01}, {0x7F, 0x08, 0x14, 0x22, 0x41}, {0x7F, 0x40, 0x40, 0x40, 0x40},
    {0x7F, 0x02, 0x0C, 0x02, 0x7F}, {0x7F, 0x04, 0x08, 0x10, 0x7F}, {0x3E, 0x41, 0x41, 0x41, 0x3E},
    {0x7F, 0x09, 0x09, 0x09, 0x06}, {0x3E, 0x41, 0x51, 0x21, 0x5E}, {0x7F, 0x09, 0x19, 0x29, 0x46},
    {0x46, 0x49, 0x49, 0x49, 0x31}, {0x01, 0x01, 0x7F, 0x01, 0x01}, {0x3F, 0x40, 0x40, 0x40, 0x3F},
    {0x1F, 0x20, 0x40, 0x20, 0x1F}, {0x3F, 0x40, 0x38, 0x40, 0x3F}, {0x63, 0x14, 0x08, 0x14, 0x63},
    {0x07, 0x08, 0x70, 0x08, 0x07}, {0x61, 0x51, 0x49, 0x45, 0x43}, {0x00, 0x7F, 0x41, 0x41, 0x00},
    {0x02, 0x04, 0x08, 0x10, 0x20}, {0x00, 0x41, 0x41, 0x7F, 0x00}, {0x04, 0x02, 0x01, 0x02, 0x04},
    {0x40, 0x40, 0x40, 0x40, 0x40}, {0x00, 0x01, 0x02, 0x04, 0x00}, {0x20, 0x54, 0x54, 0x54, 0x78},
    {0x7F, 0x48, 0x44, 0x44, 0x38}, {0x38, 0x44, 0x44, 0x44, 0x20}, {0x38, 0x44, 0x44, 0x48, 0x7F},
    {0x38, 0x54, 0x54, 0x54, 0x18}, {0x08, 0x7E, 0x09, 0x01, 0x02}, {0x0C, 0x52, 0x52, 0x52, 0x3E},
    {0x7F, 0x08, 0x04, 0x04, 0x78}, {0x00, 0x44, 0x7D, 0x40, 0x00}, {0x20, 0x40, 0x44, 0x3D, 0x00},
    {0x7F, 0x10, 0x28, 0x44, 0x00}, {0x00, 0x41, 0x7F, 0x40, 0x00}, {0x7C, 0x04, 0x18, 0x04, 0x78},
    {0x7C, 0x08, 0x04, 0x04, 0x78}, {0x38, 0x44, 0x44, 0x44, 0x38}, {0x7C, 0x14, 0x14, 0x14, 0x08},
    {0x08, 0x14, 0x14, 0x18, 0x7C}, {0x7C, 0x08, 0x04, 0x04, 0x08}, {0x48, 0x54, 0x54, 0x54, 0x20},
    {0x04, 0x3F, 0x44, 0x40, 0x20}, {0x3C, 0x40, 0x40, 0x20, 0x7C}, {0x1C, 0x20, 0x40, 0x20, 0x1C},
    {0x3C, 0x40, 0x30, 0x40, 0x3C}, {0x44, 0x28, 0x10, 0x28, 0x44}, {0x0C, 0x50, 0x50, 0x50, 0x3C},
    {0x44, 0x64, 0x54, 0x4C, 0x44}, {0x00, 0x08, 0x36, 0x41, 0x00}, {0x00, 0x00, 0x7F, 0x00, 0x00},
    {0x00, 0x41, 0x36, 0x08, 0x00}, {0x08, 0x04, 0x08, 0x10, 0x08}};

constexpr Rgb kWhite{255, 255, 255};
constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kGrey{200, 200, 200};
constexpr int kText = 2;  // font scale of all labels: 12 x 16 pixel cells

// Tableau's categorical colours, distinguishable and colour-blind tolerant.
constexpr std::array<Rgb, 8> kPalette = {{{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40},
                                          {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127}}};

int round_to_int(double v) { return static_cast<int>(std::lround(v)); }

}  // namespace

Rgb viridis(double t) {
  if (!(t > 0)) return kViridis.front();  // also NaN
  if (t >= 1) return kViridis.back();
  const double s = t * 10;
  const auto i = static_cast<std::size_t>(s);
  const double f = s - static_cast<double>(i);
  const Rgb a = kViridis[i], b = kViridis[i + 1];
  const auto mix = [f](std::uint8_t u, std::uint8_t v) {
    return static_cast<std::uint8_t>(std::lround(u + f * (static_cast<double>(v) - u)));
  };
  return {mix(a.r, b.r), mix(a.g, b.g), mix(a.b, b.b)};
}

void draw_text(Image& image, int x, int y, std::string_view text, Rgb colour, int scale) {
  for (std::size_t k = 0; k < text.size(); ++k) {
    const auto ch = static_cast<unsigned char>(text[k]);
    const std::uint8_t* glyph = kFont[(ch >= 0x20 && ch <= 0x7e ? ch : '?') - 0x20];
    const int x0 = x + static_cast<int>(k) * 6 * scale;
    for (int col = 0; col < 5; ++col)
      for (int row = 0; row < 7; ++row)
        if (glyph[col] >> row & 1) fill_rect(image, x0 + col * scale, y + row * scale, x0 + (col + 1) * scale - 1, y + (row + 1) * scale - 1, colour);
  }
}

int text_width(std::string_view text, int scale) {
  return text.empty() ? 0 : static_cast<int>(text.size()) * 6 * scale - scale;
}

void fill_rect(Image& image, int x0, int y0, int x1, int y1, Rgb colour) {
  for (int y = std::max(0, std::min(y0, y1)); y <= std::min(image.height - 1, std::max(y0, y1)); ++y)
    for (int x = std::max(0, std::min(x0, x1)); x <= std::min(image.width - 1, std::max(x0, x1)); ++x)
      image.set(x, y, colour);
}

void draw_line(Image& image, int x0, int y0, int x1, int y1, Rgb colour, int thickness) {
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0);
  const int sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  const int lo = -(thickness - 1) / 2, hi = thickness / 2;
  int err = dx + dy;
  for (;;) {
    fill_rect(image, x0 + lo, y0 + lo, x0 + hi, y0 + hi, colour);
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) { err += dy; x0 += sx; }
    if (e2 <= dx) { err += dx; y0 += sy; }
  }
}

std::vector<double> nice_ticks(double lo, double hi, int target) {
  if (!(hi > lo)) return {lo};
  const double raw = (hi - lo) / std::max(1, target);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * magnitude >= raw) { step = m * magnitude; break; }
  std::vector<double> ticks;
  // Bounded: where step is below the resolution of lo (a range of 16 at 1e17), v += step stops moving.
  const double first = std::ceil(lo / step - 1e-9) * step;
  for (int k = 0; k < 1000; ++k) {
    const double v = first + k * step;
    if (!(v <= hi + step * 1e-9)) break;
    if (!ticks.empty() && !(v > ticks.back())) break;
    ticks.push_back(std::abs(v) < step * 1e-9 ? 0.0 : v);
  }
  if (ticks.empty()) ticks.push_back(lo);
  return ticks;
}

std::string tick_label(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

namespace {
// The heat map's frame: margins for ticks, title and colour bar around a map of at least 16 x 16.
constexpr int kHeatCell = 8 * kText;
constexpr int kHeatLeft = 5 * 6 * kText, kHeatTop = 2 * kHeatCell + 4, kHeatBottom = 2 * kHeatCell + 4,
              kHeatRight = 56 + 7 * 6 * kText, kHeatMinMap = 16;
// The line plot's frame: margins for ticks, labels and title around a plot area of at least 32 x 32.
constexpr int kPlotCell = 8 * kText;
constexpr int kPlotLeft = 7 * 6 * kText + kPlotCell, kPlotTop = 3 * kPlotCell + 4, kPlotBottom = 3 * kPlotCell + 8,
              kPlotRight = 24, kPlotMinArea = 32;

void check_frame(int width, int height, int min_width, int min_height, std::string_view what) {
  if (width < min_width || height < min_height)
    throw std::invalid_argument("--width/--height: image " + std::to_string(width) + " x " + std::to_string(height) +
                                " is too small for the " + std::string(what) + " (expected at least " +
                                std::to_string(min_width) + " x " + std::to_string(min_height) + ")");
}
}  // namespace

void check_heat_map_size(const HeatMapOptions& o) {
  check_frame(o.width, o.height, kHeatLeft + kHeatRight + kHeatMinMap, kHeatTop + kHeatBottom + kHeatMinMap,
              "heat map");
}

void check_line_plot_size(const LinePlotOptions& o) {
  check_frame(o.width, o.height, kPlotLeft + kPlotRight + kPlotMinArea, kPlotTop + kPlotBottom + kPlotMinArea, "plot");
}

Image draw_heat_map(const EgiHistogram& h, const HeatMapOptions& o) {
  check_heat_map_size(o);
  Image image(o.width, o.height, kWhite);
  const int cell = kHeatCell;
  const int left = kHeatLeft, top = kHeatTop;
  const int mw = o.width - left - kHeatRight, mh = o.height - top - kHeatBottom;
  const double peak = *std::max_element(h.density.begin(), h.density.end());
  const std::size_t cols = h.grid.longitude_bins, rows = h.grid.latitude_bins;
  for (int y = 0; y < mh; ++y) {
    const std::size_t row = std::min(rows - 1, static_cast<std::size_t>((y + 0.5) * static_cast<double>(rows) / mh));
    for (int x = 0; x < mw; ++x) {
      const std::size_t col = std::min(cols - 1, static_cast<std::size_t>((x + 0.5) * static_cast<double>(cols) / mw));
      image.set(left + x, top + y, viridis(peak > 0 ? h.at(row, col) / peak : 0));
    }
  }
  // Frame and ticks: longitude every 90 deg, latitude every 30 deg (at z = sin(latitude)).
  draw_line(image, left - 1, top - 1, left + mw, top - 1, kBlack);
  draw_line(image, left - 1, top + mh, left + mw, top + mh, kBlack);
  draw_line(image, left - 1, top - 1, left - 1, top + mh, kBlack);
  draw_line(image, left + mw, top - 1, left + mw, top + mh, kBlack);
  for (int lon = -180; lon <= 180; lon += 90) {
    const int x = left + round_to_int((lon + 180) / 360.0 * mw);
    draw_line(image, x, top + mh, x, top + mh + 4, kBlack);
    const std::string label = std::to_string(lon);
    draw_text(image, std::clamp(x - text_width(label, kText) / 2, 0, o.width - text_width(label, kText)), top + mh + 7, label, kBlack, kText);
  }
  for (int lat = -60; lat <= 60; lat += 30) {
    const int y = top + round_to_int((1 - std::sin(lat * std::numbers::pi / 180)) / 2 * mh);
    draw_line(image, left - 5, y, left - 1, y, kBlack);
    const std::string label = std::to_string(lat);
    draw_text(image, left - 7 - text_width(label, kText), y - 7, label, kBlack, kText);
  }
  draw_text(image, left, 6, o.title, kBlack, kText);
  // Colour bar: the map's range 0..peak, labelled in 1/sr.
  const int bx = left + mw + 32, bw = 16;
  for (int y = 0; y < mh; ++y) {
    const Rgb c = viridis(1 - (y + 0.5) / mh);
    fill_rect(image, bx, top + y, bx + bw - 1, top + y, c);
  }
  draw_line(image, bx - 1, top - 1, bx + bw, top - 1, kBlack);
  draw_line(image, bx - 1, top + mh, bx + bw, top + mh, kBlack);
  draw_line(image, bx - 1, top - 1, bx - 1, top + mh, kBlack);
  draw_line(image, bx + bw, top - 1, bx + bw, top + mh, kBlack);
  if (peak > 0)
    for (double v : nice_ticks(0, peak, 5)) {
      const int y = top + mh - round_to_int(v / peak * mh);
      draw_line(image, bx + bw, y, bx + bw + 4, y, kBlack);
      draw_text(image, bx + bw + 7, std::clamp(y - 7, 0, o.height - 16), tick_label(v), kBlack, kText);
    }
  draw_text(image, bx - 4, top - cell - 2, "1/sr", kBlack, kText);
  return image;
}

Image draw_line_plot(const std::vector<Series>& series, const LinePlotOptions& o) {
  double x_lo = INFINITY, x_hi = -INFINITY, y_hi = -INFINITY, y_min_positive = INFINITY;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      x_lo = std::min(x_lo, s.x[i]);
      x_hi = std::max(x_hi, s.x[i]);
      y_hi = std::max(y_hi, s.y[i]);
      if (s.y[i] > 0) y_min_positive = std::min(y_min_positive, s.y[i]);
    }
  if (!(x_hi >= x_lo)) throw std::invalid_argument("plot: no points to draw");
  if (x_hi == x_lo) { x_lo -= 1; x_hi += 1; }
  check_line_plot_size(o);
  const int cell = kPlotCell;
  const int legend_rows_h = static_cast<int>(series.size()) * (cell + 4) + 8;
  const bool below = o.legend && o.legend_below;
  Image image(o.width, o.height + (below ? legend_rows_h + 8 : 0), kWhite);
  const int left = kPlotLeft, top = kPlotTop, bottom = kPlotBottom, right = kPlotRight;
  const int pw = o.width - left - right, ph = o.height - top - bottom;
  // y axis: linear 0..nice max, or log10 over whole decades.
  double y_lo = 0, y_top = y_hi > 0 ? y_hi : 1;
  std::vector<double> y_ticks;
  if (o.log_y) {
    if (!(y_min_positive < INFINITY)) y_min_positive = y_top = 1;
    // Whole decades, kept finite and normal (errors near 1e308 or subnormal ones would give inf or 0).
    y_lo = std::clamp(std::pow(10.0, std::floor(std::log10(y_min_positive))), 1e-300, 1e300);
    y_top = std::clamp(std::pow(10.0, std::ceil(std::log10(y_top))), 1e-300, 1e300);
    if (y_top <= y_lo) y_top = y_lo * 10;
    for (double v = y_lo; v <= y_top * 1.0001 && y_ticks.size() < 700; v *= 10) y_ticks.push_back(v);
  } else {
    y_ticks = nice_ticks(0, y_top, 6);
    y_top = std::max(y_top, y_ticks.back());
  }
  const auto px = [&](double x) { return left + round_to_int((x - x_lo) / (x_hi - x_lo) * pw); };
  const auto py = [&](double y) {
    double t = o.log_y ? (y > 0 ? (std::log10(y) - std::log10(y_lo)) / (std::log10(y_top) - std::log10(y_lo)) : 0)
                       : y / y_top;
    t = std::clamp(t, 0.0, 1.0);
    return top + ph - round_to_int(t * ph);
  };
  for (double v : y_ticks) {
    const int y = py(v);
    draw_line(image, left, y, left + pw, y, kGrey);
    draw_line(image, left - 5, y, left, y, kBlack);
    const std::string label = tick_label(v);
    draw_text(image, left - 8 - text_width(label, kText), y - 7, label, kBlack, kText);
  }
  for (double v : nice_ticks(x_lo, x_hi, 10)) {
    const int x = px(v);
    draw_line(image, x, top + ph, x, top + ph + 4, kBlack);
    const std::string label = tick_label(v);
    draw_text(image, x - text_width(label, kText) / 2, top + ph + 8, label, kBlack, kText);
  }
  draw_line(image, left, top, left, top + ph, kBlack);
  draw_line(image, left, top + ph, left + pw, top + ph, kBlack);
  draw_text(image, left + (pw - text_width(o.x_label, kText)) / 2, top + ph + 8 + cell + 4, o.x_label, kBlack, kText);
  // The y label runs along the top of the axis (the font has no rotated glyphs).
  draw_text(image, 4, top - cell - 10, o.y_label, kBlack, kText);
  draw_text(image, std::max(4, left + (pw - text_width(o.title, kText)) / 2), 4, o.title, kBlack, kText);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const Rgb c = kPalette[k % kPalette.size()];
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i) draw_line(image, px(s.x[i]), py(s.y[i]), px(s.x[i + 1]), py(s.y[i + 1]), c, 2);
    for (std::size_t i = 0; i < s.x.size(); ++i) fill_rect(image, px(s.x[i]) - 2, py(s.y[i]) - 2, px(s.x[i]) + 2, py(s.y[i]) + 2, c);
  }
  // Legend, top right (or below): a coloured swatch and the label per series.
  if (!o.legend) return image;
  int legend_w = 0;
  for (const auto& s : series) legend_w = std::max(legend_w, text_width(s.label, kText));
  legend_w += 40;
  // Below: under the x label (which ends 4 px above o.height), left-aligned with the plot.
  const int lx = below ? left : left + pw - legend_w - 8, ly = below ? o.height + 2 : top + 8;
  const int lh = legend_rows_h;
  fill_rect(image, lx, ly, lx + legend_w, ly + lh, kWhite);
  draw_line(image, lx, ly, lx + legend_w, ly, kBlack);
  draw_line(image, lx, ly + lh, lx + legend_w, ly + lh, kBlack);
  draw_line(image, lx, ly, lx, ly + lh, kBlack);
  draw_line(image, lx + legend_w, ly, lx + legend_w, ly + lh, kBlack);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int y = ly + 6 + static_cast<int>(k) * (cell + 4);
    const Rgb c = kPalette[k % kPalette.size()];
    draw_line(image, lx + 6, y + 7, lx + 26, y + 7, c, 3);
    draw_text(image, lx + 32, y, series[k].label, kBlack, kText);
  }
  return image;
}

}  // namespace bmm::cli
