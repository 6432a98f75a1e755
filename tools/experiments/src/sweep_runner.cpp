// The sweep's runner (sweep.hpp): the seeds, one parametrization on one sequence (its late MAP
// errors), the Table II metrics, and the TBB-parallel run over all (parametrization, sequence) pairs.
#include "bmm/experiments/sweep.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/kernels/random.hpp"
#include "bmm/models/measurement_models.hpp"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/partitioner.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <variant>

namespace bmm {
namespace {

// Within the models' own tolerance the weights go as given (the model divides by the sum, so a sweep run
// is bit-identical to `bmm fuse` with the same alpha); further off (Table III's 1.01, 0.99) divided here.
std::vector<double> normalized(std::span<const double> a) {
  const double sum = std::accumulate(a.begin(), a.end(), 0.0);
  std::vector<double> out(a.begin(), a.end());
  if (std::abs(sum - 1) > kProbabilitySumTolerance)
    for (double& v : out) v /= sum;
  return out;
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

}  // namespace bmm
