// The symmetry groups (symmetry_group.hpp): orders, rotation-angle classes and, independently of the
// group's own closure, the solid each group is the rotation group of: every element maps the solid's
// vertices onto themselves, and a group of that many distinct such rotations is the solid's whole
// rotation group. Then check_symmetry_group's refusals and the group names.
#include "bmm/models/symmetry_group.hpp"

#include "error_of.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <random>
#include <string>
#include <vector>

using namespace bmm;

namespace {

Eigen::Vector3d random_direction(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

// A random frame (a, b): a random, b random perpendicular to it.
std::pair<Eigen::Vector3d, Eigen::Vector3d> random_frame(std::mt19937_64& rng) {
  const Eigen::Vector3d a = random_direction(rng);
  Eigen::Vector3d b = random_direction(rng);
  b = (b - b.dot(a) * a).normalized();
  return {a, b};
}

// The rotation of the frame: x -> b, y -> a x b, z -> a.
Eigen::Matrix3d frame_matrix(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Matrix3d R;
  R.col(0) = b;
  R.col(1) = a.cross(b);
  R.col(2) = a;
  return R;
}

// Rotation angles in whole degrees -> how many elements have them.
std::map<int, int> angle_classes(const std::vector<Quaternion>& g) {
  std::map<int, int> classes;
  for (const Quaternion& q : g) ++classes[static_cast<int>(std::lround(angular_distance_deg(q, Quaternion{})))];
  return classes;
}

// Every element maps the point set onto itself (each image within 1e-12 of a point).
void check_preserves(const std::vector<Quaternion>& g, const std::vector<Eigen::Vector3d>& points) {
  double worst = 0;
  for (const Quaternion& s : g)
    for (const Eigen::Vector3d& p : points) {
      const Eigen::Vector3d image = s.rotate(p);
      double nearest = 1e300;
      for (const Eigen::Vector3d& r : points) nearest = std::min(nearest, (image - r).norm());
      worst = std::max(worst, nearest);
    }
  CHECK(worst < 1e-12);
}

std::vector<Eigen::Vector3d> in_frame(const std::vector<Eigen::Vector3d>& standard, const Eigen::Matrix3d& R) {
  std::vector<Eigen::Vector3d> out;
  for (const Eigen::Vector3d& p : standard) out.push_back(R * p);
  return out;
}

std::vector<Eigen::Vector3d> cube_vertices() {
  std::vector<Eigen::Vector3d> v;
  for (int s = 0; s < 8; ++s) v.emplace_back(s & 1 ? -1 : 1, s & 2 ? -1 : 1, s & 4 ? -1 : 1);
  return v;
}

std::vector<Eigen::Vector3d> tetrahedron_vertices() {
  return {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
}

// (0, +-1, +-phi) and its cyclic permutations.
std::vector<Eigen::Vector3d> icosahedron_vertices() {
  const double phi = std::numbers::phi;
  std::vector<Eigen::Vector3d> v;
  for (const double s : {1.0, -1.0})
    for (const double t : {phi, -phi}) {
      v.emplace_back(0, s, t);
      v.emplace_back(s, t, 0);
      v.emplace_back(t, 0, s);
    }
  return v;
}

// A prism over the regular n-gon, first vertex on x, half height h (not a cube for h = 0.3).
std::vector<Eigen::Vector3d> prism_vertices(int n, double h) {
  std::vector<Eigen::Vector3d> v;
  for (int k = 0; k < n; ++k) {
    const double t = 2 * std::numbers::pi * k / n;
    v.emplace_back(std::cos(t), std::sin(t), h);
    v.emplace_back(std::cos(t), std::sin(t), -h);
  }
  return v;
}

void check_is_group(const std::vector<Quaternion>& g) {
  CHECK_MESSAGE(check_symmetry_group(g).empty(), check_symmetry_group(g));
  CHECK(g.front().w == 1);  // exactly the identity, first
  for (const Quaternion& q : g) CHECK(std::abs(q.norm() - 1) < 1e-15);
}

std::string message_of(const std::vector<Quaternion>& g) { return check_symmetry_group(g); }

void contains(const std::string& text, const std::string& part) {
  CHECK_MESSAGE(text.find(part) != std::string::npos, "'" << text << "' lacks '" << part << "'");
}

}  // namespace

TEST_CASE("C_n and D_n: orders n and 2n, the prism's rotations, the frame's axes as elements") {
  std::mt19937_64 rng(21);
  for (int n = 1; n <= 9; ++n) {
    const auto [a, b] = random_frame(rng);
    const std::vector<Quaternion> c = rotation_group(a, n), d = dihedral_group(a, b, n);
    CHECK(c.size() == static_cast<std::size_t>(n));
    REQUIRE(d.size() == static_cast<std::size_t>(2 * n));
    check_is_group(c);
    check_is_group(d);
    // D_n starts with C_n, then n half turns; the first about b.
    for (int k = 0; k < n; ++k) CHECK(angular_distance_deg(d[static_cast<std::size_t>(k)], c[static_cast<std::size_t>(k)]) < 1e-12);
    CHECK(angular_distance_deg(d[static_cast<std::size_t>(n)], Quaternion{0, b.x(), b.y(), b.z()}) < 1e-12);
    for (int k = n; k < 2 * n; ++k) CHECK(std::abs(d[static_cast<std::size_t>(k)].w) < 1e-15);
    // The prism over the n-gon (first vertex on b, axis a) is mapped onto itself by every element:
    // with 2n distinct such rotations, D_n is the prism's rotation group.
    const Eigen::Matrix3d R = frame_matrix(a, b);
    check_preserves(d, in_frame(prism_vertices(n, 0.3), R));
  }
}

TEST_CASE("T, O, I: orders 12, 24, 60, their angle classes, and the solids' rotations in any frame") {
  std::mt19937_64 rng(22);
  for (int trial = 0; trial < 4; ++trial) {
    const auto [a, b] = trial == 0 ? std::pair{Eigen::Vector3d(Eigen::Vector3d::UnitZ()), Eigen::Vector3d(Eigen::Vector3d::UnitX())}
                                   : random_frame(rng);
    const Eigen::Matrix3d R = frame_matrix(a, b);

    const std::vector<Quaternion> t = tetrahedral_group(a, b);
    REQUIRE(t.size() == 12);
    check_is_group(t);
    CHECK(angle_classes(t) == std::map<int, int>{{0, 1}, {120, 8}, {180, 3}});
    check_preserves(t, in_frame(tetrahedron_vertices(), R));

    const std::vector<Quaternion> o = octahedral_group(a, b);
    REQUIRE(o.size() == 24);
    check_is_group(o);
    CHECK(angle_classes(o) == std::map<int, int>{{0, 1}, {90, 6}, {120, 8}, {180, 9}});
    check_preserves(o, in_frame(cube_vertices(), R));

    const std::vector<Quaternion> i = icosahedral_group(a, b);
    REQUIRE(i.size() == 60);
    check_is_group(i);
    CHECK(angle_classes(i) == std::map<int, int>{{0, 1}, {72, 12}, {120, 20}, {144, 12}, {180, 15}});
    check_preserves(i, in_frame(icosahedron_vertices(), R));

    // The frame's axes: half turns about a, b and a x b are elements of T and I; quarter turns about a
    // and b of O.
    const auto has = [](const std::vector<Quaternion>& g, const Quaternion& q) {
      return std::any_of(g.begin(), g.end(), [&](const Quaternion& s) { return angular_distance_deg(s, q) < 1e-9; });
    };
    const Eigen::Vector3d c = a.cross(b);
    for (const Eigen::Vector3d& axis : {a, b, c}) {
      const Quaternion half{0, axis.x(), axis.y(), axis.z()};
      CHECK(has(t, half));
      CHECK(has(i, half));
    }
    for (const Eigen::Vector3d& axis : {a, b}) {
      const double h = std::numbers::sqrt2 / 2;
      CHECK(has(o, Quaternion{h, h * axis.x(), h * axis.y(), h * axis.z()}));
    }
    // Ordered by rotation angle after the identity.
    for (const auto* g : {&t, &o, &i})
      for (std::size_t k = 2; k < g->size(); ++k)
        CHECK(angular_distance_deg((*g)[k - 1], Quaternion{}) <= angular_distance_deg((*g)[k], Quaternion{}) + 1e-9);
  }
}

TEST_CASE("symmetry_group by name: C<n>, D<n>, T, O, I - unknown names and bad frames refused") {
  const Eigen::Vector3d a(0, 0, 2), b(3, 0, 0);
  const std::vector<Quaternion> c4 = symmetry_group("C4", a, b), ref = rotation_group(a, 4);
  REQUIRE(c4.size() == ref.size());
  for (std::size_t k = 0; k < ref.size(); ++k) CHECK(c4[k].wxyz() == ref[k].wxyz());
  CHECK(symmetry_group("D3", a, b).size() == 6);
  CHECK(symmetry_group("C1", a, b).size() == 1);
  CHECK(symmetry_group("D1", a, b).size() == 2);
  CHECK(symmetry_group("T", a, b).size() == 12);
  CHECK(symmetry_group("O", a, b).size() == 24);
  CHECK(symmetry_group("I", a, b).size() == 60);
  CHECK(symmetry_group("D1000", a, b).size() == 2000);
  for (const char* bad : {"", "X", "C", "D", "C0", "C04", "C-1", "C1001", "Cx", "c4", "O2", "D 2", "C4 "}) {
    CAPTURE(bad);
    const std::string m = bmm::test::invalid_argument_of([&] { symmetry_group(bad, a, b); });
    contains(m, "is not known");
    contains(m, "expected C<n>, D<n> with n in 1..1000, T, O or I");
  }
  contains(bmm::test::invalid_argument_of([&] { symmetry_group("D2", a, Eigen::Vector3d(1, 0, 1)); }),
           "the second axis (1, 0, 1) is not perpendicular to the main axis (0, 0, 2)");
  contains(bmm::test::invalid_argument_of([&] { symmetry_group("O", Eigen::Vector3d::Zero(), b); }),
           "the main axis (0, 0, 0) must be finite and non-zero");
  contains(bmm::test::invalid_argument_of([&] { symmetry_group("T", a, Eigen::Vector3d(NAN, 0, 0)); }), "second axis");
  contains(bmm::test::invalid_argument_of([&] { dihedral_group(a, b, 0); }), "n = 0 must be >= 1");
  // Nearly perpendicular (within 1e-6) is made exactly perpendicular: still a group.
  check_is_group(symmetry_group("D4", Eigen::Vector3d::UnitZ(), Eigen::Vector3d(1, 0, 5e-7)));
}

TEST_CASE("check_symmetry_group: what is wrong is named - typed six-decimal groups pass") {
  contains(message_of({}), "the group is empty");
  // At most 2000 elements (D1000), checked before any product: a huge list is refused at once.
  CHECK(message_of(dihedral_group(Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX(), 1000)).empty());
  contains(message_of(std::vector<Quaternion>(2001, Quaternion{})), "2001 elements are too many (at most 2000");
  contains(message_of({Quaternion{}, Quaternion{0, 0, 0, 1.1}}), "element [1] = (0, 0, 0, 1.1) has norm 1.1");
  contains(message_of({Quaternion{0, 0, 0, 1}, Quaternion{}}), "element [0] = (0, 0, 0, 1) is not the identity");
  contains(message_of({Quaternion{}, Quaternion{0, 0, 0, 1}, Quaternion{0, 0, 0, -1}}),
           "elements [1] and [2] are the same rotation");
  const double h = std::sqrt(0.5);
  contains(message_of({Quaternion{}, Quaternion{h, 0, 0, h}}), "not closed under the product: [1] o [1] = (");
  // D2 without one of its half turns: the missing product is named.
  const std::string m = message_of({Quaternion{}, Quaternion{0, 1, 0, 0}, Quaternion{0, 0, 1, 0}});
  contains(m, "[1] o [2] = (0, 0, 0, 1) is not one of its rotations (within 0.001 degrees)");

  // O in a random frame, rounded to six decimals as a user would type it: accepted.
  std::mt19937_64 rng(23);
  const auto [a, b] = random_frame(rng);
  std::vector<Quaternion> typed = octahedral_group(a, b);
  for (Quaternion& q : typed)
    for (double* c : {&q.w, &q.x, &q.y, &q.z}) *c = std::round(*c * 1e6) / 1e6;
  CHECK_MESSAGE(message_of(typed).empty(), message_of(typed));
  // One element turned by 0.01 degrees: no longer closed.
  typed[5] = (typed[5] * Quaternion{std::cos(0.5e-2 * std::numbers::pi / 180), 0, 0, std::sin(0.5e-2 * std::numbers::pi / 180)}).normalized();
  contains(message_of(typed), "not closed under the product");
}
