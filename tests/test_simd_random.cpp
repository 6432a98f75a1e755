// The SIMD random streams of kernels/internal/simd_random.hpp (a private header, through bmm_test_internal).
//
// This program is compiled at the baseline architecture (x86-64: SSE2, 2 lanes per register; aarch64:
// NEON) and, as test_simd_random_sse4, _avx2 and _avx512, once more with each x86 target's flags
// where the building CPU runs them (tests/CMakeLists.txt): every target's multiply, shifts and
// compress. The library's own per-target instantiations are checked end to end in
// tests/test_sampling.cpp: at K = 0 the exact sampler's output is rebuilt from pcg-cpp streams.
//
// References: pcg-cpp's pcg32 (bit-for-bit), the scalar double form of every transform on the
// same bits (std::log, std::sqrt, std::sin, std::cos), and the known laws of U(0, 1), N(0, 1) and
// of a coordinate of a uniform point of S^3. Every generator is seeded; critical values stated.
#include "simd_random.hpp"

#include <doctest/doctest.h>
#include <pcg_random.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <vector>

namespace {

using Arch = xsimd::default_arch;
using Rng = bmm::simd::Pcg32Batch<Arch>;
using U64 = xsimd::batch<std::uint64_t, Arch>;
using D = xsimd::batch<double, Arch>;
constexpr std::size_t W = Rng::width;

// 5 sigma two-sided: 5.7e-7 per comparison (a few dozen comparisons here).
constexpr double kSigmas = 5.0;
// Kolmogorov-Smirnov: P(sqrt(n) D_n > 2.5) ~ 2 exp(-2 * 2.5^2) = 7.5e-6 (asymptotic law).
constexpr double kKsCritical = 2.5;
// The reference angles 2 pi u in long double (x86: 64-bit mantissa), so that their rounding does
// not hide the SIMD transform's own error.
constexpr long double kTwoPi = 2 * std::numbers::pi_v<long double>;

std::array<std::uint64_t, W> lanes(const U64& v) {
  alignas(64) std::array<std::uint64_t, W> a;
  v.store_aligned(a.data());
  return a;
}
std::array<double, W> lanes(const D& v) {
  alignas(64) std::array<double, W> a;
  v.store_aligned(a.data());
  return a;
}

/// The scalar reference of the uniform transform: k = (a << 20) | (b >> 12), U = (2k + 1) 2^-53.
double reference_uniform(pcg32& g) {
  const std::uint64_t a = g(), b = g();
  const std::uint64_t k = (a << 20) | (b >> 12);
  return static_cast<double>(2 * k + 1) * 0x1p-53;
}

template <class Cdf>
double ks_statistic(std::vector<double> values, const Cdf& cdf) {
  std::sort(values.begin(), values.end());
  const double n = static_cast<double>(values.size());
  double d = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double f = cdf(values[i]);
    d = std::max({d, f - static_cast<double>(i) / n, static_cast<double>(i + 1) / n - f});
  }
  return std::sqrt(n) * d;
}

/// Mean, variance and KS distance of `u` against U(0, 1). SE of the mean sqrt(1/12 / n); of the
/// variance sqrt((1/80 - 1/144) / n) (mu4 = 1/80).
void check_uniform_law(const std::vector<double>& u) {
  const double n = static_cast<double>(u.size());
  double mean = 0, var = 0;
  for (double v : u) mean += v;
  mean /= n;
  for (double v : u) var += (v - mean) * (v - mean);
  var /= n - 1;
  CHECK(std::abs(mean - 0.5) < kSigmas * std::sqrt(1.0 / 12.0 / n));
  CHECK(std::abs(var - 1.0 / 12.0) < kSigmas * std::sqrt((1.0 / 80.0 - 1.0 / 144.0) / n));
  CHECK(ks_statistic(u, [](double x) { return x; }) < kKsCritical);
}

}  // namespace

TEST_CASE("every SIMD PCG lane is pcg-cpp's pcg32(seed, first_stream + j), bit for bit") {
  struct Case {
    std::uint64_t seed, first_stream;
  };
  // Includes stream numbers beyond 2^63 (pcg32 drops the top bit: inc = 2 stream + 1) and a
  // first_stream whose lanes wrap around 2^64.
  const std::vector<Case> cases = {{0, 0},
                                   {42, 7},
                                   {0xdeadbeefcafef00dULL, 123456789},
                                   {1, (std::uint64_t{1} << 63) + 3},
                                   {99, ~std::uint64_t{0} - 1},
                                   {~std::uint64_t{0}, std::uint64_t{5} << 32}};
  for (const Case& c : cases) {
    Rng rng(c.seed, c.first_stream);
    std::vector<pcg32> reference;
    for (std::size_t j = 0; j < W; ++j) reference.emplace_back(c.seed, c.first_stream + j);
    std::size_t mismatches = 0;
    for (int step = 0; step < 10000; ++step) {
      const auto out = lanes(rng.next32());
      for (std::size_t j = 0; j < W; ++j) mismatches += out[j] != static_cast<std::uint64_t>(reference[j]());
    }
    INFO("seed ", c.seed, " first_stream ", c.first_stream);
    CHECK(mismatches == 0);
    // The 52-bit draws are two consecutive outputs.
    std::size_t bit_mismatches = 0;
    for (int step = 0; step < 1000; ++step) {
      const auto bits = lanes(rng.next52());
      for (std::size_t j = 0; j < W; ++j) {
        const std::uint64_t a = reference[j](), b = reference[j]();
        bit_mismatches += bits[j] != ((a << 20) | (b >> 12));
      }
    }
    CHECK(bit_mismatches == 0);
  }
  // Streams 2^63 apart are the same pcg32 stream (the documented 63-bit stream space).
  Rng a(5, 17), b(5, (std::uint64_t{1} << 63) + 17);
  CHECK(lanes(a.next32()) == lanes(b.next32()));
}

TEST_CASE("SIMD uniforms are (2k + 1) 2^-53 exactly: in (0, 1), never 0 or 1, with U(0, 1) moments") {
  // The extreme bit patterns map to the extreme values.
  const auto lo = lanes(bmm::simd::uniform_from_bits52<Arch>(U64(0)));
  const auto hi = lanes(bmm::simd::uniform_from_bits52<Arch>(U64((std::uint64_t{1} << 52) - 1)));
  for (std::size_t j = 0; j < W; ++j) {
    CHECK(lo[j] == 0x1p-53);
    CHECK(hi[j] == 1.0 - 0x1p-53);
  }
  const std::size_t rounds = (std::size_t{1} << 20) / W;
  Rng rng(2024, 11);
  std::vector<pcg32> reference;
  for (std::size_t j = 0; j < W; ++j) reference.emplace_back(2024, 11 + j);
  std::vector<double> u;
  u.reserve(rounds * W);
  std::size_t mismatches = 0, outside = 0;
  for (std::size_t r = 0; r < rounds; ++r) {
    const auto v = lanes(bmm::simd::uniform(rng));
    for (std::size_t j = 0; j < W; ++j) {
      mismatches += v[j] != reference_uniform(reference[j]);
      outside += !(v[j] > 0.0 && v[j] < 1.0);
      u.push_back(v[j]);
    }
  }
  CHECK(mismatches == 0);
  CHECK(outside == 0);
  check_uniform_law(u);
}

TEST_CASE("SIMD 32-bit uniforms are (k + 1/2) 2^-32 + 2^-53 from one step: in (0, 1), U(0, 1) moments") {
  const std::size_t rounds = (std::size_t{1} << 20) / W;
  Rng rng(2025, 3);
  std::vector<pcg32> reference;
  for (std::size_t j = 0; j < W; ++j) reference.emplace_back(2025, 3 + j);
  std::vector<double> u;
  u.reserve(rounds * W);
  std::size_t mismatches = 0, outside = 0;
  for (std::size_t r = 0; r < rounds; ++r) {
    const auto v = lanes(bmm::simd::uniform32(rng));
    for (std::size_t j = 0; j < W; ++j) {
      const std::uint64_t k = reference[j]();
      mismatches += v[j] != (static_cast<double>(k) + 0.5) * 0x1p-32 + 0x1p-53;
      outside += !(v[j] >= 0x1p-33 && v[j] <= 1 - 0x1p-33);
      u.push_back(v[j]);
    }
  }
  CHECK(mismatches == 0);
  CHECK(outside == 0);
  check_uniform_law(u);
}

TEST_CASE("SIMD Box-Muller normals match the scalar double transform and have the N(0 1) law") {
  const std::size_t rounds = (std::size_t{1} << 19) / W;  // 2^20 normals
  Rng rng(7, 1000);
  std::vector<pcg32> reference;
  for (std::size_t j = 0; j < W; ++j) reference.emplace_back(7, 1000 + j);
  std::vector<double> z;
  z.reserve(2 * rounds * W);
  double max_error = 0;
  for (std::size_t r = 0; r < rounds; ++r) {
    const auto [a, b] = bmm::simd::normal_pair(rng);
    const auto za = lanes(a), zb = lanes(b);
    for (std::size_t j = 0; j < W; ++j) {
      const double u1 = reference_uniform(reference[j]), u2 = reference_uniform(reference[j]);
      const double radius = std::sqrt(-2.0 * std::log(u1));
      const long double angle = kTwoPi * u2;
      max_error = std::max({max_error, std::abs(za[j] - radius * static_cast<double>(std::cos(angle))),
                            std::abs(zb[j] - radius * static_cast<double>(std::sin(angle)))});
      z.push_back(za[j]);
      z.push_back(zb[j]);
    }
  }
  // |z| <= 8.57; xsimd's log and sqrt and sincos_2pi are within a few ulp: 1e-14 absolute is
  // ~10 ulp at the largest |z| (the reference angle in long double; measured max by INFO).
  INFO("max |SIMD - scalar| = ", max_error);
  CHECK(max_error < 1e-14);
  const double n = static_cast<double>(z.size());
  double m1 = 0, m2 = 0, m4 = 0;
  for (double v : z) {
    m1 += v;
    m2 += v * v;
    m4 += v * v * v * v;
  }
  m1 /= n;
  m2 /= n;
  m4 /= n;
  // Var z = 1, Var z^2 = 2, Var z^4 = 105 - 9 = 96.
  CHECK(std::abs(m1) < kSigmas * std::sqrt(1.0 / n));
  CHECK(std::abs(m2 - 1.0) < kSigmas * std::sqrt(2.0 / n));
  CHECK(std::abs(m4 - 3.0) < kSigmas * std::sqrt(96.0 / n));
  CHECK(ks_statistic(z, [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); }) < kKsCritical);
}

TEST_CASE("SIMD uniform points of S^3 match the scalar transform and are uniform on the sphere") {
  const std::size_t rounds = (std::size_t{1} << 19) / W;
  Rng rng(31337, 5);
  std::vector<pcg32> reference;
  for (std::size_t j = 0; j < W; ++j) reference.emplace_back(31337, 5 + j);
  std::array<std::vector<double>, 4> x;
  double max_error = 0, max_norm_error = 0;
  for (std::size_t r = 0; r < rounds; ++r) {
    const auto p = bmm::simd::sphere3(rng);
    const auto c = p.coordinates();
    const std::array<std::array<double, W>, 4> v = {lanes(c[0]), lanes(c[1]), lanes(c[2]), lanes(c[3])};
    for (std::size_t j = 0; j < W; ++j) {
      const double rho = reference_uniform(reference[j]);
      const long double t1 = kTwoPi * reference_uniform(reference[j]);
      const long double t2 = kTwoPi * reference_uniform(reference[j]);
      const double a = std::sqrt(rho), b = std::sqrt(1.0 - rho);
      const std::array<double, 4> e = {a * static_cast<double>(std::cos(t1)), a * static_cast<double>(std::sin(t1)),
                                       b * static_cast<double>(std::cos(t2)), b * static_cast<double>(std::sin(t2))};
      double norm2 = 0;
      for (int i = 0; i < 4; ++i) {
        max_error = std::max(max_error, std::abs(v[i][j] - e[i]));
        norm2 += v[i][j] * v[i][j];
        x[i].push_back(v[i][j]);
      }
      max_norm_error = std::max(max_norm_error, std::abs(norm2 - 1.0));
    }
  }
  INFO("max |SIMD - scalar| = ", max_error, ", max | |x|^2 - 1 | = ", max_norm_error);
  CHECK(max_error < 1e-15);
  CHECK(max_norm_error < 1e-15);
  const double n = static_cast<double>(x[0].size());
  // Uniform on S^3: E x_i^2 = 1/4, E x_i^4 = 3 / (4 * 6) = 1/8 (Var x_i^2 = 1/16, Var x_i^4 =
  // E x^8 - 1/64 = 105 / (4 6 8 10) - 1/64 = 1/18.29 - 1/64), E x_i^2 x_j^2 = 1/24 (i != j).
  const double var4 = 105.0 / 1920.0 - 1.0 / 64.0;
  for (int i = 0; i < 4; ++i) {
    double m2 = 0, m4 = 0, cross = 0;
    for (std::size_t k = 0; k < x[i].size(); ++k) {
      const double s = x[i][k] * x[i][k];
      m2 += s;
      m4 += s * s;
      cross += s * x[(i + 1) % 4][k] * x[(i + 1) % 4][k];
    }
    m2 /= n;
    m4 /= n;
    cross /= n;
    INFO("coordinate ", i, ": E x^2 ", m2, " E x^4 ", m4, " E x_i^2 x_j^2 ", cross);
    CHECK(std::abs(m2 - 0.25) < kSigmas * std::sqrt(1.0 / 16.0 / n));
    CHECK(std::abs(m4 - 0.125) < kSigmas * std::sqrt(var4 / n));
    // Var(x_i^2 x_j^2) <= E x_i^4 x_j^4 = 9 / 1920 (Dirichlet moments on S^3).
    CHECK(std::abs(cross - 1.0 / 24.0) < kSigmas * std::sqrt(9.0 / 1920.0 / n));
    // One coordinate of a uniform point of S^3 has density (2 / pi) sqrt(1 - x^2) on [-1, 1].
    const double ks = ks_statistic(x[i], [](double v) {
      v = std::clamp(v, -1.0, 1.0);
      return 0.5 + (v * std::sqrt(1.0 - v * v) + std::asin(v)) / std::numbers::pi;
    });
    INFO("sqrt(n) D = ", ks);
    CHECK(ks < kKsCritical);
  }
}

TEST_CASE("lane_bits sets bit j for a true lane j") {
  alignas(64) double values[W];
  for (std::size_t pattern = 0; pattern < (std::size_t{1} << W); ++pattern) {
    for (std::size_t j = 0; j < W; ++j) values[j] = (pattern >> j) & 1u ? 1.0 : -1.0;
    const D v = D::load_aligned(values);
    CHECK(bmm::simd::lane_bits<Arch>(v > D(0.0)) == pattern);
  }
}

TEST_CASE("compress_store writes the masked lanes in lane order, bit for bit, and zeros after them") {
  alignas(64) double values[W];
  for (std::size_t j = 0; j < W; ++j) values[j] = 1.0 / static_cast<double>(3 + j);  // distinct, non-zero
  const D v = D::load_aligned(values);
  for (std::uint32_t pattern = 0; pattern < (std::uint32_t{1} << W); ++pattern) {
    double out[W];
    std::fill(out, out + W, 7.0);
    bmm::simd::compress_store<Arch>(v, pattern, out);
    std::size_t k = 0;
    for (std::size_t j = 0; j < W; ++j)
      if ((pattern >> j) & 1u) CHECK(out[k++] == values[j]);
    for (; k < W; ++k) CHECK(out[k] == 0.0);
  }
}

TEST_CASE("sincos_2pi matches sin and cos of 2 pi u within 1.5 ulp of 1, octant edges included") {
  // The reference is long double (64-bit mantissa: 2 pi u and sin/cos to ~1e-19), so the
  // difference is sincos_2pi's own error; 3.3e-16 = 1.5 ulp of 1.
  std::vector<double> u;
  for (int k = 0; k <= 8; ++k) {
    const double edge = k / 8.0;
    for (double d : {-3 * 0x1p-53, -0x1p-53, 0.0, 0x1p-53, 3 * 0x1p-53})
      if (edge + d > 0 && edge + d < 1) u.push_back(edge + d);
  }
  pcg32 g(123, 4);
  for (int i = 0; i < (1 << 20); ++i) u.push_back(reference_uniform(g));
  while (u.size() % W != 0) u.push_back(0.5);
  double max_error = 0;
  for (std::size_t i = 0; i < u.size(); i += W) {
    const auto [s, c] = bmm::simd::sincos_2pi<Arch>(D::load_unaligned(u.data() + i));
    const auto sv = lanes(s), cv = lanes(c);
    for (std::size_t j = 0; j < W; ++j) {
      const long double angle = kTwoPi * u[i + j];
      max_error = std::max({max_error, std::abs(sv[j] - static_cast<double>(std::sin(angle))),
                            std::abs(cv[j] - static_cast<double>(std::cos(angle)))});
    }
  }
  INFO("max error ", max_error);
  CHECK(max_error < 3.3e-16);
}
