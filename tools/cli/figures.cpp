// Heat map and line plot on a cairo canvas (see figures.hpp). Coordinates are pixels: a 1-pixel rule
// along pixel column c is stroked through c + 0.5, so that it covers that column exactly.
#include "figures.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string_view>

namespace bmm::cli {
namespace {

// Viridis at t = 0, 0.1, ..., 1 (R's viridis(11), from matplotlib's table).
constexpr std::array<Rgb, 11> kViridis = {{{0x44, 0x01, 0x54}, {0x48, 0x25, 0x76}, {0x41, 0x44, 0x87},
                                           {0x35, 0x60, 0x8D}, {0x2A, 0x78, 0x8E}, {0x21, 0x90, 0x8C},
                                           {0x22, 0xA8, 0x84}, {0x43, 0xBF, 0x71}, {0x7A, 0xD1, 0x51},
                                           {0xBB, 0xDF, 0x27}, {0xFD, 0xE7, 0x25}}};

constexpr Rgb kBlack{0, 0, 0};
constexpr Rgb kGrey{200, 200, 200};

// Tableau's categorical colours, distinguishable and colour-blind tolerant.
constexpr std::array<Rgb, 8> kPalette = {{{31, 119, 180}, {255, 127, 14}, {44, 160, 44}, {214, 39, 40},
                                          {148, 103, 189}, {140, 86, 75}, {227, 119, 194}, {127, 127, 127}}};

// Text: the em size of labels and of the title; every text line has a row of kRow pixels, and a text
// at row top y has the middle of its capitals at y + kRowMiddle.
constexpr double kLabelSize = 14, kTitleSize = 16;
constexpr int kRow = 16;
constexpr double kRowMiddle = 7;

// The heat map's frame: margins for ticks, title and colour bar around a map of at least 16 x 16.
constexpr int kHeatLeft = 60, kHeatTop = 2 * kRow + 4, kHeatBottom = 2 * kRow + 4, kHeatRight = 140, kHeatMinMap = 16;
// The colour bar: its gap to the map and its width.
constexpr int kBarGap = 32, kBarWidth = 16;
// The line plot's frame: margins for ticks, labels and title around a plot area of at least 32 x 32.
constexpr int kPlotLeft = 100, kPlotTop = 3 * kRow + 4, kPlotBottom = 3 * kRow + 8, kPlotRight = 24, kPlotMinArea = 32;
// A legend row: a swatch and a label.
constexpr int kLegendRow = kRow + 4;

int round_to_int(double v) { return static_cast<int>(std::lround(v)); }

// Viridis at t in [0, 1] (clamped): linear interpolation between its 11 tabulated values.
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

// "Nice" tick values (steps 1, 2 or 5 times a power of ten) covering [lo, hi], about `target` of them.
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

// A tick label: %g with up to 4 significant digits ("0", "0.25", "1e+03").
std::string tick_label(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.4g", v);
  return buffer;
}

// A 1-pixel rule over the pixels (x, y0)..(x, y1), or (x0, y)..(x1, y), ends included.
void vertical_rule(Canvas& canvas, int x, int y0, int y1, Rgb colour) {
  canvas.line({x + 0.5, static_cast<double>(y0)}, {x + 0.5, y1 + 1.0}, 1, colour);
}
void horizontal_rule(Canvas& canvas, int x0, int x1, int y, Rgb colour) {
  canvas.line({static_cast<double>(x0), y + 0.5}, {x1 + 1.0, y + 0.5}, 1, colour);
}
// The 1-pixel frame just outside `r` (an integer rectangle).
void frame(Canvas& canvas, const Rect& r) {
  canvas.stroke_rect({r.x - 0.5, r.y - 0.5, r.width + 1, r.height + 1}, 1, kBlack);
}

void label(Canvas& canvas, std::string_view text, double x, double middle, Align align) {
  canvas.text(text, {x, middle}, align, kLabelSize, kBlack);
}

void check_frame(int width, int height, int min_width, int min_height, std::string_view what) {
  if (width < min_width || height < min_height)
    throw std::invalid_argument("--width/--height: image " + std::to_string(width) + " x " + std::to_string(height) +
                                " is too small for the " + std::string(what) + " (expected at least " +
                                std::to_string(min_width) + " x " + std::to_string(min_height) + ")");
}

// --- Heat map ---------------------------------------------------------------------------------------

// Longitude ticks every 90 deg under the map, latitude ticks every 30 deg (at z = sin(latitude)) left.
void draw_map_ticks(Canvas& canvas, const Rect& map) {
  const int left = static_cast<int>(map.x), top = static_cast<int>(map.y);
  const int mw = static_cast<int>(map.width), mh = static_cast<int>(map.height);
  for (int lon = -180; lon <= 180; lon += 90) {
    const int x = left + round_to_int((lon + 180) / 360.0 * mw);
    vertical_rule(canvas, x, top + mh, top + mh + 4, kBlack);
    const std::string text = std::to_string(lon);
    const double w = canvas.text_width(text, kLabelSize);
    const double start = std::clamp(x + 0.5 - w / 2, 0.0, std::max(0.0, canvas.width() - w));
    label(canvas, text, start, top + mh + 7 + kRowMiddle, Align::left);
  }
  for (int lat = -60; lat <= 60; lat += 30) {
    const int y = top + round_to_int((1 - std::sin(lat * std::numbers::pi / 180)) / 2 * mh);
    horizontal_rule(canvas, left - 5, left - 1, y, kBlack);
    label(canvas, std::to_string(lat), left - 7, y + 0.5, Align::right);
  }
}

// Right of the map: the map's range 0..peak as a viridis bar, ticks labelled in 1/sr.
void draw_colour_bar(Canvas& canvas, const Rect& map, double peak) {
  const Rect bar{map.x + map.width + kBarGap, map.y, kBarWidth, map.height};
  canvas.fill_vertical_gradient(bar, kViridis);
  frame(canvas, bar);
  const int right = static_cast<int>(bar.x + bar.width), bottom = static_cast<int>(bar.y + bar.height);
  if (peak > 0)
    for (double v : nice_ticks(0, peak, 5)) {
      const int y = bottom - round_to_int(v / peak * bar.height);
      horizontal_rule(canvas, right, right + 4, y, kBlack);
      label(canvas, tick_label(v), right + 7, std::clamp(y + 0.5, kRowMiddle, canvas.height() - kRowMiddle - 2), Align::left);
    }
  label(canvas, "1/sr", bar.x - 4, bar.y - kRow - 2 + kRowMiddle, Align::left);
}

// --- Line plot --------------------------------------------------------------------------------------

// The plot's value ranges and their mapping onto the plot area.
struct PlotAxes {
  Rect area;
  double x_lo = 0, x_hi = 1, y_lo = 0, y_top = 1;
  bool log_y = false;
  std::vector<double> y_ticks;

  double tx(double x) const { return (x - x_lo) / (x_hi - x_lo); }
  double ty(double y) const {
    const double t = log_y ? (y > 0 ? (std::log10(y) - std::log10(y_lo)) / (std::log10(y_top) - std::log10(y_lo)) : 0)
                           : y / y_top;
    return std::clamp(t, 0.0, 1.0);
  }
  // The pixel column of x and the pixel row of y (for ticks and grid lines).
  int column(double x) const { return static_cast<int>(area.x) + round_to_int(tx(x) * area.width); }
  int row(double y) const { return static_cast<int>(area.y + area.height) - round_to_int(ty(y) * area.height); }
  // Where a data point is drawn: the centre of the pixel at (column, row), unrounded.
  Point at(double x, double y) const {
    return {area.x + 0.5 + tx(x) * area.width, area.y + area.height + 0.5 - ty(y) * area.height};
  }
};

// x from the smallest to the largest x; y linear from 0 to a nice value, or log10 over whole decades.
PlotAxes plot_axes(const std::vector<Series>& series, const Rect& area, bool log_y) {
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
  PlotAxes a{.area = area, .x_lo = x_lo, .x_hi = x_hi, .y_lo = 0, .y_top = y_hi > 0 ? y_hi : 1, .log_y = log_y, .y_ticks = {}};
  if (log_y) {
    if (!(y_min_positive < INFINITY)) y_min_positive = a.y_top = 1;
    // Whole decades, kept finite and normal (errors near 1e308 or subnormal ones would give inf or 0).
    a.y_lo = std::clamp(std::pow(10.0, std::floor(std::log10(y_min_positive))), 1e-300, 1e300);
    a.y_top = std::clamp(std::pow(10.0, std::ceil(std::log10(a.y_top))), 1e-300, 1e300);
    if (a.y_top <= a.y_lo) a.y_top = a.y_lo * 10;
    for (double v = a.y_lo; v <= a.y_top * 1.0001 && a.y_ticks.size() < 700; v *= 10) a.y_ticks.push_back(v);
  } else {
    a.y_ticks = nice_ticks(0, a.y_top, 6);
    a.y_top = std::max(a.y_top, a.y_ticks.back());
  }
  return a;
}

// Grid lines and ticks, the two axes and their labels.
void draw_plot_axes(Canvas& canvas, const PlotAxes& a, const LinePlotOptions& o) {
  const int left = static_cast<int>(a.area.x), top = static_cast<int>(a.area.y);
  const int pw = static_cast<int>(a.area.width), bottom = top + static_cast<int>(a.area.height);
  for (double v : a.y_ticks) {
    const int y = a.row(v);
    horizontal_rule(canvas, left, left + pw, y, kGrey);
    horizontal_rule(canvas, left - 5, left, y, kBlack);
    label(canvas, tick_label(v), left - 8, y + 0.5, Align::right);
  }
  for (double v : nice_ticks(a.x_lo, a.x_hi, 10)) {
    const int x = a.column(v);
    vertical_rule(canvas, x, bottom, bottom + 4, kBlack);
    label(canvas, tick_label(v), x + 0.5, bottom + 8 + kRowMiddle, Align::centre);
  }
  vertical_rule(canvas, left, top, bottom, kBlack);
  horizontal_rule(canvas, left, left + pw, bottom, kBlack);
  label(canvas, o.x_label, left + pw / 2.0, bottom + 8 + kRow + 4 + kRowMiddle, Align::centre);
  // The y label runs along the top of the axis, horizontal: a long label has the image's width there.
  label(canvas, o.y_label, 4, top - kRow - 10 + kRowMiddle, Align::left);
}

void draw_curves(Canvas& canvas, const std::vector<Series>& series, const PlotAxes& a) {
  for (std::size_t k = 0; k < series.size(); ++k) {
    const Series& s = series[k];
    const Rgb c = kPalette[k % kPalette.size()];
    std::vector<Point> points(s.x.size());
    for (std::size_t i = 0; i < s.x.size(); ++i) points[i] = a.at(s.x[i], s.y[i]);
    canvas.polyline(points, 2, c);
    for (const Point& p : points) canvas.fill_circle(p, 2.5, c);
  }
}

int legend_height(const std::vector<Series>& series) { return static_cast<int>(series.size()) * kLegendRow + 8; }

// A box of one row per series (a coloured swatch and the label), its top-left corner at (x, y).
void draw_legend(Canvas& canvas, const std::vector<Series>& series, int x, int y, int width) {
  const int height = legend_height(series);
  canvas.fill_rect({static_cast<double>(x), static_cast<double>(y), width + 1.0, height + 1.0}, {255, 255, 255});
  canvas.stroke_rect({x + 0.5, y + 0.5, static_cast<double>(width), static_cast<double>(height)}, 1, kBlack);
  for (std::size_t k = 0; k < series.size(); ++k) {
    const int row = y + 6 + static_cast<int>(k) * kLegendRow;
    canvas.line({x + 6.0, row + 7.5}, {x + 27.0, row + 7.5}, 3, kPalette[k % kPalette.size()]);
    label(canvas, series[k].label, x + 32, row + kRowMiddle, Align::left);
  }
}

int legend_width(Canvas& canvas, const std::vector<Series>& series) {
  double widest = 0;
  for (const auto& s : series) widest = std::max(widest, canvas.text_width(s.label, kLabelSize));
  return static_cast<int>(std::ceil(widest)) + 40;
}

}  // namespace

void check_heat_map_size(const HeatMapOptions& o) {
  check_frame(o.width, o.height, kHeatLeft + kHeatRight + kHeatMinMap, kHeatTop + kHeatBottom + kHeatMinMap,
              "heat map");
}

void check_line_plot_size(const LinePlotOptions& o) {
  check_frame(o.width, o.height, kPlotLeft + kPlotRight + kPlotMinArea, kPlotTop + kPlotBottom + kPlotMinArea, "plot");
}

Canvas draw_heat_map(const EgiHistogram& h, const HeatMapOptions& o) {
  check_heat_map_size(o);
  Canvas canvas(o.width, o.height);
  const Rect map{kHeatLeft, kHeatTop, static_cast<double>(o.width - kHeatLeft - kHeatRight),
                 static_cast<double>(o.height - kHeatTop - kHeatBottom)};
  const double peak = *std::max_element(h.density.begin(), h.density.end());
  canvas.fill_cells(map, h.grid.longitude_bins, h.grid.latitude_bins,
                    [&](std::size_t row, std::size_t column) { return viridis(peak > 0 ? h.at(row, column) / peak : 0); });
  frame(canvas, map);
  draw_map_ticks(canvas, map);
  canvas.text(o.title, {map.x, 6 + kRowMiddle}, Align::left, kTitleSize, kBlack);
  draw_colour_bar(canvas, map, peak);
  return canvas;
}

Canvas draw_line_plot(const std::vector<Series>& series, const LinePlotOptions& o) {
  check_line_plot_size(o);
  const Rect area{kPlotLeft, kPlotTop, static_cast<double>(o.width - kPlotLeft - kPlotRight),
                  static_cast<double>(o.height - kPlotTop - kPlotBottom)};
  const PlotAxes axes = plot_axes(series, area, o.log_y);
  const bool below = o.legend && o.legend_below;
  Canvas canvas(o.width, o.height + (below ? legend_height(series) + 8 : 0));
  draw_plot_axes(canvas, axes, o);
  const double title_width = canvas.text_width(o.title, kTitleSize);
  canvas.text(o.title, {std::max(4.0, area.x + (area.width - title_width) / 2), 4 + kRowMiddle}, Align::left, kTitleSize,
              kBlack);
  draw_curves(canvas, series, axes);
  if (!o.legend) return canvas;
  // Top right inside the plot, or below: under the x label, left-aligned with the plot.
  const int width = legend_width(canvas, series);
  const int x = below ? kPlotLeft : static_cast<int>(area.x + area.width) - width - 8;
  draw_legend(canvas, series, x, below ? o.height + 2 : kPlotTop + 8, width);
  return canvas;
}

}  // namespace bmm::cli
