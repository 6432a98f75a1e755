// bmm fuse's run loop (fuse_run.hpp): per view t the measurement model turns the measurement into a
// Bingham mixture over the object orientation q (eqs. 8-11), the filter fuses it,
// p(q | z_0..z_t) ~ p(z_t | q) p(q | z_0..z_{t-1}) (eq. 6, uniform first prior), and the MAP estimate
// of the posterior (sec. II-B: 50,000 samples, the most probable one, refined) goes to the sink.
#include "fuse_run.hpp"

#include "common.hpp"
#include "filter_setup.hpp"
#include "limits.hpp"

#include "bmm/engine/baselines.hpp"
#include "bmm/engine/filters.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/kernels/random.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"

#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

namespace bmm::cli::fuse {
namespace {

/// The MAP seed of each view, independent of the filter's own streams.
std::uint64_t map_seed(std::uint64_t seed, std::uint64_t view) {
  return splitmix64(splitmix64(seed ^ 0x6D61702D65737469ull /* "map-esti" */) + view);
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

/// The measurements, one per view, in the format the model reads.
struct Measurements {
  std::vector<std::uint64_t> views;
  io::RotationSequence rotations;  // gaussian, symmetric
  io::ViewSequence classifications;  // views
  std::vector<Quaternion> motions;  // u_t per view, or empty: a static object
};

Measurements read_measurements(const Input& input, ModelKind model, FilterKind filter) {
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
    m.motions = m.classifications.motions;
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
    m.motions = m.rotations.motions;
  }
  return m;
}

/// --truth-file: the true orientation of every view of the sequence (view,w,x,y,z; extra rows and
/// motion columns are allowed), in the sequence's view order.
std::vector<Quaternion> read_truths(const std::string& path, const std::vector<std::uint64_t>& views) {
  const Input input = read_input(path);
  const io::RotationSequence truth = io::parse_rotation_sequence_csv(input.text, input.source);
  std::vector<Quaternion> out;
  out.reserve(views.size());
  for (const std::uint64_t view : views) {
    const auto it = std::lower_bound(truth.views.begin(), truth.views.end(), view);  // increasing (the reader's rule)
    if (it == truth.views.end() || *it != view)
      throw std::invalid_argument("--truth-file " + input.source + ": no row for view " + std::to_string(view) +
                                  " (expected a true orientation for every view of the sequence)");
    out.push_back(truth.orientations[static_cast<std::size_t>(it - truth.views.begin())].normalized());
  }
  return out;
}

BinghamMixture measurement_mixture(const Model& model, const Measurements& m, std::size_t i) {
  if (const auto* g = std::get_if<GaussianMeasurementModel>(&model)) return g->measurement_mixture(m.rotations.orientations[i]);
  if (const auto* s = std::get_if<SymmetricMeasurementModel>(&model)) return s->measurement_mixture(m.rotations.orientations[i]);
  const auto& v = std::get<ViewClassificationModel>(model);
  return v.measurement_mixture(m.classifications.cameras[i], m.classifications.probabilities_of(i));
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

void run_fuse(const FuseArgs& args, FuseSink& sink, const std::optional<std::string>& sequence_text) {
  check_stdin_once({args.sequence, args.directions, args.truth_file, args.symmetry_rotations});
  const Setup setup = parse_setup(args);

  std::vector<Eigen::Vector3d> directions;
  if (setup.model == ModelKind::views && !model_free(setup.filter)) {
    const Input input = read_input(args.directions);
    directions = io::parse_directions_csv(input.text, input.source);
  }
  check_memory("fuse", fuse_memory(fuse_size(setup, directions.size())));
  const Measurements measurements =
      read_measurements(sequence_text ? Input{*sequence_text, args.sequence} : read_input(args.sequence), setup.model,
                        setup.filter);
  if (setup.model == ModelKind::views && measurements.classifications.direction_count != directions.size()) {
    const std::size_t D = measurements.classifications.direction_count;
    throw std::invalid_argument(args.sequence + " has " + std::to_string(D) + " class probabilities per view (p_0..p_" +
                                std::to_string(D - 1) + ") but " + args.directions + " has " +
                                std::to_string(directions.size()) +
                                " directions; expected one probability per training direction");
  }
  const bool moving = !measurements.motions.empty();
  if (moving && (setup.filter == FilterKind::average || setup.filter == FilterKind::histogram))
    throw std::invalid_argument(args.sequence + " has motion columns u_w,u_x,u_y,u_z (a moving object), which --filter " +
                                setup.filter_name + " cannot follow (use smc or mr; raw takes each measurement as it is)");
  std::vector<Quaternion> truths;  // --truth-file
  if (!args.truth_file.empty()) truths = read_truths(args.truth_file, measurements.views);
  // Everything is built before the header is written, so that a bad setup writes nothing.
  std::optional<Model> model;
  if (!model_free(setup.filter)) model.emplace(make_model(model_setup(setup, std::move(directions))));
  std::unique_ptr<OrientationFilter> filter;
  std::optional<HistogramFilter> histogram;
  if (setup.filter == FilterKind::histogram) {
    HistogramOptions o;
    o.rotations = setup.grid;
    histogram.emplace(o);  // o validated in parse_setup
  } else if (!model_free(setup.filter)) {
    filter = make_filter(filter_setup(setup));
  }
  QuaternionAverage average;  // --filter average
  MapEstimator map_estimator{MapOptions{}};
  // The MAP search runs on the filter's thread count too (its result does not depend on it).
  oneapi::tbb::task_arena arena(setup.threads == 0 ? oneapi::tbb::task_arena::automatic : arena_threads(setup.threads));

  // The prediction x_t = n_t o u_t o x_{t-1} before each view but the first: with motion columns, or
  // with --process-kappa alone (a random walk about a static orientation).
  std::optional<Bingham> process_noise;
  if (setup.process_kappa) process_noise = gaussian_noise(*setup.process_kappa);
  const bool predicting = filter && (moving || process_noise);

  if (!setup.alpha_note.empty()) sink.note(setup.alpha_note);
  sink.begin(setup.truth.has_value() || !truths.empty());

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
          std::optional<double> predict_seconds;
          if (predicting) {
            if (i > 0) {
              const Quaternion u = moving ? measurements.motions[i] : Quaternion{};
              if (process_noise) filter->predict(u, *process_noise);
              else filter->predict(u);
            }
            predict_seconds = seconds_since(start);
          }
          const StepSummary summary = filter->step(measurement_mixture(*model, measurements, i));
          const auto map_start = std::chrono::steady_clock::now();
          MapEstimate map;
          arena.execute([&] { map = map_estimator.estimate(filter->posterior(), map_seed(setup.seed, view)); });
          out.q = map.mode;
          out.log_density = map.log_density;
          out.summary = summary_json(summary, setup.filter, seconds_since(map_start), predict_seconds);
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
    sink.estimate(view, std::move(out), truths.empty() ? setup.truth : std::optional<Quaternion>(truths[i]));
  }
}

}  // namespace bmm::cli::fuse
