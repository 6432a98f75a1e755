#pragma once
// Shared pieces of the libFuzzer targets (tests/fuzz/fuzz_*.cpp, see docs/RELIABILITY.md).
//
// Contract checked by every target: the code under test either returns a result that satisfies the
// documented postconditions (finite numbers, unit quaternions, ...) or throws std::invalid_argument.
// Anything else is a finding: a crash, a sanitizer report, a leak, a hang (libFuzzer -timeout), an
// exception of another type (escapes LLVMFuzzerTestOneInput: std::terminate), or a violated
// postcondition (fuzz_check: abort with the message).
#include <fuzzer/FuzzedDataProvider.h>

#include <Eigen/Core>
#include <Eigen/QR>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string_view>

namespace bmm::fuzz {

/// A postcondition: aborts (a libFuzzer crash, input saved) with `what` if `ok` is false.
inline void fuzz_check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz postcondition violated: %s\n", what);
    std::abort();
  }
}

inline std::string_view as_text(const std::uint8_t* data, std::size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

/// A double from the fuzzer's bytes, spread over what breaks numeric code: raw bit patterns (NaN
/// payloads, infinities, subnormals, huge values), the edge values of the library's ranges, and
/// ordinary values of the size the models use.
inline double consume_double(FuzzedDataProvider& in) {
  static constexpr double kSpecial[] = {0.0,
                                        -0.0,
                                        1.0,
                                        -1.0,
                                        0.5,
                                        -1e-300,
                                        1e-300,
                                        -1e5,
                                        -1e5 - 1,
                                        -1e12,
                                        -1.0000001e12,
                                        -1e77,
                                        1e-6,
                                        -1e-6,
                                        std::numeric_limits<double>::denorm_min(),
                                        -std::numeric_limits<double>::denorm_min(),
                                        std::numeric_limits<double>::max(),
                                        std::numeric_limits<double>::lowest(),
                                        std::numeric_limits<double>::epsilon(),
                                        std::numeric_limits<double>::infinity(),
                                        -std::numeric_limits<double>::infinity(),
                                        std::numeric_limits<double>::quiet_NaN()};
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0: {  // raw bits
      std::uint64_t bits = in.ConsumeIntegral<std::uint64_t>();
      double v;
      static_assert(sizeof v == sizeof bits);
      __builtin_memcpy(&v, &bits, sizeof v);
      return v;
    }
    case 1: return kSpecial[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kSpecial) - 1)];
    case 2: return in.ConsumeFloatingPointInRange<double>(-1e3, 1e3);
    default: return -std::exp(in.ConsumeFloatingPointInRange<double>(-30.0, 30.0));  // concentrations
  }
}

template <int R, int C>
Eigen::Matrix<double, R, C> consume_matrix(FuzzedDataProvider& in) {
  Eigen::Matrix<double, R, C> m;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < C; ++j) m(i, j) = consume_double(in);
  return m;
}

/// A 4x4 matrix that is orthonormal, nearly so (a perturbation around the constructors' tolerance),
/// or arbitrary: arbitrary doubles alone almost never pass validation and would leave the accepted
/// paths unexplored.
inline Eigen::Matrix4d consume_basis(FuzzedDataProvider& in) {
  Eigen::Matrix4d raw = consume_matrix<4, 4>(in);
  const int kind = in.ConsumeIntegralInRange<int>(0, 2);
  if (kind == 0 || !raw.allFinite()) return raw;
  Eigen::Matrix4d Q = Eigen::HouseholderQR<Eigen::Matrix4d>(raw).householderQ();
  if (kind == 2) {
    const double scale = std::pow(10.0, in.ConsumeFloatingPointInRange<double>(-12, -3));
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) Q(i, j) += scale * in.ConsumeFloatingPointInRange<double>(-1, 1);
  }
  return Q;
}

}  // namespace bmm::fuzz
