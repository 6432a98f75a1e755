// Building the measurement model and the filter of a fusion run (filter_setup.hpp).
#include "filter_setup.hpp"

#include <stdexcept>
#include <utility>

namespace bmm::cli {

Model make_model(ModelSetup s) {
  switch (s.kind) {
    case ModelKind::gaussian: {
      GaussianModelOptions o;
      o.kappa = s.kappa;
      if (!s.alpha.empty()) o.alpha = {s.alpha[0], s.alpha[1]};
      return with_context("--kappa/--alpha", [&] { return Model(GaussianMeasurementModel(o)); });
    }
    case ModelKind::symmetric: {
      SymmetricModelOptions o;
      o.kappa = s.kappa;
      if (!s.symmetry_group.empty()) o.symmetry_group = s.symmetry_group;
      o.continuous_axis = s.continuous_axis;
      o.alpha = s.alpha;
      return with_context("--kappa/--alpha/--symmetry-*", [&] { return Model(SymmetricMeasurementModel(o)); });
    }
    case ModelKind::views: {
      ViewModelOptions o;
      o.directions = std::move(s.directions);
      o.view_kappa = s.view_kappa;
      return with_context("--view-kappa/--directions", [&] { return Model(ViewClassificationModel(o)); });
    }
  }
  throw std::logic_error("unknown model");
}

std::unique_ptr<OrientationFilter> make_filter(const FilterSetup& s) {
  if (s.smc) {
    SmcOptions o;
    o.particles = s.particles;
    o.seed = s.seed;
    o.threads = s.threads;
    return with_context("--particles", [&] { return std::unique_ptr<OrientationFilter>(std::make_unique<SmcFilter>(o)); });
  }
  MultiplyReduceOptions o;
  o.n_max = s.n_max;
  o.threads = s.threads;
  return with_context("--nmax", [&] { return std::unique_ptr<OrientationFilter>(std::make_unique<MultiplyReduceFilter>(o)); });
}

}  // namespace bmm::cli
