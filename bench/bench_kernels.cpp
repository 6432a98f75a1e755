// Kernels layer: explicit-SIMD batch kernels against plain scalar loops over the same SoA data.
//
// "Scalar" loops are compiled with the vectorizer off, so they are what one core does one
// element at a time; the "autovec" variant of the Hamilton product lets GCC vectorize the plain
// loop (it can here: no transcendental function in it) to show what explicit SIMD adds over that.
// 100k quaternions: 1.6 MB (float) / 3.2 MB (double) per SoA array set, i.e. L2/L3, not L1.
#include "bmm/kernels/bingham_kernel.hpp"
#include "bmm/kernels/quaternion_batch.hpp"

#include <benchmark/benchmark.h>
#include <Eigen/Dense>

#include <cstddef>
#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace {

constexpr std::size_t kN = 100000;

template <class T>
bmm::QuaternionArray<T> random_quaternions(std::size_t n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g;
  bmm::QuaternionArray<T> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Vector4d v(g(rng), g(rng), g(rng), g(rng));
    v.normalize();
    q.set(i, {T(v[0]), T(v[1]), T(v[2]), T(v[3])});
  }
  return q;
}

/// A = V diag(-900, -60, -2, 0) V^T with a seeded random basis.
Eigen::Matrix4d parameter_matrix() {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  Eigen::Matrix4d m;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) m(i, j) = g(rng);
  const Eigen::Matrix4d V = Eigen::HouseholderQR<Eigen::Matrix4d>(m).householderQ();
  return V * Eigen::Vector4d(-900, -60, -2, 0).asDiagonal() * V.transpose();
}
constexpr double kLogF = -3.5;

// The scalar variants: the vectorizer off for the function (GCC's optimize attribute) or for its
// loop (clang has no per-function switch, only the loop pragma).
#if defined(__clang__)
#define BMM_SCALAR __attribute__((noinline))
#define BMM_SCALAR_LOOP _Pragma("clang loop vectorize(disable) interleave(disable)")
#else
#define BMM_SCALAR __attribute__((noinline, optimize("no-tree-vectorize")))
#define BMM_SCALAR_LOOP
#endif

// ---- Hamilton product -------------------------------------------------------------------------

// The plain loop over raw SoA pointers, written once and expanded into both variants below (a
// shared callee would be compiled once, with one setting of the vectorizer). __restrict
// parameters: without them GCC does not vectorize (12 arrays that might alias).
#define BMM_HAMILTON_PARAMETERS                                                           \
  std::size_t n, const T *__restrict aw, const T *__restrict ax, const T *__restrict ay,  \
      const T *__restrict az, const T *__restrict bw, const T *__restrict bx,             \
      const T *__restrict by, const T *__restrict bz, T *__restrict ow, T *__restrict ox, \
      T *__restrict oy, T *__restrict oz
#define BMM_HAMILTON_LOOP                                                  \
  for (std::size_t i = 0; i < n; ++i) {                                    \
    ow[i] = aw[i] * bw[i] - ax[i] * bx[i] - ay[i] * by[i] - az[i] * bz[i]; \
    ox[i] = aw[i] * bx[i] + ax[i] * bw[i] + ay[i] * bz[i] - az[i] * by[i]; \
    oy[i] = aw[i] * by[i] - ax[i] * bz[i] + ay[i] * bw[i] + az[i] * bx[i]; \
    oz[i] = aw[i] * bz[i] + ax[i] * by[i] - ay[i] * bx[i] + az[i] * bw[i]; \
  }

template <class T>
BMM_SCALAR void hamilton_scalar(BMM_HAMILTON_PARAMETERS) {
  BMM_SCALAR_LOOP
  BMM_HAMILTON_LOOP
}

template <class T>
__attribute__((noinline)) void hamilton_autovec(BMM_HAMILTON_PARAMETERS) {
  BMM_HAMILTON_LOOP
}
#undef BMM_HAMILTON_LOOP
#undef BMM_HAMILTON_PARAMETERS

/// Calls one of the plain loops on SoA arrays.
template <class T, class Loop>
void call_loop(Loop loop, const bmm::QuaternionArray<T>& a, const bmm::QuaternionArray<T>& b,
               bmm::QuaternionArray<T>& o) {
  loop(a.size(), a.w().data(), a.x().data(), a.y().data(), a.z().data(), b.w().data(), b.x().data(),
       b.y().data(), b.z().data(), o.w().data(), o.x().data(), o.y().data(), o.z().data());
}

template <class T>
void BM_HamiltonSimd(benchmark::State& state) {
  const auto a = random_quaternions<T>(kN, 1), b = random_quaternions<T>(kN, 2);
  bmm::QuaternionArray<T> out(kN);
  for (auto _ : state) {
    bmm::multiply(a.view(), b.view(), out.mutable_view());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

template <class T>
void BM_HamiltonScalarLoop(benchmark::State& state) {
  const auto a = random_quaternions<T>(kN, 1), b = random_quaternions<T>(kN, 2);
  bmm::QuaternionArray<T> out(kN);
  for (auto _ : state) {
    call_loop<T>(hamilton_scalar<T>, a, b, out);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

template <class T>
void BM_HamiltonAutovecLoop(benchmark::State& state) {
  const auto a = random_quaternions<T>(kN, 1), b = random_quaternions<T>(kN, 2);
  bmm::QuaternionArray<T> out(kN);
  for (auto _ : state) {
    call_loop<T>(hamilton_autovec<T>, a, b, out);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

BENCHMARK(BM_HamiltonSimd<float>);
BENCHMARK(BM_HamiltonScalarLoop<float>);
BENCHMARK(BM_HamiltonAutovecLoop<float>);
BENCHMARK(BM_HamiltonSimd<double>);
BENCHMARK(BM_HamiltonScalarLoop<double>);
BENCHMARK(BM_HamiltonAutovecLoop<double>);

// ---- Bingham log-density ----------------------------------------------------------------------

/// The same grouped quadratic form as the SIMD kernel, one element at a time.
template <class T>
BMM_SCALAR void log_density_scalar(
    const bmm::QuadraticFormCoefficients<T>& k, const bmm::QuaternionSpan<T>& q, std::span<T> out) {
  const T* c = k.c;
  const T c4 = 2 * c[4], c5 = 2 * c[5], c6 = 2 * c[6], c7 = 2 * c[7], c8 = 2 * c[8], c9 = 2 * c[9];
  BMM_SCALAR_LOOP
  for (std::size_t i = 0; i < q.size(); ++i) {
    const T w = q.w[i], x = q.x[i], y = q.y[i], z = q.z[i];
    out[i] = w * (c[0] * w + c4 * x + c5 * y + c6 * z) + x * (c[1] * x + c7 * y + c8 * z) +
             y * (c[2] * y + c9 * z) + c[3] * z * z + k.offset;
  }
}

template <class T>
void BM_LogDensitySimd(benchmark::State& state) {
  const auto q = random_quaternions<T>(kN, 4);
  const auto k =
      bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(parameter_matrix(), kLogF);
  std::vector<T> out(kN);
  for (auto _ : state) {
    bmm::bingham_log_density(k, q.view(), std::span<T>(out));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

/// Row-major (N, 4) records as a numpy array holds them.
template <class T>
std::vector<T> random_rows(std::size_t n, std::uint64_t seed) {
  const auto q = random_quaternions<T>(n, seed);
  std::vector<T> rows(4 * n);
  bmm::to_rows(q.view(), rows.data());
  return rows;
}

/// The same densities read from row-major records (the Python package's input), checked on the way.
template <class T>
void BM_LogDensityRows(benchmark::State& state) {
  const auto rows = random_rows<T>(kN, 4);
  const auto k = bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(parameter_matrix(), kLogF);
  std::vector<T> out(kN);
  for (auto _ : state) {
    benchmark::DoNotOptimize(bmm::bingham_log_density_rows(k, rows.data(), std::span<T>(out)));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

/// Row-major records to structure-of-arrays, checked (from_rows), and back (to_rows).
template <class T>
void BM_FromRows(benchmark::State& state) {
  const auto rows = random_rows<T>(kN, 5);
  bmm::QuaternionArray<T> q(kN);
  for (auto _ : state) {
    benchmark::DoNotOptimize(bmm::from_rows(rows.data(), q.mutable_view()));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

template <class T>
void BM_ToRows(benchmark::State& state) {
  const auto q = random_quaternions<T>(kN, 6);
  std::vector<T> rows(4 * kN);
  for (auto _ : state) {
    bmm::to_rows(q.view(), rows.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

template <class T>
void BM_LogDensityScalar(benchmark::State& state) {
  const auto q = random_quaternions<T>(kN, 4);
  const auto k =
      bmm::QuadraticFormCoefficients<T>::from_parameter_matrix(parameter_matrix(), kLogF);
  std::vector<T> out(kN);
  for (auto _ : state) {
    log_density_scalar<T>(k, q.view(), std::span<T>(out));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

/// The library's scalar double reference (full 4 x 4 sum), as the compiler makes of it.
void BM_LogDensityReferenceDouble(benchmark::State& state) {
  const auto q = random_quaternions<double>(kN, 4);
  const Eigen::Matrix4d A = parameter_matrix();
  std::vector<double> out(kN);
  for (auto _ : state) {
    bmm::bingham_log_density_reference(A, kLogF, q.view(), std::span<double>(out));
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * kN);
}

BENCHMARK(BM_LogDensitySimd<float>);
BENCHMARK(BM_LogDensitySimd<double>);
BENCHMARK(BM_LogDensityRows<float>);
BENCHMARK(BM_LogDensityRows<double>);
BENCHMARK(BM_FromRows<float>);
BENCHMARK(BM_FromRows<double>);
BENCHMARK(BM_ToRows<float>);
BENCHMARK(BM_ToRows<double>);
BENCHMARK(BM_LogDensityReferenceDouble);
BENCHMARK(BM_LogDensityScalar<float>);
BENCHMARK(BM_LogDensityScalar<double>);

}  // namespace
