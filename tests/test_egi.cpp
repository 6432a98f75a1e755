// EGI histograms (bmm/experiments/egi.hpp): the equal-area grid, normalization, the uniform distribution
// against its analytic density 1/(4 pi), the peak of a concentrated Bingham at R(mode) p, and a
// general Bingham against an independent importance-sampling estimate of every bin's probability.
#include "bmm/experiments/egi.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace {

using bmm::Bingham;
using bmm::EgiGrid;
using bmm::EgiHistogram;
using bmm::EgiOptions;
using bmm::test::basis_with_mode;

constexpr double kPi = std::numbers::pi;

// The rotation matrix of a unit quaternion (w, x, y, z), written out (independent of the library's
// quaternion code).
Eigen::Matrix3d rotation_matrix(double w, double x, double y, double z) {
  Eigen::Matrix3d R;
  R << 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),  //
      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),   //
      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y);
  return R;
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) * 180 / kPi;
}

}  // namespace

TEST_CASE("EGI grid: equal solid angles, bin_of inverts bin_center, edges fold inward") {
  const EgiGrid g{.longitude_bins = 12, .latitude_bins = 7};
  CHECK(g.bin_solid_angle() * static_cast<double>(g.size()) == doctest::Approx(4 * kPi).epsilon(1e-15));
  for (std::size_t r = 0; r < g.latitude_bins; ++r)
    for (std::size_t c = 0; c < g.longitude_bins; ++c) {
      const Eigen::Vector3d u = g.bin_center(r, c);
      CHECK(u.norm() == doctest::Approx(1).epsilon(1e-14));
      CHECK(g.bin_of(u) == r * g.longitude_bins + c);
    }
  // North pole: row 0; south pole: last row; longitude pi (x < 0, y = 0): last column.
  CHECK(g.bin_of(Eigen::Vector3d(0, 0, 1)) / g.longitude_bins == 0);
  CHECK(g.bin_of(Eigen::Vector3d(0, 0, -1)) / g.longitude_bins == g.latitude_bins - 1);
  CHECK(g.bin_of(Eigen::Vector3d(-1, 0, 0)) % g.longitude_bins == g.longitude_bins - 1);
  // The band boundaries are equal steps of z: z = 1 - 2/7 - 1e-9 is in row 1, + 1e-9 in row 0.
  const double z = 1 - 2.0 / 7;
  const double s = std::sqrt(1 - z * z);
  CHECK(g.bin_of(Eigen::Vector3d(s, 0, z + 1e-9)) / g.longitude_bins == 0);
  CHECK(g.bin_of(Eigen::Vector3d(s, 0, z - 1e-9)) / g.longitude_bins == 1);

  CHECK_FALSE(EgiGrid{.longitude_bins = 0, .latitude_bins = 5}.IsValid());
  CHECK_FALSE(EgiGrid{.longitude_bins = 5, .latitude_bins = 0}.IsValid());
  CHECK_FALSE(EgiGrid{.longitude_bins = 1 << 14, .latitude_bins = 1 << 13}.IsValid());
}

TEST_CASE("EGI: the histogram of a mixture integrates to 1 and counts every sample") {
  const Eigen::Vector4d q1 = Eigen::Vector4d(1, 0.2, -0.3, 0.1).normalized();
  const Eigen::Vector4d q2 = Eigen::Vector4d(0.2, 1, 0.4, -0.5).normalized();
  const bmm::BinghamMixture m({0.3, 0.7}, {Bingham({-200, -50, -5}, basis_with_mode(q1)),
                                           Bingham({-30, -30, -30}, basis_with_mode(q2))});
  EgiOptions o;
  o.samples = 50000;
  o.seed = 11;
  o.grid = {.longitude_bins = 90, .latitude_bins = 45};
  const EgiHistogram h = bmm::egi(m, o);
  std::uint64_t total = 0;
  double integral = 0;
  for (std::size_t b = 0; b < h.counts.size(); ++b) {
    total += h.counts[b];
    integral += h.density[b] * h.grid.bin_solid_angle();
  }
  CHECK(total == o.samples);
  CHECK(integral == doctest::Approx(1).epsilon(1e-12));
  CHECK(h.point.norm() == doctest::Approx(1).epsilon(1e-15));
  CHECK(h.point.x() == doctest::Approx(1 / std::sqrt(3.0)));
  // Deterministic for the seed, different for another.
  CHECK(bmm::egi(m, o).counts == h.counts);
  o.seed = 12;
  CHECK(bmm::egi(m, o).counts != h.counts);
}

TEST_CASE("EGI of the uniform Bingham: every bin 1/(4 pi) within the binomial error") {
  // Uniform rotations move p uniformly over S^2, so count_b ~ Binomial(n, 1/B). Critical value:
  // |z| < 4.5 per bin (two-sided p = 6.8e-6), over B = 288 bins a family-wise false-alarm rate
  // below 2e-3 (Bonferroni).
  EgiOptions o;
  o.samples = 200000;
  o.seed = 3;
  o.grid = {.longitude_bins = 24, .latitude_bins = 12};
  const EgiHistogram h = bmm::egi(Bingham::uniform(), o);
  const double B = static_cast<double>(h.grid.size());
  const double n = static_cast<double>(o.samples);
  const double sd = std::sqrt(n * (1 / B) * (1 - 1 / B));
  double max_z = 0;
  for (std::size_t b = 0; b < h.counts.size(); ++b) {
    max_z = std::max(max_z, std::abs((static_cast<double>(h.counts[b]) - n / B) / sd));
    // The same statement for the density: |f_b - 1/(4 pi)| < 4.5 sd / (n Omega).
    CHECK(std::abs(h.density[b] - 1 / (4 * kPi)) < 4.5 * sd / (n * h.grid.bin_solid_angle()));
  }
  MESSAGE("uniform EGI: max |z| over ", h.counts.size(), " bins = ", max_z);
  CHECK(max_z < 4.5);
}

TEST_CASE("EGI of a concentrated Bingham: the peak bin is at R(mode) p") {
  // K = -2000 (1, 1, 1): rotation angles of ~2 deg; bins of 5 deg in longitude and ~3.2 deg in
  // latitude near the equator. The peak bin's centre must lie within one bin diagonal (6 deg) of
  // R(mode) p.
  EgiOptions o;
  o.samples = 100000;
  o.seed = 5;
  o.grid = {.longitude_bins = 72, .latitude_bins = 36};
  for (const Eigen::Vector4d& mode_raw : {Eigen::Vector4d(1, 0, 0, 0), Eigen::Vector4d(0.9, 0.1, -0.35, 0.5),
                                          Eigen::Vector4d(0.3, -0.6, 0.2, 0.7)}) {
    const Eigen::Vector4d mode = mode_raw.normalized();
    const EgiHistogram h = bmm::egi(Bingham({-2000, -2000, -2000}, basis_with_mode(mode)), o);
    const Eigen::Vector3d target = rotation_matrix(mode[0], mode[1], mode[2], mode[3]) * h.point;
    const std::size_t peak = h.peak_bin();
    const Eigen::Vector3d centre = h.grid.bin_center(peak / h.grid.longitude_bins, peak % h.grid.longitude_bins);
    CAPTURE(mode.transpose());
    CHECK(angle_deg(centre, target) < 6.0);
  }
  // The paper's Fig. 1 (mode at the identity, k3 < 0): the peak is at p itself.
  Eigen::Matrix4d V;
  V << 0, 0, 0, 1,  //
      1, 0, 0, 0,   //
      0, 1, 0, 0,   //
      0, 0, 1, 0;
  const EgiHistogram h = bmm::egi(Bingham({-900, -900, -480}, V), o);
  const std::size_t peak = h.peak_bin();
  CHECK(angle_deg(h.grid.bin_center(peak / h.grid.longitude_bins, peak % h.grid.longitude_bins), h.point) < 6.0);
}

TEST_CASE("EGI of a general Bingham matches an independent importance-sampling estimate per bin") {
  // Independent estimate of P_b = P(R(q) p in bin b): uniform quaternions q_i (normalized Gaussian
  // 4-vectors, std::mt19937_64), weights w_i = exp(q_i^T A q_i) (A = V diag(K, 0) V^T, unnormalized),
  // rotated by the explicit rotation matrix, P_b = sum_{i in b} w_i / sum_i w_i. Its variance is
  // estimated by the delta method, sum_i w_i^2 (1_b(q_i) - P_b)^2 / (sum_i w_i)^2; the EGI's by
  // P_b (1 - P_b) / n. Critical value |z| < 4.0 per bin (p = 6.3e-5), 32 bins: family-wise < 2.1e-3.
  const Eigen::Vector4d mode = Eigen::Vector4d(0.8, -0.3, 0.4, 0.33).normalized();
  const Eigen::Matrix4d V = basis_with_mode(mode);
  const Eigen::Vector3d kappa(-8, -4, -1);
  const Bingham b(kappa, V);
  EgiOptions o;
  o.samples = 400000;
  o.seed = 21;
  o.grid = {.longitude_bins = 8, .latitude_bins = 4};
  const EgiHistogram h = bmm::egi(b, o);

  const Eigen::Matrix4d A = V * Eigen::Vector4d(kappa[0], kappa[1], kappa[2], 0).asDiagonal() * V.transpose();
  std::mt19937_64 rng(2024);
  std::normal_distribution<double> normal;
  const std::size_t m = 400000;
  std::vector<double> weight(m);
  std::vector<std::size_t> bin(m);
  std::vector<double> bin_weight(o.grid.size(), 0);
  double total = 0;
  for (std::size_t i = 0; i < m; ++i) {
    Eigen::Vector4d q(normal(rng), normal(rng), normal(rng), normal(rng));
    q.normalize();
    weight[i] = std::exp(q.dot(A * q));
    bin[i] = o.grid.bin_of(rotation_matrix(q[0], q[1], q[2], q[3]) * h.point);
    bin_weight[bin[i]] += weight[i];
    total += weight[i];
  }
  double max_z = 0;
  for (std::size_t k = 0; k < o.grid.size(); ++k) {
    const double p_is = bin_weight[k] / total;
    double var_is = 0;
    for (std::size_t i = 0; i < m; ++i) {
      const double d = (bin[i] == k ? 1.0 : 0.0) - p_is;
      var_is += weight[i] * weight[i] * d * d;
    }
    var_is /= total * total;
    const double p_egi = h.density[k] * h.grid.bin_solid_angle();
    const double var_egi = p_is * (1 - p_is) / static_cast<double>(o.samples);
    max_z = std::max(max_z, std::abs(p_egi - p_is) / std::sqrt(var_egi + var_is));
  }
  MESSAGE("EGI vs importance sampling: max |z| over ", o.grid.size(), " bins = ", max_z);
  CHECK(max_z < 4.0);
}

TEST_CASE("EGI: invalid input is rejected with the reason") {
  bmm::QuaternionArray<double> none;
  CHECK_THROWS_AS(bmm::egi_histogram(none.view(), Eigen::Vector3d::Ones()), std::invalid_argument);
  bmm::QuaternionArray<double> one(1);
  one.set(0, {1, 0, 0, 0});
  CHECK_THROWS_WITH_AS(bmm::egi_histogram(one.view(), Eigen::Vector3d::Zero()), doctest::Contains("nonzero"),
                       std::invalid_argument);
  CHECK_THROWS_AS(bmm::egi_histogram(one.view(), Eigen::Vector3d(NAN, 0, 1)), std::invalid_argument);
  CHECK_THROWS_AS(bmm::egi_histogram(one.view(), Eigen::Vector3d::UnitX(), EgiGrid{.longitude_bins = 0}),
                  std::invalid_argument);
  // One rotation of the identity: all mass in the bin of p.
  const EgiHistogram h = bmm::egi_histogram(one.view(), Eigen::Vector3d(0, 0, 2), EgiGrid{.longitude_bins = 4, .latitude_bins = 2});
  CHECK(h.counts[h.grid.bin_of(Eigen::Vector3d::UnitZ())] == 1);
  CHECK(h.density[h.peak_bin()] == doctest::Approx(1 / h.grid.bin_solid_angle()));

  EgiOptions o;
  o.samples = 0;
  CHECK_FALSE(o.IsValid());
  CHECK_THROWS_AS(bmm::egi(Bingham::uniform(), o), std::invalid_argument);
  o.samples = 10;
  o.point = Eigen::Vector3d::Zero();
  CHECK(o.validate().find("point") != std::string::npos);
  CHECK_THROWS_AS(bmm::egi(bmm::BinghamMixture(), EgiOptions{}), std::logic_error);
}
