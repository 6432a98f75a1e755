// libFuzzer target: the maximum-likelihood fit on arbitrary inputs. fit_bingham(S) for an arbitrary
// 4x4 "scatter matrix" (and for genuine scatter matrices built from the input: symmetric, PSD, unit
// trace, degenerate ones included), fit_concentrations(m) for arbitrary eigenvalues, FitOptions with
// arbitrary values. Each either throws std::invalid_argument or returns a valid Bingham (finite
// k_i <= 0, finite log F). A std::runtime_error ("Newton did not converge") on a valid scatter matrix
// escapes and is reported: the fit promises a result for every valid input.
#include "fuzz_support.hpp"

#include "bmm/models/fit.hpp"

#include <Eigen/Eigenvalues>

#include <stdexcept>

namespace {

using namespace bmm;
using fuzz::fuzz_check;

void check_valid(const Bingham& b) {
  fuzz_check(b.kappa().allFinite() && b.kappa().maxCoeff() <= 0, "fitted kappa finite, <= 0");
  fuzz_check(std::isfinite(b.log_normalizer()), "fitted log F finite");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  FuzzedDataProvider in(data, size);
  FitOptions options;
  if (in.ConsumeBool()) {
    options.min_kappa = fuzz::consume_double(in);
    options.tolerance = fuzz::consume_double(in);
    options.max_iterations = in.ConsumeIntegralInRange<int>(-1, 200);
  }
  const bool options_valid = options.IsValid();

  Eigen::Matrix4d S;
  switch (in.ConsumeIntegralInRange<int>(0, 2)) {
    case 0: S = fuzz::consume_matrix<4, 4>(in); break;  // anything
    case 1: {  // a genuine scatter matrix: V diag(m) V^T, m >= 0 summing to 1 (zeros allowed)
      Eigen::Vector4d m = fuzz::consume_matrix<4, 1>(in);
      for (int i = 0; i < 4; ++i) m[i] = std::isfinite(m[i]) ? std::abs(m[i]) : 0.0;
      if (!(m.sum() > 0 && std::isfinite(m.sum()))) m = Eigen::Vector4d(0, 0, 0, 1);
      m /= m.sum();
      Eigen::Matrix4d V = fuzz::consume_basis(in);
      if (!V.allFinite()) V.setIdentity();
      V = Eigen::HouseholderQR<Eigen::Matrix4d>(V).householderQ();
      S = V * m.asDiagonal() * V.transpose();
      S = (0.5 * (S + S.transpose())).eval();
      break;
    }
    default: {  // scatter of a few quaternions from the input (identical or antipodal points included)
      S.setZero();
      const int n = in.ConsumeIntegralInRange<int>(1, 6);
      for (int i = 0; i < n; ++i) {
        Eigen::Vector4d x = fuzz::consume_matrix<4, 1>(in);
        if (!(x.allFinite() && std::isfinite(x.norm()) && x.norm() > 1e-100)) x = Eigen::Vector4d(1, 0, 0, 0);
        x.normalize();
        S += x * x.transpose() / n;
      }
      break;
    }
  }
  try {
    check_valid(fit_bingham(S, options));
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error& e) {
    // Only acceptable when the options themselves limit Newton (max_iterations tiny, tolerance 0).
    fuzz_check(!options_valid || options.max_iterations < 100 || options.tolerance < 1e-11,
               "fit_bingham: Newton failed on a valid scatter matrix with default-strength options");
  }

  const Eigen::Vector3d m = fuzz::consume_matrix<3, 1>(in);
  try {
    const Eigen::Vector3d k = fit_concentrations(m, options);
    fuzz_check(k.allFinite() && k.maxCoeff() <= 0, "fit_concentrations finite, <= 0");
  } catch (const std::invalid_argument&) {
  } catch (const std::runtime_error&) {
    fuzz_check(!options_valid || options.max_iterations < 100 || options.tolerance < 1e-11,
               "fit_concentrations: Newton failed on valid eigenvalues with default-strength options");
  }
  return 0;
}
