#include "bmm/experiments/synthetic.hpp"

#include "format_number.hpp"
#include "random_stream.hpp"

#include "bmm/models/measurement_models.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace bmm {
namespace {

using detail::format_number;

constexpr double kPi = std::numbers::pi;
constexpr double kDegree = kPi / 180;

// Stream numbers of the seed (documented in the header).
constexpr std::uint64_t kTruthStream = 0, kNoiseStream = 1, kFlipStream = 2, kOutlierStream = 3, kViewStreamBase = 1000;

// Uniform on SO(3): a standard normal 4-vector, normalized (isotropic on S^3), sign fixed to w >= 0.
Quaternion uniform_rotation(RandomStream& rng) {
  Eigen::Vector4d v;
  do {
    for (int i = 0; i < 4; ++i) v[i] = rng.normal();
  } while (!(v.norm() > 1e-6));  // a zero vector has probability ~0; redrawn all the same
  v.normalize();
  if (v[0] < 0) v = -v;
  return Quaternion::from_wxyz(v);
}

// exp(omega / 2): the rotation by |omega| about omega / |omega|.
Quaternion rotation_from_vector(const Eigen::Vector3d& omega) {
  const double angle = omega.norm();
  if (angle == 0) return Quaternion{};
  const Eigen::Vector3d axis = omega / angle;
  const double s = std::sin(angle / 2);
  return Quaternion{std::cos(angle / 2), s * axis.x(), s * axis.y(), s * axis.z()};
}

Quaternion rotation_about(const Eigen::Vector3d& unit_axis, double angle) {
  const double s = std::sin(angle / 2);
  return Quaternion{std::cos(angle / 2), s * unit_axis.x(), s * unit_axis.y(), s * unit_axis.z()};
}

Quaternion positive_w(const Quaternion& q) { return q.w < 0 ? -q : q; }

// A uniform index in [0, n) from 53 random bits (n small: the bias is below 2^-40).
std::size_t uniform_index(RandomStream& rng, std::size_t n) {
  const auto k = static_cast<std::size_t>(rng.uniform() * static_cast<double>(n));
  return std::min(k, n - 1);
}

// The first m entries of `items` become a uniform random m-subset (partial Fisher-Yates).
void choose_subset(RandomStream& rng, std::vector<std::size_t>& items, std::size_t m) {
  for (std::size_t i = 0; i < m; ++i) std::swap(items[i], items[i + uniform_index(rng, items.size() - i)]);
}

// Gamma(shape, 1) by Marsaglia and Tsang (2000) for shape >= 1; for shape < 1, Gamma(shape + 1) U^(1/shape)
// (exact; underflows to 0 for tiny shapes, which is the right limit: such components get p = 0).
double gamma_variate(RandomStream& rng, double shape) {
  if (shape < 1) {
    const double g = gamma_variate(rng, shape + 1);
    return g * std::exp(std::log(rng.uniform()) / shape);
  }
  const double d = shape - 1.0 / 3.0, c = 1.0 / std::sqrt(9 * d);
  for (;;) {
    double x, v;
    do {
      x = rng.normal();
      v = 1 + c * x;
    } while (v <= 0);
    v = v * v * v;
    const double u = rng.uniform();
    if (std::log(u) < 0.5 * x * x + d - d * v + d * std::log(v)) return d * v;
  }
}

double angle_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  // atan2 form: accurate for nearly (anti)parallel unit vectors, where acos loses digits.
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

std::string check_axis(const Eigen::Vector3d& axis, const char* name) {
  if (!is_direction(axis))
    return std::string(name) + " = (" + format_number(axis.x()) + ", " + format_number(axis.y()) + ", " +
           format_number(axis.z()) + ") must be a finite non-zero vector";
  return {};
}

}  // namespace

double maxwell_cdf(double x) {
  if (!(x > 0)) return 0;
  return std::erf(x / std::numbers::sqrt2) - std::sqrt(2 / kPi) * x * std::exp(-x * x / 2);
}

double maxwell_quantile(double p) {
  if (!(p > 0 && p < 1)) throw std::invalid_argument("maxwell_quantile: p = " + format_number(p) + " must be in (0, 1)");
  // The chi_3 CDF is increasing; bisect on [0, 40] (F(40) = 1 to double precision) to the last bit.
  double lo = 0, hi = 40;
  for (int i = 0; i < 200 && hi - lo > 0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (maxwell_cdf(mid) < p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double heavy_noise_sigma(double angle, double p, double fraction, double scale) {
  const std::string who = "heavy_noise_sigma: ";
  if (!(std::isfinite(angle) && angle > 0)) throw std::invalid_argument(who + "angle = " + format_number(angle) + " must be finite and > 0");
  if (!(p > 0 && p < 1)) throw std::invalid_argument(who + "p = " + format_number(p) + " must be in (0, 1)");
  if (!(fraction >= 0 && fraction < 1))
    throw std::invalid_argument(who + "fraction = " + format_number(fraction) + " must be in [0, 1)");
  if (!(std::isfinite(scale) && scale >= 1)) throw std::invalid_argument(who + "scale = " + format_number(scale) + " must be finite and >= 1");
  // G(sigma) = P(|omega| <= angle) decreases in sigma. Bracket: sigma_hi = angle / chi3^-1(p) gives
  // G <= p (the outlier term's M(angle / (s sigma)) <= M(angle / sigma) = p); sigma_lo = sigma_hi / s
  // gives G >= p (M(angle / sigma_lo) >= M(angle / (s sigma_lo)) = p).
  const double hi0 = angle / maxwell_quantile(p);
  double lo = hi0 / scale, hi = hi0;
  const auto G = [&](double sigma) { return (1 - fraction) * maxwell_cdf(angle / sigma) + fraction * maxwell_cdf(angle / (scale * sigma)); };
  for (int i = 0; i < 200 && hi - lo > 0; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (mid == lo || mid == hi) break;
    (G(mid) > p ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double tangent_noise_sigma(double angle, double p) {
  if (!(std::isfinite(angle) && angle > 0))
    throw std::invalid_argument("tangent_noise_sigma: angle = " + format_number(angle) + " must be finite and > 0");
  return angle / maxwell_quantile(p);
}

std::string_view object_name(RotationObject object) {
  switch (object) {
    case RotationObject::valve: return "valve";
    case RotationObject::control: return "control";
    case RotationObject::filter: return "filter";
  }
  return "?";
}

std::string_view object_name(ViewObject object) { return object == ViewObject::bunny ? "bunny" : "mug"; }

// ---------------------------------------------------------------------------------------------------
// III-A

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
  if (flips > 0 && symmetry_folds < 2)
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
    const int folds = options.symmetry_folds;
    for (const std::size_t t : positions) {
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

  RandomStream noise_rng(options.seed, streams + kNoiseStream);
  out.measurements.resize(n);
  out.noise_deg.resize(n);
  for (std::size_t t = 0; t < n; ++t) {
    Eigen::Vector3d omega;
    const double scale = out.noise_scale[t] * sigma;
    for (int i = 0; i < 3; ++i) omega[i] = scale * noise_rng.normal();
    const Quaternion w = rotation_from_vector(omega);
    out.noise_deg[t] = angular_distance_deg(w, Quaternion{});
    Quaternion z = w * out.truth;
    // s_t on the right: a rotation about the object-frame axis (paper III-A: z_t o s, cf. p_S).
    if (out.flip_deg[t] != 0) z = z * rotation_about(axis, out.flip_deg[t] * kDegree);
    out.measurements[t] = positive_w(z);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------
// III-B

std::vector<Eigen::Vector3d> training_view_directions() {
  struct Ring {
    double polar_deg;
    int count;
    double offset;
  };
  constexpr Ring rings[] = {{0, 1, 0}, {27, 6, 0.5}, {54, 9, 0}, {81, 12, 0.5}};
  std::vector<Eigen::Vector3d> d;
  d.reserve(28);
  for (const Ring& r : rings) {
    const double polar = r.polar_deg * kDegree;
    for (int j = 0; j < r.count; ++j) {
      const double azimuth = 2 * kPi * (j + r.offset) / r.count;
      d.emplace_back(std::sin(polar) * std::cos(azimuth), std::sin(polar) * std::sin(azimuth), std::cos(polar));
      d.back().normalize();
    }
  }
  return d;
}

std::string ViewExperimentOptions::validate() const {
  const std::string who = "ViewExperimentOptions: ";
  if (sequences == 0) return who + "sequences = 0 (expected at least 1)";
  if (views == 0) return who + "views = 0 (expected at least 1)";
  if (views > kMaxSyntheticViews || sequences > kMaxSyntheticViews || views * sequences > kMaxSyntheticViews)
    return who + "views x sequences = " + std::to_string(views) + " x " + std::to_string(sequences) +
           " is too many (at most 2^40 views in all: the buffers would not fit)";
  if (!(std::isfinite(view_sigma_deg) && view_sigma_deg > 0 && view_sigma_deg <= 180))
    return who + "view_sigma_deg = " + format_number(view_sigma_deg) + " must be in (0, 180] degrees";
  if (!(symmetry_confusion >= 0 && symmetry_confusion <= 1))
    return who + "symmetry_confusion = " + format_number(symmetry_confusion) + " must be in [0, 1]";
  if (std::string e = check_axis(symmetry_axis, "symmetry_axis"); !e.empty()) return who + e;
  if (!(std::isfinite(concentration) && concentration > 0))
    return who + "concentration = " + format_number(concentration) + " must be finite and > 0";
  if (!(min_training_separation_deg >= 0 && min_training_separation_deg <= 10))
    return who + "min_training_separation_deg = " + format_number(min_training_separation_deg) +
           " must be in [0, 10] degrees";
  if (!(probability_floor >= 0 && probability_floor <= 0.01))
    return who + "probability_floor = " + format_number(probability_floor) + " must be in [0, 0.01]";
  if (object_stream >> 32) return who + "object_stream = " + std::to_string(object_stream) + " must be < 2^32";
  // Sequence streams must not run into the next object's.
  if (sequences > (std::uint64_t{1} << 32) - 1000) return who + "sequences = " + std::to_string(sequences) + " is too many";
  return {};
}

ViewExperimentOptions paper_view_options(ViewObject object) {
  ViewExperimentOptions o;
  o.object_stream = object == ViewObject::bunny ? 3 : 4;
  if (object == ViewObject::mug) o.symmetry_confusion = 0.4;
  return o;
}

namespace {

// t(d) for validated options; `axis` normalized, `directions` the training directions.
std::vector<double> confusion(const ViewExperimentOptions& o, const Eigen::Vector3d& axis,
                              const std::vector<Eigen::Vector3d>& directions, const Eigen::Vector3d& d) {
  const double s = o.view_sigma_deg * kDegree, beta = o.symmetry_confusion;
  const double to_axis = angle_between(axis, d);
  std::vector<double> t(directions.size());
  double sum = 0;
  for (std::size_t k = 0; k < directions.size(); ++k) {
    const double theta = angle_between(d, directions[k]);
    const double phi = std::abs(to_axis - angle_between(axis, directions[k]));
    t[k] = (1 - beta) * std::exp(-theta * theta / (2 * s * s)) + beta * std::exp(-phi * phi / (2 * s * s));
    sum += t[k];
  }
  if (!(sum > 0)) {
    // Every weight underflowed (s tiny, d far from all): the confusion is the nearest direction alone.
    std::size_t best = 0;
    for (std::size_t k = 1; k < directions.size(); ++k)
      if (d.dot(directions[k]) > d.dot(directions[best])) best = k;
    std::fill(t.begin(), t.end(), 0.0);
    t[best] = 1;
    return t;
  }
  for (double& v : t) v /= sum;
  return t;
}

}  // namespace

std::vector<double> view_confusion(const ViewExperimentOptions& options, const Eigen::Vector3d& d) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  return confusion(options, safe_normalized(options.symmetry_axis), training_view_directions(), d);
}

ViewExperiment generate_view_experiment(const ViewExperimentOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument(e);
  ViewExperiment out;
  out.training_directions = training_view_directions();
  const auto& training = out.training_directions;
  const std::size_t D = training.size();
  const Eigen::Vector3d axis = safe_normalized(options.symmetry_axis);
  const double min_cos = std::cos(options.min_training_separation_deg * kDegree);

  out.sequences.resize(options.sequences);
  for (std::size_t s = 0; s < options.sequences; ++s) {
    RandomStream rng(options.seed, (options.object_stream << 32) + kViewStreamBase + s);
    SyntheticViewSequence& seq = out.sequences[s];
    seq.truth = uniform_rotation(rng);
    seq.directions.resize(options.views);
    seq.nearest.resize(options.views);
    seq.cameras.resize(options.views);
    seq.probabilities.resize(options.views * D);
    std::vector<double> g(D);
    for (std::size_t i = 0; i < options.views; ++i) {
      // Uniform on the half-sphere z >= 0: z = U1 (Archimedes), azimuth 2 pi U2; redrawn near training views.
      Eigen::Vector3d d;
      std::size_t nearest = 0;
      for (;;) {
        const double z = rng.uniform(), azimuth = 2 * kPi * rng.uniform();
        const double r = std::sqrt(std::max(0.0, 1 - z * z));
        d = Eigen::Vector3d(r * std::cos(azimuth), r * std::sin(azimuth), z);
        double best = -2;
        for (std::size_t k = 0; k < D; ++k) {
          const double c = d.dot(training[k]);
          if (c > best) best = c, nearest = k;
        }
        if (!(best > min_cos) || options.min_training_separation_deg == 0) break;
      }
      seq.directions[i] = d;
      seq.nearest[i] = nearest;

      const Eigen::Vector3d c = seq.truth.rotate(d);  // world direction object -> camera, R_q d
      const double roll = 2 * kPi * rng.uniform();
      seq.cameras[i] = positive_w(shortest_arc(Eigen::Vector3d::UnitZ(), -c) * rotation_about(Eigen::Vector3d::UnitZ(), roll));

      const std::vector<double> t = confusion(options, axis, training, d);
      double* p = &seq.probabilities[i * D];
      for (;;) {
        double sum = 0;
        for (std::size_t k = 0; k < D; ++k) sum += g[k] = gamma_variate(rng, options.concentration * t[k]);
        if (!(sum > 0)) continue;  // every variate underflowed: probability ~0, redrawn
        double kept = 0;
        for (std::size_t k = 0; k < D; ++k) {
          p[k] = g[k] / sum;
          if (p[k] < options.probability_floor) p[k] = 0;
          kept += p[k];
        }
        if (!(kept > 0)) continue;
        for (std::size_t k = 0; k < D; ++k) p[k] /= kept;
        break;
      }
    }
  }
  return out;
}

}  // namespace bmm
