// Public functions that take a direction (3-vector) or a quaternion, fed NaN, Inf, zero and non-unit
// values: the setup paths refuse them with std::invalid_argument; the per-sample paths documented as
// unchecked return (a non-finite result is fine) instead of crashing, recursing or looping (e.g. a
// NaN must not send shortest_arc into recursion until the stack overflows).
#include "bmm/engine/baselines.hpp"
#include "bmm/experiments/sweep.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/experiments/egi.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/experiments/synthetic.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

using namespace bmm;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// The bad 3-vectors every validating function must refuse (name for the failure message).
struct BadVector {
  const char* name;
  Eigen::Vector3d v;
};
std::vector<BadVector> bad_directions() {
  return {{"NaN", {kNaN, 0, 1}}, {"Inf", {0, kInf, 0}}, {"-Inf", {-kInf, 1, 0}}, {"zero", {0, 0, 0}}};
}

struct BadQuaternion {
  const char* name;
  Quaternion q;
};
std::vector<BadQuaternion> bad_unit_quaternions() {
  return {{"NaN", {kNaN, 0, 0, 0}},     {"Inf", {1, kInf, 0, 0}}, {"zero", {0, 0, 0, 0}},
          {"non-unit 2", {2, 0, 0, 0}}, {"non-unit 1.01", {1.01, 0, 0, 0}}};
}

std::vector<Eigen::Vector3d> axes_directions() {
  return {Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ()};
}

bool unit_quaternions(const std::vector<Quaternion>& g) {
  for (const Quaternion& q : g)
    if (!(std::abs(q.norm() - 1) < 1e-14)) return false;
  return true;
}

}  // namespace

TEST_CASE("shortest_arc and direction_to_camera (unchecked): NaN, Inf and zero return, no recursion") {
  const Eigen::Vector3d n(kNaN, kNaN, kNaN), i(kInf, 0, 0), z(0, 0, 0), e = Eigen::Vector3d::UnitZ();
  // Each of these must return for a NaN dot product (no recursion into the antiparallel branch).
  for (const auto& [from, to] : std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{
           {n, e}, {e, n}, {n, n}, {i, e}, {e, i}, {-i, e}, {i, -i}, {Eigen::Vector3d(kNaN, 0, 1), -e}}) {
    const Quaternion q = shortest_arc(from, to);
    CHECK_FALSE(std::isfinite(q.norm()));
  }
  // Zero vectors: no direction, a finite or NaN result, but a return.
  (void)shortest_arc(z, e);
  (void)shortest_arc(e, z);
  (void)shortest_arc(z, z);
  // Finite unit input still works (antiparallel included).
  CHECK(std::abs(shortest_arc(e, -e).norm() - 1) < 1e-15);
  CHECK_FALSE(std::isfinite(direction_to_camera(Quaternion(kNaN, 0, 0, 0)).norm()));
}

TEST_CASE("ViewClassificationModel: view_component and measurement_mixture validate the camera") {
  ViewModelOptions o;
  o.directions = axes_directions();
  const ViewClassificationModel model(o);
  const std::vector<double> p = {0.2, 0.3, 0.5};
  for (const BadQuaternion& bad : bad_unit_quaternions()) {
    const Quaternion& q = bad.q;
    CAPTURE(bad.name);
    CHECK_THROWS_AS(model.view_component(q, 0), std::invalid_argument);
    CHECK_THROWS_AS(model.measurement_mixture(q, p), std::invalid_argument);
  }
  CHECK_THROWS_AS(model.view_component(Quaternion(), 3), std::invalid_argument);
  CHECK_NOTHROW(model.view_component(Quaternion(), 2));
  // The training directions: finite, unit within kUnitNormTolerance.
  for (const BadVector& bad : bad_directions()) {
    const Eigen::Vector3d& v = bad.v;
    CAPTURE(bad.name);
    ViewModelOptions b = o;
    b.directions[1] = v;
    CHECK_FALSE(b.IsValid());
    CHECK_THROWS_AS(ViewClassificationModel{b}, std::invalid_argument);
  }
  ViewModelOptions b = o;
  b.directions[0] = Eigen::Vector3d(1.01, 0, 0);
  CHECK_THROWS_AS(ViewClassificationModel{b}, std::invalid_argument);
}

TEST_CASE("measurement models and left_noise_likelihood refuse NaN, Inf, zero and non-unit z") {
  const GaussianMeasurementModel gaussian;
  const SymmetricMeasurementModel symmetric;
  for (const BadQuaternion& bad : bad_unit_quaternions()) {
    const Quaternion& q = bad.q;
    CAPTURE(bad.name);
    CHECK_THROWS_AS(gaussian.measurement_mixture(q), std::invalid_argument);
    CHECK_THROWS_AS(symmetric.measurement_mixture(q), std::invalid_argument);
    CHECK_THROWS_AS(left_noise_likelihood(gaussian.noise(), q), std::invalid_argument);
    SymmetricModelOptions o;
    o.symmetry_group[1] = q;
    CHECK_THROWS_AS(SymmetricMeasurementModel{o}, std::invalid_argument);
  }
}

TEST_CASE("rotation_group: NaN, Inf, zero axes refused, huge and tiny finite axes normalized safely") {
  for (const BadVector& bad : bad_directions()) {
    const Eigen::Vector3d& v = bad.v;
    CAPTURE(bad.name);
    CHECK_THROWS_AS(rotation_group(v, 4), std::invalid_argument);
  }
  const std::vector<Quaternion> ref = rotation_group(Eigen::Vector3d(1, 1, 0), 4);
  for (const Eigen::Vector3d& axis : {Eigen::Vector3d(1e300, 1e300, 0), Eigen::Vector3d(1e-300, 1e-300, 0),
                                      Eigen::Vector3d(4e-324, 4e-324, 0), Eigen::Vector3d(1.7e308, 1.7e308, 0)}) {
    CAPTURE(axis.x());
    const std::vector<Quaternion> g = rotation_group(axis, 4);
    REQUIRE(g.size() == ref.size());
    CHECK(unit_quaternions(g));
    for (std::size_t k = 0; k < g.size(); ++k) CHECK(angular_distance_deg(g[k], ref[k]) < 1e-12);
  }
  // An ordinary axis is normalized exactly as before (v.normalized()).
  CHECK(safe_normalized(Eigen::Vector3d(0.3, 0.4, 1.2)) == Eigen::Vector3d(0.3, 0.4, 1.2).normalized());
  CHECK_FALSE(is_direction(Eigen::Vector3d(0, 0, 0)));
  CHECK(is_direction(Eigen::Vector3d(0, 4e-324, 0)));
}

TEST_CASE("synthetic options and the sweep grid: the symmetry axis is validated and normalized safely") {
  for (const BadVector& bad : bad_directions()) {
    const Eigen::Vector3d& v = bad.v;
    CAPTURE(bad.name);
    RotationExperimentOptions r;
    r.symmetry_axis = v;
    CHECK_FALSE(r.IsValid());
    ViewExperimentOptions w;
    w.symmetry_axis = v;
    CHECK_FALSE(w.IsValid());
    SweepGrid g;
    g.symmetry_axis = v;
    CHECK_FALSE(g.IsValid());
  }
  RotationExperimentOptions r = paper_rotation_options(RotationObject::filter);
  r.symmetry_axis = Eigen::Vector3d(0, 0, 1e300);
  const RotationExperiment huge = generate_rotation_experiment(r);
  r.symmetry_axis = Eigen::Vector3d(0, 0, 1);
  const RotationExperiment unit = generate_rotation_experiment(r);
  CHECK(huge.measurements == unit.measurements);
  ViewExperimentOptions w = paper_view_options(ViewObject::mug);
  w.sequences = 1;
  w.views = 2;
  w.symmetry_axis = Eigen::Vector3d(0, 0, 1e-300);
  CHECK_NOTHROW(generate_view_experiment(w));
}

TEST_CASE("egi: the base point is validated (NaN, Inf, zero) and huge or tiny points work") {
  QuaternionArray<double> q;
  q.push_back(Quaternion());
  for (const BadVector& bad : bad_directions()) {
    const Eigen::Vector3d& v = bad.v;
    CAPTURE(bad.name);
    CHECK_THROWS_AS(egi_histogram(q.view(), v), std::invalid_argument);
    EgiOptions o;
    o.point = v;
    CHECK_FALSE(o.IsValid());
  }
  for (const Eigen::Vector3d& p : {Eigen::Vector3d(1e300, 1e300, 1e300), Eigen::Vector3d(1e-320, 0, 0)}) {
    const EgiHistogram h = egi_histogram(q.view(), p);
    CHECK(std::abs(h.point.norm() - 1) < 1e-15);
  }
  // bin_of (unchecked: the per-sample path) returns a valid bin for NaN and zero.
  const EgiGrid grid;
  CHECK(grid.bin_of(Eigen::Vector3d(kNaN, kNaN, kNaN)) < grid.size());
  CHECK(grid.bin_of(Eigen::Vector3d(0, 0, 0)) < grid.size());
}

TEST_CASE("refine_mode validates its start, densities (unchecked) return NaN for NaN") {
  const BinghamMixture m(gaussian_noise(-50));
  for (const Quaternion& s : {Quaternion(kNaN, 0, 0, 0), Quaternion(0, kInf, 0, 0), Quaternion(0, 0, 0, 0)})
    CHECK_THROWS_AS(refine_mode(m, s), std::invalid_argument);
  // Any non-zero finite start, however large or small.
  for (const double scale : {1.0, 1e300, 1e-300}) {
    const RefinedMode r = refine_mode(m, Quaternion(0.9 * scale, 0.1 * scale, 0, 0));
    CHECK(angular_distance_deg(r.mode, Quaternion()) < 1e-6);
  }
  const Bingham& b = m.component(0);
  CHECK(std::isnan(b.log_density(Quaternion(kNaN, 0, 0, 0))));
  CHECK(std::isnan(m.log_density(Quaternion(kNaN, 0, 0, 0))));
  QuaternionArray<double> x;
  x.push_back(Quaternion(kNaN, kNaN, kNaN, kNaN));
  x.push_back(Quaternion(kInf, 0, 0, 0));
  std::vector<double> out(2);
  m.log_density(x.view(), std::span<double>(out));
  CHECK_FALSE(std::isfinite(out[0]));
  CHECK(std::isnan(angular_distance_deg(Quaternion(kNaN, 0, 0, 0), Quaternion())));
  // view_confusion's direction is unchecked (documented): NaN returns.
  (void)view_confusion(paper_view_options(ViewObject::mug), Eigen::Vector3d(kNaN, 0, 0));
}

TEST_CASE("the quaternion average refuses a non-finite measurement") {
  QuaternionAverage a;
  CHECK_THROWS_AS(a.add(Quaternion(kNaN, 0, 0, 0)), std::invalid_argument);
  CHECK_THROWS_AS(a.add(Quaternion(0, 0, -kInf, 0)), std::invalid_argument);
  CHECK(a.count() == 0);
}
