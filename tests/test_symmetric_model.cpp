// p_S with any symmetry group and with a continuous symmetry (measurement_models.hpp): the
// measurement mixture and the exact posterior (the product of measurement mixtures, M+R before any
// reduction) are invariant under q -> q o s for every group element s, to 1e-12 in the log-density
// (a relative density difference of 1e-12: rounding, the components being computed separately); the
// continuous components against their closed form; and the filters' MAPs on sequences flipped by
// D_2 and O, modulo the group.
#include "bmm/engine/filters.hpp"
#include "bmm/experiments/synthetic.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/mixture_product.hpp"
#include "bmm/models/symmetry_group.hpp"

#include "error_of.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>
#include <vector>

using namespace bmm;
using bmm::test::random_rotation;

namespace {

constexpr double kInvarianceTolerance = 1e-12;

Eigen::Vector3d random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

Eigen::Vector3d perpendicular_to(const Eigen::Vector3d& a, std::mt19937_64& rng) {
  const Eigen::Vector3d b = random_direction(rng);
  return (b - b.dot(a) * a).normalized();
}

Quaternion about(const Eigen::Vector3d& unit_axis, double angle) {
  const double s = std::sin(angle / 2);
  return {std::cos(angle / 2), s * unit_axis.x(), s * unit_axis.y(), s * unit_axis.z()};
}

// Equal weights on the group's components (then the density is invariant), 0.1 for the uniform.
SymmetricModelOptions equal_weights(std::vector<Quaternion> group, double kappa) {
  SymmetricModelOptions o;
  o.kappa = kappa;
  o.alpha.assign(group.size(), 0.9 / static_cast<double>(group.size()));
  o.alpha.push_back(0.1);
  o.symmetry_group = std::move(group);
  return o;
}

// Evaluation points: uniform ones and ones near the mixture's modes (where the density is large).
std::vector<Quaternion> probe_points(const Quaternion& z, const std::vector<Quaternion>& group, std::mt19937_64& rng,
                                     std::size_t count) {
  std::vector<Quaternion> q;
  std::uniform_int_distribution<std::size_t> pick(0, group.size() - 1);
  for (std::size_t i = 0; i < count; ++i) {
    if (i % 2 == 0) q.push_back(random_rotation(rng));
    else q.push_back((about(random_direction(rng), 0.2) * z * group[pick(rng)].conjugate()).normalized());
  }
  return q;
}

// max over q and s of |log p(q o s) - log p(q)|.
double invariance_defect(const BinghamMixture& m, const std::vector<Quaternion>& group, const std::vector<Quaternion>& q) {
  double worst = 0;
  for (const Quaternion& x : q) {
    const double base = m.log_density(x);
    for (const Quaternion& s : group) worst = std::max(worst, std::abs(m.log_density((x * s).normalized()) - base));
  }
  return worst;
}

struct NamedGroup {
  std::string name;
  std::vector<Quaternion> elements;
};

std::vector<NamedGroup> test_groups(std::mt19937_64& rng) {
  std::vector<NamedGroup> g;
  for (const char* name : {"C5", "D2", "D3", "T", "O", "I"}) {
    const Eigen::Vector3d a = random_direction(rng);
    g.push_back({name, symmetry_group(name, a, perpendicular_to(a, rng))});
  }
  return g;
}

// The smallest angle between q o s and the truth over s in the group.
double error_modulo_deg(const Quaternion& q, const Quaternion& truth, const std::vector<Quaternion>& group) {
  double best = 180;
  for (const Quaternion& s : group) best = std::min(best, angular_distance_deg((q * s).normalized(), truth));
  return best;
}

}  // namespace

TEST_CASE("p_S with equal weights: measurement mixture and exact posterior invariant under C5, D2, D3, T, O, I") {
  std::mt19937_64 rng(31);
  for (const NamedGroup& g : test_groups(rng)) {
    CAPTURE(g.name);
    const SymmetricMeasurementModel model(equal_weights(g.elements, -60));
    const Quaternion z1 = random_rotation(rng);
    const Quaternion z2 = (about(random_direction(rng), 0.3) * z1).normalized();
    const BinghamMixture m1 = model.measurement_mixture(z1), m2 = model.measurement_mixture(z2);
    REQUIRE(m1.size() == g.elements.size() + 1);
    const std::vector<Quaternion> q = probe_points(z1, g.elements, rng, g.elements.size() > 30 ? 40 : 100);
    const double measurement_defect = invariance_defect(m1, g.elements, q);
    // The posterior after two views from a uniform prior: the exact product (|G|+1)^2 components.
    const BinghamMixture posterior = multiply(m1, m2);
    REQUIRE(posterior.size() == m1.size() * m2.size());
    const double posterior_defect = invariance_defect(posterior, g.elements, q);
    MESSAGE(g.name << " (order " << g.elements.size() << "): max |log p(q o s) - log p(q)| measurement "
                   << measurement_defect << ", posterior " << posterior_defect);
    CHECK(measurement_defect <= kInvarianceTolerance);
    CHECK(posterior_defect <= kInvarianceTolerance);
  }
}

TEST_CASE("p_S: unequal weights break the invariance (the check above can fail)") {
  std::mt19937_64 rng(32);
  const Eigen::Vector3d a = random_direction(rng);
  const std::vector<Quaternion> d2 = dihedral_group(a, perpendicular_to(a, rng), 2);
  SymmetricModelOptions o = equal_weights(d2, -60);
  o.alpha = {0.45, 0.15, 0.15, 0.15, 0.1};
  const SymmetricMeasurementModel model(o);
  const Quaternion z = random_rotation(rng);
  CHECK(invariance_defect(model.measurement_mixture(z), d2, probe_points(z, d2, rng, 50)) > 0.1);
}

TEST_CASE("p_S continuous: closed form, invariance under every rotation about the axis and the end flip") {
  std::mt19937_64 rng(33);
  const double kappa = -80;
  const double log_f = log_normalizer(Eigen::Vector3d(kappa, kappa, 0));
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::Vector3d a = random_direction(rng), b = perpendicular_to(a, rng);
    const Quaternion z = random_rotation(rng);

    // The identity alone, weight 1: log p(q) = kappa (1 - (q . z)^2 - (q . z o (0, a))^2) - log F(kappa, kappa, 0).
    SymmetricModelOptions one;
    one.kappa = kappa;
    one.symmetry_group = {Quaternion{}};
    one.alpha = {1, 0};
    one.continuous_axis = 3.0 * a;  // any length
    const SymmetricMeasurementModel cylinder(one);
    const BinghamMixture m = cylinder.measurement_mixture(z);
    const Quaternion za = z * Quaternion{0, a.x(), a.y(), a.z()};
    double closed_form_error = 0;
    for (int i = 0; i < 200; ++i) {
      const Quaternion q = i % 2 ? random_rotation(rng) : (about(random_direction(rng), 0.3) * z).normalized();
      const double d1 = q.wxyz().dot(z.wxyz()), d2 = q.wxyz().dot(za.wxyz());
      const double expected = kappa * (1 - d1 * d1 - d2 * d2) - log_f;
      closed_form_error = std::max(closed_form_error, std::abs(m.log_density(q) - expected));
    }
    CHECK(closed_form_error < 1e-12);
    // Largest, 1/F, on the whole circle z o r.
    for (int i = 0; i < 8; ++i)
      CHECK(std::abs(m.log_density(z * about(a, 2 * std::numbers::pi * i / 8 + 0.1)) + log_f) < 1e-12);

    // With the end flip (D1 about a: the half turn about b), equal weights.
    SymmetricModelOptions two = equal_weights(dihedral_group(a, b, 1), kappa);
    two.continuous_axis = a;
    const SymmetricMeasurementModel flipped(two);
    const BinghamMixture f = flipped.measurement_mixture(z);
    std::vector<Quaternion> symmetries = {Quaternion{0, b.x(), b.y(), b.z()}};
    std::uniform_real_distribution<double> angle(-std::numbers::pi, std::numbers::pi);
    for (int i = 0; i < 6; ++i) {
      symmetries.push_back(about(a, angle(rng)));
      symmetries.push_back(about(a, angle(rng)) * Quaternion{0, b.x(), b.y(), b.z()});
    }
    const std::vector<Quaternion> q = probe_points(z, {Quaternion{}, Quaternion{0, b.x(), b.y(), b.z()}}, rng, 100);
    CHECK(invariance_defect(m, {about(a, 0.7), about(a, -2.1)}, q) <= kInvarianceTolerance);
    CHECK(invariance_defect(f, symmetries, q) <= kInvarianceTolerance);
    CHECK(invariance_defect(multiply(f, flipped.measurement_mixture(za)), symmetries, q) <= kInvarianceTolerance);
  }
}

TEST_CASE("p_S continuous: a group that does not keep the axis, or repeats a coset, is refused") {
  SymmetricModelOptions o;
  o.continuous_axis = Eigen::Vector3d::UnitZ();
  o.symmetry_group = rotation_group(Eigen::Vector3d::UnitX(), 4);  // the quarter turns tilt z
  o.alpha = {0.3, 0.2, 0.2, 0.2, 0.1};
  bmm::test::check_contains(bmm::test::invalid_argument_of([&] { SymmetricMeasurementModel m(o); }),
                                    {"symmetry_group[1]", "does not turn continuous_axis onto itself or its opposite"});
  o.symmetry_group = rotation_group(Eigen::Vector3d::UnitZ(), 2);  // a half turn about the axis itself
  o.alpha = {0.45, 0.45, 0.1};
  bmm::test::check_contains(bmm::test::invalid_argument_of([&] { SymmetricMeasurementModel m(o); }),
                                    {"symmetry_group[0] and [1] differ by a rotation about continuous_axis"});
  o.symmetry_group = dihedral_group(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 1);
  CHECK(o.IsValid());
  o.continuous_axis = Eigen::Vector3d::Zero();
  bmm::test::check_contains(bmm::test::invalid_argument_of([&] { SymmetricMeasurementModel m(o); }),
                                    {"continuous_axis (0, 0, 0) must be finite and non-zero"});
}

TEST_CASE("fused MAPs on sequences flipped by D2 and O stay within a few degrees of the truth modulo the group") {
  // The filter object's law (III-A: 6.9 deg, 7 flips, 6 of them in the last 10 views), its flips
  // drawn from the group; the model p_S with that group, the default weights (.45 for the identity,
  // .45 shared by the others, .1 uniform), kappa -60.
  const int seeds = bmm::test::quick_test_mode() ? 2 : 5;
  for (const std::string name : {"D2", "O"}) {
    CAPTURE(name);
    const std::vector<Quaternion> group = symmetry_group(name, Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
    SymmetricModelOptions mo;
    mo.kappa = -60;
    mo.symmetry_group = group;
    mo.alpha.assign(group.size() + 1, 0.45 / static_cast<double>(group.size() - 1));
    mo.alpha.front() = 0.45;
    mo.alpha.back() = 0.1;
    const SymmetricMeasurementModel model(mo);
    double smc_sum = 0, mr_sum = 0, worst = 0;
    int counted = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      RotationExperimentOptions o = paper_rotation_options(RotationObject::filter);
      o.seed = static_cast<std::uint64_t>(seed);
      o.symmetry_group = group;
      const RotationExperiment e = generate_rotation_experiment(o);
      std::size_t flipped = 0;
      for (const std::size_t k : e.flip_element) flipped += k != 0;
      CHECK(flipped == 7);
      SmcOptions so;
      so.particles = 20000;
      so.seed = static_cast<std::uint64_t>(seed);
      SmcFilter smc(so);
      MultiplyReduceFilter mr(MultiplyReduceOptions{});
      MapOptions map_options;
      map_options.samples = 20000;
      MapEstimator map(map_options);
      for (std::size_t t = 0; t < e.measurements.size(); ++t) {
        const BinghamMixture l = model.measurement_mixture(e.measurements[t]);
        smc.step(l);
        mr.step(l);
        if (t < 10) continue;  // the paper's window: the last ten views
        const double es = error_modulo_deg(map.estimate(smc.posterior(), 100 + t).mode, e.truth, group);
        const double em = error_modulo_deg(map.estimate(mr.posterior(), 200 + t).mode, e.truth, group);
        smc_sum += es;
        mr_sum += em;
        worst = std::max({worst, es, em});
        ++counted;
      }
    }
    MESSAGE(name << ": mean MAP error modulo the group over the last ten views of " << seeds << " sequences: SMC "
                 << smc_sum / counted << " deg, M+R " << mr_sum / counted << " deg; worst " << worst << " deg");
    CHECK(smc_sum / counted < 4.0);
    CHECK(mr_sum / counted < 4.0);
    CHECK(worst < 10.0);
  }
}
