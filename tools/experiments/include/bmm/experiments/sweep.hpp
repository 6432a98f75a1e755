#pragma once
// Parameter sweeps of the paper's evaluation (sec. III-A, Tables I-III): every parametrization of a
// grid (fusion method x measurement model x concentration) fuses every rotation sequence view by view,
// and is scored by the MAP error of its posterior over the last views, as in Table II.
//
// Grid (SweepGrid, expanded by parametrizations() in this order):
//   fusion:  SMC with M in `particles`, then M+R with N_max in `n_max` x `product_weights`
//            (exact: w_ij = alpha_i beta_j Int(B_i B_j); dropped: w_ij = alpha_i beta_j, the older C
//            library's product, MultiplyReduceOptions::exact_product_weights);
//   model:   p_G with alpha in `gaussian_alpha`, then p_S with alpha in `symmetric_alpha`;
//   kappa:   `kappa`, innermost.
// Table I (table1_grid): M {100000}, N_max {1, 5, 10}, p_G alpha {(.9,.1), (.95,.05), (.99,.01)},
// kappa {-900, -480, -240, -120, -60, -27}: 4 x 3 x 6 = 72. Table III (table3_grid): Table I plus
// p_S alpha {(.25,.22,.22,.22,.1), (.45,.15,.15,.15,.1), (.65,.08,.08,.08,.1), (.85,.02,.02,.02,.1)}
// (the first sums to 1.01, the third to 0.99 as printed: each is divided by its sum): 4 x 7 x 6 = 168.
// With `baselines` the grid ends with the baselines of bmm/engine/baselines.hpp: the raw measurement,
// the quaternion average (one row each) and the histogram filter for every (model, alpha, kappa).
//
// Seeding: parametrization p (its index in the full expanded grid) on sequence s uses the SMC seed
// stream_seed(seed, p, s, 0) and, for the MAP estimate after view t, stream_seed(seed, p, s, 1 + t):
// the results do not depend on the thread count, on the order in which the pairs run, or on which
// subset of the grid a process runs (MPI ranks).
//
// Metrics (Table II) of one parametrization over S sequences, with L = late_views and e_{s,t} the
// MAP error angle(MAP_t, truth_s) in degrees (angular_distance_deg: the rotation angle between them)
// after fusing view t of sequence s; T_s = the last min(L, views_s) views of sequence s:
//   avg_map_deg = (1/S) sum_s (1/|T_s|) sum_{t in T_s} e_{s,t}    (the paper's "avg. MAP error")
//   max_map_deg = max_s max_{t in T_s} e_{s,t}                      ("max. MAP")
//   below_k     = |{(s, t): t in T_s, e_{s,t} < k degrees}| / sum_s |T_s|,  k = 1, 3, 5   ("% < 1")
// MAP estimates (MapEstimator, sec. II-B: 50,000 samples, the best one refined by Newton ascent) are
// taken after the views in T_s only. Ranking: avg_map_deg ascending, then max_map_deg, then the index.
#include "bmm/engine/baselines.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/map_estimate.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace bmm {

/// How a parametrization fuses the measurements: the two BMM filters of the paper, then the baselines.
enum class SweepFusion { smc, mr, histogram, raw, average };
enum class SweepModel { gaussian, symmetric, none };

/// "smc", "mr", "histogram", "raw", "average"; "gaussian", "symmetric", "none".
std::string_view fusion_name(SweepFusion f);
std::string_view model_name(SweepModel m);

struct Parametrization {
  SweepFusion fusion = SweepFusion::smc;
  std::size_t particles = 0;          ///< SMC: M; 0 otherwise
  std::size_t n_max = 0;              ///< M+R: N_max; 0 otherwise
  bool exact_product_weights = true;  ///< M+R: see the file comment; true otherwise
  SweepModel model = SweepModel::gaussian;  ///< none for raw and average
  std::vector<double> alpha;          ///< as given in the grid (the model divides by their sum); empty for none
  double kappa = 0;                   ///< < 0; 0 for none
};

struct SweepGrid {
  std::vector<std::size_t> particles = {100000};
  std::vector<std::size_t> n_max = {1, 5, 10};
  /// M+R product weights to sweep: true = exact, false = dropped integral. Paper grid: exact only.
  std::vector<bool> product_weights = {true};
  std::vector<std::array<double, 2>> gaussian_alpha = {{0.9, 0.1}, {0.95, 0.05}, {0.99, 0.01}};
  /// |G| + 1 weights each (group order 0, +90, -90, 180 for the 4-fold group, then the uniform).
  /// Empty in Table I; an alpha that sums to 1 within 0.02 is divided by its sum (Table III prints
  /// vectors that sum to 1.01 and 0.99), further off is an error.
  std::vector<std::vector<double>> symmetric_alpha = {};
  std::vector<double> kappa = {-900, -480, -240, -120, -60, -27};
  /// p_S's group: symmetry_folds-fold rotations about symmetry_axis (object frame). The filter's.
  int symmetry_folds = 4;
  Eigen::Vector3d symmetry_axis = Eigen::Vector3d::UnitZ();
  /// Append the baseline rows (raw, average, histogram per model/alpha/kappa).
  bool baselines = true;

  /// Empty if valid, otherwise the field, what is wrong and what was expected.
  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// Table I (72 BMM parametrizations) and Table III (168), baselines on.
SweepGrid table1_grid();
SweepGrid table3_grid();

/// How many parametrizations parametrizations(grid) gives, without expanding it (a double: no
/// overflow for any list sizes). Not validated.
double parametrization_count(const SweepGrid& grid);

/// The grid expanded in the documented order. Validates (std::invalid_argument).
std::vector<Parametrization> parametrizations(const SweepGrid& grid);

/// One rotation sequence and its ground truth.
struct SweepSequence {
  std::string name;
  Quaternion truth;
  std::vector<Quaternion> measurements;  ///< z_0..z_{n-1}, unit within kUnitNormTolerance
};

struct SweepOptions {
  std::uint64_t seed = 0;
  /// Threads of the sweep (tbb::parallel_for over (parametrization, sequence) pairs; every filter runs
  /// with threads = 1 in the worker's arena); 0 = all cores; more than the cores: the cores (arena_threads in
  /// filters.hpp). The result does not depend on it.
  int threads = 0;
  /// L, the late window of the metrics (paper: 10). >= 1.
  std::size_t late_views = 10;
  /// The MAP estimate of the BMM posteriors (paper: 50,000 samples).
  MapOptions map{};
  HistogramOptions histogram{};
  /// Called after each (parametrization, sequence) pair with (done, total); serialized by the sweep
  /// (never concurrently), from any thread.
  std::function<void(std::size_t, std::size_t)> progress;

  std::string validate() const;
  bool IsValid() const { return validate().empty(); }
};

/// Reads a grid config (JSON object; docs/formats.md "Sweep config"): every field optional, starting
/// from `base`; fields "particles", "n_max", "product_weights" (["exact", "dropped"]), "gaussian_alpha",
/// "symmetric_alpha", "kappa", "symmetry_folds", "symmetry_axis", "baselines", and the run options
/// "late_views", "map_samples", "map_refine", "histogram_rotations" (into `options` if not null).
/// "table" (1 or 3) replaces `base` by table1_grid() / table3_grid() (and is stored in `*table`) before
/// the other fields apply, wherever it stands. Unknown fields, wrong types and invalid values throw
/// std::invalid_argument naming the field ("`source`: field \"kapa\": unknown field (expected one of ...)").
/// JSON nested deeper than 64 levels is refused before it is parsed (io::check_json_depth).
SweepGrid read_sweep_config(std::string_view json_text, std::string_view source, const SweepGrid& base,
                            SweepOptions* options = nullptr, int* table = nullptr);

/// splitmix64-derived seed of (seed, parametrization, sequence, slot); see the file comment.
std::uint64_t stream_seed(std::uint64_t seed, std::uint64_t parametrization, std::uint64_t sequence, std::uint64_t slot);

/// The MAP errors e_{s,t} (degrees) of parametrization `p` (grid index `index`) on `sequence` (index
/// `sequence_index`), for t in the last min(L, n) views, in view order. `grid` is the histogram's
/// rotation grid (rotation_grid(options.histogram.rotations)), shared; unused by the other methods.
/// Filters run single-threaded. Throws std::invalid_argument for invalid input.
std::vector<double> late_map_errors(const Parametrization& p, std::size_t index, const SweepSequence& sequence,
                                    std::size_t sequence_index, const SweepOptions& options,
                                    const QuaternionArray<double>& grid, const SweepGrid& model_grid);

struct SweepMetrics {
  double avg_map_deg = 0;
  double max_map_deg = 0;
  double below_1 = 0, below_3 = 0, below_5 = 0;
  std::size_t errors = 0;  ///< sum_s |T_s|

  static constexpr std::size_t kDoubles = 6;  ///< as doubles for MPI: the fields in order (errors last)
  std::array<double, kDoubles> to_doubles() const;
  static SweepMetrics from_doubles(std::span<const double> d);
};

/// The Table II metrics of per-sequence late errors (file comment). Non-empty, each sequence non-empty.
SweepMetrics sweep_metrics(std::span<const std::vector<double>> late_errors);

/// Runs the parametrizations `selected` (indices into `all`; empty = all) over all sequences, TBB-parallel
/// over the pairs; returns their metrics in the order of `selected`. Validates everything first.
std::vector<SweepMetrics> run_sweep(std::span<const Parametrization> all, std::span<const std::size_t> selected,
                                    std::span<const SweepSequence> sequences, const SweepGrid& grid,
                                    const SweepOptions& options);

struct SweepRow {
  std::size_t rank = 0;  ///< 1-based, after ranking
  std::size_t index = 0;
  Parametrization parametrization;
  SweepMetrics metrics;
};

/// Rows ranked as in the file comment (rank 1 = best).
std::vector<SweepRow> rank_rows(std::span<const Parametrization> all, std::span<const SweepMetrics> metrics);

/// CSV: rank,index,fusion,particles,n_max,product_weights,model,alpha,kappa,avg_map_deg,max_map_deg,
/// below_1,below_3,below_5,errors (docs/formats.md); numbers in the fewest of 15-17 significant digits
/// that read back exactly, alpha joined by ';', fields that do not apply empty.
std::string format_sweep_csv(std::span<const SweepRow> rows);
/// Markdown table in Table II's layout (avg., max. MAP in degrees with 2 decimals, fractions with 2),
/// at most `max_rows` rows (0 = all).
std::string format_sweep_markdown(std::span<const SweepRow> rows, std::size_t max_rows = 0);

}  // namespace bmm
