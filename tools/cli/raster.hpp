#pragma once
// Drawing for the picture commands: a perceptual colour map, a tiny built-in bitmap font (no font
// dependency), a heat map of an EGI histogram with a colour bar, and line plots with axes, ticks and
// a legend. Everything draws into a png.hpp Image.
#include "png.hpp"

#include "bmm/experiments/egi.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace bmm::cli {

/// Viridis (matplotlib's perceptually uniform map) at t in [0, 1] (clamped): linear interpolation
/// between its 11 tabulated values at t = 0, 0.1, ..., 1.
Rgb viridis(double t);

/// Text in the 5 x 7 font (printable ASCII; others draw as '?'), each glyph in a 6 x 8 cell times
/// `scale`, top-left corner at (x, y).
void draw_text(Image& image, int x, int y, std::string_view text, Rgb colour, int scale = 1);
/// Width in pixels of `text` at `scale` (6 * scale per character, minus the last gap).
int text_width(std::string_view text, int scale = 1);

/// A straight line of the given thickness (a square brush along Bresenham's line).
void draw_line(Image& image, int x0, int y0, int x1, int y1, Rgb colour, int thickness = 1);
void fill_rect(Image& image, int x0, int y0, int x1, int y1, Rgb colour);  // inclusive corners

/// "Nice" tick values (steps 1, 2 or 5 times a power of ten) covering [lo, hi], about `target` of them.
std::vector<double> nice_ticks(double lo, double hi, int target);
/// A tick label: %g with up to 4 significant digits ("0", "0.25", "1e+03").
std::string tick_label(double v);

struct HeatMapOptions {
  std::string title;
  int width = 900;
  int height = 460;
};

/// The histogram as a heat map in its own projection (Lambert cylindrical equal-area: columns are
/// longitude -180..180 deg, rows equal steps of z = sin(latitude)), density scaled linearly from 0 to
/// its maximum onto viridis, with latitude / longitude ticks, a title and a colour bar labelled in
/// 1/sr. Bins map to pixels by nearest neighbour.
Image draw_heat_map(const EgiHistogram& h, const HeatMapOptions& options);
/// Throws std::invalid_argument naming --width/--height if the image is too small for the heat map's
/// frame (draw_heat_map checks it too; callers check it before the work that feeds the picture).
void check_heat_map_size(const HeatMapOptions& options);

struct Series {
  std::string label;
  std::vector<double> x, y;
};

struct LinePlotOptions {
  std::string title;
  std::string x_label = "view";
  std::string y_label = "MAP error (deg)";
  bool log_y = false;
  /// The legend box (top right); off for many curves of one kind (Fig. 4).
  bool legend = true;
  /// The legend under the plot instead, one row per curve, the image that much taller (the plot area
  /// as without): for many labelled curves that reach the top right.
  bool legend_below = false;
  int width = 800;
  int height = 500;
};

/// The series as lines with point markers over common axes (x from the smallest to the largest x,
/// y from 0 — or, log_y, from the decade below the smallest positive y — to a nice value above the
/// largest), ticks, a title and a legend (top right). On a log axis values <= 0 are clipped to the
/// bottom. Throws std::invalid_argument if there is no point at all.
Image draw_line_plot(const std::vector<Series>& series, const LinePlotOptions& options);
/// As check_heat_map_size, for the line plot (the legend below adds to the height, not to the minimum).
void check_line_plot_size(const LinePlotOptions& options);

}  // namespace bmm::cli
