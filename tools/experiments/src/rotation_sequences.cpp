// III-A: rotation measurement sequences of a static object (synthetic.hpp): the truth, the flips by a
// symmetry rotation, the outlier views of the heavy law and the tangent noise, each from its own stream.
#include "synthetic_support.hpp"

#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bmm {
namespace {

using namespace synthetic;

// exp(omega / 2): the rotation by |omega| about omega / |omega|.
Quaternion rotation_from_vector(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  if (angle == 0) return Quaternion{};
  const Eigen::Vector3d axis = omega / angle;
  const double s = std::sin(angle / 2);
  return Quaternion{std::cos(angle / 2), s * axis.x(), s * axis.y(), s * axis.z()};
}

// A uniform index in [0, n) from 53 random bits (n small: the bias is below 2^-40).
std::size_t uniform_index(RandomStream& rng, std::size_t n) {
  const auto k = static_cast<std::size_t>(rng.uniform() * static_cast<double>(n));
  return std::min(k, n - 1);
}

// The first m entries of `items` become a uniform random m-subset (partial Fisher-Yates).
void choose_subset(RandomStream& rng, std::vector<std::size_t>& items, std::size_t m) {
  for (std::size_t i = 0; i < m; ++i) std::swap(items[i], items[i + uniform_index(rng, items.size() - i)]);
}

}  // namespace

std::string_view object_name(RotationObject object) {
  switch (object) {
    case RotationObject::valve: return "valve";
    case RotationObject::control: return "control";
    case RotationObject::filter: return "filter";
  }
  return "?";
}

std::string MotionOptions::validate() const {
  const std::string who = "MotionOptions: ";
  if (kind != MotionKind::none && kind != MotionKind::spin && kind != MotionKind::tumble)
    return who + "kind = " + std::to_string(static_cast<int>(kind)) + " is not a MotionKind (expected none, spin or tumble)";
  if (!(min_step_deg >= 0 && min_step_deg <= max_step_deg && max_step_deg <= 180))
    return who + "step angles [" + format_number(min_step_deg) + ", " + format_number(max_step_deg) +
           "] deg must satisfy 0 <= min <= max <= 180";
  if (!(process_kappa == 0 || (process_kappa < 0 && process_kappa >= kMinConcentration)))
    return who + "process_kappa = " + format_number(process_kappa) + " must be 0 (none) or in [" +
           format_number(kMinConcentration) + ", 0)";
  return {};
}

std::string RotationExperimentOptions::validate() const {
  const std::string who = "RotationExperimentOptions: ";
  if (views == 0) return who + "views = 0 (expected at least 1)";
  if (views > kMaxSyntheticViews)
    return who + "views = " + std::to_string(views) + " is too many (at most 2^40: the buffers would not fit)";
  if (!(std::isfinite(error_quantile_deg) && error_quantile_deg > 0 && error_quantile_deg <= 90))
    return who + "error_quantile_deg = " + format_number(error_quantile_deg) + " must be in (0, 90] degrees";
  if (!(quantile_probability > 0 && quantile_probability < 1))
    return who + "quantile_probability = " + format_number(quantile_probability) + " must be in (0, 1)";
  if (noise != RotationNoise::gaussian && noise != RotationNoise::heavy)
    return who + "noise = " + std::to_string(static_cast<int>(noise)) + " is not a RotationNoise (expected gaussian or heavy)";
  if (!(outlier_fraction >= 0 && outlier_fraction < 1))
    return who + "outlier_fraction = " + format_number(outlier_fraction) + " must be in [0, 1)";
  if (!(outlier_scale >= 1 && outlier_scale <= 20))
    return who + "outlier_scale = " + format_number(outlier_scale) + " must be in [1, 20]";
  if (symmetry_folds < 1) return who + "symmetry_folds = " + std::to_string(symmetry_folds) + " must be >= 1";
  if (std::string e = check_axis(symmetry_axis, "symmetry_axis"); !e.empty()) return who + e;
  if (!symmetry_group.empty()) {
    if (std::string e = check_symmetry_group(symmetry_group); !e.empty()) return who + "symmetry_group: " + e;
    if (flips > 0 && symmetry_group.size() < 2)
      return who + "flips = " + std::to_string(flips) + " needs a symmetry_group of order >= 2 (the trivial group has no flip)";
  } else if (flips > 0 && symmetry_folds < 2)
    return who + "flips = " + std::to_string(flips) + " needs symmetry_folds >= 2 (a 1-fold object has no flip)";
  if (late_views > views)
    return who + "late_views = " + std::to_string(late_views) + " exceeds views = " + std::to_string(views);
  if (late_flips > flips)
    return who + "late_flips = " + std::to_string(late_flips) + " exceeds flips = " + std::to_string(flips);
  if (late_flips > late_views)
    return who + "late_flips = " + std::to_string(late_flips) + " exceeds late_views = " + std::to_string(late_views);
  if (flips - late_flips > views - late_views)
    return who + "flips - late_flips = " + std::to_string(flips - late_flips) + " do not fit in the first views - late_views = " +
           std::to_string(views - late_views) + " views";
  if (object_stream >> 32) return who + "object_stream = " + std::to_string(object_stream) + " must be < 2^32";
  if (std::string e = motion.validate(); !e.empty()) return who + e;
  return {};
}

RotationExperimentOptions paper_rotation_options(RotationObject object) {
  RotationExperimentOptions o;
  o.object_stream = static_cast<std::uint64_t>(object);
  if (object == RotationObject::filter) {
    o.error_quantile_deg = 6.9;
    o.flips = 7;
    o.late_flips = 6;
  }
  return o;
}

void synthetic::motion_path(const MotionOptions& motion, const Quaternion& start, std::size_t n, RandomStream& path_rng,
                 RandomStream& noise_seed_rng, std::vector<Quaternion>& truths, std::vector<Quaternion>& motions) {
  const auto axis_from = [](RandomStream& r) {
    Eigen::Vector3d a;
    do {
      for (int i = 0; i < 3; ++i) a[i] = r.normal();
    } while (!(a.norm() > 1e-6));
    return a.normalized();
  };
  const Eigen::Vector3d spin_axis = axis_from(path_rng);
  QuaternionArray<double> noise(n > 1 ? n - 1 : 0);
  if (motion.process_kappa != 0 && n > 1) {
    const auto noise_seed = static_cast<std::uint64_t>(noise_seed_rng.uniform() * 0x1p53);
    sample(gaussian_noise(motion.process_kappa), noise_seed, noise.mutable_view());
  }
  truths.assign(1, start);
  motions.assign(1, Quaternion{});
  for (std::size_t t = 1; t < n; ++t) {
    const Eigen::Vector3d a = motion.kind == MotionKind::tumble ? axis_from(path_rng) : spin_axis;
    const double theta = motion.min_step_deg + (motion.max_step_deg - motion.min_step_deg) * path_rng.uniform();
    const Quaternion u = rotation_about(a, theta * kDegree);
    Quaternion x = u * truths.back();
    if (motion.process_kappa != 0) x = noise.view()[t - 1] * x;
    motions.push_back(u);
    truths.push_back(positive_w(x.normalized()));
  }
}

RotationExperiment generate_rotation_experiment(const RotationExperimentOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  const std::size_t n = options.views;
  RotationExperiment out;
  const bool heavy = options.noise == RotationNoise::heavy;
  out.sigma_deg = heavy ? heavy_noise_sigma(options.error_quantile_deg, options.quantile_probability, options.outlier_fraction,
                                            options.outlier_scale)
                        : tangent_noise_sigma(options.error_quantile_deg, options.quantile_probability);
  const double sigma = out.sigma_deg * kDegree;
  const Eigen::Vector3d axis = safe_normalized(options.symmetry_axis);

  const std::uint64_t streams = options.object_stream << 32;
  RandomStream truth_rng(options.seed, streams + kTruthStream);
  out.truth = uniform_rotation(truth_rng);

  // Flip positions: a uniform subset of each window, then one group element per flip.
  out.flip_deg.assign(n, 0.0);
  if (options.flips > 0) {
    RandomStream rng(options.seed, streams + kFlipStream);
    const std::size_t early_count = n - options.late_views;
    std::vector<std::size_t> early(early_count), late(options.late_views);
    for (std::size_t i = 0; i < early_count; ++i) early[i] = i;
    for (std::size_t i = 0; i < options.late_views; ++i) late[i] = early_count + i;
    choose_subset(rng, late, options.late_flips);
    choose_subset(rng, early, options.flips - options.late_flips);
    std::vector<std::size_t> positions(late.begin(), late.begin() + static_cast<std::ptrdiff_t>(options.late_flips));
    positions.insert(positions.end(), early.begin(), early.begin() + static_cast<std::ptrdiff_t>(options.flips - options.late_flips));
    std::sort(positions.begin(), positions.end());
    const std::vector<Quaternion>& group = options.symmetry_group;
    if (!group.empty()) out.flip_element.assign(n, 0);
    const int folds = options.symmetry_folds;
    for (const std::size_t t : positions) {
      if (!group.empty()) {
        const std::size_t k = 1 + uniform_index(rng, group.size() - 1);
        out.flip_element[t] = k;
        out.flip_deg[t] = angular_distance_deg(group[k], Quaternion{});
        continue;
      }
      const int k = 1 + static_cast<int>(uniform_index(rng, static_cast<std::size_t>(folds - 1)));
      // 360 k / n folded into (-180, 180]; exact for n = 4 (90, 180, -90).
      const double deg = 360.0 * k / folds;
      out.flip_deg[t] = deg > 180 ? deg - 360 : deg;
    }
  }

  // c_t from its own stream, so that the normals (and so the noise axes) are those of the gaussian law.
  out.noise_scale.assign(n, 1.0);
  if (heavy) {
    RandomStream rng(options.seed, streams + kOutlierStream);
    for (std::size_t t = 0; t < n; ++t)
      if (rng.uniform() < options.outlier_fraction) out.noise_scale[t] = options.outlier_scale;
  }

  // The moving object's path x_t = n_t o u_t o x_{t-1}.
  if (options.motion.kind != MotionKind::none) {
    RandomStream path_rng(options.seed, streams + kMotionStream), seed_rng(options.seed, streams + kProcessNoiseStream);
    motion_path(options.motion, out.truth, n, path_rng, seed_rng, out.truths, out.motions);
  }

  RandomStream noise_rng(options.seed, streams + kNoiseStream);
  out.measurements.resize(n);
  out.noise_deg.resize(n);
  for (std::size_t t = 0; t < n; ++t) {
    Eigen::Vector3d omega;
    const double scale = out.noise_scale[t] * sigma;
    for (int i = 0; i < 3; ++i) omega[i] = scale * noise_rng.normal();
    const Quaternion w = rotation_from_vector(omega);
    out.noise_deg[t] = angular_distance_deg(w, Quaternion{});
    Quaternion z = w * (out.truths.empty() ? out.truth : out.truths[t]);
    // s_t on the right: a rotation about the object-frame axis (paper III-A: z_t o s, cf. p_S).
    if (!out.flip_element.empty()) z = z * options.symmetry_group[out.flip_element[t]].normalized();
    else if (out.flip_deg[t] != 0) z = z * rotation_about(axis, out.flip_deg[t] * kDegree);
    out.measurements[t] = positive_w(z);
  }
  return out;
}

}  // namespace bmm
