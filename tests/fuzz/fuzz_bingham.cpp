// libFuzzer target: the Bingham constructors and the closed forms fed with arbitrary doubles.
// Bingham(kappa, V), Bingham::from_parameter_matrix(A), log_normalizer(_derivatives)(kappa) either
// throw std::invalid_argument or give finite results: sorted k_i <= 0, orthonormal V, finite log F,
// moments in [0, 1] summing to 1; and on two accepted Binghams multiply / kl_divergence / entropy /
// log_density are finite (kl >= 0 up to rounding).
#include "fuzz_support.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"

#include <optional>
#include <stdexcept>

namespace {

using namespace bmm;
using fuzz::fuzz_check;

void check_valid(const Bingham& b) {
  const auto& k = b.kappa();
  fuzz_check(k.allFinite() && k[0] <= k[1] && k[1] <= k[2] && k[2] <= 0, "kappa sorted, finite, <= 0");
  fuzz_check((b.basis().transpose() * b.basis() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() <= 1e-12,
             "V orthonormal");
  fuzz_check(std::isfinite(b.log_normalizer()), "log F finite");
  const auto& m = b.moments();
  fuzz_check(m.allFinite() && m.minCoeff() >= -1e-12 && m.maxCoeff() <= 1 + 1e-12 && std::abs(m.sum() - 1) <= 1e-9,
             "moments in [0, 1], sum 1");
  fuzz_check(std::isfinite(b.entropy()), "entropy finite");
}

std::optional<Bingham> consume_bingham(FuzzedDataProvider& in) {
  try {
    if (in.ConsumeBool()) {
      const Eigen::Vector3d k = fuzz::consume_matrix<3, 1>(in);
      return Bingham(k, fuzz::consume_basis(in));
    }
    Eigen::Matrix4d A = fuzz::consume_matrix<4, 4>(in);
    if (in.ConsumeBool()) A = (0.5 * (A + A.transpose())).eval();  // symmetric (if it does not overflow)
    return Bingham::from_parameter_matrix(A);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);

  const Eigen::Vector3d k = fuzz::consume_matrix<3, 1>(in);
  try {
    const NormalizerDerivatives d = log_normalizer_derivatives(k, in.ConsumeBool());
    fuzz_check(std::isfinite(d.log_F) && d.dlog_F.allFinite() && d.hess_log_F.allFinite(), "normalizer finite");
    fuzz_check(std::abs(d.dlog_F.sum() - 1) <= 1e-9, "dlogF sums to 1");
    fuzz_check(log_normalizer(k) == d.log_F, "log_normalizer == derivatives' log F");
  } catch (const std::invalid_argument&) {
  }

  const std::optional<Bingham> a = consume_bingham(in), b = consume_bingham(in);
  if (a) check_valid(*a);
  if (b) check_valid(*b);
  if (a && b) {
    try {
      const BinghamProduct p = multiply(*a, *b);
      check_valid(p.product);
      fuzz_check(std::isfinite(p.log_integral), "product log integral finite");
    } catch (const std::invalid_argument&) {
      // the summed concentrations may leave the normalizer's supported range
    }
    const double kl = kl_divergence(*a, *b);
    fuzz_check(std::isfinite(kl) && kl >= -1e-6 * (1 + std::abs(a->log_normalizer()) + std::abs(b->log_normalizer())),
               "kl finite and >= 0");
    Eigen::Vector4d x = fuzz::consume_matrix<4, 1>(in);
    if (x.allFinite() && x.norm() > 1e-100 && std::isfinite(x.norm())) {
      x.normalize();
      fuzz_check(std::isfinite(a->log_density(x)), "log_density finite at a unit quaternion");
    }
  }
  return 0;
}
