#include "bmm/engine/baselines.hpp"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace bmm {

QuaternionArray<double> rotation_grid(std::size_t rotations) {
  if (rotations < 1) throw std::invalid_argument("rotation_grid: rotations must be >= 1");
  // Alexa's constants: phi = sqrt(2), psi the real root > 1 of psi^4 = psi + 4.
  constexpr double kPhi = 1.4142135623730950488;
  constexpr double kPsi = 1.5337511687552043;
  const std::size_t n = 2 * rotations;
  QuaternionArray<double> grid;
  grid.reserve(rotations + rotations / 8 + 16);
  for (std::size_t i = 0; i < n; ++i) {
    const double s = static_cast<double>(i) + 0.5;
    const double t = s / static_cast<double>(n);
    const double r = std::sqrt(t), R = std::sqrt(1 - t);
    const double a = 2 * std::numbers::pi * s / kPhi, b = 2 * std::numbers::pi * s / kPsi;
    const Quaternion p(r * std::sin(a), r * std::cos(a), R * std::sin(b), R * std::cos(b));
    if (p.w >= 0) grid.push_back(p);
  }
  return grid;
}

Quaternion quaternion_average(std::span<const Quaternion> measurements) {
  if (measurements.empty()) throw std::invalid_argument("quaternion_average: no measurements");
  QuaternionAverage average;
  for (const Quaternion& z : measurements) {
    if (!z.wxyz().allFinite()) throw std::invalid_argument("quaternion_average: a measurement is not finite");
    average.add(z);
  }
  return average.estimate();
}

void QuaternionAverage::add(const Quaternion& z) {
  const Eigen::Vector4d v = z.wxyz();
  if (!v.allFinite()) throw std::invalid_argument("QuaternionAverage::add: the measurement is not finite");
  scatter_ += v * v.transpose();
  ++count_;
}

Quaternion QuaternionAverage::estimate() const {
  if (count_ == 0) throw std::invalid_argument("QuaternionAverage::estimate: no measurements");
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(scatter_);
  Eigen::Vector4d q = eig.eigenvectors().col(3);  // eigenvalues ascending: the largest is last
  if (q[0] < 0) q = -q;
  return Quaternion::from_wxyz(q.normalized());
}

std::string HistogramOptions::validate() const {
  if (rotations < 1 || rotations > 100000000)
    return "rotations: " + std::to_string(rotations) + " is out of range (expected 1 to 10^8)";
  return {};
}

HistogramFilter::HistogramFilter(const HistogramOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument("HistogramOptions: " + e);
  owned_grid_ = rotation_grid(options.rotations);
  grid_ = &owned_grid_;
  log_posterior_.assign(grid_->size(), 0.0);
  scratch_.resize(grid_->size());
}

HistogramFilter::HistogramFilter(const QuaternionArray<double>& grid) : grid_(&grid) {
  if (grid.size() == 0) throw std::invalid_argument("HistogramFilter: the grid is empty");
  log_posterior_.assign(grid_->size(), 0.0);
  scratch_.resize(grid_->size());
}

HistogramFilter::HistogramFilter(const HistogramFilter& other)
    : owned_grid_(other.owned_grid_),
      grid_(other.grid_ == &other.owned_grid_ ? &owned_grid_ : other.grid_),
      log_posterior_(other.log_posterior_),
      scratch_(other.scratch_),
      steps_(other.steps_) {}

HistogramFilter::HistogramFilter(HistogramFilter&& other) noexcept
    : owned_grid_(std::move(other.owned_grid_)),
      grid_(other.grid_ == &other.owned_grid_ ? &owned_grid_ : other.grid_),
      log_posterior_(std::move(other.log_posterior_)),
      scratch_(std::move(other.scratch_)),
      steps_(other.steps_) {}

HistogramFilter& HistogramFilter::operator=(const HistogramFilter& other) {
  if (this != &other) *this = HistogramFilter(other);
  return *this;
}

HistogramFilter& HistogramFilter::operator=(HistogramFilter&& other) noexcept {
  if (this == &other) return *this;
  const bool owned = other.grid_ == &other.owned_grid_;
  owned_grid_ = std::move(other.owned_grid_);
  grid_ = owned ? &owned_grid_ : other.grid_;
  log_posterior_ = std::move(other.log_posterior_);
  scratch_ = std::move(other.scratch_);
  steps_ = other.steps_;
  return *this;
}

void HistogramFilter::step(const BinghamMixture& measurement) {
  measurement.log_density(grid_->view(), std::span<double>(scratch_));
  for (std::size_t k = 0; k < log_posterior_.size(); ++k) log_posterior_[k] += scratch_[k];
  ++steps_;
}

std::size_t HistogramFilter::map_index() const {
  std::size_t best = 0;
  for (std::size_t k = 1; k < log_posterior_.size(); ++k)
    if (log_posterior_[k] > log_posterior_[best]) best = k;
  return best;
}

Quaternion HistogramFilter::map_estimate() const { return (*grid_)[map_index()]; }

double HistogramFilter::log_density(std::size_t k) const {
  if (k >= log_posterior_.size())
    throw std::invalid_argument("HistogramFilter::log_density: index " + std::to_string(k) + " >= grid size " +
                                std::to_string(log_posterior_.size()));
  // log sum_j exp(lp_j), shifted by the maximum so that nothing overflows or underflows to all zeros.
  double top = log_posterior_[0];
  for (double lp : log_posterior_) top = std::max(top, lp);
  double sum = 0;
  for (double lp : log_posterior_) sum += std::exp(lp - top);
  const double n = static_cast<double>(log_posterior_.size());
  return log_posterior_[k] - top - std::log(sum) + std::log(n / (2 * std::numbers::pi * std::numbers::pi));
}

}  // namespace bmm
