#include "bmm/engine/sweep.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/io/text.hpp"
#include "json_error.hpp"
#include "printable.hpp"

#include <nlohmann/json.hpp>
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <stdexcept>
#include <variant>

namespace bmm {
namespace {

/// Alpha vectors summing to 1 within this are divided by their sum (Table III prints 1.01 and 0.99).
constexpr double kAlphaSumTolerance = 0.02;
constexpr std::size_t kMaxParticles = 100000000;
constexpr std::size_t kMaxNmax = 10000;
constexpr int kMaxFolds = 1000;

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
// The shortest of %.15g, %.16g, %.17g that reads back as v: 0.95 stays "0.95", every value round-trips.
std::string num17(double v) {
  char b[40];
  for (int digits = 15; digits <= 17; ++digits) {
    std::snprintf(b, sizeof b, "%.*g", digits, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

// "" if the alpha vector is usable (>= 0, finite, sum within kAlphaSumTolerance of 1), else why not.
std::string check_alpha(std::span<const double> a) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!std::isfinite(a[i]) || a[i] < 0)
      return "weight " + std::to_string(i + 1) + " is " + num(a[i]) + " (expected a finite number >= 0)";
    sum += a[i];
  }
  if (std::abs(sum - 1) > kAlphaSumTolerance)
    return "the weights sum to " + num(sum) + " (expected 1, within " + num(kAlphaSumTolerance) + ")";
  return {};
}

// Within the models' own tolerance the weights go as given (the model divides by the sum, so a sweep run
// is bit-identical to `bmm fuse` with the same alpha); further off (Table III's 1.01, 0.99) divided here.
std::vector<double> normalized(std::span<const double> a) {
  const double sum = std::accumulate(a.begin(), a.end(), 0.0);
  std::vector<double> out(a.begin(), a.end());
  if (std::abs(sum - 1) > kProbabilitySumTolerance)
    for (double& v : out) v /= sum;
  return out;
}

#if defined(__GNUC__) && !defined(__clang__)  // GCC 12: false -Wrestrict in std::string's "x" + s (inlined)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
std::string join_alpha(std::span<const double> a, bool full) {
  std::string s;
  for (double v : a) s += (s.empty() ? "" : ";") + (full ? num17(v) : num(v));
  return s;
}
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

using Model = std::variant<GaussianMeasurementModel, SymmetricMeasurementModel>;

Model make_model(const Parametrization& p, const SweepGrid& grid) {
  if (p.model == SweepModel::gaussian) {
    GaussianModelOptions o;
    o.kappa = p.kappa;
    const std::vector<double> a = normalized(p.alpha);
    o.alpha = {a[0], a[1]};
    return GaussianMeasurementModel(o);
  }
  SymmetricModelOptions o;
  o.kappa = p.kappa;
  o.symmetry_group = rotation_group(grid.symmetry_axis, grid.symmetry_folds);
  o.alpha = normalized(p.alpha);
  return SymmetricMeasurementModel(o);
}

void measurement_mixture(const Model& model, const Quaternion& z, BinghamMixture& out) {
  std::visit([&](const auto& m) { m.measurement_mixture(z, out); }, model);
}

}  // namespace

std::string_view fusion_name(SweepFusion f) {
  switch (f) {
    case SweepFusion::smc: return "smc";
    case SweepFusion::mr: return "mr";
    case SweepFusion::histogram: return "histogram";
    case SweepFusion::raw: return "raw";
    case SweepFusion::average: return "average";
  }
  return "?";
}

std::string_view model_name(SweepModel m) {
  switch (m) {
    case SweepModel::gaussian: return "gaussian";
    case SweepModel::symmetric: return "symmetric";
    case SweepModel::none: return "none";
  }
  return "?";
}

std::string SweepGrid::validate() const {
  // The expanded grid (parametrizations()) must fit a vector.
  if (const double runs = parametrization_count(*this); runs > static_cast<double>(std::vector<Parametrization>().max_size()))
    return "particles, n_max, product_weights, gaussian_alpha, symmetric_alpha, kappa: " + num(runs) +
           " parametrizations are too many (the expanded grid would not fit size_t)";
  for (std::size_t m : particles)
    if (m < 2 || m > kMaxParticles)  // SmcOptions needs >= 2: checked here, before any run starts
      return "particles: " + std::to_string(m) + " is out of range (expected 2 to " + std::to_string(kMaxParticles) + ")";
  for (std::size_t n : n_max)
    if (n < 1 || n > kMaxNmax)
      return "n_max: " + std::to_string(n) + " is out of range (expected 1 to " + std::to_string(kMaxNmax) + ")";
  if (!n_max.empty() && product_weights.empty()) return "product_weights: empty (expected \"exact\" and/or \"dropped\")";
  if (particles.empty() && n_max.empty() && !baselines)
    return "particles, n_max: both empty and no baselines (expected at least one fusion method)";
  for (std::size_t i = 0; i < gaussian_alpha.size(); ++i)
    if (const std::string e = check_alpha(gaussian_alpha[i]); !e.empty())
      return "gaussian_alpha[" + std::to_string(i) + "]: " + e;
  if (symmetry_folds < 1 || symmetry_folds > kMaxFolds)
    return "symmetry_folds: " + std::to_string(symmetry_folds) + " is out of range (expected 1 to " +
           std::to_string(kMaxFolds) + ")";
  if (!is_direction(symmetry_axis))
    return "symmetry_axis: expected a finite non-zero vector";
  for (std::size_t i = 0; i < symmetric_alpha.size(); ++i) {
    if (symmetric_alpha[i].size() != static_cast<std::size_t>(symmetry_folds) + 1)
      return "symmetric_alpha[" + std::to_string(i) + "]: " + std::to_string(symmetric_alpha[i].size()) +
             " weights (expected symmetry_folds + 1 = " + std::to_string(symmetry_folds + 1) +
             ": one per rotation of the group, then the uniform component's)";
    if (const std::string e = check_alpha(symmetric_alpha[i]); !e.empty())
      return "symmetric_alpha[" + std::to_string(i) + "]: " + e;
  }
  if (gaussian_alpha.empty() && symmetric_alpha.empty())
    return "gaussian_alpha, symmetric_alpha: both empty (expected at least one measurement model)";
  if (kappa.empty()) return "kappa: empty (expected at least one concentration)";
  for (double k : kappa)
    if (!std::isfinite(k) || !(k < 0) || k < kMinConcentration)
      return "kappa: " + num(k) + " is out of range (expected a finite concentration < 0 and >= " +
             num(kMinConcentration) + ")";
  return {};
}

double parametrization_count(const SweepGrid& grid) {
  const double models = (static_cast<double>(grid.gaussian_alpha.size()) + static_cast<double>(grid.symmetric_alpha.size())) *
                        static_cast<double>(grid.kappa.size());
  return static_cast<double>(grid.particles.size()) * models +
         static_cast<double>(grid.n_max.size()) * static_cast<double>(grid.product_weights.size()) * models +
         (grid.baselines ? 2 + models : 0);
}

SweepGrid table1_grid() { return SweepGrid{}; }

SweepGrid table3_grid() {
  SweepGrid g;
  g.symmetric_alpha = {{0.25, 0.22, 0.22, 0.22, 0.1},
                       {0.45, 0.15, 0.15, 0.15, 0.1},
                       {0.65, 0.08, 0.08, 0.08, 0.1},
                       {0.85, 0.02, 0.02, 0.02, 0.1}};
  return g;
}

std::vector<Parametrization> parametrizations(const SweepGrid& grid) {
  if (const std::string e = grid.validate(); !e.empty()) throw std::invalid_argument("sweep grid: " + e);
  std::vector<Parametrization> models;  // model x alpha x kappa, fusion left blank
  for (const auto& a : grid.gaussian_alpha)
    for (double k : grid.kappa) {
      Parametrization p;
      p.model = SweepModel::gaussian;
      p.alpha.assign(a.begin(), a.end());
      p.kappa = k;
      models.push_back(std::move(p));
    }
  for (const auto& a : grid.symmetric_alpha)
    for (double k : grid.kappa) {
      Parametrization p;
      p.model = SweepModel::symmetric;
      p.alpha = a;
      p.kappa = k;
      models.push_back(std::move(p));
    }
  std::vector<Parametrization> all;
  for (std::size_t m : grid.particles)
    for (Parametrization p : models) {
      p.fusion = SweepFusion::smc;
      p.particles = m;
      all.push_back(std::move(p));
    }
  for (std::size_t n : grid.n_max)
    for (bool exact : grid.product_weights)
      for (Parametrization p : models) {
        p.fusion = SweepFusion::mr;
        p.n_max = n;
        p.exact_product_weights = exact;
        all.push_back(std::move(p));
      }
  if (grid.baselines) {
    Parametrization raw;
    raw.fusion = SweepFusion::raw;
    raw.model = SweepModel::none;
    all.push_back(raw);
    Parametrization avg = raw;
    avg.fusion = SweepFusion::average;
    all.push_back(avg);
    for (Parametrization p : models) {
      p.fusion = SweepFusion::histogram;
      all.push_back(std::move(p));
    }
  }
  return all;
}

std::string SweepOptions::validate() const {
  if (threads < 0) return "threads: " + std::to_string(threads) + " is negative (expected 0 = all cores, or >= 1)";
  if (late_views < 1) return "late_views: must be >= 1";
  if (const std::string e = map.validate(); !e.empty()) return "map: " + e;
  if (const std::string e = histogram.validate(); !e.empty()) return "histogram: " + e;
  return {};
}

std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t parametrization, std::uint64_t sequence, std::uint64_t slot) {
  std::uint64_t h = splitmix64(seed ^ 0x7377656570ull /* "sweep" */);
  h = splitmix64(h + parametrization);
  h = splitmix64(h + sequence);
  return splitmix64(h + slot);
}

std::vector<double> late_map_errors(const Parametrization& p, std::size_t index, const SweepSequence& sequence,
                                    std::size_t sequence_index, const SweepOptions& options,
                                    const QuaternionArray<double>& grid, const SweepGrid& model_grid) {
  const std::vector<Quaternion>& z = sequence.measurements;
  if (z.empty()) throw std::invalid_argument("sequence '" + sequence.name + "': no measurements");
  const std::size_t n = z.size();
  const std::size_t first = n - std::min(options.late_views, n);
  std::vector<double> errors;
  errors.reserve(n - first);
  const Quaternion truth = sequence.truth.normalized();

  switch (p.fusion) {
    case SweepFusion::raw:
      for (std::size_t t = first; t < n; ++t) errors.push_back(angular_distance_deg(z[t].normalized(), truth));
      return errors;
    case SweepFusion::average: {
      // Running scatter sum: O(1) per view, the same bits as quaternion_average(z_0..z_t).
      QuaternionAverage average;
      for (std::size_t t = 0; t < n; ++t) {
        average.add(z[t]);
        if (t >= first) errors.push_back(angular_distance_deg(average.estimate(), truth));
      }
      return errors;
    }
    default:
      break;
  }

  const Model model = make_model(p, model_grid);
  BinghamMixture measurement;
  if (p.fusion == SweepFusion::histogram) {
    HistogramFilter filter(grid);
    for (std::size_t t = 0; t < n; ++t) {
      measurement_mixture(model, z[t], measurement);
      filter.step(measurement);
      if (t >= first) errors.push_back(angular_distance_deg(filter.map_estimate(), truth));
    }
    return errors;
  }

  // One thread per (parametrization, sequence): the sweep's parallelism is over the pairs.
  oneapi::tbb::task_arena arena(1);
  std::unique_ptr<OrientationFilter> filter;
  if (p.fusion == SweepFusion::smc) {
    SmcOptions o;
    o.particles = p.particles;
    o.seed = stream_seed(options.seed, index, sequence_index, 0);
    o.arena = &arena;
    filter = std::make_unique<SmcFilter>(o);
  } else {
    MultiplyReduceOptions o;
    o.n_max = p.n_max;
    o.exact_product_weights = p.exact_product_weights;
    o.arena = &arena;
    filter = std::make_unique<MultiplyReduceFilter>(o);
  }
  MapEstimator map(options.map);
  for (std::size_t t = 0; t < n; ++t) {
    measurement_mixture(model, z[t], measurement);
    filter->step(measurement);
    if (t >= first) {
      MapEstimate e;
      arena.execute([&] { e = map.estimate(filter->posterior(), stream_seed(options.seed, index, sequence_index, 1 + t)); });
      errors.push_back(angular_distance_deg(e.mode, truth));
    }
  }
  return errors;
}

std::array<double, SweepMetrics::kDoubles> SweepMetrics::to_doubles() const {
  return {avg_map_deg, max_map_deg, below_1, below_3, below_5, static_cast<double>(errors)};
}

SweepMetrics SweepMetrics::from_doubles(std::span<const double> d) {
  if (d.size() != kDoubles) throw std::invalid_argument("SweepMetrics::from_doubles: expected 6 doubles");
  SweepMetrics m;
  m.avg_map_deg = d[0];
  m.max_map_deg = d[1];
  m.below_1 = d[2];
  m.below_3 = d[3];
  m.below_5 = d[4];
  m.errors = static_cast<std::size_t>(d[5]);
  return m;
}

SweepMetrics sweep_metrics(std::span<const std::vector<double>> late_errors) {
  if (late_errors.empty()) throw std::invalid_argument("sweep_metrics: no sequences");
  SweepMetrics m;
  std::size_t b1 = 0, b3 = 0, b5 = 0;
  double avg_sum = 0;
  for (const auto& e : late_errors) {
    if (e.empty()) throw std::invalid_argument("sweep_metrics: a sequence without late errors");
    double sum = 0;
    for (double x : e) {
      sum += x;
      m.max_map_deg = std::max(m.max_map_deg, x);
      b1 += x < 1;
      b3 += x < 3;
      b5 += x < 5;
    }
    avg_sum += sum / static_cast<double>(e.size());
    m.errors += e.size();
  }
  m.avg_map_deg = avg_sum / static_cast<double>(late_errors.size());
  const double total = static_cast<double>(m.errors);
  m.below_1 = static_cast<double>(b1) / total;
  m.below_3 = static_cast<double>(b3) / total;
  m.below_5 = static_cast<double>(b5) / total;
  return m;
}

std::vector<SweepMetrics> run_sweep(std::span<const Parametrization> all, std::span<const std::size_t> selected,
                                    std::span<const SweepSequence> sequences, const SweepGrid& grid,
                                    const SweepOptions& options) {
  if (const std::string e = options.validate(); !e.empty()) throw std::invalid_argument("sweep options: " + e);
  if (const std::string e = grid.validate(); !e.empty()) throw std::invalid_argument("sweep grid: " + e);
  if (sequences.empty()) throw std::invalid_argument("sweep: no sequences");
  for (const auto& s : sequences) {
    if (s.measurements.empty()) throw std::invalid_argument("sequence '" + s.name + "': no measurements");
    if (!is_unit(s.truth)) throw std::invalid_argument("sequence '" + s.name + "': the truth is not a unit quaternion");
    for (std::size_t t = 0; t < s.measurements.size(); ++t)
      if (!is_unit(s.measurements[t]))
        throw std::invalid_argument("sequence '" + s.name + "': measurement " + std::to_string(t) +
                                    " is not a unit quaternion");
  }
  std::vector<std::size_t> indices(selected.begin(), selected.end());
  if (selected.empty()) {
    indices.resize(all.size());
    std::iota(indices.begin(), indices.end(), std::size_t{0});
  }
  bool histogram = false;
  for (std::size_t i : indices) {
    if (i >= all.size()) throw std::invalid_argument("run_sweep: index " + std::to_string(i) + " is out of the grid");
    const Parametrization& p = all[i];
    histogram = histogram || p.fusion == SweepFusion::histogram;
    if (p.model == SweepModel::symmetric && p.alpha.size() != static_cast<std::size_t>(grid.symmetry_folds) + 1)
      throw std::invalid_argument("run_sweep: parametrization " + std::to_string(i) + " does not fit the grid's symmetry group");
  }
  const QuaternionArray<double> rotations = histogram ? rotation_grid(options.histogram.rotations) : QuaternionArray<double>{};

  const std::size_t S = sequences.size(), pairs = indices.size() * S;
  std::vector<std::vector<double>> errors(pairs);
  std::mutex progress_mutex;
  std::size_t done = 0;
  oneapi::tbb::task_arena arena(options.threads == 0 ? oneapi::tbb::task_arena::automatic : arena_threads(options.threads));
  arena.execute([&] {
    // The heavy SMC pairs come first in the grid; grain 1 with simple_partitioner lets idle threads take
    // any pair left, so the long ones do not end up serialized on one thread at the end.
    oneapi::tbb::parallel_for(
        oneapi::tbb::blocked_range<std::size_t>(0, pairs, 1),
        [&](const oneapi::tbb::blocked_range<std::size_t>& r) {
          for (std::size_t k = r.begin(); k != r.end(); ++k) {
            const std::size_t i = indices[k / S], s = k % S;
            errors[k] = late_map_errors(all[i], i, sequences[s], s, options, rotations, grid);
            if (options.progress) {
              const std::lock_guard lock(progress_mutex);
              options.progress(++done, pairs);
            }
          }
        },
        oneapi::tbb::simple_partitioner());
  });
  std::vector<SweepMetrics> metrics(indices.size());
  for (std::size_t j = 0; j < indices.size(); ++j)
    metrics[j] = sweep_metrics(std::span(errors).subspan(j * S, S));
  return metrics;
}

std::vector<SweepRow> rank_rows(std::span<const Parametrization> all, std::span<const SweepMetrics> metrics) {
  if (all.size() != metrics.size()) throw std::invalid_argument("rank_rows: one metrics entry per parametrization expected");
  std::vector<SweepRow> rows(all.size());
  for (std::size_t i = 0; i < all.size(); ++i) rows[i] = {0, i, all[i], metrics[i]};
  std::stable_sort(rows.begin(), rows.end(), [](const SweepRow& a, const SweepRow& b) {
    if (a.metrics.avg_map_deg != b.metrics.avg_map_deg) return a.metrics.avg_map_deg < b.metrics.avg_map_deg;
    if (a.metrics.max_map_deg != b.metrics.max_map_deg) return a.metrics.max_map_deg < b.metrics.max_map_deg;
    return a.index < b.index;
  });
  for (std::size_t r = 0; r < rows.size(); ++r) rows[r].rank = r + 1;
  return rows;
}

std::string format_sweep_csv(std::span<const SweepRow> rows) {
  std::string out =
      "rank,index,fusion,particles,n_max,product_weights,model,alpha,kappa,avg_map_deg,max_map_deg,below_1,"
      "below_3,below_5,errors\n";
  for (const SweepRow& r : rows) {
    const Parametrization& p = r.parametrization;
    const SweepMetrics& m = r.metrics;
    out += std::to_string(r.rank) + "," + std::to_string(r.index) + "," + std::string(fusion_name(p.fusion)) + ",";
    out += (p.fusion == SweepFusion::smc ? std::to_string(p.particles) : "") + ",";
    out += (p.fusion == SweepFusion::mr ? std::to_string(p.n_max) : "") + ",";
    out += std::string(p.fusion == SweepFusion::mr ? (p.exact_product_weights ? "exact" : "dropped") : "") + ",";
    out += std::string(model_name(p.model)) + "," + join_alpha(p.alpha, true) + ",";
    out += (p.model == SweepModel::none ? "" : num17(p.kappa)) + ",";
    out += num17(m.avg_map_deg) + "," + num17(m.max_map_deg) + "," + num17(m.below_1) + "," + num17(m.below_3) + "," +
           num17(m.below_5) + "," + std::to_string(m.errors) + "\n";
  }
  return out;
}

std::string format_sweep_markdown(std::span<const SweepRow> rows, std::size_t max_rows) {
  const auto fixed = [](double v, int digits) {
    char b[40];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return std::string(b);
  };
  std::string out =
      "| rank | avg. MAP | max. MAP | < 1° | < 3° | < 5° | fusion | M / N_max | weights | model | alpha | kappa |\n"
      "| ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | --- | --- | --- | ---: |\n";
  const std::size_t n = max_rows == 0 ? rows.size() : std::min(max_rows, rows.size());
  for (std::size_t i = 0; i < n; ++i) {
    const SweepRow& r = rows[i];
    const Parametrization& p = r.parametrization;
    const SweepMetrics& m = r.metrics;
    std::string size;
    if (p.fusion == SweepFusion::smc) size = std::to_string(p.particles);
    if (p.fusion == SweepFusion::mr) size = std::to_string(p.n_max);
#if defined(__GNUC__) && !defined(__clang__)  // GCC 12: false -Wrestrict in std::string's "x" + s (inlined)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
    std::string alpha = p.alpha.empty() ? "" : "[" + join_alpha(p.alpha, false) + "]";
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
    std::replace(alpha.begin(), alpha.end(), ';', ',');
    out += "| " + std::to_string(r.rank) + " | " + fixed(m.avg_map_deg, 2) + "° | " + fixed(m.max_map_deg, 2) +
           "° | " + fixed(m.below_1, 2) + " | " + fixed(m.below_3, 2) + " | " + fixed(m.below_5, 2) + " | " +
           std::string(p.fusion == SweepFusion::smc ? "SMC" : p.fusion == SweepFusion::mr ? "M+R" : fusion_name(p.fusion)) +
           " | " + size + " | " +
           std::string(p.fusion == SweepFusion::mr ? (p.exact_product_weights ? "exact" : "dropped") : "") + " | " +
           std::string(p.model == SweepModel::gaussian ? "p_G" : p.model == SweepModel::symmetric ? "p_S" : "") +
           " | " + alpha + " | " + (p.model == SweepModel::none ? "" : num(p.kappa)) + " |\n";
  }
  return out;
}

// ---------------------------------------------------------------------------------------------------
// Config reader.

namespace {

using Json = nlohmann::json;

[[noreturn]] void config_error(std::string_view source, std::string_view field, const std::string& what) {
  throw std::invalid_argument(std::string(source) + ": field \"" + std::string(field) + "\": " + what);
}

// A value for a message, bounded: a scalar as written (cut to 40 bytes), an array or object by its type
// only (dumping it would copy, and recurse over, whatever the config holds there).
std::string describe(const Json& v) {
  if (v.is_array() || v.is_object()) return std::string("an ") + v.type_name();
  return detail::printable(v.dump(), 40);
}

const Json& array_field(std::string_view source, std::string_view field, const Json& v) {
  if (!v.is_array()) config_error(source, field, "expected an array, got " + std::string(v.type_name()));
  return v;
}

double number(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_number()) config_error(source, field, "expected a number, got " + std::string(v.type_name()));
  return v.get<double>();
}

std::uint64_t count(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_number_integer() || (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0))
    config_error(source, field, "expected a non-negative integer, got " + describe(v));
  return v.get<std::uint64_t>();
}

std::vector<double> numbers(std::string_view source, const std::string& field, const Json& v) {
  array_field(source, field, v);
  std::vector<double> out;
  for (std::size_t i = 0; i < v.size(); ++i) out.push_back(number(source, field + "[" + std::to_string(i) + "]", v[i]));
  return out;
}

std::vector<std::size_t> counts(std::string_view source, const std::string& field, const Json& v) {
  array_field(source, field, v);
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < v.size(); ++i)
    out.push_back(static_cast<std::size_t>(count(source, field + "[" + std::to_string(i) + "]", v[i])));
  return out;
}

bool boolean(std::string_view source, const std::string& field, const Json& v) {
  if (!v.is_boolean()) config_error(source, field, "expected true or false, got " + describe(v));
  return v.get<bool>();
}

constexpr const char* kFields =
    "table, particles, n_max, product_weights, gaussian_alpha, symmetric_alpha, kappa, symmetry_folds, "
    "symmetry_axis, baselines, late_views, map_samples, map_refine, histogram_rotations";

}  // namespace

SweepGrid read_sweep_config(std::string_view json_text, std::string_view source, const SweepGrid& base,
                            SweepOptions* options, int* table) {
  io::check_json_depth(json_text, source);  // before parsing: nlohmann's values are recursive
  Json j;
  try {
    j = Json::parse(json_text);
  } catch (const Json::exception& e) {
    throw std::invalid_argument(std::string(source) + ": not valid JSON (" + detail::json_error_message(e) + ")");
  }
  if (!j.is_object()) throw std::invalid_argument(std::string(source) + ": expected a JSON object of sweep fields");
  SweepGrid g = base;
  if (j.contains("table")) {
    const std::uint64_t t = count(source, "table", j["table"]);
    if (t != 1 && t != 3) config_error(source, "table", describe(j["table"]) + " is not 1 or 3 (Table I or Table III)");
    g = t == 1 ? table1_grid() : table3_grid();
    if (table) *table = static_cast<int>(t);
  }
  for (const auto& [key, v] : j.items()) {
    if (key == "table") continue;
    if (key == "particles") g.particles = counts(source, key, v);
    else if (key == "n_max") g.n_max = counts(source, key, v);
    else if (key == "product_weights") {
      array_field(source, key, v);
      g.product_weights.clear();
      for (const auto& w : v) {
        if (w == "exact") g.product_weights.push_back(true);
        else if (w == "dropped") g.product_weights.push_back(false);
        else config_error(source, key, describe(w) + " is not \"exact\" or \"dropped\"");
      }
    } else if (key == "gaussian_alpha") {
      array_field(source, key, v);
      g.gaussian_alpha.clear();
      for (std::size_t i = 0; i < v.size(); ++i) {
        const std::string f = key + "[" + std::to_string(i) + "]";
        const std::vector<double> a = numbers(source, f, v[i]);
        if (a.size() != 2) config_error(source, f, "expected 2 weights (noise, outlier), got " + std::to_string(a.size()));
        g.gaussian_alpha.push_back({a[0], a[1]});
      }
    } else if (key == "symmetric_alpha") {
      array_field(source, key, v);
      g.symmetric_alpha.clear();
      for (std::size_t i = 0; i < v.size(); ++i) g.symmetric_alpha.push_back(numbers(source, key + "[" + std::to_string(i) + "]", v[i]));
    } else if (key == "kappa") g.kappa = numbers(source, key, v);
    else if (key == "symmetry_folds") {
      const std::uint64_t f = count(source, key, v);
      if (f < 1 || f > static_cast<std::uint64_t>(kMaxFolds)) config_error(source, key, describe(v) + " is out of range (expected 1 to 1000)");
      g.symmetry_folds = static_cast<int>(f);
    } else if (key == "symmetry_axis") {
      const std::vector<double> a = numbers(source, key, v);
      if (a.size() != 3) config_error(source, key, "expected 3 numbers [x, y, z], got " + std::to_string(a.size()));
      g.symmetry_axis = {a[0], a[1], a[2]};
    } else if (key == "baselines") g.baselines = boolean(source, key, v);
    else if (key == "late_views" || key == "map_samples" || key == "map_refine" || key == "histogram_rotations") {
      SweepOptions ignored;
      SweepOptions& o = options ? *options : ignored;
      if (key == "late_views") o.late_views = static_cast<std::size_t>(count(source, key, v));
      else if (key == "map_samples") o.map.samples = static_cast<std::size_t>(count(source, key, v));
      else if (key == "map_refine") o.map.refine = boolean(source, key, v);
      else o.histogram.rotations = static_cast<std::size_t>(count(source, key, v));
      if (const std::string e = o.validate(); !e.empty()) config_error(source, key, e);
    } else {
      config_error(source, key, std::string("unknown field (expected one of ") + kFields + ")");
    }
  }
  if (const std::string e = g.validate(); !e.empty()) {
    const std::string field = e.substr(0, e.find(':'));
    throw std::invalid_argument(std::string(source) + ": field \"" + field.substr(0, field.find('[')) + "\": " + e);
  }
  return g;
}

}  // namespace bmm
