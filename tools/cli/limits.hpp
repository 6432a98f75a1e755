#pragma once
// The size limits of the bmm subcommands, in one place: each size flag's documented maximum, and
// an upper bound of each run's peak memory (resident set) estimated from its flags alone, checked
// against a memory limit before anything is allocated, read or written (docs/cli.md "Limits").
//
// Memory limit: BMM_MEMORY_LIMIT (decimal bytes) if set, otherwise half of this machine's physical
// memory, or half of the process's cgroup memory limit if that is lower.
// BMM_PRINT_MEMORY_ESTIMATE=1 makes every check write "bmm CMD: memory estimate: N bytes (limit L
// bytes)" to standard error first (for the tests, which compare N with the measured peak).
//
// Each estimate is base + sum of per-unit terms, the coefficients measured as peak RSS
// (/usr/bin/time -v, wait4's ru_maxrss) of the real commands at several sizes, rounded up: the
// estimate is >= the measured peak at every size tried and at most about twice it. Input files add
// their own size on top (bounded by the readers' limits, not counted here).
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace bmm::cli {

// Documented maxima of the size flags (the memory check may refuse smaller values).
inline constexpr std::uint64_t kMaxFuseParticles = 100000000;  ///< fuse --particles, 10^8
inline constexpr std::uint64_t kMaxFuseNmax = 10000;           ///< fuse --nmax, 10^4
inline constexpr std::uint64_t kMaxFuseGrid = 10000000;        ///< fuse --grid, 10^7
inline constexpr std::uint64_t kMaxSampleCount = 1000000000;   ///< sample -n, 10^9
inline constexpr double kMaxSampleProposals = 1e10;           ///< sample --method mh: -n x --thinning
inline constexpr std::uint64_t kMaxEgiSamples = 1000000000;    ///< egi -n, 10^9
inline constexpr std::uint64_t kMaxSweepRuns = 100000;         ///< sweep: parametrizations of the grid
inline constexpr std::uint64_t kMaxSweepPairs = 1000000;       ///< sweep: runs x sequences
inline constexpr std::uint64_t kMaxSweepMapSamples = 10000000; ///< sweep config "map_samples", 10^7
inline constexpr std::uint64_t kMaxSweepGrid = 10000000;       ///< sweep config "histogram_rotations", 10^7

/// The memory a run may use and where that number came from (for messages).
struct MemoryLimit {
  std::uint64_t bytes = 0;
  std::string origin;
};
/// BMM_MEMORY_LIMIT if set (throws std::invalid_argument naming it for anything but a decimal integer
/// >= 1), else half of min(physical memory, cgroup limit).
MemoryLimit memory_limit();

/// One part of an estimate: what sizes it (a flag and its value, e.g. "--particles 1000") and bytes.
struct MemoryTerm {
  std::string what;
  double bytes = 0;
};
struct MemoryEstimate {
  double base = 0;  ///< the process without the sized buffers
  std::vector<MemoryTerm> terms;
  double total() const;
};

/// "~1.25 GB", "~340 MB", "~12 kB" (decimal units, 3 significant digits).
std::string format_bytes(double bytes);

/// Throws std::invalid_argument("WHAT needs ~X; at most Y (ORIGIN)") naming the largest term if the
/// total exceeds memory_limit(); see BMM_PRINT_MEMORY_ESTIMATE above.
void check_memory(std::string_view command, const MemoryEstimate& estimate);

// --- One estimate per subcommand run --------------------------------------------------------------
// `threads` as the flag gives it (0 = all cores; more than the cores count as the cores).

enum class FuseMethod { smc, mr, histogram, baseline };
struct FuseSize {
  FuseMethod method = FuseMethod::smc;
  std::uint64_t particles = 0;   ///< smc: M
  std::uint64_t n_max = 0;       ///< mr: N_max
  std::uint64_t grid = 0;        ///< histogram: G
  std::uint64_t components = 0;  ///< mr: mixture components of one measurement (p_G 2, p_S folds + 1, views D)
  int threads = 0;
};
MemoryEstimate fuse_memory(const FuseSize& s);

/// sample: the n draws are held before the CSV is written.
MemoryEstimate sample_memory(std::uint64_t n);

struct EgiSize {
  std::uint64_t samples = 0, bins = 0, width = 0, height = 0;
};
MemoryEstimate egi_memory(const EgiSize& s);

struct SynthSize {
  bool view_object = false;  ///< bunny, mug
  std::uint64_t views = 0, sequences = 1;
};
MemoryEstimate synth_memory(const SynthSize& s);

struct SweepSize {
  std::uint64_t runs = 0, sequences = 0;
  std::uint64_t late_errors = 0;    ///< errors kept per (run, sequence): min(late_views, longest sequence)
  std::uint64_t max_particles = 0;  ///< largest M of the grid (0: no SMC runs)
  std::uint64_t max_nmax = 0;       ///< largest N_max of the grid (0: no M+R runs)
  std::uint64_t components = 0;     ///< most measurement components (p_G 2, p_S folds + 1)
  std::uint64_t grid = 0;           ///< histogram rotations (0: no histogram rows)
  std::uint64_t map_samples = 0;    ///< 0: no MAP search (baselines only)
  int threads = 0;
};
MemoryEstimate sweep_memory(const SweepSize& s);

struct PlotSize {
  std::uint64_t width = 0, height = 0;
};
MemoryEstimate plot_memory(const PlotSize& s);

}  // namespace bmm::cli
