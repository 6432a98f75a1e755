#include "bmm/models/symmetry_group.hpp"

#include "checks.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace bmm {
namespace {

using models_detail::format_number;
using models_detail::format_quaternion;

std::string format_vector(const Eigen::Vector3d& v) {
  std::string out = "(";
  out += format_number(v.x()) + ", " + format_number(v.y()) + ", " + format_number(v.z());
  out += ")";
  return out;
}

Eigen::Vector3d checked_axis(const Eigen::Vector3d& axis, std::string_view who, std::string_view what) {
  if (!is_direction(axis))
    throw std::invalid_argument(std::string(who) + ": the " + std::string(what) + " " + format_vector(axis) +
                                " must be finite and non-zero");
  return safe_normalized(axis);
}

// (a, b) unit and exactly perpendicular, or std::invalid_argument.
std::pair<Eigen::Vector3d, Eigen::Vector3d> checked_frame(const Eigen::Vector3d& main_axis,
                                                          const Eigen::Vector3d& second_axis, std::string_view who) {
  const Eigen::Vector3d a = checked_axis(main_axis, who, "main axis");
  const Eigen::Vector3d b = checked_axis(second_axis, who, "second axis");
  const double c = a.dot(b);
  if (!(std::abs(c) <= kAxisPerpendicularTolerance))
    throw std::invalid_argument(std::string(who) + ": the second axis " + format_vector(second_axis) +
                                " is not perpendicular to the main axis " + format_vector(main_axis) +
                                " (cosine of their angle " + format_number(c) + "; expected 0 within " +
                                format_number(kAxisPerpendicularTolerance) + ")");
  return {a, (b - c * a).normalized()};
}

Quaternion half_turn(const Eigen::Vector3d& unit_axis) { return {0, unit_axis.x(), unit_axis.y(), unit_axis.z()}; }

// Whether q is the representative of +-q: its first non-zero component (w, x, y, z order) is positive.
bool is_canonical(const Quaternion& q) {
  for (const double c : {q.w, q.x, q.y, q.z})
    if (c != 0) return c > 0;
  return true;
}
Quaternion canonical(const Quaternion& q) { return is_canonical(q) ? q : -q; }

// A group listed in the standard frame (identity first), carried to the frame x -> b, z -> a by
// conjugation with the rotation F of that frame, then ordered by rotation angle (stable: ties keep
// the list's order).
std::vector<Quaternion> in_frame(std::vector<Quaternion> standard, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  Eigen::Matrix3d R;
  R.col(0) = b;
  R.col(1) = a.cross(b);
  R.col(2) = a;
  const Quaternion f = Quaternion::from_eigen(Eigen::Quaterniond(R)).normalized();
  const auto angle = [](const Quaternion& q) { return angular_distance_deg(q, Quaternion{}); };
  std::stable_sort(standard.begin() + 1, standard.end(),
                   [&](const Quaternion& p, const Quaternion& q) { return angle(p) < angle(q) - 1e-9; });
  for (Quaternion& q : standard) q = canonical((f * q * f.conjugate()).normalized());
  standard.front() = Quaternion{};  // exactly, not to rounding
  return standard;
}

// The 24 unit Hurwitz quaternions up to sign: +-1, +-i, +-j, +-k and (+-1 +-i +-j +-k) / 2, i.e. the
// binary tetrahedral group: the rotation group T with its half turns about x, y, z.
std::vector<Quaternion> tetrahedral_standard() {
  std::vector<Quaternion> g{Quaternion{}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
  for (int s = 0; s < 8; ++s)
    g.push_back({0.5, s & 1 ? -0.5 : 0.5, s & 2 ? -0.5 : 0.5, s & 4 ? -0.5 : 0.5});
  return g;
}

}  // namespace

std::vector<Quaternion> rotation_group(const Eigen::Vector3d& axis, int folds) {
  if (folds < 1) throw std::invalid_argument("rotation_group: folds = " + std::to_string(folds) + " must be >= 1");
  const Eigen::Vector3d a = checked_axis(axis, "rotation_group", "axis");  // no overflow for huge components
  const auto element = [&](int k) {  // rotation by 2 pi k / n, k in (-n/2, n/2]
    if (2 * k == folds) return half_turn(a);  // exactly 180 degrees
    const double half = std::numbers::pi * k / folds;
    const double s = std::sin(half);
    return Quaternion{std::cos(half), s * a.x(), s * a.y(), s * a.z()};
  };
  std::vector<Quaternion> group{Quaternion{}};
  for (int k = 1; 2 * k <= folds; ++k) {
    group.push_back(element(k));
    if (2 * k != folds) group.push_back(element(-k));
  }
  return group;
}

std::vector<Quaternion> dihedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis, int n) {
  if (n < 1) throw std::invalid_argument("dihedral_group: n = " + std::to_string(n) + " must be >= 1");
  const auto [a, b] = checked_frame(main_axis, second_axis, "dihedral_group");
  std::vector<Quaternion> group = rotation_group(a, n);
  const Eigen::Vector3d c = a.cross(b);
  for (int k = 0; k < n; ++k) {
    const double t = std::numbers::pi * k / n;  // the half-turn axes: b rotated by pi k / n about a
    group.push_back(half_turn(k == 0 ? b : (std::cos(t) * b + std::sin(t) * c).normalized()));
  }
  return group;
}

std::vector<Quaternion> tetrahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis) {
  const auto [a, b] = checked_frame(main_axis, second_axis, "tetrahedral_group");
  return in_frame(tetrahedral_standard(), a, b);
}

std::vector<Quaternion> octahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis) {
  const auto [a, b] = checked_frame(main_axis, second_axis, "octahedral_group");
  // T, then (+-1 +-e_i) / sqrt 2 and (e_i +- e_j) / sqrt 2 up to sign: the binary octahedral group.
  std::vector<Quaternion> g = tetrahedral_standard();
  const double h = std::numbers::sqrt2 / 2;
  for (int i = 1; i <= 3; ++i)
    for (const double s : {h, -h}) {
      Eigen::Vector4d v = Eigen::Vector4d::Zero();
      v[0] = h;
      v[i] = s;
      g.push_back(Quaternion::from_wxyz(v));  // quarter turns about x, y, z
    }
  for (int i = 1; i <= 3; ++i)
    for (int j = i + 1; j <= 3; ++j)
      for (const double s : {h, -h}) {
        Eigen::Vector4d v = Eigen::Vector4d::Zero();
        v[i] = h;
        v[j] = s;
        g.push_back(Quaternion::from_wxyz(v));  // half turns about the face diagonals
      }
  return in_frame(std::move(g), a, b);
}

std::vector<Quaternion> icosahedral_group(const Eigen::Vector3d& main_axis, const Eigen::Vector3d& second_axis) {
  const auto [a, b] = checked_frame(main_axis, second_axis, "icosahedral_group");
  // T, then (0, +-1, +-1/phi, +-phi) / 2 under the even permutations of (w, x, y, z), up to sign: the
  // 120 icosians, the binary icosahedral group.
  std::vector<Quaternion> g = tetrahedral_standard();
  const double phi = std::numbers::phi;
  const std::array<double, 4> base{0, 0.5, 0.5 / phi, 0.5 * phi};
  std::array<int, 4> p{0, 1, 2, 3};
  do {
    int inversions = 0;
    for (int i = 0; i < 4; ++i)
      for (int j = i + 1; j < 4; ++j) inversions += p[i] > p[j];
    if (inversions % 2 != 0) continue;
    for (int s = 0; s < 8; ++s) {
      Eigen::Vector4d v;
      for (int i = 0; i < 4; ++i) v[p[i]] = base[i];
      for (int i = 1; i < 4; ++i)
        if (s & (1 << (i - 1))) v[p[i]] = -v[p[i]];
      if (const Quaternion q = Quaternion::from_wxyz(v); is_canonical(q)) g.push_back(q);  // one of +-q
    }
  } while (std::next_permutation(p.begin(), p.end()));
  return in_frame(std::move(g), a, b);
}

std::vector<Quaternion> symmetry_group(std::string_view name, const Eigen::Vector3d& main_axis,
                                       const Eigen::Vector3d& second_axis) {
  if (name == "T") return tetrahedral_group(main_axis, second_axis);
  if (name == "O") return octahedral_group(main_axis, second_axis);
  if (name == "I") return icosahedral_group(main_axis, second_axis);
  const std::string expected = " (expected C<n>, D<n> with n in 1.." + std::to_string(kMaxGroupFolds) + ", T, O or I)";
  if (name.size() >= 2 && (name[0] == 'C' || name[0] == 'D')) {
    int n = 0;
    const char* end = name.data() + name.size();
    const auto [ptr, ec] = std::from_chars(name.data() + 1, end, n);
    if (ec == std::errc{} && ptr == end && name[1] != '0' && n >= 1 && n <= kMaxGroupFolds)
      return name[0] == 'C' ? rotation_group(main_axis, n) : dihedral_group(main_axis, second_axis, n);
  }
  throw std::invalid_argument("symmetry group '" + std::string(name) + "' is not known" + expected);
}

std::string check_symmetry_group(std::span<const Quaternion> elements) {
  if (elements.empty()) return "the group is empty (expected at least the identity)";
  std::vector<Quaternion> g;
  g.reserve(elements.size());
  for (std::size_t i = 0; i < elements.size(); ++i) {
    if (!is_unit(elements[i]))
      return "element [" + std::to_string(i) + "] = " + format_quaternion(elements[i]) + " has norm " +
             format_number(elements[i].norm()) + "; expected a unit quaternion (within " +
             format_number(kUnitNormTolerance) + ")";
    g.push_back(elements[i].normalized());
  }
  const Quaternion identity{};
  if (!(angular_distance_deg(g[0], identity) < kSymmetryToleranceDeg))
    return "element [0] = " + format_quaternion(elements[0]) + " is not the identity (expected the identity first)";
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (angular_distance_deg(g[i], g[j]) < kSymmetryToleranceDeg)
        return "elements [" + std::to_string(j) + "] and [" + std::to_string(i) +
               "] are the same rotation (q and -q are one rotation)";
  const auto found = [&](const Quaternion& q) {
    return std::any_of(g.begin(), g.end(), [&](const Quaternion& s) { return angular_distance_deg(q, s) < kSymmetryToleranceDeg; });
  };
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j)
      if (const Quaternion p = g[i] * g[j]; !found(p))
        return "not closed under the product: [" + std::to_string(i) + "] o [" + std::to_string(j) + "] = " +
               format_quaternion(canonical(p)) + " is not one of its rotations (within " +
               format_number(kSymmetryToleranceDeg) + " degrees)";
  return {};
}

}  // namespace bmm
