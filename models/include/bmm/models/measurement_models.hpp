#pragma once
// Measurement models: each turns one measurement into a Bingham mixture over the object orientation q
// (world from object), the likelihood p(z | q) written as a density in q (paper eqs. 8-11).
//
// Noise on the left, z = w o q with w ~ BMM(alpha, K, V): p(z | q) = BMM(z o q*; alpha, K, V), and since
// v . (z o q*) = (v o q) . z = q . (v* o z), the same function of q is
//
//   p(z | q) = BMM(q; alpha, K, V* o z)      (eq. 11; column i of component j's basis is v_ij* o z),
//
// with the same concentrations and normalizers, so the mixture over q integrates to one and its
// log-density at q is exactly log p(z | q). A uniform component stays uniform.
//
// Conventions (docs/formats.md): quaternions (w, x, y, z), Hamilton product, q maps object to world
// coordinates (R_q v = q (0, v) q*); the camera orientation maps camera to world; the camera looks
// along its +z axis.
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/mixture.hpp"
#include "bmm/models/symmetry_group.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace bmm {

/// Model weights alpha and class probabilities must sum to 1 within this (they are then divided by
/// their sum). Loose enough for numbers typed with six decimals.
inline constexpr double kProbabilitySumTolerance = 1e-6;

/// The measurement mixture of noise on the left (eqs. 8-11): component i of `noise` with basis V_i
/// becomes the Bingham with the same K and basis V_i* o z (each column conjugated, times z on the
/// right); weights unchanged. `z` must be a unit quaternion (checked: std::invalid_argument).
BinghamMixture left_noise_likelihood(const BinghamMixture& noise, const Quaternion& z);

/// The Bingham of eq. 15 as a noise distribution: K = kappa (1, 1, 1), mode at the identity
/// (V = [e_x e_y e_z e_w] as quaternion columns (0,1,0,0), (0,0,1,0), (0,0,0,1), (1,0,0,0)).
/// kappa must be in [kMinConcentration, 0] (std::invalid_argument otherwise).
Bingham gaussian_noise(double kappa);

// ---------------------------------------------------------------------------------------------------
// p_G (paper eqs. 15-17): z = w o q with w ~ alpha1 B(K, V) + alpha2 B_uni.

struct GaussianModelOptions {
  /// Measurement concentration kappa < 0 of K = kappa (1, 1, 1). -60 is Table II's best (with M+R,
  /// N_max = 1); -27, -60, -120, -240 put 68% of the noise within 29, 19, 14, 9.8 degrees.
  double kappa = -60;
  /// (alpha1, alpha2): weight of the noise Bingham and of the uniform outlier component; each >= 0,
  /// summing to 1 within kProbabilitySumTolerance. Table I explores (.9,.1), (.95,.05), (.99,.01).
  std::array<double, 2> alpha = {0.95, 0.05};

  /// Empty if valid, otherwise what is wrong and what was expected.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class GaussianMeasurementModel {
 public:
  /// Validates the options (std::invalid_argument with validate()'s message).
  explicit GaussianMeasurementModel(const GaussianModelOptions& options = {});

  const GaussianModelOptions& options() const { return options_; }
  /// Components of every measurement mixture: 2 (noise + uniform).
  std::size_t component_count() const { return 2; }
  /// The noise distribution of w (eq. 17 at q = identity): alpha1 B(K, V) + alpha2 B_uni.
  const BinghamMixture& noise() const { return noise_; }

  /// p_G(z | q) as a mixture over q: alpha1 B(q; K, V* o z) + alpha2 B_uni; its mode is q = z.
  /// `z` is the measured object orientation, unit within kUnitNormTolerance (checked; normalized).
  BinghamMixture measurement_mixture(const Quaternion& z) const;
  /// The same into `out`, reusing its storage: no heap allocation once `out` has held
  /// component_count() components (for control loops). Invalid input throws before `out` is touched.
  void measurement_mixture(const Quaternion& z, BinghamMixture& out) const;

 private:
  GaussianModelOptions options_;
  BinghamMixture noise_;
};

// ---------------------------------------------------------------------------------------------------
// p_S (paper III-A): an object with a finite rotational symmetry group G looks the same at q and at
// q o s for s in G, so the measurement is z = w o q o s with s from G:
//
//   p_S(z | q) = sum_j alpha_j B(z o s_j* o q*; K, V) + alpha_{|G|+1} B_uni
//              = sum_j alpha_j B(q; K, V* o z o s_j*) + alpha_{|G|+1} B_uni.
//
// Component j has its mode at q = z o s_j*. With equal alpha_j the density is invariant under
// q -> q o s for s in G (the group permutes the components). The groups: symmetry_group.hpp.
//
// Continuous symmetry (a cylinder, the paper's Fig. 1 with k3 = 0): an object that looks the same
// after any rotation r about its object axis a is seen at q o r for every r; component j is then the
// Bingham with k1 = k2 = kappa, k3 = 0 and basis z o s_j* o (0, e1), z o s_j* o (0, e2),
// z o s_j* o (0, a_j), z o s_j* (a_j = R_{s_j} a, (e1, e2, a_j) orthonormal): its density is largest
// on the whole circle { z o s_j* o r : r about a_j } and invariant under q -> q o r. This is the view
// model's form (III-B), not the exact average of the isotropic noise over the circle. The finite group
// G then holds the rotations that turn a onto +-a, one per coset of the rotations about a: the
// identity, and for a part whose two ends look alike a half turn about an axis perpendicular to a.

/// The default weights of p_S for a group of order n (|G| + 1 of them): 0.45 for the identity, 0.45
/// shared by the other n - 1 elements, 0.1 for the uniform component; n = 1: 0.9 and 0.1. For C4 this
/// is Table III's second vector (0.45, 0.15, 0.15, 0.15, 0.1). n >= 1 (std::invalid_argument otherwise).
std::vector<double> default_symmetric_alpha(std::size_t order);

struct SymmetricModelOptions {
  /// Concentration kappa < 0 of each symmetric component, K = kappa (1, 1, 1).
  double kappa = -60;
  /// The object's symmetry group in the object frame: unit quaternions (within kUnitNormTolerance;
  /// normalized), closed under the product up to sign, no rotation twice. Default: 4-fold about z.
  std::vector<Quaternion> symmetry_group = rotation_group(Eigen::Vector3d::UnitZ(), 4);
  /// Set: the object is also symmetric under every rotation about this object axis (non-zero,
  /// finite; normalized). symmetry_group must then map the axis to +-itself and hold no two elements
  /// that differ by a rotation about it (so at most two: see the comment above).
  std::optional<Eigen::Vector3d> continuous_axis{};
  /// One weight per group element, in the group's order, then the uniform component's: |G| + 1
  /// weights >= 0 summing to 1 within kProbabilitySumTolerance. Default: Table III's second vector.
  /// (Table III's first and third vectors sum to 1.01 and 0.99: divide them by their sum.)
  std::vector<double> alpha = {0.45, 0.15, 0.15, 0.15, 0.1};

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class SymmetricMeasurementModel {
 public:
  explicit SymmetricMeasurementModel(const SymmetricModelOptions& options = {});

  /// The options as validated: group elements and alpha normalized.
  const SymmetricModelOptions& options() const { return options_; }
  /// |G| + 1.
  std::size_t component_count() const { return options_.symmetry_group.size() + 1; }
  /// The noise Bingham of every symmetric component (mode at the identity); for a continuous
  /// symmetry the component of the identity element at z = identity, K = (kappa, kappa, 0).
  const Bingham& noise_component() const { return noise_; }

  /// p_S(z | q) as a mixture over q, components in the group's order then the uniform one.
  /// `z` unit within kUnitNormTolerance (checked; normalized).
  BinghamMixture measurement_mixture(const Quaternion& z) const;
  /// The same into `out`, reusing its storage (no heap allocation once `out` has held
  /// component_count() components). Invalid input throws before `out` is touched.
  void measurement_mixture(const Quaternion& z, BinghamMixture& out) const;

 private:
  SymmetricModelOptions options_;
  Bingham noise_;
  Bingham uniform_;                        // built once: Bingham() evaluates the normalizer
  std::vector<Quaternion> inverse_group_;  // s_j*, precomputed
  std::vector<Eigen::Matrix4d> right_bases_;  // continuous: columns s_j* o (0, e1), (0, e2), (0, a_j), 1
};

// ---------------------------------------------------------------------------------------------------
// View classification (paper III-B). A classifier gives p(D = d | f) over D object-frame training
// directions. A direction d is the object-frame direction from the object to the camera; the world
// direction from the object to the camera is c = -R_cam e_z (the camera looks along its +z at the
// object). "Seen from d" means R_q d = c: a great circle of S^3,
//
//   { q0 o (cos t, sin t d) : t in [0, 2 pi) },   q0 = shortest_arc(d, c),
//
// (rotating about d first changes nothing). Component d is the Bingham with v4 = q0, v3 = q0 o (0, d),
// k3 = 0 (free rotation about the viewing axis) and k1 = k2 = view_kappa on v1 = q0 o (0, e1),
// v2 = q0 o (0, e2), with (e1, e2, d) an orthonormal frame: its density is largest, 1/F, on the circle.
//
//   p(f | q) ~ sum_d p(D = d | f) B(q; (view_kappa, view_kappa, 0), V_d(c)).

/// The shortest-arc rotation taking the unit vector `from` to the unit vector `to`, w >= 0.
/// Unchecked (a per-view hot path): non-unit vectors give a non-unit result, a NaN or infinite
/// component a non-finite one (it returns; no exception, no recursion). For antiparallel vectors (within ~1e-14 rad) every 180-degree rotation about an axis
/// perpendicular to `from` qualifies; this returns the one about normalize(from x e), e the coordinate
/// axis least aligned with `from`. Computed without the cancellation of 1 + from.to near antiparallel vectors, so that
/// R_q from = to holds to rounding for every pair.
Quaternion shortest_arc(const Eigen::Vector3d& from, const Eigen::Vector3d& to);

/// c = -R_cam e_z: the world direction from the object to a camera with orientation `camera`.
/// Unchecked: a non-unit camera scales c by |camera|^2, a non-finite one gives a non-finite c.
Eigen::Vector3d direction_to_camera(const Quaternion& camera);

struct ViewModelOptions {
  /// The D object-frame training directions (object to camera), unit within kUnitNormTolerance
  /// (normalized). The paper uses 28 on a half-sphere. Required: no default.
  std::vector<Eigen::Vector3d> directions;
  /// k1 = k2 of every component (k3 = 0): the spread off the great circle; < 0. The paper uses -27
  /// for the bunny and -120 for the mug.
  double view_kappa = -27;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

class ViewClassificationModel {
 public:
  explicit ViewClassificationModel(const ViewModelOptions& options);

  /// The options as validated: directions normalized.
  const ViewModelOptions& options() const { return options_; }
  /// D, the most components of a measurement mixture (zero probabilities drop out, see below).
  std::size_t component_count() const { return options_.directions.size(); }
  std::size_t direction_count() const { return options_.directions.size(); }

  /// The component of training direction `index` for a camera orientation: `camera` unit within
  /// kUnitNormTolerance (checked; normalized), index < direction_count() (checked); std::invalid_argument
  /// otherwise.
  Bingham view_component(const Quaternion& camera, std::size_t index) const;

  /// The measurement mixture for one view: `camera` maps camera to world (unit within
  /// kUnitNormTolerance; normalized), `probabilities` are p(D = d | f) in the order of the directions:
  /// D of them, each finite and >= 0, summing to 1 within kProbabilitySumTolerance (then divided by
  /// the sum); std::invalid_argument otherwise. Directions with probability exactly 0 are left out of
  /// the mixture: they add nothing to the density and would cost N products per component in M+R.
  BinghamMixture measurement_mixture(const Quaternion& camera, std::span<const double> probabilities) const;
  /// The same into `out`, reusing its storage (no heap allocation once `out` has held
  /// component_count() components). Invalid input throws before `out` is touched.
  void measurement_mixture(const Quaternion& camera, std::span<const double> probabilities, BinghamMixture& out) const;

 private:
  // view_component for a unit camera and a valid index (not checked).
  Bingham component(const Quaternion& camera, std::size_t index) const;

  ViewModelOptions options_;
  std::vector<Eigen::Vector3d> e1_, e2_;  // per direction, (e1, e2, d) an orthonormal right-handed frame
};

}  // namespace bmm
