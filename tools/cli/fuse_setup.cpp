// bmm fuse: parsing and checking its flags (fuse_setup.hpp).
#include "fuse_setup.hpp"

#include "common.hpp"

#include "bmm/io/sequence.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/symmetry_group.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace bmm::cli::fuse {
namespace {

// A flag that would have no effect with the chosen filter / model is an error, not silently ignored.
void reject(const std::string& value, const std::string& message) {
  if (!value.empty()) throw std::invalid_argument(message);
}

// A comma-separated list of any length >= 1 (parse_numbers wants the count).
std::vector<double> parse_list(const std::string& text, std::string_view flag) {
  const std::size_t count = static_cast<std::size_t>(std::count(text.begin(), text.end(), ',')) + 1;
  return parse_numbers(text, count, flag);
}

struct Alpha {
  std::vector<double> values;
  std::string note;  // non-empty if they were divided by their sum
};

// --alpha: `expected` weights >= 0. Within kProbabilitySumTolerance of 1 they go to the model as given
// (it divides by the sum); within kAlphaRenormalizeTolerance they are divided here, with a note.
Alpha parse_alpha(const std::string& text, std::size_t expected, std::string_view model_words) {
  Alpha a{parse_list(text, "--alpha"), {}};
  if (a.values.size() != expected)
    throw std::invalid_argument("--alpha: expected " + std::to_string(expected) + " weights for " +
                                std::string(model_words) + ", got " + std::to_string(a.values.size()));
  double sum = 0;
  for (std::size_t i = 0; i < a.values.size(); ++i) {
    if (a.values[i] < 0)
      throw std::invalid_argument("--alpha: item " + std::to_string(i + 1) + ": " + format_number(a.values[i]) +
                                  " is negative (weights must be >= 0)");
    sum += a.values[i];
  }
  const double off = std::abs(sum - 1);
  // 1e-12 of slack: a sum typed as exactly 1.02 (0.99 + 0.03) rounds a few ulps above it.
  if (off > kAlphaRenormalizeTolerance + 1e-12)
    throw std::invalid_argument("--alpha: the weights sum to " + format_number(sum) + "; expected 1 (within " +
                                format_number(kAlphaRenormalizeTolerance) + ")");
  if (off > kProbabilitySumTolerance) {
    for (double& v : a.values) v /= sum;
    a.note = "--alpha sums to " + format_number(sum) + ", not 1: divided by the sum";
  }
  return a;
}

// A model concentration (kappa, view_kappa): finite, < 0, >= kMinConcentration.
double parse_concentration(const std::string& text, std::string_view flag, double fallback) {
  if (text.empty()) return fallback;
  const double k = parse_numbers(text, 1, flag)[0];
  if (!(k < 0))
    throw std::invalid_argument(std::string(flag) + ": " + format_number(k) +
                                " must be < 0 (0 would be the uniform distribution)");
  if (k < kMinConcentration)
    throw std::invalid_argument(std::string(flag) + ": " + format_number(k) + " is below the supported range (>= " +
                                format_number(kMinConcentration) + ")");
  return k;
}

// The symmetric model's flags, with their names.
std::vector<std::pair<std::string, std::string>> symmetry_flags(const FuseArgs& args) {
  return {{args.symmetry_axis, "--symmetry-axis"},
          {args.folds, "--folds"},
          {args.symmetry_group, "--symmetry-group"},
          {args.symmetry_second_axis, "--symmetry-second-axis"},
          {args.symmetry_rotations, "--symmetry-rotations"},
          {args.symmetry, "--symmetry"}};
}

Eigen::Vector3d parse_axis(const std::string& text, const std::string& flag) {
  const std::vector<double> a = parse_numbers(text, 3, flag);
  const Eigen::Vector3d v(a[0], a[1], a[2]);
  if (!is_direction(v)) throw std::invalid_argument(flag + ": the axis is zero (expected a non-zero vector x,y,z)");
  return v;
}

// --symmetry, --symmetry-axis, --folds, --symmetry-group, --symmetry-second-axis, --symmetry-rotations
// into s.symmetry_group (identity first) and s.continuous_axis; returns the group in words for
// messages ("--folds 4", "--symmetry-group O (order 24)").
std::string parse_symmetry(const FuseArgs& args, Setup& s) {
  const bool continuous = !args.symmetry.empty();
  if (continuous && args.symmetry != "continuous")
    throw std::invalid_argument("--symmetry: '" + args.symmetry + "' is not continuous (the one kind: full rotational "
                                "symmetry about --symmetry-axis; finite groups are --symmetry-group)");
  const auto exclusive = [&](const std::string& a, const std::string& a_flag, const std::string& b, const std::string& b_flag) {
    if (!a.empty() && !b.empty()) throw std::invalid_argument(a_flag + " and " + b_flag + " exclude each other");
  };
  exclusive(args.folds, "--folds", args.symmetry_group, "--symmetry-group");
  exclusive(args.folds, "--folds", args.symmetry_rotations, "--symmetry-rotations");
  exclusive(args.symmetry_group, "--symmetry-group", args.symmetry_rotations, "--symmetry-rotations");
  exclusive(args.symmetry_second_axis, "--symmetry-second-axis", args.symmetry_rotations, "--symmetry-rotations");
  if (!continuous)
    exclusive(args.symmetry_axis, "--symmetry-axis", args.symmetry_rotations,
              "--symmetry-rotations (the file's rotations are in the object frame already)");
  if (continuous && !args.folds.empty())
    throw std::invalid_argument("--folds does not apply to --symmetry continuous (every rotation about the axis is a "
                                "symmetry already)");
  if (!args.symmetry_axis.empty()) s.symmetry_axis = parse_axis(args.symmetry_axis, "--symmetry-axis");
  if (continuous) s.continuous_axis = s.symmetry_axis;

  if (!args.symmetry_rotations.empty()) {
    const Input input = read_input(args.symmetry_rotations);
    s.symmetry_group = io::parse_rotations_csv(input.text, input.source);
    if (const std::string e = check_symmetry_group(s.symmetry_group); !e.empty())
      throw std::invalid_argument("--symmetry-rotations " + args.symmetry_rotations + ": not a rotation group: " + e +
                                  " (elements numbered from 0 in the file's row order)");
    return "--symmetry-rotations " + args.symmetry_rotations + " (order " + std::to_string(s.symmetry_group.size()) + ")";
  }
  if (!args.symmetry_group.empty()) {
    const bool cyclic = args.symmetry_group[0] == 'C';
    if (cyclic)
      reject(args.symmetry_second_axis, "--symmetry-second-axis does not apply to --symmetry-group " +
                                            args.symmetry_group + " (a cyclic group has one axis)");
    const Eigen::Vector3d second = args.symmetry_second_axis.empty()
                                       ? Eigen::Vector3d::UnitX()
                                       : parse_axis(args.symmetry_second_axis, "--symmetry-second-axis");
    s.symmetry_group = with_context("--symmetry-group " + args.symmetry_group, [&] {
      return symmetry_group(args.symmetry_group, s.symmetry_axis, second);
    });
    return "--symmetry-group " + args.symmetry_group + " (order " + std::to_string(s.symmetry_group.size()) + ")";
  }
  reject(args.symmetry_second_axis, "--symmetry-second-axis applies to --symmetry-group D<n>, T, O or I only");
  if (continuous) {
    s.symmetry_group = {Quaternion{}};
    return "--symmetry continuous";
  }
  int folds = kDefaultFolds;
  if (!args.folds.empty()) {
    folds = static_cast<int>(parse_count(args.folds, "--folds", kMaxFolds));
    if (folds == 0) throw std::invalid_argument("--folds: must be >= 1");
  }
  s.symmetry_group = rotation_group(s.symmetry_axis, folds);
  return "--folds " + std::to_string(folds);
}

std::optional<Quaternion> parse_truth(const std::string& text) {
  if (text.empty()) return std::nullopt;
  return unit_quaternion(parse_numbers(text, 4, "--truth"), "--truth");
}

}  // namespace

Setup parse_setup(const FuseArgs& args) {
  Setup s;
  require(args.sequence, "SEQUENCE.csv (the measurement sequence)");

  const std::string filter = args.filter.empty() ? kDefaultFilter : args.filter;
  if (filter == "smc") s.filter = FilterKind::smc;
  else if (filter == "mr") s.filter = FilterKind::mr;
  else if (filter == "raw") s.filter = FilterKind::raw;
  else if (filter == "average") s.filter = FilterKind::average;
  else if (filter == "histogram") s.filter = FilterKind::histogram;
  else throw std::invalid_argument("--filter: '" + filter + "' is not one of smc, mr, raw, average, histogram");
  s.filter_name = filter;
  const std::string with_filter = "--filter " + filter;

  if (model_free(s.filter)) {
    // No likelihood, so nothing of a measurement model applies; a view classification measures no
    // orientation that could be taken or averaged.
    if (args.model == "views")
      throw std::invalid_argument(with_filter + " needs rotation measurements; a view classification measures no "
                                  "orientation (use --filter histogram, smc or mr with --model views)");
    const std::string no_model = " does not apply to " + with_filter + " (it uses no measurement model)";
    reject(args.model, "--model" + no_model);
    reject(args.kappa, "--kappa" + no_model);
    reject(args.alpha, "--alpha" + no_model);
    for (const auto& [value, flag] : symmetry_flags(args)) reject(value, flag + no_model);
    reject(args.directions, "--directions" + no_model);
    reject(args.view_kappa, "--view-kappa" + no_model);
  } else if (args.model.empty()) {
    throw std::invalid_argument("--model is required (one of gaussian, symmetric, views)");
  }
  if (is_baseline(s.filter)) {
    reject(args.particles, "--particles applies to --filter smc only (M of SMC)");
    reject(args.nmax, "--nmax applies to --filter mr only (N_max of multiply & reduce)");
    reject(args.seed, "--seed does not apply to " + with_filter + " (it draws no random numbers)");
    reject(args.threads, "--threads does not apply to " + with_filter + " (it runs on one thread)");
  }
  if (s.filter != FilterKind::histogram)
    reject(args.grid, "--grid applies to --filter histogram only (the rotations of its grid)");
  if (is_baseline(s.filter))
    reject(args.process_kappa, "--process-kappa applies to --filter smc and mr only (" + with_filter +
                                   " has no prediction step)");
  if (!args.truth.empty() && !args.truth_file.empty())
    throw std::invalid_argument("--truth and --truth-file exclude each other (a fixed truth, or one per view)");
  if (model_free(s.filter)) {
    s.truth = parse_truth(args.truth);
    return s;
  }

  if (args.model == "gaussian") s.model = ModelKind::gaussian;
  else if (args.model == "symmetric") s.model = ModelKind::symmetric;
  else if (args.model == "views") s.model = ModelKind::views;
  else throw std::invalid_argument("--model: '" + args.model + "' is not one of gaussian, symmetric, views");

  // Flags that would have no effect with this filter / model.
  if (s.filter == FilterKind::smc) reject(args.nmax, "--nmax applies to --filter mr only (N_max of multiply & reduce)");
  if (s.filter == FilterKind::mr) reject(args.particles, "--particles applies to --filter smc only (M of SMC)");
  if (s.model != ModelKind::symmetric) {
    for (const auto& [value, flag] : symmetry_flags(args)) reject(value, flag + " applies to --model symmetric only");
  }
  if (s.model != ModelKind::views) {
    reject(args.directions, "--directions applies to --model views only");
    reject(args.view_kappa, "--view-kappa applies to --model views only");
  } else {
    reject(args.kappa, "--kappa does not apply to --model views (its concentration is --view-kappa)");
    reject(args.alpha, "--alpha does not apply to --model views (the class probabilities weight its components)");
    if (args.directions.empty())
      throw std::invalid_argument("--directions DIRS.csv is required for --model views (the D training view "
                                  "directions, CSV x,y,z)");
  }

  if (!args.seed.empty()) s.seed = parse_count(args.seed, "--seed");
  if (!args.threads.empty()) s.threads = static_cast<int>(parse_count(args.threads, "--threads", kMaxThreads));
  if (!args.particles.empty()) {
    s.particles = static_cast<std::size_t>(parse_count(args.particles, "--particles", kMaxFuseParticles));
    if (s.particles == 0) throw std::invalid_argument("--particles: must be >= 1");
  }
  if (!args.nmax.empty()) {
    s.n_max = static_cast<std::size_t>(parse_count(args.nmax, "--nmax", kMaxFuseNmax));
    if (s.n_max == 0) throw std::invalid_argument("--nmax: must be >= 1");
  }
  if (!args.grid.empty()) {
    s.grid = static_cast<std::size_t>(parse_count(args.grid, "--grid", kMaxFuseGrid));
    if (s.grid == 0) throw std::invalid_argument("--grid: must be >= 1");
  }
  s.truth = parse_truth(args.truth);
  if (!args.process_kappa.empty())
    s.process_kappa = parse_concentration(args.process_kappa, "--process-kappa", kDefaultKappa);

  switch (s.model) {
    case ModelKind::gaussian:
      s.kappa = parse_concentration(args.kappa, "--kappa", kDefaultKappa);
      if (!args.alpha.empty()) {
        Alpha a = parse_alpha(args.alpha, 2, "--model gaussian (noise, outlier)");
        s.alpha = std::move(a.values);
        s.alpha_note = std::move(a.note);
      }
      break;
    case ModelKind::symmetric: {
      s.kappa = parse_concentration(args.kappa, "--kappa", kDefaultKappa);
      const std::string group_words = parse_symmetry(args, s);
      const std::size_t order = s.symmetry_group.size();
      if (!args.alpha.empty()) {
        Alpha a = parse_alpha(args.alpha, order + 1,
                              "--model symmetric with " + group_words +
                                  " (one per rotation of the group, then the uniform component's)");
        s.alpha = std::move(a.values);
        s.alpha_note = std::move(a.note);
      } else {
        s.alpha = default_symmetric_alpha(order);
      }
      break;
    }
    case ModelKind::views:
      s.view_kappa = parse_concentration(args.view_kappa, "--view-kappa", kDefaultViewKappa);
      break;
  }
  return s;
}

ModelSetup model_setup(const Setup& s, std::vector<Eigen::Vector3d> directions) {
  ModelSetup m;
  m.kind = s.model;
  m.kappa = s.kappa;
  m.alpha = s.alpha;
  m.symmetry_group = s.symmetry_group;
  m.continuous_axis = s.continuous_axis;
  m.directions = std::move(directions);
  m.view_kappa = s.view_kappa;
  return m;
}

FilterSetup filter_setup(const Setup& s) {
  FilterSetup f;
  f.smc = s.filter == FilterKind::smc;
  f.particles = s.particles;
  f.n_max = s.n_max;
  f.seed = s.seed;
  f.threads = s.threads;
  return f;
}

FuseSize fuse_size(const Setup& s, std::size_t directions) {
  FuseSize size;
  size.threads = s.threads;
  size.method = s.filter == FilterKind::smc ? FuseMethod::smc
                : s.filter == FilterKind::mr ? FuseMethod::mr
                : s.filter == FilterKind::histogram ? FuseMethod::histogram
                                                    : FuseMethod::baseline;
  size.particles = s.particles;
  size.n_max = s.n_max;
  size.grid = s.grid;
  size.components = s.model == ModelKind::gaussian    ? 2
                    : s.model == ModelKind::symmetric ? static_cast<std::uint64_t>(s.symmetry_group.size()) + 1
                                                      : directions;
  return size;
}

}  // namespace bmm::cli::fuse
