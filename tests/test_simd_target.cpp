// The run-time choice of the SIMD target (bmm/kernels/simd_target.hpp): what is reported, what
// BMM_SIMD selects or refuses, and that forcing a target reaches code compiled for its width.
#include "bmm/kernels/normalizer.hpp"
#include "bmm/kernels/simd_target.hpp"

#include "forced_simd_target.hpp"
#include "simd_dispatch.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <stdexcept>
#include <string>

namespace {

using bmm::SimdTarget;

constexpr SimdTarget kAll[] = {SimdTarget::sse2, SimdTarget::sse4, SimdTarget::avx2, SimdTarget::avx512,
                               SimdTarget::neon};

bool supported(SimdTarget t) {
  const auto s = bmm::simd_targets_supported();
  return std::find(s.begin(), s.end(), t) != s.end();
}

// Sets BMM_SIMD for a scope and restores it (and the chosen target) after.
class ScopedEnv {
 public:
  explicit ScopedEnv(const char* value) : target_(bmm::simd_target()) {
    if (const char* old = std::getenv("BMM_SIMD")) old_ = old;
    setenv("BMM_SIMD", value, 1);
  }
  ~ScopedEnv() {
    if (old_) setenv("BMM_SIMD", old_->c_str(), 1);
    else unsetenv("BMM_SIMD");
    bmm::force_simd_target(target_);
  }
  ScopedEnv(const ScopedEnv&) = delete;
  ScopedEnv& operator=(const ScopedEnv&) = delete;

 private:
  std::optional<std::string> old_;
  SimdTarget target_;
};

}  // namespace

TEST_CASE("the supported targets: the baseline first, narrowest to widest, the active one among them") {
  const auto s = bmm::simd_targets_supported();
  REQUIRE(!s.empty());
#if defined(__x86_64__)
  CHECK(s.front() == SimdTarget::sse2);
  CHECK(!supported(SimdTarget::neon));
#else
  CHECK(s.front() == SimdTarget::neon);
#endif
  CHECK(std::is_sorted(s.begin(), s.end()));
  CHECK(supported(bmm::simd_target()));
  MESSAGE("active: " << bmm::simd_target_name(bmm::simd_target()));
  for (SimdTarget t : kAll) CHECK(bmm::simd_target_name(t).size() >= 4);
}

TEST_CASE("forcing a target runs code compiled for its register width") {
  const std::size_t expected[] = {2, 2, 4, 8, 2};  // doubles a register: sse2 sse4 avx2 avx512 neon
  for (SimdTarget t : bmm::simd_targets_supported()) {
    CAPTURE(bmm::simd_target_name(t));
    CHECK(bmm::simd_double_lanes(t) == static_cast<int>(expected[static_cast<int>(t)]));
    const bmm::test::ForcedSimdTarget forced(t);
    CHECK(bmm::simd_target() == t);
  }
}

TEST_CASE("forcing an unsupported target is refused, naming it, and the active target is kept") {
  const SimdTarget before = bmm::simd_target();
  for (SimdTarget t : kAll) {
    if (supported(t)) continue;
    CAPTURE(bmm::simd_target_name(t));
    try {
      bmm::force_simd_target(t);
      FAIL("no exception");
    } catch (const std::invalid_argument& e) {
      CHECK(std::string(e.what()).find(std::string(bmm::simd_target_name(t))) != std::string::npos);
    }
    CHECK(bmm::simd_target() == before);
  }
}

TEST_CASE("BMM_SIMD selects any supported target, scalar the baseline, and refuses anything else") {
  for (SimdTarget t : bmm::simd_targets_supported()) {
    const ScopedEnv env(std::string(bmm::simd_target_name(t)).c_str());
    CHECK(bmm::simd_dispatch::choose() == t);
    CHECK(bmm::simd_target() == t);
  }
  {
    const ScopedEnv env("scalar");
    CHECK(bmm::simd_dispatch::choose() == bmm::simd_targets_supported().front());
  }
  for (const char* bad : {"avx1024", "AVX2", "sse4 ", "neon", "sse2,avx2"}) {
#if defined(__aarch64__)
    if (std::string(bad) == "neon") continue;
#endif
    CAPTURE(bad);
    const ScopedEnv env(bad);
    try {
      bmm::simd_dispatch::choose();
      FAIL("no exception");
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      CHECK(what.find("BMM_SIMD=" + std::string(bad) + ":") != std::string::npos);
      CHECK(what.find("expected one of") != std::string::npos);
    }
  }
}

TEST_CASE("every target computes the same normalization constant to rounding") {
  // The Talbot sums of log_normalizer are added in register-width order: the targets differ by
  // rounding only. Bound: 1e-14 relative (the sums' condition is ~1; observed ~1e-16).
  const Eigen::Vector3d kappas[] = {{-1, -2, -3}, {-50, -50, -0.5}, {-900, -30, -1e-3}, {0, 0, 0}};
  for (const auto& kappa : kappas) {
    CAPTURE(kappa.transpose());
    double reference = 0;
    {
      const bmm::test::ForcedSimdTarget forced(bmm::simd_targets_supported().front());
      reference = bmm::log_normalizer(kappa);
    }
    for (SimdTarget t : bmm::simd_targets_supported()) {
      CAPTURE(bmm::simd_target_name(t));
      const bmm::test::ForcedSimdTarget forced(t);
      CHECK(std::abs(bmm::log_normalizer(kappa) - reference) <= 1e-14 * std::max(1.0, std::abs(reference)));
    }
  }
}
