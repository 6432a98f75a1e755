// libFuzzer target: the BinghamMixture constructors fed with arbitrary weights, log-weights and
// components. Each either throws std::invalid_argument or gives weights >= 0 summing to 1, and a
// log-density that is finite (or -inf nowhere: every accepted mixture has a component of positive
// weight) at unit quaternions, the scalar and the batch forms agreeing.
#include "fuzz_support.hpp"

#include "bmm/models/mixture.hpp"

#include <stdexcept>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  FuzzedDataProvider in(data, size);

  const std::size_t n = in.ConsumeIntegralInRange<std::size_t>(0, 8);
  std::vector<Bingham> components;
  for (std::size_t i = 0; i < n; ++i) {
    try {
      // Valid components (the Bingham constructor has its own target): concentrations and an
      // orthonormal basis from the input.
      Eigen::Vector3d k = fuzz::consume_matrix<3, 1>(in);
      for (int j = 0; j < 3; ++j) k[j] = std::isfinite(k[j]) ? -std::min(std::abs(k[j]), 1e6) : 0.0;
      components.emplace_back(k, fuzz::consume_basis(in));
    } catch (const std::invalid_argument&) {
      components.emplace_back();  // V not orthonormal: a uniform component instead
    }
  }
  std::vector<double> weights(in.ConsumeIntegralInRange<std::size_t>(0, 9));
  for (double& w : weights) w = fuzz::consume_double(in);
  // Sometimes weights that do sum to 1 (and underflow-sized ones), to reach the accepted path.
  if (in.ConsumeBool() && !weights.empty()) {
    double sum = 0;
    for (double& w : weights) sum += (w = std::abs(w));
    if (std::isfinite(sum) && sum > 0)
      for (double& w : weights) w /= sum;
  }

  BinghamMixture m;
  try {
    switch (in.ConsumeIntegralInRange<int>(0, 3)) {
      case 0: m = BinghamMixture(weights, components); break;
      case 1: m = BinghamMixture::from_unnormalized(weights, components); break;
      case 2: m = BinghamMixture::from_log_weights(weights, components); break;
      default: m.assign_unnormalized(weights, components); break;
    }
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(m.size() == components.size() && m.weights().size() == m.size(), "sizes");
  double sum = 0;
  for (const double w : m.weights()) {
    fuzz_check(std::isfinite(w) && w >= 0, "weight finite and >= 0");
    sum += w;
  }
  fuzz_check(std::abs(sum - 1) <= 1e-9, "weights sum to 1");

  QuaternionArray<double> q;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector4d x = fuzz::consume_matrix<4, 1>(in);
    if (!(x.allFinite() && std::isfinite(x.norm()) && x.norm() > 1e-100)) x = Eigen::Vector4d(1, 0, 0, 0);
    q.push_back(Quaternion::from_wxyz(x.normalized()));
  }
  std::vector<double> batch(q.size());
  m.log_density(q.view(), batch);
  for (std::size_t i = 0; i < q.size(); ++i) {
    const double scalar = m.log_density(q.view()[i]);
    fuzz_check(std::isfinite(scalar), "scalar log_density finite");
    fuzz_check(std::isfinite(batch[i]), "batch log_density finite");
    fuzz_check(std::abs(batch[i] - scalar) <= 1e-6 * (1 + std::abs(scalar)) + 1e-3, "batch agrees with scalar");
  }
  fuzz_check(m.scatter().allFinite(), "scatter finite");
  return 0;
}
