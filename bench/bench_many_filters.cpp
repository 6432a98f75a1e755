// Many objects, one filter each, on the machine's cores: K = 1, 4, 16, 64 independent filters (SMC
// with 10k and 100k particles, M+R with N_max = 10; the 28-component view model), every filter
// stepped once per frame (its own object and view sequence). Reports frames per second for three
// ways of running a frame:
//   stages:  the filters one after another, each step's stages parallel in one shared arena;
//   filters: the filters in parallel (a parallel_for over them), each filter single-threaded;
//   both:    the filters in parallel in one shared arena that their stages also use (nested).
// All three give the same estimates (results do not depend on threads); only the time differs.
#include "bmm/engine/filters.hpp"

#include <benchmark/benchmark.h>
#include <oneapi/tbb/parallel_for.h>
#include <oneapi/tbb/task_arena.h>

#include <cmath>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "view_scenes.hpp"

namespace {

enum class Kind { smc10k, smc100k, mr10 };
enum class Way { stages, filters, both };

constexpr std::size_t kFrames = 28;  // one pass over the training views

std::unique_ptr<bmm::OrientationFilter> make(Kind kind, oneapi::tbb::task_arena* arena, int threads, std::uint64_t seed) {
  if (kind == Kind::mr10) {
    bmm::MultiplyReduceOptions o;
    o.n_max = 10;
    o.arena = arena;
    o.threads = threads;
    return std::make_unique<bmm::MultiplyReduceFilter>(o);
  }
  bmm::SmcOptions o;
  o.particles = kind == Kind::smc10k ? 10000 : 100000;
  o.arena = arena;
  o.threads = threads;
  o.seed = seed;
  return std::make_unique<bmm::SmcFilter>(o);
}

void BM_many_filters(benchmark::State& state, Kind kind, Way way) {
  const auto k = static_cast<std::size_t>(state.range(0));
  oneapi::tbb::task_arena arena(bmm::arena_threads(0));  // all cores
  std::vector<std::unique_ptr<bmm::OrientationFilter>> filters;
  std::vector<std::vector<bmm::BinghamMixture>> sequences;
  for (std::size_t i = 0; i < k; ++i) {
    const double a = 0.37 * static_cast<double>(i);
    const bmm::Quaternion truth = bmm::Quaternion(std::cos(a), 0.3 * std::sin(a), -0.5 * std::sin(a), 0.2).normalized();
    sequences.push_back(bmm_bench::view_sequence(kFrames, truth, i));
    filters.push_back(make(kind, way == Way::filters ? nullptr : &arena, way == Way::filters ? 1 : 0, i));
  }
  std::size_t frame = 0;
  for (auto _ : state) {
    const std::size_t t = frame++ % kFrames;
    if (t == 0) {
      state.PauseTiming();  // a new pass starts from the uniform prior
      for (auto& f : filters) f->reset();
      state.ResumeTiming();
    }
    switch (way) {
      case Way::stages:
        for (std::size_t i = 0; i < k; ++i) filters[i]->step(sequences[i][t]);
        break;
      case Way::filters:
      case Way::both:
        arena.execute([&] {
          oneapi::tbb::parallel_for(std::size_t{0}, k, [&](std::size_t i) { filters[i]->step(sequences[i][t]); });
        });
        break;
    }
  }
  state.counters["frames_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["steps_per_s"] =
      benchmark::Counter(static_cast<double>(state.iterations() * k), benchmark::Counter::kIsRate);
}

// BM_many_filters/<filter>/<way>/K:<K>
const bool registered = [] {
  const std::pair<Kind, const char*> kinds[] = {{Kind::smc10k, "smc10k"}, {Kind::smc100k, "smc100k"}, {Kind::mr10, "mr_nmax10"}};
  const std::pair<Way, const char*> ways[] = {{Way::stages, "stages"}, {Way::filters, "filters"}, {Way::both, "both"}};
  for (const auto& k : kinds)
    for (const auto& w : ways) {
      const Kind kind = k.first;  // copies: clang 14 cannot capture structured bindings
      const Way way = w.first;
      benchmark::RegisterBenchmark((std::string("BM_many_filters/") + k.second + "/" + w.second).c_str(),
                                   [kind, way](benchmark::State& s) { BM_many_filters(s, kind, way); })
          ->ArgNames({"K"})
          ->Arg(1)
          ->Arg(4)
          ->Arg(16)
          ->Arg(64)
          ->Unit(benchmark::kMillisecond)
          ->UseRealTime();
    }
  return true;
}();

}  // namespace
