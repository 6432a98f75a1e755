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
//
// Files: fuse_setup.cpp (the flags and their checks), filter_setup.cpp (the model and the filter),
// fuse_writers.cpp (the output lines); here the run loop and the command's flags.
#include "common.hpp"
#include "filter_setup.hpp"
#include "fuse_setup.hpp"
#include "fuse_writers.hpp"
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
#include "bmm/models/symmetry_group.hpp"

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

namespace bmm::cli {
namespace {

using namespace fuse;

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

void run_fuse(const FuseArgs& args) {
  check_stdin_once({args.sequence, args.directions, args.truth_file, args.symmetry_rotations});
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

  if (!setup.alpha_note.empty()) std::cerr << "bmm fuse: note: " << setup.alpha_note << '\n';
  write_header(args.json, setup.truth.has_value() || !truths.empty());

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
    write_estimate(view, std::move(out), truths.empty() ? setup.truth : std::optional<Quaternion>(truths[i]), args.json);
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
                  "view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}; either may add the motion u_t of a moving object "
                  "as columns u_w,u_x,u_y,u_z (smc, mr predict with it); - = stdin")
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
                  "gaussian: noise,outlier weights (default 0.95,0.05); symmetric: one weight per rotation of the "
                  "group in its order (--folds: 0, +step, -step, ..., 180 last) then the uniform's (default 0.45 for "
                  "the identity, 0.45 shared by the other rotations, 0.1: 0.45,0.15,0.15,0.15,0.1 for 4 folds); sum 1 "
                  "(within 2%: divided by the sum, with a note)")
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
  cmd->add_option("--symmetry-group", args->symmetry_group,
                  "symmetric only: the object's symmetry group instead of --folds: C<n> (n-fold about the axis), D<n> "
                  "(order 2n: C<n> and n half turns about axes perpendicular to it, the first the second axis), T, O, I "
                  "(orders 12, 24, 60: the half turns about the axis, the second axis and their cross product are "
                  "elements; for O quarter turns; docs/formats.md)")
      ->type_name("GROUP");
  cmd->add_option("--symmetry-second-axis", args->symmetry_second_axis,
                  "--symmetry-group D<n>, T, O, I: the group's second axis, perpendicular to --symmetry-axis (default 1,0,0)")
      ->type_name("X,Y,Z");
  cmd->add_option("--symmetry-rotations", args->symmetry_rotations,
                  "symmetric only: the group as a CSV w,x,y,z of its rotations (object frame), identity first, closed "
                  "under the product within " +
                      format_number(kSymmetryToleranceDeg) + " deg")
      ->type_name("FILE.csv");
  cmd->add_option("--symmetry", args->symmetry,
                  "symmetric only: continuous: also symmetric under every rotation about --symmetry-axis (a "
                  "cylinder; components with k3 = 0); the group is then C1, or D1 for alike ends")
      ->type_name("continuous");
  cmd->add_option("--directions", args->directions,
                  "views only (required): CSV x,y,z of the D training directions (object frame, object to camera)")
      ->type_name("DIRS.csv");
  cmd->add_option("--view-kappa", args->view_kappa,
                  "views only: concentration off each viewing circle, < 0 (default " +
                      format_number(kDefaultViewKappa) + ")")
      ->type_name("K");
  cmd->add_option("--truth", args->truth, "the true orientation: adds error_deg, the angle to it in degrees")
      ->type_name("W,X,Y,Z");
  cmd->add_option("--truth-file", args->truth_file,
                  "the true orientation per view, CSV view,w,x,y,z (a row for every view of the sequence; a moving "
                  "object's): adds error_deg; excludes --truth")
      ->type_name("TRUTH.csv");
  cmd->add_option("--process-kappa", args->process_kappa,
                  "smc, mr: process noise of a moving object, n_t ~ Bingham K = KP (1,1,1), mode identity, < 0; "
                  "predicts x_t = n_t o u_t o x_{t-1} before each view but the first (u_t from the sequence's "
                  "u_w,u_x,u_y,u_z columns, the identity without them). Without it and without u columns the "
                  "object is static")
      ->type_name("KP");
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
