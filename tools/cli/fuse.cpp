// bmm fuse: sequential orientation fusion of a measurement sequence (paper II.C, III), one MAP
// estimate per view on standard output as CSV `view,w,x,y,z[,error_deg]` or as JSON lines.
//
// Per view t: the measurement model turns the measurement into a Bingham mixture over the object
// orientation q (eqs. 8-11), the filter fuses it, p(q | z_0..z_t) ~ p(z_t | q) p(q | z_0..z_{t-1})
// (eq. 6, uniform first prior), and the MAP estimate of the posterior (sec. II-B: 50,000 samples,
// the most probable one, refined) is written and flushed at once, so that the lines of the views
// fused before an error are kept.
//
// The baselines of bmm/engine/baselines.hpp (paper Fig. 3) write the same lines: raw (the estimate
// after view t is z_t), average (Markley's average of z_0..z_t; both use no measurement model, so
// they need rotation measurements and know no symmetry) and histogram (the exact posterior of the
// chosen model on a fixed rotation grid, its MAP the grid rotation of largest posterior).
#include "common.hpp"
#include "limits.hpp"

#include "bmm/engine/baselines.hpp"
#include "bmm/engine/filters.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"

#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <variant>
#include <vector>

namespace bmm::cli {
namespace {

/// Defaults of the fusion, the paper's best settings (Tables I-III).
constexpr const char* kDefaultFilter = "smc";  // the paper's choice for complex models (III-A, III-B)
constexpr double kDefaultKappa = -60;          // Table II's best p_G concentration
constexpr int kDefaultFolds = 4;               // the filter object's 4-fold symmetry (III-A)
constexpr double kDefaultViewKappa = -27;      // the bunny's (III-B)
/// An alpha whose sum is off by more than kProbabilitySumTolerance but at most this is divided by its
/// sum (with a note): Table III prints vectors summing to 1.01 and 0.99.
constexpr double kAlphaRenormalizeTolerance = 0.02;
/// Upper bounds for the integer flags: far above any use, low enough that nothing absurd is allocated.
constexpr std::uint64_t kMaxFolds = 1000;
constexpr std::uint64_t kMaxThreads = 1024;

struct FuseArgs {
  std::string sequence;
  std::string filter;  // empty: kDefaultFilter
  std::string model;
  // Empty = not given: defaults apply, and flags that do not fit the filter/model are detected.
  std::string kappa, alpha, particles, nmax, symmetry_axis, folds, directions, view_kappa, truth, threads, grid;
  std::string seed;  // empty: 0
  bool json = false;
};

enum class FilterKind { smc, mr, raw, average, histogram };
enum class ModelKind { gaussian, symmetric, views };

// A flag that would have no effect with the chosen filter / model is an error, not silently ignored.
void reject(const std::string& value, const std::string& message) {
  if (!value.empty()) throw std::invalid_argument(message);
}

// A comma-separated list of any length >= 1 (parse_numbers wants the count).
std::vector<double> parse_list(const std::string& text, std::string_view flag) {
  const std::size_t count = static_cast<std::size_t>(std::count(text.begin(), text.end(), ',')) + 1;
  return parse_numbers(text, count, flag);
}

// splitmix64: the MAP seed of each view, independent of the filter's own streams.
std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
std::uint64_t map_seed(std::uint64_t seed, std::uint64_t view) {
  return splitmix64(splitmix64(seed ^ 0x6D61702D65737469ull /* "map-esti" */) + view);
}

std::string format17(double v) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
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

// The symmetric model's default alpha for an n-fold group: Table III's second vector
// (.45, .15, .15, .15, .1) for n = 4, and in general .45 for the identity, .45 shared by the other
// n - 1 rotations, .1 for the uniform component (n = 1: .9 and .1).
std::vector<double> default_symmetric_alpha(std::size_t folds) {
  std::vector<double> alpha(folds + 1);
  alpha[0] = folds == 1 ? 0.9 : 0.45;
  for (std::size_t j = 1; j < folds; ++j) alpha[j] = 0.45 / static_cast<double>(folds - 1);
  alpha[folds] = 0.1;
  return alpha;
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

// A library constructor's std::invalid_argument behind the flag(s) it came from.
template <class F>
auto with_context(std::string_view context, F&& make) {
  try {
    return make();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string(context) + ": " + e.what());
  }
}

// The first line of `text`, for recognizing the other sequence format.
bool header_starts_with(const std::string& text, std::string_view prefix) {
  std::string_view t = text;
  if (t.substr(0, 3) == "\xEF\xBB\xBF") t.remove_prefix(3);
  const std::string_view line = io::trim(t.substr(0, t.find('\n')));
  std::string compact;
  for (std::size_t i = 0; i < line.size() && compact.size() < prefix.size(); ++i)  // not the whole of a huge line
    if (line[i] != ' ' && line[i] != '\t') compact += line[i];
  return compact.rfind(prefix, 0) == 0;
}

using Model = std::variant<GaussianMeasurementModel, SymmetricMeasurementModel, ViewClassificationModel>;

// raw and average: no measurement model, no posterior density (model-free baselines).
bool model_free(FilterKind f) { return f == FilterKind::raw || f == FilterKind::average; }
bool is_baseline(FilterKind f) { return model_free(f) || f == FilterKind::histogram; }

struct Setup {
  FilterKind filter = FilterKind::smc;
  std::string filter_name = kDefaultFilter;
  ModelKind model = ModelKind::gaussian;
  std::uint64_t seed = 0;
  int threads = 0;
  std::size_t particles = SmcOptions{}.particles;
  std::size_t n_max = MultiplyReduceOptions{}.n_max;
  std::size_t grid = HistogramOptions{}.rotations;
  double kappa = kDefaultKappa;
  std::vector<double> alpha;  // empty: the model's default
  std::string alpha_note;
  Eigen::Vector3d symmetry_axis = Eigen::Vector3d::UnitZ();
  int folds = kDefaultFolds;
  double view_kappa = kDefaultViewKappa;
  std::optional<Quaternion> truth;
};

std::optional<Quaternion> parse_truth(const std::string& text) {
  if (text.empty()) return std::nullopt;
  const std::vector<double> t = parse_numbers(text, 4, "--truth");
  const Quaternion q(t[0], t[1], t[2], t[3]);
  if (!is_unit(q))
    throw std::invalid_argument("--truth: (w, x, y, z) has norm " + format_number(q.norm()) +
                                "; expected a unit quaternion (within " + format_number(kUnitNormTolerance) + ")");
  return q.normalized();
}

// Everything the flags say, checked before any file is read.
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
    reject(args.symmetry_axis, "--symmetry-axis" + no_model);
    reject(args.folds, "--folds" + no_model);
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
    reject(args.symmetry_axis, "--symmetry-axis applies to --model symmetric only");
    reject(args.folds, "--folds applies to --model symmetric only");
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
      if (!args.symmetry_axis.empty()) {
        const std::vector<double> a = parse_numbers(args.symmetry_axis, 3, "--symmetry-axis");
        s.symmetry_axis = {a[0], a[1], a[2]};
        if (!is_direction(s.symmetry_axis))
          throw std::invalid_argument("--symmetry-axis: the axis is zero (expected a non-zero vector x,y,z)");
      }
      if (!args.folds.empty()) {
        s.folds = static_cast<int>(parse_count(args.folds, "--folds", kMaxFolds));
        if (s.folds == 0) throw std::invalid_argument("--folds: must be >= 1");
      }
      const auto folds = static_cast<std::size_t>(s.folds);
      if (!args.alpha.empty()) {
        Alpha a = parse_alpha(args.alpha, folds + 1,
                              "--model symmetric with --folds " + std::to_string(folds) +
                                  " (one per rotation of the group, then the uniform component's)");
        s.alpha = std::move(a.values);
        s.alpha_note = std::move(a.note);
      } else {
        s.alpha = default_symmetric_alpha(folds);
      }
      break;
    }
    case ModelKind::views:
      s.view_kappa = parse_concentration(args.view_kappa, "--view-kappa", kDefaultViewKappa);
      break;
  }
  return s;
}

Model make_model(const Setup& s, std::vector<Eigen::Vector3d> directions) {
  switch (s.model) {
    case ModelKind::gaussian: {
      GaussianModelOptions o;
      o.kappa = s.kappa;
      if (!s.alpha.empty()) o.alpha = {s.alpha[0], s.alpha[1]};
      return with_context("--kappa/--alpha", [&] { return Model(GaussianMeasurementModel(o)); });
    }
    case ModelKind::symmetric: {
      SymmetricModelOptions o;
      o.kappa = s.kappa;
      o.symmetry_group = with_context("--symmetry-axis/--folds", [&] { return rotation_group(s.symmetry_axis, s.folds); });
      o.alpha = s.alpha;
      return with_context("--kappa/--alpha", [&] { return Model(SymmetricMeasurementModel(o)); });
    }
    case ModelKind::views: {
      ViewModelOptions o;
      o.directions = std::move(directions);
      o.view_kappa = s.view_kappa;
      return with_context("--view-kappa/--directions", [&] { return Model(ViewClassificationModel(o)); });
    }
  }
  throw std::logic_error("unknown model");
}

/// The measurements, one per view, in the format the model reads.
struct Measurements {
  std::vector<std::uint64_t> views;
  io::RotationSequence rotations;  // gaussian, symmetric
  io::ViewSequence classifications;  // views
};

Measurements read_measurements(const std::string& path, ModelKind model, FilterKind filter) {
  const Input input = read_input(path);
  Measurements m;
  if (model == ModelKind::views) {
    try {
      m.classifications = io::parse_view_sequence_csv(input.text, input.source);
    } catch (const io::Error& e) {
      if (header_starts_with(input.text, "view,w,x,y,z"))
        throw io::Error(std::string(e.what()) + " (this is a rotation-measurement sequence: use --model gaussian or symmetric)");
      throw;
    }
    m.views = m.classifications.views;
  } else {
    try {
      m.rotations = io::parse_rotation_sequence_csv(input.text, input.source);
    } catch (const io::Error& e) {
      if (header_starts_with(input.text, "view,cam_w"))
        throw io::Error(std::string(e.what()) +
                        (model_free(filter) ? " (this is a view-classification sequence: --filter raw and average need "
                                              "rotation measurements)"
                                            : " (this is a view-classification sequence: use --model views)"));
      throw;
    }
    m.views = m.rotations.views;
  }
  return m;
}

BinghamMixture measurement_mixture(const Model& model, const Measurements& m, std::size_t i) {
  if (const auto* g = std::get_if<GaussianMeasurementModel>(&model)) return g->measurement_mixture(m.rotations.orientations[i]);
  if (const auto* s = std::get_if<SymmetricMeasurementModel>(&model)) return s->measurement_mixture(m.rotations.orientations[i]);
  const auto& v = std::get<ViewClassificationModel>(model);
  return v.measurement_mixture(m.classifications.cameras[i], m.classifications.probabilities_of(i));
}

std::unique_ptr<OrientationFilter> make_filter(const Setup& s) {
  if (s.filter == FilterKind::smc) {
    SmcOptions o;
    o.particles = s.particles;
    o.seed = s.seed;
    o.threads = s.threads;
    return with_context("--particles", [&] { return std::unique_ptr<OrientationFilter>(std::make_unique<SmcFilter>(o)); });
  }
  MultiplyReduceOptions o;
  o.n_max = s.n_max;
  o.threads = s.threads;
  return with_context("--nmax", [&] { return std::unique_ptr<OrientationFilter>(std::make_unique<MultiplyReduceFilter>(o)); });
}

// A stage time, or null for the stages the filter does not have (one key set for both filters).
nlohmann::ordered_json stage(bool has, double seconds) { return has ? nlohmann::ordered_json(seconds) : nullptr; }

nlohmann::ordered_json summary_json(const StepSummary& s, FilterKind filter, double map_seconds) {
  const bool smc = filter == FilterKind::smc, mr = !smc;
  nlohmann::ordered_json j;
  j["step"] = s.step;
  j["seconds"] = s.seconds;
  j["weighting_seconds"] = stage(smc, s.weighting_seconds);
  j["resampling_seconds"] = stage(smc, s.resampling_seconds);
  j["fit_seconds"] = stage(smc, s.fit_seconds);
  j["sampling_seconds"] = stage(smc, s.sampling_seconds);
  j["product_seconds"] = stage(mr, s.product_seconds);
  j["reduction_seconds"] = stage(mr, s.reduction_seconds);
  j["map_seconds"] = map_seconds;
  j["effective_sample_size"] = stage(smc, s.effective_sample_size);
  j["components"] = s.components;
  j["components_before_reduction"] = mr ? nlohmann::ordered_json(s.components_before_reduction) : nullptr;
  j["threads_requested"] = s.threads_requested;
  j["threads_used"] = s.threads_used;
  return j;
}

// The summary of a baseline step: the same keys as the filters', those it has no counterpart for
// null (no mixture, no thread arena: threads_requested null, threads_used 1).
nlohmann::ordered_json baseline_summary_json(std::size_t step, double seconds, std::optional<double> map_seconds) {
  nlohmann::ordered_json j;
  j["step"] = step;
  j["seconds"] = seconds;
  for (const char* key : {"weighting_seconds", "resampling_seconds", "fit_seconds", "sampling_seconds",
                          "product_seconds", "reduction_seconds"})
    j[key] = nullptr;
  j["map_seconds"] = map_seconds ? nlohmann::ordered_json(*map_seconds) : nullptr;
  j["effective_sample_size"] = nullptr;
  j["components"] = nullptr;
  j["components_before_reduction"] = nullptr;
  j["threads_requested"] = nullptr;
  j["threads_used"] = 1;
  return j;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

/// One view's output: the estimate, the log posterior density there (null for raw and average) and
/// the step summary.
struct ViewEstimate {
  Quaternion q;
  nlohmann::ordered_json log_density;
  nlohmann::ordered_json summary;
};

// What sizes the run's memory (limits.hpp), known before the sequence is read.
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
                    : s.model == ModelKind::symmetric ? static_cast<std::uint64_t>(s.folds) + 1
                                                      : directions;
  return size;
}

void run_fuse(const FuseArgs& args) {
  check_stdin_once({args.sequence, args.directions});
  const Setup setup = parse_setup(args);

  std::vector<Eigen::Vector3d> directions;
  if (setup.model == ModelKind::views && !model_free(setup.filter)) {
    const Input input = read_input(args.directions);
    directions = io::parse_directions_csv(input.text, input.source);
  }
  check_memory("fuse", fuse_memory(fuse_size(setup, directions.size())));
  const Measurements measurements = read_measurements(args.sequence, setup.model, setup.filter);
  if (setup.model == ModelKind::views && measurements.classifications.direction_count != directions.size()) {
    const std::size_t D = measurements.classifications.direction_count;
    throw std::invalid_argument(args.sequence + " has " + std::to_string(D) + " class probabilities per view (p_0..p_" +
                                std::to_string(D - 1) + ") but " + args.directions + " has " +
                                std::to_string(directions.size()) +
                                " directions; expected one probability per training direction");
  }
  // Everything is built before the header is written, so that a bad setup writes nothing.
  std::optional<Model> model;
  if (!model_free(setup.filter)) model.emplace(make_model(setup, std::move(directions)));
  std::unique_ptr<OrientationFilter> filter;
  std::optional<HistogramFilter> histogram;
  if (setup.filter == FilterKind::histogram) {
    HistogramOptions o;
    o.rotations = setup.grid;
    histogram.emplace(o);  // o validated in parse_setup
  } else if (!model_free(setup.filter)) {
    filter = make_filter(setup);
  }
  QuaternionAverage average;  // --filter average
  MapEstimator map_estimator{MapOptions{}};
  // The MAP search runs on the filter's thread count too (its result does not depend on it).
  oneapi::tbb::task_arena arena(setup.threads == 0 ? oneapi::tbb::task_arena::automatic : arena_threads(setup.threads));

  if (!setup.alpha_note.empty()) std::cerr << "bmm fuse: note: " << setup.alpha_note << '\n';
  if (!args.json) write_stdout(setup.truth ? "view,w,x,y,z,error_deg\n" : "view,w,x,y,z\n");

  const std::vector<Quaternion>& z = measurements.rotations.orientations;
  for (std::size_t i = 0; i < measurements.views.size(); ++i) {
    const std::uint64_t view = measurements.views[i];
    ViewEstimate out;
    try {
      const auto start = std::chrono::steady_clock::now();
      switch (setup.filter) {
        case FilterKind::raw:
          // As measured: for a symmetric object a flipped measurement is taken as it is.
          out.q = z[i].normalized();
          out.summary = baseline_summary_json(i + 1, seconds_since(start), std::nullopt);
          break;
        case FilterKind::average:
          // The same call as bmm sweep's average row; flipped measurements are averaged in as measured.
          average.add(z[i]);  // the running sum: O(1) per view, the bits of quaternion_average(z_0..z_i)
          out.q = average.estimate();
          out.summary = baseline_summary_json(i + 1, seconds_since(start), std::nullopt);
          break;
        case FilterKind::histogram: {
          histogram->step(measurement_mixture(*model, measurements, i));
          const double step_seconds = seconds_since(start);
          const auto map_start = std::chrono::steady_clock::now();
          const std::size_t k = histogram->map_index();
          out.q = histogram->map_estimate();
          const double map_seconds = seconds_since(map_start);
          if (args.json) out.log_density = histogram->log_density(k);
          out.summary = baseline_summary_json(i + 1, step_seconds, map_seconds);
          break;
        }
        case FilterKind::smc:
        case FilterKind::mr: {
          const StepSummary summary = filter->step(measurement_mixture(*model, measurements, i));
          const auto map_start = std::chrono::steady_clock::now();
          MapEstimate map;
          arena.execute([&] { map = map_estimator.estimate(filter->posterior(), map_seed(setup.seed, view)); });
          out.q = map.mode;
          out.log_density = map.log_density;
          out.summary = summary_json(summary, setup.filter, seconds_since(map_start));
          break;
        }
      }
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::length_error&) {
      throw;
    } catch (const std::exception& e) {
      // Lines already written stay; the error says where the sequence stopped.
      throw std::runtime_error("view " + std::to_string(view) + ": " + e.what());
    }
    const Quaternion& q = out.q;
    const double error = setup.truth ? angular_distance_deg(q, *setup.truth) : 0.0;
    if (args.json) {
      nlohmann::ordered_json j;
      j["view"] = view;
      j["w"] = q.w;
      j["x"] = q.x;
      j["y"] = q.y;
      j["z"] = q.z;
      if (setup.truth) j["error_deg"] = error;
      j["log_density"] = std::move(out.log_density);
      j["summary"] = std::move(out.summary);
      write_stdout(j.dump() + "\n");
    } else {
      std::string line = std::to_string(view) + "," + format17(q.w) + "," + format17(q.x) + "," + format17(q.y) + "," +
                         format17(q.z);
      if (setup.truth) line += "," + format17(error);
      write_stdout(line + "\n");
    }
  }
}

}  // namespace

void add_fuse_command(CLI::App& app, Commands& commands) {
  auto args = std::make_shared<FuseArgs>();
  const SmcOptions smc;
  const MultiplyReduceOptions mr;
  CLI::App* cmd = app.add_subcommand(
      "fuse", "fuse a measurement sequence view by view (MAP estimate per view: CSV view,w,x,y,z on stdout)");
  cmd->add_option("sequence", args->sequence,
                  "(required) gaussian/symmetric: rotation sequence CSV view,w,x,y,z; views: view sequence CSV "
                  "view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}; - = stdin")
      ->type_name("SEQUENCE.csv");
  cmd->add_option("--filter", args->filter,
                  "smc (default): sequential Monte Carlo (II.C.2); mr: multiply & reduce (II.C.1); baselines "
                  "(Fig. 3): raw: z_t itself; average: Markley's average of z_0..z_t (raw, average: no --model, "
                  "rotation sequences only); histogram: the model's posterior on a rotation grid, its best "
                  "grid rotation")
      ->type_name("smc|mr|raw|average|histogram");
  cmd->add_option("--model", args->model,
                  "(required; none with --filter raw, average) gaussian: p_G (eq. 15-17); symmetric: p_S, one component per symmetry rotation; "
                  "views: view classification (III-B)")
      ->type_name("gaussian|symmetric|views");
  cmd->add_option("--kappa", args->kappa,
                  "gaussian/symmetric: measurement concentration, K = kappa (1,1,1), < 0 (default " +
                      format_number(kDefaultKappa) + ")")
      ->type_name("K");
  cmd->add_option("--alpha", args->alpha,
                  "gaussian: noise,outlier weights (default 0.95,0.05); symmetric: one weight per rotation "
                  "(0, +step, -step, ..., 180 last) then the uniform's (default 0.45,0.15,0.15,0.15,0.1 for 4 "
                  "folds); sum 1 (within 2%: divided by the sum, with a note)")
      ->type_name("A1,A2,...");
  cmd->add_option("--particles", args->particles,
                  "smc only: particles M (default " + std::to_string(smc.particles) + ", at most 10^8 and the memory limit)")
      ->type_name("M");
  cmd->add_option("--nmax", args->nmax,
                  "mr only: components kept after each step, N_max (default " + std::to_string(mr.n_max) +
                      ", at most 10^4 and the memory limit)")
      ->type_name("N");
  cmd->add_option("--grid", args->grid,
                  "histogram only: rotations G of its super-Fibonacci grid, at most 10^7 (default " +
                      std::to_string(HistogramOptions{}.rotations) +
                      ": spacing 2 (pi^2/G)^(1/3) rad = 3.7 deg)")
      ->type_name("G");
  cmd->add_option("--symmetry-axis", args->symmetry_axis, "symmetric only: the object-frame axis (default 0,0,1)")
      ->type_name("X,Y,Z");
  cmd->add_option("--folds", args->folds,
                  "symmetric only: n of the n-fold rotation group about the axis (default " +
                      std::to_string(kDefaultFolds) + ", at most " + std::to_string(kMaxFolds) + ")")
      ->type_name("N");
  cmd->add_option("--directions", args->directions,
                  "views only (required): CSV x,y,z of the D training directions (object frame, object to camera)")
      ->type_name("DIRS.csv");
  cmd->add_option("--view-kappa", args->view_kappa,
                  "views only: concentration off each viewing circle, < 0 (default " +
                      format_number(kDefaultViewKappa) + ")")
      ->type_name("K");
  cmd->add_option("--truth", args->truth, "the true orientation: adds error_deg, the angle to it in degrees")
      ->type_name("W,X,Y,Z");
  cmd->add_option("--seed", args->seed,
                  "smc, mr: 64-bit seed (default 0) of the SMC filter and of the MAP sampling (view v uses a seed "
                  "derived from S and v); same output on any thread count")
      ->type_name("S");
  cmd->add_option("--threads", args->threads,
                  "smc, mr: threads of the filter and the MAP search; 0 = all cores (default), more than the cores: the cores")
      ->type_name("T");
  cmd->add_flag("--json", args->json,
                "JSON lines instead of CSV: view, w, x, y, z, [error_deg,] log_density (null for raw, average) "
                "and the step summary");
  cmd->footer("Flags that do not apply to the chosen filter or model are errors. Lines are written (and flushed) "
              "as soon as each view is fused.");
  commands.push_back({cmd, [args] { run_fuse(*args); }});
}

}  // namespace bmm::cli
