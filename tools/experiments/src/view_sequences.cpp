// III-B: view classification sequences (synthetic.hpp): the training directions, the test views and
// their cameras, and the classifier's Dirichlet output around the ideal confusion t(d).
#include "synthetic_support.hpp"

#include "bmm/models/measurement_models.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace bmm {
namespace {

using namespace synthetic;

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

}  // namespace

std::string_view object_name(ViewObject object) { return object == ViewObject::bunny ? "bunny" : "mug"; }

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
  if (std::string e = motion.validate(); !e.empty()) return who + e;
  // A moving sequence's path and noise streams (2^30 + s, 3 2^29 + s) must not meet the views' (1000 + s).
  if (motion.kind != MotionKind::none && sequences > (std::uint64_t{1} << 29) - 1000)
    return who + "sequences = " + std::to_string(sequences) + " is too many for a moving object (at most 2^29 - 1000)";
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
    if (options.motion.kind != MotionKind::none) {
      const std::uint64_t streams = options.object_stream << 32;
      RandomStream path_rng(options.seed, streams + kViewMotionStreamBase + s),
          seed_rng(options.seed, streams + kViewProcessNoiseStreamBase + s);
      motion_path(options.motion, seq.truth, options.views, path_rng, seed_rng, seq.truths, seq.motions);
    }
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

      // World direction object -> camera, R_q d (R_{x_i} d for a moving object).
      const Eigen::Vector3d c = (seq.truths.empty() ? seq.truth : seq.truths[i]).rotate(d);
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
