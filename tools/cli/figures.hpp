#pragma once
// The figures of the picture commands, drawn with cairo (canvas.hpp): the heat map of an EGI
// histogram with a colour bar (bmm egi), and line plots with axes, ticks and a legend (bmm
// plot-errors). Text is cairo's sans-serif face, 14 pixels to the em (the title 16), in rows of 16
// pixels.
#include "canvas.hpp"

#include "bmm/experiments/egi.hpp"

#include <string>
#include <vector>

namespace bmm::cli {

struct HeatMapOptions {
  std::string title;
  int width = 900;
  int height = 460;
};

/// The histogram as a heat map in its own projection (Lambert cylindrical equal-area: columns are
/// longitude -180..180 deg, rows equal steps of z = sin(latitude)), each bin a cell filled with its
/// density scaled linearly from 0 to the maximum onto viridis (matplotlib's perceptually uniform
/// map), pixels taking the bin under their centre; latitude / longitude ticks, a title and a colour
/// bar labelled in 1/sr.
Canvas draw_heat_map(const EgiHistogram& h, const HeatMapOptions& options);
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

/// The series as antialiased lines with point markers over common axes (x from the smallest to the
/// largest x, y from 0 — or, log_y, from the decade below the smallest positive y — to a nice value
/// above the largest), ticks ("nice" steps: 1, 2 or 5 times a power of ten; whole decades on a log
/// axis) with grid lines, a title and a legend (top right). On a log axis values <= 0 are clipped to
/// the bottom. Throws std::invalid_argument if there is no point at all.
Canvas draw_line_plot(const std::vector<Series>& series, const LinePlotOptions& options);
/// As check_heat_map_size, for the line plot (the legend below adds to the height, not to the minimum).
void check_line_plot_size(const LinePlotOptions& options);

}  // namespace bmm::cli
