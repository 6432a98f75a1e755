#include "bmm/models/symmetry_group.hpp"

#include "checks.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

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
    // Exactly b and a x b at 0 and 90 degrees (D2's axes as written).
    group.push_back(half_turn(k == 0 ? b : 2 * k == n ? c : (std::cos(t) * b + std::sin(t) * c).normalized()));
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

namespace {

// The elements seen so far, found again to kSymmetryToleranceDeg in O(1): a grid of cells of side
// kCell on each quaternion coordinate holds q and -q (so the sign does not matter); a query looks in
// its own cell and, where a coordinate is within kReach of a cell boundary, the neighbouring one.
// Rotations within the tolerance are within kReach of each other (chord |p - q| = 2 sin(angle / 4)
// for the nearer sign), so none is missed.
class RotationIndex {
 public:
  explicit RotationIndex(std::span<const Quaternion> g) : g_(g) {}

  void insert(std::size_t i) {
    cells_.emplace(key(cell(g_[i])), i);
    cells_.emplace(key(cell(-g_[i])), i);
  }

  // An inserted element within the tolerance of q, or g.size().
  std::size_t find(const Quaternion& q) const {
    const std::array<double, 4> c{q.w, q.x, q.y, q.z};
    std::array<std::array<int, 2>, 4> options{};
    std::array<int, 4> counts{};
    for (int d = 0; d < 4; ++d) {
      const double scaled = c[static_cast<std::size_t>(d)] / kCell;
      const int base = static_cast<int>(std::floor(scaled));
      const double frac = scaled - base;
      auto& o = options[static_cast<std::size_t>(d)];
      int& n = counts[static_cast<std::size_t>(d)];
      o[static_cast<std::size_t>(n++)] = base;
      if (frac < kReach / kCell) o[static_cast<std::size_t>(n++)] = base - 1;
      else if (frac > 1 - kReach / kCell) o[static_cast<std::size_t>(n++)] = base + 1;
    }
    for (int a = 0; a < counts[0]; ++a)
      for (int b = 0; b < counts[1]; ++b)
        for (int c2 = 0; c2 < counts[2]; ++c2)
          for (int d = 0; d < counts[3]; ++d) {
            const auto range = cells_.equal_range(key({options[0][static_cast<std::size_t>(a)], options[1][static_cast<std::size_t>(b)],
                                                       options[2][static_cast<std::size_t>(c2)], options[3][static_cast<std::size_t>(d)]}));
            for (auto it = range.first; it != range.second; ++it)
              if (angular_distance_deg(q, g_[it->second]) < kSymmetryToleranceDeg) return it->second;
          }
    return g_.size();
  }

 private:
  static constexpr double kCell = 1e-3;
  static constexpr double kReach = 2e-5;  // > 2 sin(kSymmetryToleranceDeg / 4) = 8.7e-6

  static std::array<int, 4> cell(const Quaternion& q) {
    return {static_cast<int>(std::floor(q.w / kCell)), static_cast<int>(std::floor(q.x / kCell)),
            static_cast<int>(std::floor(q.y / kCell)), static_cast<int>(std::floor(q.z / kCell))};
  }
  static std::uint64_t key(const std::array<int, 4>& c) {
    std::uint64_t k = 0;
    for (const int v : c) k = (k << 16) | static_cast<std::uint16_t>(v + 4096);  // |v| <= 1001
    return k;
  }

  std::span<const Quaternion> g_;
  std::unordered_multimap<std::uint64_t, std::size_t> cells_;
};

}  // namespace

std::string check_symmetry_group(std::span<const Quaternion> elements) {
  if (elements.empty()) return "the group is empty (expected at least the identity)";
  if (elements.size() > kMaxSymmetryGroupOrder)
    return std::to_string(elements.size()) + " elements are too many (at most " + std::to_string(kMaxSymmetryGroupOrder) +
           ", the order of D" + std::to_string(kMaxGroupFolds) + ")";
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
  RotationIndex index(g);
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (const std::size_t j = index.find(g[i]); j != g.size())
      return "elements [" + std::to_string(j) + "] and [" + std::to_string(i) +
             "] are the same rotation (q and -q are one rotation)";
    index.insert(i);
  }
  for (std::size_t i = 0; i < g.size(); ++i)
    for (std::size_t j = 0; j < g.size(); ++j)
      if (const Quaternion p = g[i] * g[j]; index.find(p) == g.size())
        return "not closed under the product: [" + std::to_string(i) + "] o [" + std::to_string(j) + "] = " +
               format_quaternion(canonical(p)) + " is not one of its rotations (within " +
               format_number(kSymmetryToleranceDeg) + " degrees)";
  return {};
}

}  // namespace bmm
