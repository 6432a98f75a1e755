#include "bmm/models/measurement_models.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/motion.hpp"
#include "checks.hpp"

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string_view>
#include <utility>

namespace bmm {
namespace {

using models_detail::check_concentration;
using models_detail::checked_unit;
using models_detail::format_number;
using models_detail::format_quaternion;

// "" or what is wrong with weights that must be finite, >= 0 and sum to 1.
std::string check_weights(std::span<const double> alpha, std::string_view name) {
  double sum = 0;
  for (std::size_t i = 0; i < alpha.size(); ++i) {
    if (!(std::isfinite(alpha[i]) && alpha[i] >= 0))
      return std::string(name) + "[" + std::to_string(i) + "] = " + format_number(alpha[i]) +
             " must be finite and >= 0";
    sum += alpha[i];
  }
  if (!(std::abs(sum - 1) <= kProbabilitySumTolerance))
    return std::string(name) + " sums to " + format_number(sum) + "; expected 1 (within " +
           format_number(kProbabilitySumTolerance) + ")";
  return {};
}

std::vector<double> normalized(std::span<const double> alpha) {
  double sum = 0;
  for (const double a : alpha) sum += a;
  std::vector<double> out(alpha.begin(), alpha.end());
  for (double& a : out) a /= sum;
  return out;
}

// Basis columns v_i -> v_i* o t (eq. 10 -> 11): conjugation and right multiplication by a unit
// quaternion are orthogonal maps of R^4, so the new basis is orthonormal again.
Bingham left_inverted(const Bingham& b, const Quaternion& t) {
  Eigen::Matrix4d V;
  for (int i = 0; i < 4; ++i) V.col(i) = (Quaternion::from_wxyz(b.basis().col(i)).conjugate() * t).wxyz();
  return Bingham(b.kappa(), V);
}

Quaternion pure(const Eigen::Vector3d& v) { return {0, v.x(), v.y(), v.z()}; }

// A unit vector perpendicular to the unit vector d: d x e normalized, e the coordinate axis least
// aligned with d (so |d x e| >= sqrt(2/3)).
Eigen::Vector3d perpendicular(const Eigen::Vector3d& d) {
  Eigen::Index axis = 0;
  d.cwiseAbs().minCoeff(&axis);
  return d.cross(Eigen::Vector3d::Unit(axis)).normalized();
}

}  // namespace

BinghamMixture left_noise_likelihood(const BinghamMixture& noise, const Quaternion& z) {
  const Quaternion t = checked_unit(z, "left_noise_likelihood", "measurement z");
  std::vector<Bingham> components;
  components.reserve(noise.size());
  for (const Bingham& b : noise.components()) components.push_back(b.is_uniform() ? b : left_inverted(b, t));
  return BinghamMixture::from_unnormalized(std::vector<double>(noise.weights().begin(), noise.weights().end()),
                                           std::move(components));
}

Bingham gaussian_noise(double kappa) {
  if (const std::string e = check_concentration(kappa, "kappa"); !e.empty())
    throw std::invalid_argument("gaussian_noise: " + e);
  Eigen::Matrix4d V = Eigen::Matrix4d::Zero();
  V(1, 0) = V(2, 1) = V(3, 2) = 1;  // v1, v2, v3 = the vector parts e_x, e_y, e_z (eq. 15)
  V(0, 3) = 1;                      // v4 = (1, 0, 0, 0): mode at the identity
  return Bingham(Eigen::Vector3d::Constant(kappa), V);
}

// --- p_G ---------------------------------------------------------------------------------------------

std::string GaussianModelOptions::validate() const {
  if (std::string e = check_concentration(kappa, "kappa"); !e.empty()) return "GaussianModelOptions: " + e;
  if (std::string e = check_weights(alpha, "alpha"); !e.empty())
    return "GaussianModelOptions: " + e + " (alpha = (noise weight, outlier weight))";
  return {};
}

GaussianMeasurementModel::GaussianMeasurementModel(const GaussianModelOptions& options) : options_(options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  const std::vector<double> a = normalized(options.alpha);
  options_.alpha = {a[0], a[1]};
  noise_ = BinghamMixture::from_unnormalized(a, {gaussian_noise(options.kappa), Bingham::uniform()});
}

BinghamMixture GaussianMeasurementModel::measurement_mixture(const Quaternion& z) const {
  BinghamMixture out;
  measurement_mixture(z, out);
  return out;
}

void GaussianMeasurementModel::measurement_mixture(const Quaternion& z, BinghamMixture& out) const {
  const Quaternion t = checked_unit(z, "GaussianMeasurementModel", "measurement z");
  const Bingham noise = left_inverted(noise_.component(0), t);
  out.clear_for_assignment();
  out.append(options_.alpha[0], noise);
  out.append(options_.alpha[1], noise_.component(1));
  out.finish_assignment();  // alpha was validated at construction: cannot throw
}

// --- p_S ---------------------------------------------------------------------------------------------

std::vector<double> default_symmetric_alpha(std::size_t order) {
  if (order == 0) throw std::invalid_argument("default_symmetric_alpha: the group order must be >= 1");
  std::vector<double> alpha(order + 1);
  alpha[0] = order == 1 ? 0.9 : 0.45;
  for (std::size_t j = 1; j < order; ++j) alpha[j] = 0.45 / static_cast<double>(order - 1);
  alpha[order] = 0.1;
  return alpha;
}

std::string SymmetricModelOptions::validate() const {
  const std::string who = "SymmetricModelOptions: ";
  if (std::string e = check_concentration(kappa, "kappa"); !e.empty()) return who + e;
  if (std::string e = check_symmetry_group(symmetry_group); !e.empty())
    return who + "symmetry_group: " + e + " (expected a rotation group, identity first, e.g. symmetry_group(\"D2\", a, b))";
  const std::size_t order = symmetry_group.size();
  if (continuous_axis) {
    if (!is_direction(*continuous_axis))
      return who + "continuous_axis (" + format_number(continuous_axis->x()) + ", " + format_number(continuous_axis->y()) +
             ", " + format_number(continuous_axis->z()) + ") must be finite and non-zero";
    const Eigen::Vector3d a = safe_normalized(*continuous_axis);
    // Angle tolerance of the group comparison, as a cosine.
    const double tol = 1 - std::cos(kSymmetryToleranceDeg * std::numbers::pi / 180);
    for (std::size_t i = 0; i < order; ++i) {
      const Quaternion s = symmetry_group[i].normalized();
      if (!(1 - std::abs(s.rotate(a).dot(a)) <= tol))
        return who + "symmetry_group[" + std::to_string(i) + "] = " + format_quaternion(symmetry_group[i]) +
               " does not turn continuous_axis onto itself or its opposite (expected the rotations that keep the "
               "axis: the identity and at most one half turn about a perpendicular axis)";
      for (std::size_t j = 0; j < i; ++j)
        if (const Quaternion d = symmetry_group[j].normalized().conjugate() * s; 1 - d.rotate(a).dot(a) <= tol)
          return who + "symmetry_group[" + std::to_string(j) + "] and [" + std::to_string(i) +
                 "] differ by a rotation about continuous_axis (the continuous symmetry already holds it: expected "
                 "one element per coset)";
    }
  }
  if (alpha.size() != order + 1)
    return who + "alpha has " + std::to_string(alpha.size()) + " weights; expected " + std::to_string(order + 1) +
           " (one per symmetry group element, then the uniform component's)";
  if (std::string e = check_weights(alpha, "alpha"); !e.empty()) return who + e;
  return {};
}

namespace {
const SymmetricModelOptions& validated(const SymmetricModelOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  return options;
}
}  // namespace

SymmetricMeasurementModel::SymmetricMeasurementModel(const SymmetricModelOptions& options)
    : options_(validated(options)), noise_(gaussian_noise(options.kappa)) {
  for (Quaternion& s : options_.symmetry_group) s = s.normalized();
  options_.alpha = normalized(options.alpha);
  inverse_group_.reserve(options_.symmetry_group.size());
  for (const Quaternion& s : options_.symmetry_group) inverse_group_.push_back(s.conjugate());
  if (options_.continuous_axis) {
    const Eigen::Vector3d a = safe_normalized(*options_.continuous_axis);
    options_.continuous_axis = a;
    const Eigen::Vector3d e1 = perpendicular(a), e2 = a.cross(e1);  // (e1, e2, a) right-handed
    // Right basis b_i = (0, e1), (0, e2), (0, a), 1; component j's columns are z o b_i o s_j*.
    const std::array<Quaternion, 4> b{pure(e1), pure(e2), pure(a), Quaternion{}};
    Eigen::Matrix4d V;
    for (int i = 0; i < 4; ++i) V.col(i) = b[static_cast<std::size_t>(i)].wxyz();
    noise_ = Bingham(Eigen::Vector3d(options_.kappa, options_.kappa, 0), V);
    for (const Quaternion& s : inverse_group_) {
      for (int i = 0; i < 4; ++i) V.col(i) = (b[static_cast<std::size_t>(i)] * s).wxyz();
      right_bases_.push_back(V);
    }
  }
}

BinghamMixture SymmetricMeasurementModel::measurement_mixture(const Quaternion& z) const {
  BinghamMixture out;
  measurement_mixture(z, out);
  return out;
}

void SymmetricMeasurementModel::measurement_mixture(const Quaternion& z, BinghamMixture& out) const {
  const Quaternion t = checked_unit(z, "SymmetricMeasurementModel", "measurement z");
  out.clear_for_assignment();
  if (!right_bases_.empty()) {
    // q on the circle z o r* o s_j* = z o s_j* o r' (r' about R_{s_j} a): columns z o b_i o s_j*.
    const Eigen::Matrix4d L = left_multiplication_matrix(t);
    for (std::size_t j = 0; j < right_bases_.size(); ++j)
      out.append(options_.alpha[j], Bingham(noise_.kappa(), L * right_bases_[j]));
  } else {
    // z = w o q o s  <=>  w = (z o s*) o q*: component j is the left inversion for z o s_j*.
    for (std::size_t j = 0; j < inverse_group_.size(); ++j)
      out.append(options_.alpha[j], left_inverted(noise_, t * inverse_group_[j]));
  }
  out.append(options_.alpha.back(), uniform_);
  out.finish_assignment();  // alpha was validated at construction: cannot throw
}

// --- view classification -----------------------------------------------------------------------------

namespace {
// The shortest arc for from . to >= 0: (1 + cos t, sin t n) normalized = (cos t/2, sin t/2 n);
// 1 + dot >= 1: no cancellation.
Quaternion acute_arc(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double dot) {
  const Eigen::Vector3d axis = from.cross(to);
  return Quaternion{1 + dot, axis.x(), axis.y(), axis.z()}.normalized();
}
}  // namespace

Quaternion shortest_arc(const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  const double dot = from.dot(to);
  if (dot >= 0) return acute_arc(from, to, dot);
  // Not finite (NaN, or Inf products): unchecked input, a non-finite result, no recursion.
  if (!(dot < 0)) return Quaternion{dot, dot, dot, dot};
  // Near antiparallel 1 + dot cancels and from x to loses its direction. Instead: flip `from` to
  // -from by 180 degrees about a perpendicular axis, then take the well-conditioned arc -from -> to
  // ((-from) . to = -dot > 0: the acute case, no recursion).
  // p maps from to to; so does every point of the circle cos t p + sin t p o (0, from), and the
  // shortest arc is the one with the largest w, at (cos t, sin t) ~ (p.w, p'.w).
  const Quaternion p = acute_arc(-from, to, -dot) * pure(perpendicular(from));
  const Quaternion p2 = p * pure(from);
  const double r = std::hypot(p.w, p2.w);
  // (Anti)parallel within rounding: every point of the circle is a 180-degree turn (to ~1e-14 rad) and
  // (p.w, p'.w) is noise; keep p, the turn about the perpendicular axis.
  if (!(r > 1e-14)) return p.w < 0 ? -p : p;
  const double a = p.w / r, b = p2.w / r;  // w of the result: r > 0
  return Quaternion{a * p.w + b * p2.w, a * p.x + b * p2.x, a * p.y + b * p2.y, a * p.z + b * p2.z}.normalized();
}

Eigen::Vector3d direction_to_camera(const Quaternion& camera) { return -camera.rotate(Eigen::Vector3d::UnitZ()); }

std::string ViewModelOptions::validate() const {
  const std::string who = "ViewModelOptions: ";
  if (std::string e = check_concentration(view_kappa, "view_kappa"); !e.empty()) return who + e;
  if (directions.empty()) return who + "no training directions (expected at least one unit 3-vector)";
  for (std::size_t i = 0; i < directions.size(); ++i) {
    const Eigen::Vector3d& d = directions[i];
    if (!(d.allFinite() && std::abs(d.norm() - 1) <= kUnitNormTolerance))
      return who + "direction " + std::to_string(i) + " = (" + format_number(d.x()) + ", " + format_number(d.y()) +
             ", " + format_number(d.z()) + ") has norm " + format_number(d.norm()) +
             "; expected a unit vector (within " + format_number(kUnitNormTolerance) + ")";
  }
  return {};
}

ViewClassificationModel::ViewClassificationModel(const ViewModelOptions& options) : options_(options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  for (Eigen::Vector3d& d : options_.directions) {
    d.normalize();
    e1_.push_back(perpendicular(d));
    e2_.push_back(d.cross(e1_.back()));  // (e1, e2, d) right-handed: e1 x e2 = d
  }
}

Bingham ViewClassificationModel::view_component(const Quaternion& camera, std::size_t index) const {
  if (index >= direction_count())
    throw std::invalid_argument("ViewClassificationModel::view_component: index " + std::to_string(index) +
                                " >= " + std::to_string(direction_count()) + " training directions");
  return component(checked_unit(camera, "ViewClassificationModel::view_component", "camera orientation"), index);
}

Bingham ViewClassificationModel::component(const Quaternion& camera, std::size_t index) const {
  const Eigen::Vector3d& d = options_.directions[index];
  const Quaternion q0 = shortest_arc(d, direction_to_camera(camera));
  // Left multiplication by q0 is orthogonal, so q0 o {(0,e1), (0,e2), (0,d), 1} is orthonormal.
  Eigen::Matrix4d V;
  V.col(0) = (q0 * pure(e1_[index])).wxyz();
  V.col(1) = (q0 * pure(e2_[index])).wxyz();
  V.col(2) = (q0 * pure(d)).wxyz();  // k3 = 0: free rotation about d (= about c in the world)
  V.col(3) = q0.wxyz();
  return Bingham(Eigen::Vector3d(options_.view_kappa, options_.view_kappa, 0), V);
}

BinghamMixture ViewClassificationModel::measurement_mixture(const Quaternion& camera,
                                                            std::span<const double> probabilities) const {
  BinghamMixture out;
  measurement_mixture(camera, probabilities, out);
  return out;
}

void ViewClassificationModel::measurement_mixture(const Quaternion& camera, std::span<const double> probabilities,
                                                  BinghamMixture& out) const {
  const Quaternion cam = checked_unit(camera, "ViewClassificationModel", "camera orientation");
  if (probabilities.size() != direction_count())
    throw std::invalid_argument("ViewClassificationModel: " + std::to_string(probabilities.size()) +
                                " class probabilities for " + std::to_string(direction_count()) +
                                " training directions (expected one per direction)");
  if (const std::string e = check_weights(probabilities, "probabilities"); !e.empty())
    throw std::invalid_argument("ViewClassificationModel: " + e);
  out.clear_for_assignment();
  for (std::size_t i = 0; i < probabilities.size(); ++i)
    if (probabilities[i] != 0) out.append(probabilities[i], component(cam, i));
  out.finish_assignment();  // probabilities checked above: cannot throw
}

}  // namespace bmm
