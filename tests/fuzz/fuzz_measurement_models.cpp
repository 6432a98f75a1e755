// libFuzzer target: the measurement models (bmm/models/measurement_models.hpp) fed with arbitrary
// options and measurements. Options are validated at construction (std::invalid_argument); an
// accepted model turns any measurement into either std::invalid_argument (non-unit quaternion,
// probabilities not >= 0 or not summing to 1, wrong count) or a mixture with weights summing to 1
// whose log-density is finite at the measured orientation.
#include "fuzz_support.hpp"

#include "bmm/models/measurement_models.hpp"

#include <stdexcept>
#include <vector>

namespace {

using namespace bmm;
using fuzz::fuzz_check;

Quaternion consume_quaternion(FuzzedDataProvider& in) {
  Eigen::Vector4d v = fuzz::consume_matrix<4, 1>(in);
  // Mostly unit (normalized from the input) to reach past the check; sometimes as given.
  if (in.ConsumeBool() && v.allFinite() && std::isfinite(v.norm()) && v.norm() > 1e-100) v.normalize();
  return Quaternion::from_wxyz(v);
}

Eigen::Vector3d consume_direction(FuzzedDataProvider& in) {
  Eigen::Vector3d v = fuzz::consume_matrix<3, 1>(in);
  if (in.ConsumeBool() && v.allFinite() && std::isfinite(v.norm()) && v.norm() > 1e-100) v.normalize();
  return v;
}

void check_mixture(const BinghamMixture& m, const Quaternion& at) {
  fuzz_check(m.size() > 0, "measurement mixture has components");
  double sum = 0;
  for (const double w : m.weights()) sum += w;
  fuzz_check(std::abs(sum - 1) <= 1e-9, "measurement mixture weights sum to 1");
  for (const Bingham& b : m.components())
    fuzz_check(b.kappa().allFinite() && std::isfinite(b.log_normalizer()), "component finite");
  fuzz_check(std::isfinite(m.log_density(at.normalized())), "log p(z | q) finite");
}

std::vector<double> consume_weights(FuzzedDataProvider& in, std::size_t n) {
  std::vector<double> w(n);
  for (double& a : w) a = fuzz::consume_double(in);
  if (in.ConsumeBool()) {  // weights that sum to 1, to reach the accepted path
    double sum = 0;
    for (double& a : w) sum += (a = std::abs(a));
    if (std::isfinite(sum) && sum > 0)
      for (double& a : w) a /= sum;
  }
  return w;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0: {
      try {
        (void)gaussian_noise(fuzz::consume_double(in));
      } catch (const std::invalid_argument&) {
      }
      GaussianModelOptions o;
      o.kappa = fuzz::consume_double(in);
      const auto w = consume_weights(in, 2);
      o.alpha = {w[0], w[1]};
      try {
        const GaussianMeasurementModel model(o);
        for (int i = 0; i < 3; ++i) {
          const Quaternion z = consume_quaternion(in);
          try {
            check_mixture(model.measurement_mixture(z), z);
          } catch (const std::invalid_argument&) {
          }
        }
      } catch (const std::invalid_argument&) {
      }
      break;
    }
    case 1: {
      SymmetricModelOptions o;
      o.kappa = fuzz::consume_double(in);
      if (in.ConsumeBool()) {
        // The group from rotation_group (folds bounded: work grows as folds^2 in validate()).
        try {
          o.symmetry_group = rotation_group(fuzz::consume_matrix<3, 1>(in), in.ConsumeIntegralInRange<int>(-2, 24));
        } catch (const std::invalid_argument&) {
          return 0;
        }
      } else {
        o.symmetry_group.resize(in.ConsumeIntegralInRange<std::size_t>(0, 6));
        for (auto& s : o.symmetry_group) s = consume_quaternion(in);
      }
      o.alpha = consume_weights(in, in.ConsumeIntegralInRange<std::size_t>(0, o.symmetry_group.size() + 2));
      try {
        const SymmetricMeasurementModel model(o);
        fuzz_check(model.component_count() == model.options().symmetry_group.size() + 1, "component count");
        const Quaternion z = consume_quaternion(in);
        try {
          check_mixture(model.measurement_mixture(z), z);
        } catch (const std::invalid_argument&) {
        }
      } catch (const std::invalid_argument&) {
      }
      break;
    }
    case 2: {
      ViewModelOptions o;
      o.view_kappa = fuzz::consume_double(in);
      o.directions.resize(in.ConsumeIntegralInRange<std::size_t>(0, 8));
      for (auto& d : o.directions) d = consume_direction(in);
      try {
        const ViewClassificationModel model(o);
        const Quaternion camera = consume_quaternion(in);
        const std::size_t D = model.direction_count();
        const auto p = consume_weights(in, in.ConsumeBool() ? D : in.ConsumeIntegralInRange<std::size_t>(0, D + 1));
        try {
          const BinghamMixture m = model.measurement_mixture(camera, p);
          check_mixture(m, m.component(0).mode_quaternion());
        } catch (const std::invalid_argument&) {
        }
      } catch (const std::invalid_argument&) {
      }
      break;
    }
    default: {
      const Eigen::Vector3d from = consume_direction(in), to = consume_direction(in);
      if (std::abs(from.norm() - 1) < 1e-12 && std::abs(to.norm() - 1) < 1e-12) {
        const Quaternion q = shortest_arc(from, to);
        fuzz_check(std::abs(q.norm() - 1) <= 1e-12, "shortest_arc unit");
      }
      const Quaternion camera = consume_quaternion(in);
      if (is_unit(camera)) fuzz_check(direction_to_camera(camera).allFinite(), "direction_to_camera finite");
      break;
    }
  }
  return 0;
}
