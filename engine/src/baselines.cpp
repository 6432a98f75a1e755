#include "bmm/engine/baselines.hpp"

#include <Eigen/Eigenvalues>

#include <cmath>
#include <numbers>
#include <stdexcept>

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
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (const Quaternion& z : measurements) {
    const Eigen::Vector4d v = z.wxyz();
    if (!v.allFinite()) throw std::invalid_argument("quaternion_average: a measurement is not finite");
    M += v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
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

void HistogramFilter::step(const BinghamMixture& measurement) {
  measurement.log_density(grid_->view(), std::span<double>(scratch_));
  for (std::size_t k = 0; k < log_posterior_.size(); ++k) log_posterior_[k] += scratch_[k];
  ++steps_;
}

Quaternion HistogramFilter::map_estimate() const {
  std::size_t best = 0;
  for (std::size_t k = 1; k < log_posterior_.size(); ++k)
    if (log_posterior_[k] > log_posterior_[best]) best = k;
  return (*grid_)[best];
}

}  // namespace bmm
