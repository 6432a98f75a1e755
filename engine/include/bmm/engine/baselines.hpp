#pragma once
// Baselines beside the two BMM filters (paper Fig. 3 compares them with a particle filter, pose
// clustering and a histogram filter on a discretized rotation space):
//
//   raw measurement      the estimate after view t is z_t itself (for p_S: as measured, flips and all).
//   quaternion average   Markley's average of z_0..z_t: the unit eigenvector of the largest eigenvalue
//                        of M_t = sum_{s<=t} z_s z_s^T (the maximizer of sum_s (q . z_s)^2, i.e. the
//                        minimizer of the summed squared chordal distances; sign-invariant in each z_s).
//   histogram filter     the posterior (eq. 6, uniform first prior) evaluated on a fixed grid of G
//                        rotations g_k: log p_t(g_k) = sum_{s<=t} log p(z_s | g_k), the measurement
//                        likelihood being the same mixture over q the BMM filters use
//                        (BinghamMixture::log_density). The estimate is the grid point of largest
//                        log p_t (ties: lowest k). No reduction, no sampling: exact Bayes up to the grid.
//
// The grid (rotation_grid): the super-Fibonacci spiral of Alexa (CVPR 2022) with 2G points on S^3,
//
//   s = i + 1/2,  r = sqrt(s / 2G),  R = sqrt(1 - s / 2G),  a = 2 pi s / sqrt(2),  b = 2 pi s / psi,
//   p_i = (r sin a, r cos a, R sin b, R cos b)   (psi = 1.5337511687552043, the root of psi^4 = psi + 4),
//
// of which the points with w = p_i.w >= 0 are kept, sign-fixed (q and -q are one rotation): ~G rotations,
// near-uniform on SO(3). Resolution: G rotations cover SO(3) (volume pi^2 on the half-sphere of S^3)
// at a spacing of about (pi^2 / G)^(1/3) rad on S^3, i.e. 2 (pi^2 / G)^(1/3) rad of rotation angle:
// 3.7 degrees for the default G = 300,000. Measured (tests/test_baselines.cpp, 200 random rotations):
// the nearest grid rotation is 1.9 degrees away in the median (as for random points: 2.0) and 3.5
// degrees at most. The histogram's MAP error cannot go below that discretization.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/soa.hpp"
#include "bmm/models/mixture.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace bmm {

/// The ~G rotations (w >= 0) of the 2G-point super-Fibonacci spiral (formula above), in spiral order.
/// G >= 1 (std::invalid_argument otherwise).
QuaternionArray<double> rotation_grid(std::size_t rotations);

/// Markley's quaternion average: the top eigenvector of sum_i z_i z_i^T (sign chosen with w >= 0).
/// Non-empty, unit quaternions (not checked beyond finiteness: std::invalid_argument if empty).
/// O(n); for a growing sequence use QuaternionAverage (O(1) per measurement, the same bits).
Quaternion quaternion_average(std::span<const Quaternion> measurements);

/// The running Markley average of a growing sequence: keeps M_t = sum_{s<=t} z_s z_s^T, so each
/// add() is a 4x4 rank-one update and each estimate() one 4x4 eigen solve, whatever the count.
/// The sum is accumulated in the order of the adds, as quaternion_average does, so estimate() after
/// adding z_0..z_t equals quaternion_average(z_0..z_t) bit for bit.
class QuaternionAverage {
 public:
  /// M += z z^T. z finite (checked: std::invalid_argument, M unchanged); unit not checked.
  void add(const Quaternion& z);
  /// The top eigenvector of M, w >= 0. At least one add() (std::invalid_argument otherwise).
  Quaternion estimate() const;
  std::size_t count() const { return count_; }
  /// M_t, the scatter sum so far (zero before any add()).
  const Eigen::Matrix4d& scatter() const { return scatter_; }

 private:
  Eigen::Matrix4d scatter_ = Eigen::Matrix4d::Zero();
  std::size_t count_ = 0;
};

struct HistogramOptions {
  /// G, the rotations of the grid (see above: spacing 2 (pi^2 / G)^(1/3) rad). In [1, 10^8].
  std::size_t rotations = 300000;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The histogram filter over a fixed rotation grid (formula above). Not thread-safe; single-threaded
/// (the sweep runs many in parallel).
class HistogramFilter {
 public:
  /// Validates (std::invalid_argument) and builds the grid (log posterior 0: uniform).
  explicit HistogramFilter(const HistogramOptions& options = {});
  /// The same on a grid built once and shared (not copied: it must outlive the filter).
  explicit HistogramFilter(const QuaternionArray<double>& grid);
  /// Copies and moves of a filter that owns its grid point at their own copy of it (the implicit ones
  /// would keep pointing at the source's); a shared grid stays shared.
  HistogramFilter(const HistogramFilter& other);
  HistogramFilter(HistogramFilter&& other) noexcept;
  HistogramFilter& operator=(const HistogramFilter& other);
  HistogramFilter& operator=(HistogramFilter&& other) noexcept;
  ~HistogramFilter() = default;

  /// log p_t(g_k) += log p(z_t | g_k) for every grid rotation; the measurement as its mixture over q.
  void step(const BinghamMixture& measurement);
  /// The grid rotation of largest log posterior (ties: lowest index); the first one before any step.
  Quaternion map_estimate() const;
  /// Its index k in the grid.
  std::size_t map_index() const;
  /// The grid posterior at g_k as a density on S^3 (the measure the Bingham densities use, area
  /// 2 pi^2): each of the N grid rotations stands for a cell of volume ~pi^2 / N on each of the two
  /// antipodal halves of S^3, so p_t(g_k) = P_k N / (2 pi^2), P_k = exp(lp_k) / sum_j exp(lp_j)
  /// (log-sum-exp; the uniform gives 1 / (2 pi^2)). O(N). k < grid_size().
  double log_density(std::size_t k) const;
  std::size_t steps() const { return steps_; }
  std::size_t grid_size() const { return grid_->size(); }
  std::span<const double> log_posterior() const { return log_posterior_; }

 private:
  QuaternionArray<double> owned_grid_;
  const QuaternionArray<double>* grid_ = nullptr;
  std::vector<double> log_posterior_;
  std::vector<double> scratch_;
  std::size_t steps_ = 0;
};

}  // namespace bmm
