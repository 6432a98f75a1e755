#pragma once
// EGI plots (paper sec. II, Figs. 1-2): a picture of a distribution over rotations on the 2-sphere.
// A base point p is rotated by n rotations q_1..q_n sampled from the distribution,
//
//   p_k = R(q_k) p = q_k (0, p) q_k*,
//
// and the rotated points are counted in bins on S^2. The paper uses p = (1, 1, 1) / sqrt(3) and
// n = 100000; for a distribution with its mode at the identity the peak is at p.
//
// Binning: equal area, so that counts compare directly. Bins are a regular grid in
// (longitude phi = atan2(y, x) in [-pi, pi), z = cos(colatitude) in [-1, 1]); by Archimedes' hat-box
// theorem the area element is dphi dz, so every bin has the same solid angle
//
//   Omega = 4 pi / (longitude_bins * latitude_bins),
//
// and the grid, drawn as an image, is the Lambert cylindrical equal-area projection. Row 0 is the
// northernmost band (z near +1, as an image is drawn top down), column 0 starts at phi = -pi.
// The estimate of the density of p_k on S^2 (w.r.t. solid angle) in bin b is
//
//   f_b = count_b / (n Omega),    sum_b f_b Omega = 1,
//
// unbiased for the bin average of the true density, with standard error sqrt(P_b (1 - P_b) / n) / Omega
// (P_b = f_b Omega the bin's probability: counts are binomial).
#include "bmm/kernels/soa.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/mixture_sampling.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace bmm {

/// The grid of an EGI histogram (see the top of the file).
struct EgiGrid {
  /// Columns: equal steps of longitude over [-pi, pi); >= 1.
  std::size_t longitude_bins = 360;
  /// Rows: equal steps of z = cos(colatitude) over [-1, 1], row 0 northmost; >= 1.
  std::size_t latitude_bins = 180;

  std::size_t size() const { return longitude_bins * latitude_bins; }
  /// Omega = 4 pi / (longitude_bins * latitude_bins).
  double bin_solid_angle() const;
  /// The bin (row * longitude_bins + column) of a unit vector u (u need not be exactly unit: z is
  /// clamped to [-1, 1]; the poles and phi = pi land in the edge bins). Unchecked (per sample): a
  /// zero or non-finite u lands in the last row's last column, never outside the grid.
  std::size_t bin_of(const Eigen::Vector3d& u) const;
  /// The unit vector at the centre of a bin (mid longitude, mid z of its band).
  Eigen::Vector3d bin_center(std::size_t row, std::size_t column) const;

  /// Empty if valid, otherwise what is wrong. Bins are bounded at 2^26 in total (a 64-megabin
  /// histogram of doubles is already half a gigabyte).
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

struct EgiOptions {
  /// n, the number of sampled rotations (the paper: 100000); >= 1.
  std::size_t samples = 100000;
  /// Seed of the mixture sampler (bmm::sample): the histogram depends on (distribution, options) only.
  std::uint64_t seed = 0;
  /// The base point p (normalized here; must be finite and nonzero). Default: the paper's (1,1,1)/sqrt 3.
  Eigen::Vector3d point = Eigen::Vector3d::Ones();
  EgiGrid grid{};
  /// How the rotations are drawn (exact Kent-Ganeiber-Mardia by default).
  MixtureSamplingOptions sampling{};

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

struct EgiHistogram {
  EgiGrid grid;
  /// The unit base point p that was rotated.
  Eigen::Vector3d point = Eigen::Vector3d::UnitZ();
  /// n.
  std::size_t samples = 0;
  /// count_b, row-major (row * longitude_bins + column).
  std::vector<std::uint64_t> counts;
  /// f_b = count_b / (n Omega), in 1/steradian, same layout.
  std::vector<double> density;

  double at(std::size_t row, std::size_t column) const { return density[row * grid.longitude_bins + column]; }
  /// The index of the largest count (the first of equals).
  std::size_t peak_bin() const;
};

/// Counts R(q_k) p for the given rotations (unit quaternions; not normalized here) in `grid`.
/// Throws std::invalid_argument for an invalid grid, no rotations, or a point that is zero or not
/// finite.
EgiHistogram egi_histogram(QuaternionSpan<double> rotations, const Eigen::Vector3d& point, const EgiGrid& grid = {});

/// The EGI of a mixture: options.samples rotations drawn with bmm::sample (mixture_sampling.hpp),
/// then egi_histogram. Throws std::invalid_argument for invalid options, std::logic_error for an
/// empty mixture.
EgiHistogram egi(const BinghamMixture& mixture, const EgiOptions& options = {});
/// The same for one Bingham (a mixture of one component).
EgiHistogram egi(const Bingham& bingham, const EgiOptions& options = {});

}  // namespace bmm
