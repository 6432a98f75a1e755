// Baselines (bmm/engine/baselines.hpp): the super-Fibonacci rotation grid is near-uniform (cap fractions
// against the exact SO(3) volume, nearest-point distances of random rotations against the stated
// spacing), Markley's average is the stationary maximizer of sum (q . z)^2, and the histogram filter's
// log posterior is the sum of the scalar measurement log-densities, its MAP the brute-force arg-max.
#include "bmm/engine/baselines.hpp"
#include "bmm/kernels/random.hpp"
#include "bmm/models/measurement_models.hpp"

#include <Eigen/Eigenvalues>
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <span>
#include <vector>

using namespace bmm;

namespace {

// Seeded uniform rotations: four standard normals, normalized.
std::vector<Quaternion> random_rotations(std::size_t n, std::uint64_t seed) {
  std::vector<double> g(4 * n);
  fill_standard_normal(seed, 0, g);
  std::vector<Quaternion> q;
  for (std::size_t i = 0; i < n; ++i) q.push_back(Quaternion(g[4 * i], g[4 * i + 1], g[4 * i + 2], g[4 * i + 3]).normalized());
  return q;
}

}  // namespace

TEST_CASE("rotation_grid: ~G unit rotations with w >= 0, near-uniform on SO(3)") {
  const std::size_t G = 300000;
  const QuaternionArray<double> grid = rotation_grid(G);
  // The kept half of the 2G spiral points: within 0.1% of G.
  CHECK(std::abs(static_cast<double>(grid.size()) - static_cast<double>(G)) < 0.001 * G);
  for (std::size_t k = 0; k < grid.size(); k += 997) {
    CHECK(grid[k].w >= 0);
    CHECK(std::abs(grid[k].norm() - 1) < 1e-14);
  }
  // Fraction of rotations within angle theta of a reference u: for the uniform (Haar) measure it is
  // (theta - sin theta) / pi. Against three references, two angles; a uniform random set of this size
  // would deviate by ~sqrt(p (1-p) / G) ~ 7e-4; the lattice does better than that.
  const std::vector<Quaternion> refs = {Quaternion(1, 0, 0, 0), Quaternion(0.5, 0.5, -0.5, 0.5),
                                        Quaternion(0.3, -0.1, 0.9, std::sqrt(1 - 0.09 - 0.01 - 0.81))};
  for (const Quaternion& u : refs)
    for (double theta : {std::numbers::pi / 2, std::numbers::pi / 6}) {
      const double c = std::cos(theta / 2);
      std::size_t inside = 0;
      for (std::size_t k = 0; k < grid.size(); ++k) inside += std::abs(grid[k].dot(u)) > c;
      const double fraction = static_cast<double>(inside) / static_cast<double>(grid.size());
      const double expected = (theta - std::sin(theta)) / std::numbers::pi;
      CHECK(std::abs(fraction - expected) < 7e-4);
    }
}

TEST_CASE("rotation_grid: nearest grid rotation of random rotations within the stated spacing") {
  const std::size_t G = 300000;
  const QuaternionArray<double> grid = rotation_grid(G);
  const std::vector<Quaternion> qs = random_rotations(200, 11);
  std::vector<double> nearest;
  for (const Quaternion& q : qs) {
    double best = 0;
    for (std::size_t k = 0; k < grid.size(); ++k) best = std::max(best, std::abs(grid[k].dot(q)));
    nearest.push_back(2 * std::acos(std::min(1.0, best)) * 180 / std::numbers::pi);
  }
  std::sort(nearest.begin(), nearest.end());
  const double spacing = 2 * std::cbrt(std::numbers::pi * std::numbers::pi / G) * 180 / std::numbers::pi;  // 3.7 deg
  MESSAGE("nearest grid rotation: median " << nearest[100] << " deg, max " << nearest.back() << " deg (spacing "
                                           << spacing << " deg)");
  CHECK(spacing == doctest::Approx(3.7).epsilon(0.01));
  // Reference: G points thrown uniformly at random (Poisson, density G / pi^2 on the half of S^3) leave
  // a geodesic ball of radius r (volume ~ 4/3 pi r^3) empty with probability exp(-G 4/3 pi r^3 / pi^2):
  // median nearest distance r = (3 pi ln 2 / (4 G))^(1/3), rotation angle 2r (2.0 deg). The lattice
  // must do at least as well in the median and have no hole wider than the spacing.
  const double poisson_median = 2 * std::cbrt(3 * std::numbers::pi * std::log(2.0) / (4.0 * G)) * 180 / std::numbers::pi;
  CHECK(nearest[100] < poisson_median);
  CHECK(nearest.back() < spacing);
}

TEST_CASE("quaternion_average: Markley's top eigenvector, sign-invariant") {
  const Quaternion q = Quaternion(0.4, -0.3, 0.8, 0.2).normalized();
  // Perturbations symmetric about q (pairs of opposite small rotations): the average is q exactly (to
  // rounding), whatever the sign of each measurement.
  std::vector<Quaternion> z;
  const double e = 0.05;
  for (int axis = 0; axis < 3; ++axis)
    for (int s : {-1, 1}) {
      Quaternion d(std::cos(e), 0, 0, 0);
      (axis == 0 ? d.x : axis == 1 ? d.y : d.z) = s * std::sin(e);
      const Quaternion m = q * d;
      z.push_back(z.size() % 2 ? Quaternion(-m.w, -m.x, -m.y, -m.z) : m);
    }
  const Quaternion a = quaternion_average(z);
  CHECK(std::abs(std::abs(a.dot(q)) - 1) < 1e-13);
  CHECK(a.w >= 0);

  // Random measurements: stationary (M a = lambda a) and no random unit quaternion does better on
  // sum (q . z)^2.
  const std::vector<Quaternion> r = random_rotations(7, 3);
  const Quaternion b = quaternion_average(r);
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (const auto& x : r) M += x.wxyz() * x.wxyz().transpose();
  const Eigen::Vector4d Mb = M * b.wxyz();
  const double lambda = b.wxyz().dot(Mb);
  CHECK((Mb - lambda * b.wxyz()).norm() < 1e-12);
  for (const Quaternion& t : random_rotations(2000, 4)) CHECK(t.wxyz().dot(M * t.wxyz()) <= lambda + 1e-12);
  CHECK_THROWS_AS(quaternion_average({}), std::invalid_argument);
}

// The from-scratch formula (O(t) per view), the reference for the running sum. Compiled here
// without the library's -march=native (FMA contractions differ), so it agrees with the library to
// rounding, not bit for bit.
static Quaternion from_scratch_average(std::span<const Quaternion> z) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (const Quaternion& x : z) {
    const Eigen::Vector4d v = x.wxyz();
    M += v * v.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(M);
  Eigen::Vector4d q = eig.eigenvectors().col(3);
  if (q[0] < 0) q = -q;
  return Quaternion::from_wxyz(q.normalized());
}

TEST_CASE("QuaternionAverage: the running sum gives quaternion_average bit for bit, every prefix") {
  // Noisy measurements about one rotation with random signs (the CLI's case), then random ones.
  std::vector<Quaternion> z;
  const Quaternion q = Quaternion(0.4, -0.3, 0.8, 0.2).normalized();
  for (const Quaternion& d : random_rotations(300, 11)) {
    const Quaternion small = Quaternion(8 + d.w, d.x, d.y, d.z).normalized();  // within ~7 degrees
    const Quaternion m = q * small;
    z.push_back(z.size() % 3 == 1 ? -m : m);
  }
  for (const Quaternion& r : random_rotations(100, 12)) z.push_back(r);
  QuaternionAverage average;
  CHECK_THROWS_AS(average.estimate(), std::invalid_argument);
  double max_deg = 0;
  for (std::size_t t = 0; t < z.size(); ++t) {
    average.add(z[t]);
    const Quaternion a = average.estimate();
    REQUIRE(quaternion_average(std::span(z).first(t + 1)) == a);
    max_deg = std::max(max_deg, angular_distance_deg(a, from_scratch_average(std::span(z).first(t + 1))));
  }
  // Rounding only (3e-14 degrees here); a wrong running sum would be degrees off.
  MESSAGE("running vs from-scratch average: max ", max_deg, " deg");
  CHECK(max_deg < 1e-12);
  CHECK(average.count() == z.size());
  // A non-finite measurement is refused and leaves the sum as it was.
  const Eigen::Matrix4d before = average.scatter();
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(average.add(Quaternion(nan, 0, 0, 0)), std::invalid_argument);
  CHECK_THROWS_AS(average.add(Quaternion(0, inf, 0, 0)), std::invalid_argument);
  CHECK(average.scatter() == before);
  CHECK(average.count() == z.size());
  CHECK_THROWS_AS(quaternion_average(std::vector<Quaternion>{Quaternion(), Quaternion(nan, 0, 0, 0)}),
                  std::invalid_argument);
}

TEST_CASE("HistogramFilter: log posterior = sum of scalar log-likelihoods, MAP = brute-force arg-max") {
  HistogramOptions o;
  o.rotations = 4000;
  HistogramFilter filter(o);
  const QuaternionArray<double> grid = rotation_grid(o.rotations);
  REQUIRE(filter.grid_size() == grid.size());
  CHECK(filter.map_estimate() == grid[0]);  // uniform: ties go to the lowest index

  const SymmetricMeasurementModel model(SymmetricModelOptions{.kappa = -30});
  const std::vector<Quaternion> z = random_rotations(3, 21);
  std::vector<BinghamMixture> m;
  for (const auto& x : z) m.push_back(model.measurement_mixture(x));
  for (const auto& x : m) filter.step(x);
  CHECK(filter.steps() == 3);
  std::vector<double> expected(grid.size(), 0.0);
  for (std::size_t k = 0; k < grid.size(); ++k) {
    for (const auto& x : m) expected[k] += x.log_density(grid[k]);
    CHECK(filter.log_posterior()[k] == doctest::Approx(expected[k]).epsilon(1e-12).scale(1));
  }
  // The MAP is the first arg-max of the filter's own values; against the scalar sums it is a maximum up
  // to the kernel's rounding (1e-9 nats).
  const auto lp = filter.log_posterior();
  const std::size_t k_map = static_cast<std::size_t>(std::max_element(lp.begin(), lp.end()) - lp.begin());
  CHECK(filter.map_estimate() == grid[k_map]);
  CHECK(*std::max_element(expected.begin(), expected.end()) - expected[k_map] < 1e-9);

  HistogramOptions bad;
  bad.rotations = 0;
  CHECK_THROWS_AS(HistogramFilter{bad}, std::invalid_argument);
}
