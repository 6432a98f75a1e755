#include "limits.hpp"

#include "common.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/io/text.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <stdexcept>

namespace bmm::cli {
namespace {

// The process's cgroup v2 memory.max (or v1 memory.limit_in_bytes), 0 if none or unreadable.
std::uint64_t cgroup_memory_limit() {
  std::string path;
  {
    std::ifstream cg("/proc/self/cgroup");
    for (std::string line; std::getline(cg, line);)
      if (line.rfind("0::", 0) == 0) path = line.substr(3);
  }
  const auto read_number = [](const std::string& file) -> std::uint64_t {
    std::ifstream in(file);
    std::string text;
    if (!(in >> text)) return 0;
    const auto parsed = io::parse_uint64(text);  // "max": no limit
    return parsed ? parsed.value : 0;
  };
  std::uint64_t limit = 0;
  for (const std::string& file : {"/sys/fs/cgroup" + path + "/memory.max", std::string("/sys/fs/cgroup/memory.max"),
                                  std::string("/sys/fs/cgroup/memory/memory.limit_in_bytes")}) {
    if (const std::uint64_t v = read_number(file); v > 0) {
      limit = v;
      break;
    }
  }
  return limit;
}

}  // namespace

MemoryLimit memory_limit() {
  if (const char* v = std::getenv("BMM_MEMORY_LIMIT")) {
    const std::string text = v;
    const auto parsed = io::parse_uint64(text);
    if (!parsed || parsed.value < 1 || text.find_first_not_of("0123456789") != std::string::npos)
      throw std::invalid_argument("BMM_MEMORY_LIMIT: '" + text.substr(0, 40) +
                                  "' is not a number of bytes (expected a decimal integer >= 1, e.g. 4000000000)");
    return {parsed.value, "BMM_MEMORY_LIMIT"};
  }
  const long pages = ::sysconf(_SC_PHYS_PAGES), page = ::sysconf(_SC_PAGE_SIZE);
  const std::uint64_t physical = pages > 0 && page > 0 ? static_cast<std::uint64_t>(pages) * static_cast<std::uint64_t>(page) : 0;
  const std::uint64_t cgroup = cgroup_memory_limit();
  if (cgroup > 0 && (physical == 0 || cgroup < physical))
    return {cgroup / 2, "half of this process's cgroup memory limit; BMM_MEMORY_LIMIT sets it"};
  if (physical == 0)  // sysconf failed: no automatic limit
    return {UINT64_MAX, "no limit: this machine's memory is unknown; BMM_MEMORY_LIMIT sets it"};
  return {physical / 2, "half of this machine's memory; BMM_MEMORY_LIMIT sets it"};
}

double MemoryEstimate::total() const {
  double sum = base;
  for (const auto& t : terms) sum += t.bytes;
  return sum;
}

std::string format_bytes(double bytes) {
  const char* unit = "bytes";
  double v = bytes;
  if (bytes >= 1e12) v = bytes / 1e12, unit = "TB";
  else if (bytes >= 1e9) v = bytes / 1e9, unit = "GB";
  else if (bytes >= 1e6) v = bytes / 1e6, unit = "MB";
  else if (bytes >= 1e3) v = bytes / 1e3, unit = "kB";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, v >= 100 ? "~%.0f %s" : "~%.3g %s", v, unit);
  return buffer;
}

void check_memory(std::string_view command, const MemoryEstimate& estimate) {
  const MemoryLimit limit = memory_limit();
  const double total = estimate.total();
  if (const char* p = std::getenv("BMM_PRINT_MEMORY_ESTIMATE"); p && std::string_view(p) == "1") {
    char buffer[128];
    std::snprintf(buffer, sizeof buffer, ": memory estimate: %.0f bytes (limit %llu bytes)\n", std::ceil(total),
                  static_cast<unsigned long long>(limit.bytes));
    std::cerr << "bmm " << command << buffer << std::flush;
  }
  if (total <= static_cast<double>(limit.bytes)) return;
  std::string what = "this run";
  double largest = -1;
  for (const auto& t : estimate.terms)
    if (t.bytes > largest) largest = t.bytes, what = t.what;
  throw std::invalid_argument(what + " needs " + format_bytes(total) + " of memory; at most " +
                              format_bytes(static_cast<double>(limit.bytes)) + " (" + limit.origin + ")");
}

// --- Estimates ------------------------------------------------------------------------------------
// Bytes of peak RSS per unit, measured (see the header; the measured values are in docs/cli.md
// "Limits") and rounded up.

namespace {
constexpr double kBase = 12e6;       // the process: libraries, the measurement model, the MAP search (50,000 samples)
constexpr double kPerThread = 1e6;   // a oneTBB worker: its stack and scratch
constexpr double kPerParticle = 240;                     // SMC: particles, ancestors, weights, fit buffers
constexpr double kPerProductComponent = 3000;            // M+R: product, multiplier and reducer per component
constexpr double kPerProductPair = 18;                   // M+R: Runnalls' n x n tables (17.25 bytes a pair)
constexpr double kPerGridRotation = 56;                  // histogram: grid, log posterior, scratch
constexpr double kPerSample = 40;                        // sample, egi: one quaternion of doubles
constexpr double kPerBin = 24;                           // egi: counts, densities and the drawn cells' image
constexpr double kPerPixel = 5;                          // egi, plot-errors: the cairo RGB image and its PNG
constexpr double kDrawing = 6e6;                         // egi, plot-errors: cairo, fontconfig and the font
constexpr double kPerRotationView = 2000;                // synth valve|control|filter: measurement, truth JSON, CSV
constexpr double kPerClassificationView = 2200;          // synth bunny|mug: 28 probabilities, truth JSON, CSV
constexpr double kPerSweepRun = 1000;                    // sweep: parametrization, metrics, table rows
constexpr double kPerSweepPair = 64;                     // sweep: one (run, sequence)'s late errors, plus 8 a view
constexpr double kPerMapSample = 60;                     // sweep: the MAP search's samples and densities
constexpr double kPerSharedGridRotation = 40;            // sweep: the histogram grid, built once
constexpr double kPerHistogramRotation = 24;             // sweep: each running histogram filter's arrays

double d(std::uint64_t v) { return static_cast<double>(v); }
double mr_bytes(double n) { return kPerProductComponent * n + kPerProductPair * n * n; }
MemoryEstimate with_threads(int threads) { return {kBase + kPerThread * arena_threads(threads), {}}; }
}  // namespace

MemoryEstimate fuse_memory(const FuseSize& s) {
  MemoryEstimate e = with_threads(s.method == FuseMethod::smc || s.method == FuseMethod::mr ? s.threads : 1);
  switch (s.method) {
    case FuseMethod::smc:
      e.terms.push_back({"--particles " + std::to_string(s.particles), kPerParticle * d(s.particles)});
      break;
    case FuseMethod::mr:
      // The product of N_max x K components, reduced with n x n tables (reserved in the first step).
      e.terms.push_back({"--nmax " + std::to_string(s.n_max) + " (x " + std::to_string(s.components) +
                             " measurement components)",
                         mr_bytes(d(s.n_max) * d(std::max<std::uint64_t>(s.components, 1)))});
      break;
    case FuseMethod::histogram:
      e.terms.push_back({"--grid " + std::to_string(s.grid), kPerGridRotation * d(s.grid)});
      break;
    case FuseMethod::baseline:
      break;
  }
  return e;
}

MemoryEstimate sample_memory(std::uint64_t n) {
  MemoryEstimate e = with_threads(0);
  e.terms.push_back({"-n " + std::to_string(n), kPerSample * d(n)});
  return e;
}

MemoryEstimate egi_memory(const EgiSize& s) {
  MemoryEstimate e = with_threads(0);
  e.base += kDrawing;
  e.terms.push_back({"-n " + std::to_string(s.samples), kPerSample * d(s.samples)});
  e.terms.push_back({"--bins (" + std::to_string(s.bins) + " bins)", kPerBin * d(s.bins)});
  e.terms.push_back({"--width x --height " + std::to_string(s.width) + " x " + std::to_string(s.height),
                     kPerPixel * d(s.width) * d(s.height)});
  return e;
}

MemoryEstimate synth_memory(const SynthSize& s) {
  MemoryEstimate e = with_threads(1);
  if (s.view_object)
    e.terms.push_back({"--views x --sequences " + std::to_string(s.views) + " x " + std::to_string(s.sequences),
                       kPerClassificationView * d(s.views) * d(s.sequences)});
  else
    e.terms.push_back({"--views " + std::to_string(s.views), kPerRotationView * d(s.views)});
  return e;
}

MemoryEstimate sweep_memory(const SweepSize& s) {
  MemoryEstimate e = with_threads(s.threads);
  const double workers = arena_threads(s.threads);
  e.terms.push_back({"the grid's " + std::to_string(s.runs) + " runs x " + std::to_string(s.sequences) + " sequences",
                     kPerSweepRun * d(s.runs) + (kPerSweepPair + 8.0 * d(s.late_errors)) * d(s.runs) * d(s.sequences)});
  if (s.max_particles > 0)
    e.terms.push_back({"config \"particles\" " + std::to_string(s.max_particles),
                       workers * kPerParticle * d(s.max_particles)});
  if (s.max_nmax > 0)
    e.terms.push_back({"config \"n_max\" " + std::to_string(s.max_nmax) + " (x " + std::to_string(s.components) +
                           " measurement components)",
                       workers * mr_bytes(d(s.max_nmax) * d(std::max<std::uint64_t>(s.components, 1)))});
  if (s.grid > 0)
    e.terms.push_back({"config \"histogram_rotations\" " + std::to_string(s.grid),
                       (kPerSharedGridRotation + workers * kPerHistogramRotation) * d(s.grid)});
  if (s.map_samples > 0)
    e.terms.push_back({"config \"map_samples\" " + std::to_string(s.map_samples), workers * kPerMapSample * d(s.map_samples)});
  return e;
}

MemoryEstimate plot_memory(const PlotSize& s) {
  MemoryEstimate e = with_threads(1);
  e.base += kDrawing;
  e.terms.push_back({"--width x --height " + std::to_string(s.width) + " x " + std::to_string(s.height),
                     kPerPixel * d(s.width) * d(s.height)});
  return e;
}

}  // namespace bmm::cli
