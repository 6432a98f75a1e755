#pragma once
// The measurement model and the filter of a fusion run, built from plain settings: what `bmm fuse`
// builds from its flags (fuse_setup.cpp). A library constructor's std::invalid_argument comes back
// behind the flags it came from ("--kappa/--alpha: ...").
#include "bmm/engine/filters.hpp"
#include "bmm/models/measurement_models.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace bmm::cli {

enum class ModelKind { gaussian, symmetric, views };

/// The model defaults of `bmm fuse`, the paper's best settings (Tables I-III).
constexpr double kDefaultKappa = -60;      // Table II's best p_G concentration
constexpr int kDefaultFolds = 4;           // the filter object's 4-fold symmetry (III-A)
constexpr double kDefaultViewKappa = -27;  // the bunny's (III-B)

using Model = std::variant<GaussianMeasurementModel, SymmetricMeasurementModel, ViewClassificationModel>;

/// What a measurement model is made of (the fields of the chosen kind are used).
struct ModelSetup {
  ModelKind kind = ModelKind::gaussian;
  /// gaussian, symmetric: the concentration K = kappa (1, 1, 1) and the weights (empty: the model's
  /// default; gaussian: noise, outlier; symmetric: one per group rotation, then the uniform's).
  double kappa = kDefaultKappa;
  std::vector<double> alpha;
  /// symmetric: the symmetry group (empty: the model's default, C4 about z) and the axis of a
  /// continuous symmetry.
  std::vector<Quaternion> symmetry_group;
  std::optional<Eigen::Vector3d> continuous_axis;
  /// views: the training directions and the concentration off each viewing circle.
  std::vector<Eigen::Vector3d> directions;
  double view_kappa = kDefaultViewKappa;
};

/// The model (std::invalid_argument behind the flags: --kappa/--alpha, --symmetry-*,
/// --view-kappa/--directions).
Model make_model(ModelSetup setup);

/// What a filter is made of.
struct FilterSetup {
  bool smc = true;  // false: multiply & reduce
  std::size_t particles = SmcOptions{}.particles;
  std::size_t n_max = MultiplyReduceOptions{}.n_max;
  std::uint64_t seed = 0;
  int threads = 0;
};

/// The filter (std::invalid_argument behind --particles or --nmax).
std::unique_ptr<OrientationFilter> make_filter(const FilterSetup& setup);

/// A library constructor's std::invalid_argument behind the flag(s) it came from.
template <class F>
auto with_context(std::string_view context, F&& make) {
  try {
    return make();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(context) + ": " + e.what());
  }
}

}  // namespace bmm::cli
