// EGI histograms (see bmm/experiments/egi.hpp).
#include "bmm/experiments/egi.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace bmm {
namespace {

constexpr std::size_t kMaxBins = std::size_t{1} << 26;

Eigen::Vector3d unit_point(const Eigen::Vector3d& p) {
  if (!p.allFinite()) throw std::invalid_argument("EGI point: must be finite");
  const double norm = p.stableNorm();  // no overflow for huge coordinates (1e200, ...)
  if (!(norm > 0)) throw std::invalid_argument("EGI point: must be nonzero (a direction to rotate)");
  return p / norm;
}

}  // namespace

double EgiGrid::bin_solid_angle() const {
  return 4 * std::numbers::pi / static_cast<double>(longitude_bins * latitude_bins);
}

std::size_t EgiGrid::bin_of(const Eigen::Vector3d& u) const {
  // Row from z (equal-area bands), column from longitude; the edges (z = -1, phi = pi) fold into the
  // last row / column.
  // A zero or non-finite u (a NaN rotation handed to egi_histogram) gives NaN here; it goes to the last
  // bin rather than through a NaN-to-integer conversion (undefined behaviour).
  const double zu = u.z() / u.stableNorm();
  const double z = std::isnan(zu) ? -1.0 : std::clamp(zu, -1.0, 1.0);
  const double rows = static_cast<double>(latitude_bins);
  const double cols = static_cast<double>(longitude_bins);
  const auto row = std::min(latitude_bins - 1, static_cast<std::size_t>((1 - z) / 2 * rows));
  const double atan = std::atan2(u.y(), u.x());  // [-pi, pi]
  const double phi = std::isnan(atan) ? std::numbers::pi : atan;
  const auto col = std::min(longitude_bins - 1, static_cast<std::size_t>((phi + std::numbers::pi) / (2 * std::numbers::pi) * cols));
  return row * longitude_bins + col;
}

Eigen::Vector3d EgiGrid::bin_center(std::size_t row, std::size_t column) const {
  const double z = 1 - 2 * (static_cast<double>(row) + 0.5) / static_cast<double>(latitude_bins);
  const double phi = -std::numbers::pi + 2 * std::numbers::pi * (static_cast<double>(column) + 0.5) /
                                             static_cast<double>(longitude_bins);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

std::string EgiGrid::validate() const {
  if (longitude_bins < 1) return "EgiGrid: longitude_bins must be >= 1";
  if (latitude_bins < 1) return "EgiGrid: latitude_bins must be >= 1";
  if (longitude_bins > kMaxBins || latitude_bins > kMaxBins || longitude_bins * latitude_bins > kMaxBins)
    return "EgiGrid: " + std::to_string(longitude_bins) + " x " + std::to_string(latitude_bins) +
           " bins is too many (at most 2^26 in total)";
  return {};
}

std::string EgiOptions::validate() const {
  if (samples < 1) return "EgiOptions: samples must be >= 1";
  if (samples > std::vector<double>().max_size())  // one double per sample and coordinate
    return "EgiOptions: samples = " + std::to_string(samples) + " is too many (its buffers would not fit size_t)";
  if (!is_direction(point)) return "EgiOptions: point must be finite and nonzero";
  if (std::string e = grid.validate(); !e.empty()) return e;
  return sampling.validate();
}

std::size_t EgiHistogram::peak_bin() const {
  return static_cast<std::size_t>(std::max_element(counts.begin(), counts.end()) - counts.begin());
}

EgiHistogram egi_histogram(QuaternionSpan<double> rotations, const Eigen::Vector3d& point, const EgiGrid& grid) {
  if (std::string e = grid.validate(); !e.empty()) throw std::invalid_argument(e);
  if (rotations.size() == 0) throw std::invalid_argument("EGI: no rotations to count (expected at least one)");
  EgiHistogram h;
  h.grid = grid;
  h.point = unit_point(point);
  h.samples = rotations.size();
  h.counts.assign(grid.size(), 0);
  const Eigen::Vector3d& p = h.point;
  for (std::size_t k = 0; k < rotations.size(); ++k) {
    // R(q) p = p + 2 w (v x p) + 2 v x (v x p), v = (x, y, z): q (0, p) q* for a unit q, without
    // forming the two Hamilton products.
    const Eigen::Vector3d v(rotations.x[k], rotations.y[k], rotations.z[k]);
    const Eigen::Vector3d t = 2 * v.cross(p);
    const Eigen::Vector3d u = p + rotations.w[k] * t + v.cross(t);
    ++h.counts[grid.bin_of(u)];
  }
  h.density.resize(grid.size());
  const double scale = 1 / (static_cast<double>(h.samples) * grid.bin_solid_angle());
  for (std::size_t b = 0; b < h.counts.size(); ++b) h.density[b] = static_cast<double>(h.counts[b]) * scale;
  return h;
}

EgiHistogram egi(const BinghamMixture& mixture, const EgiOptions& options) {
  if (std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  if (mixture.empty()) throw std::logic_error("EGI: the mixture is empty");
  const QuaternionArray<double> q = sample(mixture, options.samples, options.seed, options.sampling);
  return egi_histogram(q.view(), options.point, options.grid);
}

EgiHistogram egi(const Bingham& bingham, const EgiOptions& options) { return egi(BinghamMixture(bingham), options); }

}  // namespace bmm
