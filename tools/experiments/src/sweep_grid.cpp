// The sweep's grid (sweep.hpp): names, validation, the Table I and III grids and their expansion into
// parametrizations in the documented order.
#include "bmm/experiments/sweep.hpp"

#include "sweep_support.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/measurement_models.hpp"

#include <cmath>
#include <stdexcept>

namespace bmm {
namespace {

using namespace sweep_detail;

/// Alpha vectors summing to 1 within this are divided by their sum (Table III prints 1.01 and 0.99).
constexpr double kAlphaSumTolerance = 0.02;
constexpr std::size_t kMaxParticles = 100000000;
constexpr std::size_t kMaxNmax = 10000;

// "" if the alpha vector is usable (>= 0, finite, sum within kAlphaSumTolerance of 1), else why not.
std::string check_alpha(std::span<const double> a) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || a[i] < 0)
      return "weight " + std::to_string(i + 1) + " is " + num(a[i]) + " (expected a finite number >= 0)";
    sum += a[i];
  }
  if (std::abs(sum - 1) > kAlphaSumTolerance)
    return "the weights sum to " + num(sum) + " (expected 1, within " + num(kAlphaSumTolerance) + ")";
  return {};
}

}  // namespace

std::string_view fusion_name(SweepFusion f) {
  switch (f) {
    case SweepFusion::smc: return "smc";
    case SweepFusion::mr: return "mr";
    case SweepFusion::histogram: return "histogram";
    case SweepFusion::raw: return "raw";
    case SweepFusion::average: return "average";
  }
  return "?";
}

std::string_view model_name(SweepModel m) {
  switch (m) {
    case SweepModel::gaussian: return "gaussian";
    case SweepModel::symmetric: return "symmetric";
    case SweepModel::none: return "none";
  }
  return "?";
}

std::string SweepGrid::validate() const {
  // The expanded grid (parametrizations()) must fit a vector.
  if (const double runs = parametrization_count(*this); runs > static_cast<double>(std::vector<Parametrization>().max_size()))
    return "particles, n_max, product_weights, gaussian_alpha, symmetric_alpha, kappa: " + num(runs) +
           " parametrizations are too many (the expanded grid would not fit size_t)";
  for (std::size_t m : particles)
    if (m < 2 || m > kMaxParticles)  // SmcOptions needs >= 2: checked here, before any run starts
      return "particles: " + std::to_string(m) + " is out of range (expected 2 to " + std::to_string(kMaxParticles) + ")";
  for (std::size_t n : n_max)
    if (n < 1 || n > kMaxNmax)
      return "n_max: " + std::to_string(n) + " is out of range (expected 1 to " + std::to_string(kMaxNmax) + ")";
  if (!n_max.empty() && product_weights.empty()) return "product_weights: empty (expected \"exact\" and/or \"dropped\")";
  if (particles.empty() && n_max.empty() && !baselines)
    return "particles, n_max: both empty and no baselines (expected at least one fusion method)";
  for (std::size_t i = 0; i < gaussian_alpha.size(); ++i)
    if (const std::string e = check_alpha(gaussian_alpha[i]); !e.empty())
      return "gaussian_alpha[" + std::to_string(i) + "]: " + e;
  if (symmetry_folds < 1 || symmetry_folds > kMaxFolds)
    return "symmetry_folds: " + std::to_string(symmetry_folds) + " is out of range (expected 1 to " +
           std::to_string(kMaxFolds) + ")";
  if (!is_direction(symmetry_axis))
    return "symmetry_axis: expected a finite non-zero vector";
  for (std::size_t i = 0; i < symmetric_alpha.size(); ++i) {
    if (symmetric_alpha[i].size() != static_cast<std::size_t>(symmetry_folds) + 1)
      return "symmetric_alpha[" + std::to_string(i) + "]: " + std::to_string(symmetric_alpha[i].size()) +
             " weights (expected symmetry_folds + 1 = " + std::to_string(symmetry_folds + 1) +
             ": one per rotation of the group, then the uniform component's)";
    if (const std::string e = check_alpha(symmetric_alpha[i]); !e.empty())
      return "symmetric_alpha[" + std::to_string(i) + "]: " + e;
  }
  if (gaussian_alpha.empty() && symmetric_alpha.empty())
    return "gaussian_alpha, symmetric_alpha: both empty (expected at least one measurement model)";
  if (kappa.empty()) return "kappa: empty (expected at least one concentration)";
  for (double k : kappa)
    if (!std::isfinite(k) || !(k < 0) || k < kMinConcentration)
      return "kappa: " + num(k) + " is out of range (expected a finite concentration < 0 and >= " +
             num(kMinConcentration) + ")";
  return {};
}

double parametrization_count(const SweepGrid& grid) {
  const double models = (static_cast<double>(grid.gaussian_alpha.size()) + static_cast<double>(grid.symmetric_alpha.size())) *
                        static_cast<double>(grid.kappa.size());
  return static_cast<double>(grid.particles.size()) * models +
         static_cast<double>(grid.n_max.size()) * static_cast<double>(grid.product_weights.size()) * models +
         (grid.baselines ? 2 + models : 0);
}

SweepGrid table1_grid() { return SweepGrid{}; }

SweepGrid table3_grid() {
  SweepGrid g;
  g.symmetric_alpha = {{0.25, 0.22, 0.22, 0.22, 0.1},
                       {0.45, 0.15, 0.15, 0.15, 0.1},
                       {0.65, 0.08, 0.08, 0.08, 0.1},
                       {0.85, 0.02, 0.02, 0.02, 0.1}};
  return g;
}

std::vector<Parametrization> parametrizations(const SweepGrid& grid) {
  if (const std::string e = grid.validate(); !e.empty()) throw std::invalid_argument("sweep grid: " + e);
  std::vector<Parametrization> models;  // model x alpha x kappa, fusion left blank
  for (const auto& a : grid.gaussian_alpha)
    for (double k : grid.kappa) {
      Parametrization p;
      p.model = SweepModel::gaussian;
      p.alpha.assign(a.begin(), a.end());
      p.kappa = k;
      models.push_back(std::move(p));
    }
  for (const auto& a : grid.symmetric_alpha)
    for (double k : grid.kappa) {
      Parametrization p;
      p.model = SweepModel::symmetric;
      p.alpha = a;
      p.kappa = k;
      models.push_back(std::move(p));
    }
  std::vector<Parametrization> all;
  for (std::size_t m : grid.particles)
    for (Parametrization p : models) {
      p.fusion = SweepFusion::smc;
      p.particles = m;
      all.push_back(std::move(p));
    }
  for (std::size_t n : grid.n_max)
    for (bool exact : grid.product_weights)
      for (Parametrization p : models) {
        p.fusion = SweepFusion::mr;
        p.n_max = n;
        p.exact_product_weights = exact;
        all.push_back(std::move(p));
      }
  if (grid.baselines) {
    Parametrization raw;
    raw.fusion = SweepFusion::raw;
    raw.model = SweepModel::none;
    all.push_back(raw);
    Parametrization avg = raw;
    avg.fusion = SweepFusion::average;
    all.push_back(avg);
    for (Parametrization p : models) {
      p.fusion = SweepFusion::histogram;
      all.push_back(std::move(p));
    }
  }
  return all;
}

std::string SweepOptions::validate() const {
  if (threads < 0) return "threads: " + std::to_string(threads) + " is negative (expected 0 = all cores, or >= 1)";
  if (late_views < 1) return "late_views: must be >= 1";
  if (const std::string e = map.validate(); !e.empty()) return "map: " + e;
  if (const std::string e = histogram.validate(); !e.empty()) return "histogram: " + e;
  return {};
}

}  // namespace bmm
