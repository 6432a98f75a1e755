// Normalizer, fit, product and KL: the scalar-double paths every later stage calls per component.
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/fit.hpp"
#include "bmm/models/sampling.hpp"

#include <benchmark/benchmark.h>

#include <Eigen/QR>

#include <random>

namespace {

// Concentration triples from mild to very peaked, cycled through so that no branch predictor or
// cache sees one input only.
const Eigen::Vector3d kCases[] = {{-1, -0.5, -0.2}, {-27, -27, -27}, {-900, -480, -27}, {-1e5, -3, 0}, {-5e4, -5e4, -5e4}};

void BM_log_normalizer(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(bmm::log_normalizer(kCases[i++ % 5]));
}
BENCHMARK(BM_log_normalizer);

void BM_normalizer_F_dF(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(bmm::log_normalizer_derivatives(kCases[i++ % 5]));
}
BENCHMARK(BM_normalizer_F_dF);

void BM_normalizer_F_dF_hessian(benchmark::State& state) {
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(bmm::log_normalizer_derivatives(kCases[i++ % 5], true));
}
BENCHMARK(BM_normalizer_F_dF_hessian);

void BM_fit_concentrations(benchmark::State& state) {
  Eigen::Vector3d m[5];
  for (int c = 0; c < 5; ++c) m[c] = bmm::log_normalizer_derivatives(kCases[c]).dlog_F.head<3>();
  std::size_t i = 0;
  for (auto _ : state) benchmark::DoNotOptimize(bmm::fit_concentrations(m[i++ % 5]));
}
BENCHMARK(BM_fit_concentrations);

Eigen::Matrix4d basis(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n;
  Eigen::Matrix4d G;
  for (int i = 0; i < 16; ++i) G(i) = n(rng);
  Eigen::HouseholderQR<Eigen::Matrix4d> qr(G);
  return qr.householderQ();
}

void BM_fit_samples(benchmark::State& state) {
  const bmm::Bingham b({-900, -480, -27}, basis(1));
  const bmm::QuaternionArray<double> s = bmm::sample(b, state.range(0), 42);
  for (auto _ : state) benchmark::DoNotOptimize(bmm::fit_bingham(s.view()));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_fit_samples)->Arg(100000)->Unit(benchmark::kMicrosecond);

void BM_product(benchmark::State& state) {
  const bmm::Bingham a({-900, -480, -27}, basis(2)), b({-60, -60, -60}, basis(3));
  for (auto _ : state) benchmark::DoNotOptimize(bmm::multiply(a, b));
}
BENCHMARK(BM_product);

void BM_kl_divergence(benchmark::State& state) {
  const bmm::Bingham a({-900, -480, -27}, basis(2)), b({-60, -60, -60}, basis(3));
  for (auto _ : state) benchmark::DoNotOptimize(bmm::kl_divergence(a, b));
}
BENCHMARK(BM_kl_divergence);

}  // namespace
