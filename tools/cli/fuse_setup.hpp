#pragma once
// bmm fuse: its flags, checked before any file is read, and the settings they give (the defaults
// are the paper's best settings); fuse.cpp runs them.
#include "filter_setup.hpp"
#include "limits.hpp"

#include "bmm/engine/baselines.hpp"
#include "bmm/engine/filters.hpp"
#include "bmm/kernels/quaternion.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace bmm::cli::fuse {

/// Defaults of the fusion, the paper's best settings (Tables I-III; the model's in filter_setup.hpp).
constexpr const char* kDefaultFilter = "smc";  // the paper's choice for complex models (III-A, III-B)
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
  std::string process_kappa, truth_file;
  std::string symmetry_group, symmetry_second_axis, symmetry_rotations, symmetry;
  std::string seed;  // empty: 0
  bool json = false;
};

enum class FilterKind { smc, mr, raw, average, histogram };

// raw and average: no measurement model, no posterior density (model-free baselines).
inline bool model_free(FilterKind f) { return f == FilterKind::raw || f == FilterKind::average; }
inline bool is_baseline(FilterKind f) { return model_free(f) || f == FilterKind::histogram; }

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
  /// symmetric: the group (identity first; from --folds, --symmetry-group or --symmetry-rotations;
  /// default C4 about the axis, C1 with --symmetry continuous) and the continuous symmetry's axis.
  std::vector<Quaternion> symmetry_group;
  std::optional<Eigen::Vector3d> continuous_axis;
  double view_kappa = kDefaultViewKappa;
  std::optional<Quaternion> truth;
  /// --process-kappa: the isotropic process noise n_t of a moving object, K = KP (1, 1, 1).
  std::optional<double> process_kappa;
};

/// Everything the flags say, checked before the sequence is read (std::invalid_argument naming the
/// flag); a --symmetry-rotations file is read and checked here.
Setup parse_setup(const FuseArgs& args);

/// The settings of the measurement model (`directions`: the views model's training directions).
ModelSetup model_setup(const Setup& s, std::vector<Eigen::Vector3d> directions);
/// The settings of the filter (smc or mr).
FilterSetup filter_setup(const Setup& s);

/// What sizes the run's memory (limits.hpp), known before the sequence is read.
FuseSize fuse_size(const Setup& s, std::size_t directions);

}  // namespace bmm::cli::fuse
