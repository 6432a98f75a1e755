// The model-free baselines of bmm fuse / bmm sweep over a long sequence: --filter average keeps the
// running scatter sum (QuaternionAverage), so a whole sequence of n views costs n rank-one updates
// and n 4x4 eigen solves; the time per view must not grow with n. One benchmark iteration fuses the
// whole sequence; items_per_second is views per second.
#include "bmm/engine/baselines.hpp"

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <vector>

namespace {

// Measurements within a few degrees of one rotation, signs alternating (q and -q are one rotation),
// drawn from a fixed-seed LCG so that the input is the same on every machine.
std::vector<bmm::Quaternion> noisy_sequence(std::size_t n) {
  std::vector<bmm::Quaternion> z;
  z.reserve(n);
  const bmm::Quaternion truth = bmm::Quaternion(0.4, -0.3, 0.8, 0.2).normalized();
  std::uint64_t state = 0x9E3779B97F4A7C15u;
  const auto uniform = [&] {  // in [-1, 1)
    state = state * 6364136223846793005u + 1442695040888963407u;
    return static_cast<double>(state >> 11) * 0x1.0p-52 - 1;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const bmm::Quaternion d = bmm::Quaternion(1, 0.05 * uniform(), 0.05 * uniform(), 0.05 * uniform()).normalized();
    const bmm::Quaternion m = truth * d;
    z.push_back(i % 2 ? -m : m);
  }
  return z;
}

void BM_AverageSequence(benchmark::State& state) {
  const std::vector<bmm::Quaternion> z = noisy_sequence(static_cast<std::size_t>(state.range(0)));
  for (auto _ : state) {
    bmm::QuaternionAverage average;
    double w = 0;
    for (const bmm::Quaternion& q : z) {
      average.add(q);
      w += average.estimate().w;  // one estimate per view, as bmm fuse writes one line per view
    }
    benchmark::DoNotOptimize(w);
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * state.range(0));
}
BENCHMARK(BM_AverageSequence)->Arg(20000)->Arg(1000000)->Unit(benchmark::kMillisecond);

}  // namespace
