#pragma once
// Synthetic data that mimic the paper's experiments (sec. III), seeded and deterministic: the input of
// `bmm fuse` (docs/formats.md) plus the ground truth. Everything is a fixed function of the options
// and the seed: the variates come from the library's PCG64 streams (bmm/kernels/random.hpp), stream
// numbers as documented below, so the same seed gives the same numbers on every platform with the same
// libm (normals and the noise rotations go through std::log/sqrt/sin/cos).
//
// III-A, rotation measurements (valve, control, filter). A static object at the true orientation q
// (world from object, uniform on SO(3): four standard normals, normalized, w >= 0) is measured in
// `views` views as (paper eq. 7, noise on the left; s_t a symmetry rotation, the identity unless the
// view is "flipped"):
//
//   z_t = w_t o q o s_t,    w_t = (cos(|omega|/2), sin(|omega|/2) omega/|omega|),  omega ~ N(0, sigma^2 I_3).
//
// omega is the rotation vector of w_t in the world frame (isotropic Gaussian tangent noise), so the
// rotation error angle(z_t o s_t*, q) = |omega| (for |omega| <= pi) has the Maxwell distribution
//
//   P(|omega| <= r) = erf(r / (sigma sqrt 2)) - sqrt(2/pi) (r/sigma) exp(-r^2 / (2 sigma^2)),
//
// i.e. |omega| / sigma is chi with 3 degrees of freedom. The scale is calibrated so that a fraction
// p = 0.68 of the errors lie below the stated angle theta_p:  sigma = theta_p / chi3^-1(p),
// chi3^-1(0.68) = 1.8724002 (maxwell_quantile). The paper's 68% angles: valve and control 4.4
// degrees (sigma = 2.350 deg), filter 6.9 degrees (sigma = 3.685 deg). That is RotationNoise::gaussian.
//
// RotationNoise::heavy: a real pose estimator is a few degrees off in most views and 10-30 degrees
// off in some (bad segmentation, partial occlusion, a wrong feature match). A scale mixture of two
// Gaussians models that: per view independently, with probability epsilon = outlier_fraction the view
// is an outlier view, c_t = s = outlier_scale, otherwise c_t = 1, and omega ~ N(0, (c_t sigma)^2 I_3):
//
//   P(|omega| <= r) = (1 - epsilon) M(r / sigma) + epsilon M(r / (s sigma)),   M the chi_3 CDF above,
//
// with sigma calibrated to the same contract, P(|omega| <= theta_p) = p (heavy_noise_sigma, bisection).
// Defaults epsilon = 0.15, s = 5: valve and control sigma = 2.051 deg (outlier views 10.26 deg, their
// errors median 16 deg), filter 3.217 deg (16.08 deg); 68% of the errors below 4.4 / 4.4 / 6.9 deg as
// for gaussian, but 12.2% above 10 deg and 4.3% above 20 deg for the valve (gaussian: 0.04% and 0),
// mean error 5.2 deg (gaussian 3.75).
// The default is gaussian (paper_rotation_options, `bmm synth`), because that is what the paper's data
// look like as far as the paper tells: (1) the reported mean error "around four degrees" with 68%
// below 4.4 / 4.4 / 6.9 deg: gaussian has means 3.75 / 3.75 / 5.9 deg, heavy 5.2 / 5.2 / 8.2; (2) the
// paper's best fused error, avg. MAP 0.57 deg (Table II), is about half of what i.i.d. gaussian noise
// at these quantiles gives (1.27 deg on our nine sequences), and heavy tails raise ours (1.61 deg); (3) heavy tails
// do not produce the paper's Table I finding (broad kappa best): they reverse it, kappa -900 is then
// best (docs/experiments/table1-pg.md). So the paper's errors are not heavier-tailed than gaussian in
// any way the paper shows; heavy is there for robustness studies and data with occlusions.
// For the filter (4-fold symmetry about its object z axis), 7 of the 20 measurements are flipped,
// s_t = R_z(+90), R_z(-90) or R_z(180) (each equally likely), 6 of them among the last ten views: the
// positions are drawn by the seed (a uniform subset of size `late_flips` of the last `late_views` views
// and one of size flips - late_flips of the others), as is each flip's angle.
// Streams of the seed: (k << 32) + 0 the truth, + 1 the noise (three normals per view, in view
// order), + 2 the flips (positions, then the angles), + 3 the outlier views of the heavy law (one
// uniform per view, c_t = s iff it is < epsilon; not drawn for gaussian), k = object_stream (valve 0,
// control 1, filter 2 in paper_rotation_options, so that one seed gives three different objects).
// So for one seed the two laws share the truth, the flips and the normals: view t's heavy noise is its
// gaussian noise times c_t sigma_heavy / sigma_gaussian, same axis.
//
// Moving objects (MotionOptions; `bmm synth --motion`). The object turns between views:
//
//   x_0 = q,   x_t = n_t o u_t o x_{t-1}   (world frame; the model of `bmm fuse --process-kappa`),
//
// u_t the rotation by theta_t, uniform in [min_step_deg, max_step_deg], about a_t: for spin one axis
// a (uniform on S^2) for the whole sequence, for tumble a new uniform axis every view. n_t is the
// process noise, a Bingham sample with K = KP (1, 1, 1) and mode identity (bmm::sample, exact), or the
// identity when process_kappa is 0. The measurements are those above with x_t for q: z_t = w_t o x_t o s_t.
// Streams: + 4 the motion (the spin axis, then per view its axis for tumble and theta_t), + 5 the
// seed of the one bmm::sample call that draws n_1..n_{views-1}. A moving view sequence s (III-B
// below) follows the same law from its truth, with its path from stream 2^30 + s and its noise seed
// from 3 2^29 + s; its directions, rolls and probabilities are those of the static sequence, and the
// camera of view i looks at the object from d with x_i for q.
//
// III-B, view classification (bunny, mug). D = 28 training directions on the half-sphere z >= 0 of
// the object frame (training_view_directions: rings at polar angles 0, 27, 54, 81 degrees with 1, 6,
// 9, 12 directions, odd rings turned by half a step; neighbours 26-32 degrees apart). Each of
// `sequences` sequences has its own truth q (uniform, as above) and `views` random test directions d
// (object frame, object to camera): uniform on the half-sphere z >= 0, redrawn while within
// min_training_separation_deg of a training direction (the test views are non-training views). The
// camera of a view looks at the object from d: c = R_q d is the world direction from the object to
// the camera and the camera orientation (camera to world) is
//
//   R_cam = shortest_arc(e_z, -c) o (cos(psi/2), 0, 0, sin(psi/2)),   psi uniform in [0, 2 pi)
//
// (the optical axis +z points at the object, c = -R_cam e_z; psi is the roll about the optical axis).
// The classifier output p(D = k | f) is a Dirichlet draw around the ideal confusion t(d):
//
//   u_k = (1 - beta) exp(-theta_k^2 / (2 s^2)) + beta exp(-phi_k^2 / (2 s^2)),   t_k = u_k / sum_j u_j,
//   (g_0..g_{D-1}) independent, g_k ~ Gamma(c t_k, 1),   p_k = g_k / sum_j g_j,
//
// with theta_k = angle(d, d_k), phi_k = |angle(a, d) - angle(a, d_k)| the angle from d to the circle of
// d_k rotated about the near-symmetry axis a (the mug looks alike from views rotated about its axis
// when the handle is hidden), s = view_sigma_deg, beta = symmetry_confusion, c = concentration. So
// E[p_k] = t_k exactly (the output is calibrated in the mean: averaged over draws it is the
// confusion distribution t(d), which peaks on the training directions nearest d), with Var p_k =
// t_k (1 - t_k) / (c + 1); p_k below probability_floor are set to 0 and the rest renormalized (so
// that far directions drop out of the measurement mixture). Measured (20,000 views each, see
// tests/test_synth.cpp): the argmax is the nearest training direction in 90% of the bunny's views
// (among the 3 nearest in 99.9%), E[p_nearest] = 0.61; the mug's argmax is the nearest in 43% (among
// the 3 nearest in 59%), E[p_nearest] = 0.17, and 44% of its mass is on training directions more
// than 60 degrees away (round the axis). Fused by `bmm fuse --model views` (SMC, 100,000
// particles; seed 1, 20 sequences): average MAP error over the last ten views 2.4 degrees for the
// bunny (view_kappa -27) and 9.1 degrees for the mug (view_kappa -120); the paper reports 4.74 and 9.08.
// Streams: sequence i uses stream (k << 32) + 1000 + i, k = object_stream (bunny 3, mug 4 in
// paper_view_options): the truth, then per view the direction (two uniforms per try), the roll (one
// uniform) and the D gamma variates (normals and uniforms).
//
// All constants not from the paper (the ring lattice, s = 12 degrees, c = 30, beta = 0.4 for the mug,
// the 2-degree separation) are choices of this generator, stated here and in docs/formats.md.
#include "bmm/kernels/quaternion.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace bmm {

/// x with P(chi_3 <= x) = p: the p-quantile of |omega| / sigma for omega ~ N(0, sigma^2 I_3), solving
/// erf(x / sqrt 2) - sqrt(2/pi) x exp(-x^2 / 2) = p by bisection to full precision. p in (0, 1)
/// (std::invalid_argument otherwise). maxwell_quantile(0.68) = 1.8724001590921
double maxwell_quantile(double p);

/// sigma such that P(|omega| <= angle) = p for omega ~ N(0, sigma^2 I_3): angle / maxwell_quantile(p).
/// Same units as `angle` (> 0, finite); p in (0, 1).
double tangent_noise_sigma(double angle, double p);

/// P(chi_3 <= x) = erf(x / sqrt 2) - sqrt(2/pi) x exp(-x^2 / 2), x >= 0 (0 for x <= 0).
double maxwell_cdf(double x);

/// sigma of the heavy law: (1 - fraction) M(angle / sigma) + fraction M(angle / (scale sigma)) = p, M
/// the chi_3 CDF (bisection to full precision; the left side decreases in sigma). angle > 0 finite,
/// p in (0, 1), fraction in [0, 1), scale >= 1 finite (std::invalid_argument otherwise). fraction 0 or
/// scale 1 give tangent_noise_sigma(angle, p). heavy_noise_sigma(4.4, 0.68, 0.15, 5) = 2.05142 degrees.
double heavy_noise_sigma(double angle, double p, double fraction, double scale);

// ---------------------------------------------------------------------------------------------------
// III-A

enum class RotationObject { valve, control, filter };

/// The law of the tangent noise omega (formulas in the file comment).
enum class RotationNoise {
  gaussian,  ///< omega ~ N(0, sigma^2 I_3): errors chi_3 sigma, no tail (0.04% above 10 deg at 4.4)
  heavy,     ///< scale mixture: a fraction outlier_fraction of views with sigma times outlier_scale
};

/// The most views an experiment generates (RotationExperimentOptions::views, ViewExperimentOptions'
/// views x sequences): their buffers must fit size_t (validate() rejects more).
inline constexpr std::size_t kMaxSyntheticViews = std::size_t{1} << 40;

enum class MotionKind {
  none,    ///< a static object (the paper's experiments)
  spin,    ///< about one fixed axis, drawn once
  tumble,  ///< about a new axis each view
};

/// How a moving object turns between views (file comment: "Moving objects").
struct MotionOptions {
  MotionKind kind = MotionKind::none;
  /// The angle theta_t of u_t is uniform in [min_step_deg, max_step_deg], 0 <= min <= max <= 180.
  double min_step_deg = 5;
  double max_step_deg = 15;
  /// KP of the process noise n_t ~ Bingham(KP (1, 1, 1), I): < 0 and >= kMinConcentration, or 0 for none.
  double process_kappa = 0;

  /// Empty if valid, otherwise what is wrong.
  std::string validate() const;
};

struct RotationExperimentOptions {
  /// Measurements z_0..z_{views-1}, at most kMaxSyntheticViews. The paper: 20.
  std::size_t views = 20;
  /// theta_p: a fraction quantile_probability of the rotation errors |omega| lie below it, degrees,
  /// in (0, 90]. The paper: valve and control 4.4, filter 6.9.
  double error_quantile_deg = 4.4;
  /// p of theta_p, in (0, 1). The paper: 0.68.
  double quantile_probability = 0.68;
  /// The noise law; either is calibrated to theta_p. gaussian, as the paper's data look (file comment).
  RotationNoise noise = RotationNoise::gaussian;
  /// heavy only: epsilon, the probability that a view is an outlier view, in [0, 1). 0.15: about 3
  /// of 20 views.
  double outlier_fraction = 0.15;
  /// heavy only: s, the outlier views' sigma over the others', finite, in [1, 20]. 5: the outlier
  /// views' errors have median 16 deg and 90% range 6-29 deg for theta_p = 4.4 deg. (An |omega| above
  /// 180 deg wraps round, as with gaussian and a large theta_p: noise_deg is the angle of w_t.)
  double outlier_scale = 5;
  /// n of the object's n-fold symmetry about symmetry_axis (>= 1); a flipped view is rotated by a
  /// uniformly chosen non-identity element, R_a(360 k / n), k = 1..n-1 (n = 4: +90, 180, -90).
  int symmetry_folds = 4;
  /// The symmetry axis a in the object frame, non-zero (normalized). The filter's: z.
  Eigen::Vector3d symmetry_axis = Eigen::Vector3d::UnitZ();
  /// Non-empty: the object's symmetry group instead (symmetry_group.hpp: identity first, a group
  /// within kSymmetryToleranceDeg, order >= 2 if flips > 0); a flipped view is rotated by a
  /// uniformly chosen non-identity element, and symmetry_folds and symmetry_axis are not used.
  std::vector<Quaternion> symmetry_group;
  /// Flipped measurements in all (<= views; needs symmetry_folds >= 2 if > 0). The paper's filter: 7.
  std::size_t flips = 0;
  /// Of them, how many among the last late_views views (<= flips, <= late_views; the remaining
  /// flips - late_flips must fit in the first views - late_views views). The paper's filter: 6.
  std::size_t late_flips = 0;
  /// The late window: the paper averages the MAP error over the last ten views. <= views.
  std::size_t late_views = 10;
  std::uint64_t seed = 0;
  /// Selects the streams of the seed (high 32 bits of the stream number), < 2^32.
  std::uint64_t object_stream = 0;
  /// A moving object; none: static (the paper's).
  MotionOptions motion;

  /// Empty if valid, otherwise what is wrong (naming the field) and what was expected.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The paper's settings for an object (seed 0): valve, control: 4.4 degrees, no flips; filter:
/// 6.9 degrees, 4-fold about z, 7 flips, 6 of them in the last 10 views. 20 views each, noise
/// gaussian. object_stream valve 0, control 1, filter 2.
RotationExperimentOptions paper_rotation_options(RotationObject object);

struct RotationExperiment {
  Quaternion truth;                      ///< q, world from object (w >= 0)
  std::vector<Quaternion> measurements;  ///< z_t = w_t o q o s_t, t = 0..views-1 (w >= 0)
  std::vector<double> noise_deg;         ///< the rotation angle of w_t, degrees (= |omega| for |omega| <= pi)
  std::vector<double> flip_deg;          ///< the angle of s_t about the axis, in (-180, 180]: 0 unless flipped
                                         ///< (with symmetry_group: the rotation angle of s_t, in [0, 180])
  /// With symmetry_group: the index of s_t in it (0, the identity, unless flipped); else empty.
  std::vector<std::size_t> flip_element;
  std::vector<double> noise_scale;       ///< c_t: 1, or outlier_scale for an outlier view of the heavy law
  double sigma_deg = 0;                  ///< the noise scale sigma (of the views with c_t = 1)
  /// A moving object only (empty if static): x_t, the true orientation of view t (x_0 = truth, w >= 0),
  /// and u_t, the motion before view t (u_0 = identity).
  std::vector<Quaternion> truths;
  std::vector<Quaternion> motions;
};

/// Validates (std::invalid_argument with validate()'s message) and generates.
RotationExperiment generate_rotation_experiment(const RotationExperimentOptions& options);

// ---------------------------------------------------------------------------------------------------
// III-B

enum class ViewObject { bunny, mug };

/// The 28 training directions (object frame, object to camera, unit): the pole (0, 0, 1), then rings
/// at polar angles 27, 54, 81 degrees with 6, 9, 12 directions at azimuths 2 pi (j + o_r) / n_r,
/// o_r = 1/2 for the rings at 27 and 81 degrees, 0 for 54.
std::vector<Eigen::Vector3d> training_view_directions();

struct ViewExperimentOptions {
  /// Sequences, each with its own truth. The paper: 20.
  std::size_t sequences = 20;
  /// Views per sequence (views x sequences at most kMaxSyntheticViews). The paper: 20.
  std::size_t views = 20;
  /// s, the angular width of the confusion between directions, degrees, > 0.
  double view_sigma_deg = 12;
  /// beta in [0, 1]: the part of the confusion that only sees the angle to the symmetry axis (the
  /// mug's 0.4; the bunny's 0).
  double symmetry_confusion = 0;
  /// The near-symmetry axis a (object frame, non-zero; normalized). The mug's: z.
  Eigen::Vector3d symmetry_axis = Eigen::Vector3d::UnitZ();
  /// c > 0 of the Dirichlet: the larger, the closer p is to t(d).
  double concentration = 30;
  /// Test directions are at least this far from every training direction, degrees, in [0, 10].
  double min_training_separation_deg = 2;
  /// Probabilities below this are set to 0 (then the rest renormalized), in [0, 0.01].
  double probability_floor = 1e-9;
  std::uint64_t seed = 0;
  /// Selects the streams of the seed (high 32 bits of the stream number), < 2^32.
  std::uint64_t object_stream = 3;
  /// A moving object (each sequence its own path from its truth); none: static (the paper's).
  MotionOptions motion;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// The settings for an object (seed 0, 20 x 20 views): bunny beta = 0, object_stream 3; mug
/// beta = 0.4, object_stream 4.
ViewExperimentOptions paper_view_options(ViewObject object);

/// t(d), the ideal confusion over the training directions for the object-frame direction d (unit,
/// unchecked: a per-view path; a NaN d returns a non-finite or degenerate confusion, no exception):
/// the mean of the classifier output (formula above). Validates the options.
std::vector<double> view_confusion(const ViewExperimentOptions& options, const Eigen::Vector3d& d);

struct SyntheticViewSequence {
  Quaternion truth;                         ///< q, world from object
  std::vector<Eigen::Vector3d> directions;  ///< per view, the true object-frame direction d
  std::vector<std::size_t> nearest;         ///< per view, the index of the training direction nearest d
  std::vector<Quaternion> cameras;          ///< per view, camera to world: -R_cam e_z = R_q d
  std::vector<double> probabilities;        ///< row-major, views x D: p(D = k | f) of view i at i * D + k
  /// A moving object only (empty if static): x_i, the orientation at view i (x_0 = truth), and u_i,
  /// the motion before view i (u_0 = identity); then -R_cam e_z = R_{x_i} d.
  std::vector<Quaternion> truths;
  std::vector<Quaternion> motions;

  std::size_t size() const { return directions.size(); }
};

struct ViewExperiment {
  std::vector<Eigen::Vector3d> training_directions;  ///< training_view_directions()
  std::vector<SyntheticViewSequence> sequences;
};

/// Validates (std::invalid_argument) and generates.
ViewExperiment generate_view_experiment(const ViewExperimentOptions& options);

/// "valve", "control", "filter", "bunny", "mug".
std::string_view object_name(RotationObject object);
std::string_view object_name(ViewObject object);

}  // namespace bmm
