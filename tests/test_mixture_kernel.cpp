// The SIMD Bingham-mixture log-density (kernels/mixture_kernel.hpp) against its scalar double
// reference, and BinghamMixture's batch log_density against the scalar one.
#include "bmm/kernels/mixture_kernel.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/mixture.hpp"

#include "test_support.hpp"

#include <doctest/doctest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

using namespace bmm;

namespace {

constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

enum class Kind { plain, with_uniform_and_great_circles, underflowing_weights, all_underflowing, nonsymmetric };

struct Case {
  std::vector<MixtureReferenceComponent> components;
  std::vector<Eigen::Vector4d> modes;
};

/// N components: concentrations log-uniform in [-1e4, -1], Haar-random bases, random weights
/// (log-weights in [-5, 0]); the kind adds uniform components (A = 0), great circles (two k = 0),
/// weights ~ e^-10000 (offsets ~ -1e4) or a non-symmetric A with the same quadratic form.
Case make_case(std::size_t N, Kind kind, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  Case c;
  for (std::size_t i = 0; i < N; ++i) {
    Eigen::Vector3d k;
    for (int j = 0; j < 3; ++j) k[j] = -std::pow(10.0, 4 * u(rng));
    if (kind == Kind::with_uniform_and_great_circles) {
      if (i % 3 == 1) k = Eigen::Vector3d::Zero();
      if (i % 3 == 2) k[1] = k[2] = 0;
    }
    const Eigen::Matrix4d V = test::random_basis(rng);
    MixtureReferenceComponent m;
    m.A = V * Eigen::Vector4d(k[0], k[1], k[2], 0).asDiagonal() * V.transpose();
    if (kind == Kind::nonsymmetric) {
      Eigen::Matrix4d S;
      for (int j = 0; j < 16; ++j) S(j) = 1e3 * (2 * u(rng) - 1);
      m.A += S - S.transpose();  // antisymmetric: q^T A q unchanged
    }
    m.log_F = log_normalizer(k);
    m.log_weight = -5 * u(rng);
    if (kind == Kind::underflowing_weights && i % 2 == 1) m.log_weight = -1e4 - 10 * u(rng);
    if (kind == Kind::all_underflowing) m.log_weight = -1e4 - 10 * u(rng);
    c.components.push_back(m);
    c.modes.push_back(V.col(3));
  }
  return c;
}

/// n points: a quarter within ~1e-3 of a component mode (where the errors relative to the terms are
/// largest), the rest uniform on S^3; rounded to T.
template <class T>
QuaternionArray<T> make_points(std::size_t n, const Case& c, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  QuaternionArray<T> q(n);
  for (std::size_t p = 0; p < n; ++p) {
    Eigen::Vector4d v = test::random_unit(rng);
    if (p % 4 == 0 && !c.modes.empty()) {
      v = c.modes[p % c.modes.size()] + 1e-3 * Eigen::Vector4d(g(rng), g(rng), g(rng), g(rng));
      v.normalize();
    }
    q.set(p, {T(v[0]), T(v[1]), T(v[2]), T(v[3])});
  }
  return q;
}

/// The contract's scale: 4 sum_i p_i (sum |A_i| + |o_i|) + 2 |ref| + 3 N + 8, p_i = exp(e_i - ref).
double error_scale(const std::vector<MixtureReferenceComponent>& comps, const Eigen::Vector4d& q, double ref) {
  double weighted = 0;
  std::size_t N = 0;
  for (const auto& c : comps) {
    if (c.log_weight == kMinusInf) continue;
    ++N;
    const double o = c.log_weight - c.log_F;
    const double e = q.dot(c.A * q) + o;
    weighted += std::exp(e - ref) * (c.A.cwiseAbs().sum() + std::abs(o));
  }
  return 4 * weighted + 2 * std::abs(ref) + 3.0 * N + 8;
}

template <class T>
MixtureCoefficients<T> coefficients_of(const std::vector<MixtureReferenceComponent>& comps) {
  MixtureCoefficients<T> k;
  for (const auto& c : comps) k.add(c.A, c.log_F, c.log_weight);
  return k;
}

template <class T>
Eigen::Vector4d as_double(const QuaternionArray<T>& q, std::size_t p) {
  const auto v = q[p];
  return Eigen::Vector4d(v.w, v.x, v.y, v.z);
}

}  // namespace

TEST_CASE_TEMPLATE("mixture kernel vs the scalar double reference: tails, 1-40 components, underflow", T, float,
                   double) {
  std::mt19937_64 rng(std::is_same_v<T, float> ? 7001 : 7002);
  const double eps = std::numeric_limits<T>::epsilon();
  double worst = 0;
  std::size_t points = 0;
  for (std::size_t N : {1, 5, 28, 40}) {
    for (Kind kind : {Kind::plain, Kind::with_uniform_and_great_circles, Kind::underflowing_weights,
                      Kind::all_underflowing, Kind::nonsymmetric}) {
      const Case c = make_case(N, kind, rng);
      const MixtureCoefficients<T> k = coefficients_of<T>(c.components);
      REQUIRE(k.size() == N);
      for (std::size_t n : {0, 1, 7, 15, 16, 17, 1003}) {
        const QuaternionArray<T> q = make_points<T>(n, c, rng);
        std::vector<T> out(n, T(12345));
        std::vector<double> ref(n);
        mixture_log_density<T>(k, q, out);
        mixture_log_density_reference<T>(c.components, q, ref);
        for (std::size_t p = 0; p < n; ++p) {
          const double err = std::abs(double(out[p]) - ref[p]);
          const double bound = eps * error_scale(c.components, as_double(q, p), ref[p]);
          worst = std::max(worst, err / (eps * error_scale(c.components, as_double(q, p), ref[p])));
          ++points;
          if (!(err <= bound)) {
            CAPTURE(N);
            CAPTURE(static_cast<int>(kind));
            CAPTURE(n);
            CAPTURE(p);
            CAPTURE(ref[p]);
            CAPTURE(out[p]);
            CHECK(err <= bound);
          }
        }
      }
    }
  }
  MESSAGE("max |err| / (eps_T * scale) over " << points << " points: " << worst);
  CHECK(points > 0);
}

TEST_CASE_TEMPLATE("mixture kernel: results do not depend on sub-range, tail position or thread count", T, float,
                   double) {
  std::mt19937_64 rng(7101);
  const Case c = make_case(28, Kind::with_uniform_and_great_circles, rng);
  const MixtureCoefficients<T> k = coefficients_of<T>(c.components);
  const std::size_t n = 5 * kMixtureParticleChunk + 77;  // several TBB chunks and a ragged end
  const QuaternionArray<T> q = make_points<T>(n, c, rng);
  std::vector<T> one(n), two(n);
  tbb::task_arena(1).execute([&] { mixture_log_density<T>(k, q, one); });
  tbb::task_arena(2).execute([&] { mixture_log_density<T>(k, q, two); });
  CHECK(std::memcmp(one.data(), two.data(), n * sizeof(T)) == 0);
  // Any sub-range moves particles between the 2-register body, the 1-register loop and the padded
  // tail: the values must be bit-identical anyway.
  for (std::size_t offset : {0, 1, 3, 5, 13, 100}) {
    for (std::size_t len : {1, 7, 15, 16, 17, 33, 50}) {
      std::vector<T> part(len);
      mixture_log_density<T>(k, q.view().subspan(offset, len), part);
      CHECK(std::memcmp(part.data(), one.data() + offset, len * sizeof(T)) == 0);
    }
  }
}

TEST_CASE("mixture kernel: empty mixture, single uniform component, dropped zero weights") {
  std::mt19937_64 rng(7201);
  const QuaternionArray<double> q = make_points<double>(19, Case{}, rng);
  std::vector<double> out(19);
  MixtureCoefficients<double> k;
  mixture_log_density<double>(k, q, out);
  for (double v : out) CHECK(v == kMinusInf);  // log of the empty sum

  // A uniform component of weight 1: log(1 / (2 pi^2)) everywhere.
  CHECK(k.add(Eigen::Matrix4d::Zero(), std::log(2 * std::numbers::pi * std::numbers::pi), 0.0));
  // Zero weights are dropped: they change nothing, not even the size.
  CHECK_FALSE(k.add(-100 * Eigen::Matrix4d::Identity(), 3.0, kMinusInf));
  CHECK(k.size() == 1);
  mixture_log_density<double>(k, q, out);
  for (double v : out) CHECK(v == doctest::Approx(-std::log(2 * std::numbers::pi * std::numbers::pi)).epsilon(1e-15));

  // Three equal uniform components of log-weight -1e4: -1e4 + log 3 - log 2 pi^2, no underflow.
  MixtureCoefficients<double> tiny;
  for (int i = 0; i < 3; ++i) tiny.add(Eigen::Matrix4d::Zero(), 0.0, -1e4);
  mixture_log_density<double>(tiny, q, out);
  for (double v : out) CHECK(v == doctest::Approx(-1e4 + std::log(3.0)).epsilon(1e-15));
}

TEST_CASE("mixture coefficients: copies hold the components and not the capacity, moves leave the source empty") {
  // The M+R filter copies a product (capacity n_max x M) into a posterior reserved for n_max: the
  // copy must fit there without allocating, and evaluate exactly as the source.
  std::mt19937_64 rng(7202);
  const QuaternionArray<double> q = make_points<double>(37, Case{}, rng);
  MixtureCoefficients<double> source;
  source.reserve(1000);
  for (int i = 0; i < 3; ++i) {
    Eigen::Matrix4d A = Eigen::Matrix4d::Zero();
    A(i, i) = -10.0 * (i + 1);
    source.add(A, 0.5 * i, -0.3 * i);
  }
  std::vector<double> expected(37), got(37);
  mixture_log_density<double>(source, q, expected);
  auto same = [&](const MixtureCoefficients<double>& k) {
    std::fill(got.begin(), got.end(), 0.0);
    mixture_log_density<double>(k, q, got);
    return std::memcmp(got.data(), expected.data(), got.size() * sizeof(double)) == 0;
  };

  const MixtureCoefficients<double> copy(source);
  CHECK(copy.size() == 3);
  CHECK(copy.capacity() == 3);
  CHECK(same(copy));

  MixtureCoefficients<double> target;
  target.reserve(8);
  target.add(Eigen::Matrix4d::Zero(), 0.0, 0.0);
  target = source;  // fits: the target keeps its storage
  CHECK(target.size() == 3);
  CHECK(target.capacity() == 8);
  CHECK(same(target));

  MixtureCoefficients<double> small;
  small.reserve(2);
  small = source;  // does not fit: grows to the source's size
  CHECK(small.capacity() == 3);
  CHECK(same(small));

  MixtureCoefficients<double> moved(std::move(small));
  CHECK(same(moved));
  CHECK(small.size() == 0);  // NOLINT(bugprone-use-after-move): the documented moved-from state
  CHECK(small.capacity() == 0);
  MixtureCoefficients<double> assigned;
  assigned = std::move(moved);
  CHECK(same(assigned));
  CHECK(moved.empty());  // NOLINT(bugprone-use-after-move)
  moved.add(Eigen::Matrix4d::Zero(), 0.0, 0.0);  // still usable
  CHECK(moved.size() == 1);
}

TEST_CASE("mixture kernel: bad arguments are rejected") {
  QuaternionArray<float> q(10);
  std::vector<float> out(9);
  MixtureCoefficients<float> k;
  k.add(Eigen::Matrix4d::Zero(), 0.0, 0.0);
  CHECK_THROWS_WITH_AS(mixture_log_density<float>(k, q, out), doctest::Contains("'out' has 9 elements, expected 10"),
                       std::invalid_argument);
  std::vector<float> w(10);
  CHECK_THROWS_WITH_AS(mixture_log_density<float>(k, QuaternionSpan<float>{w, q.x(), q.y(), std::span<const float>(w).first(3)}, std::span<float>(out.data(), 10)),
                       doctest::Contains("component sizes"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(mixture_log_density<float>(k, q, q.w()), doctest::Contains("in place"), std::invalid_argument);
  MixtureCoefficientsView<float> broken = k.view();
  broken.c[3] = {};
  std::vector<float> out10(10);
  CHECK_THROWS_WITH_AS(mixture_log_density<float>(broken, q, out10), doctest::Contains("c[3] has 0 entries, expected 1"),
                       std::invalid_argument);
  CHECK_THROWS_WITH_AS(k.add(Eigen::Matrix4d::Zero(), 0.0, NAN), doctest::Contains("log_weight"), std::invalid_argument);
  CHECK_THROWS_WITH_AS(k.add(Eigen::Matrix4d::Zero(), 0.0, INFINITY), doctest::Contains("log_weight"),
                       std::invalid_argument);
  Eigen::Matrix4d bad = Eigen::Matrix4d::Zero();
  bad(1, 2) = NAN;
  CHECK_THROWS_WITH_AS(k.add(bad, 0.0, 0.0), doctest::Contains("A(1, 2)"), std::invalid_argument);
  CHECK(k.size() == 1);
}

TEST_CASE_TEMPLATE("BinghamMixture batch log_density agrees with the scalar form", T, float, double) {
  std::mt19937_64 rng(7301);
  std::vector<Bingham> comps;
  std::vector<double> lw;
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < 28; ++i) {
    Eigen::Vector3d k(-std::pow(10.0, 3 * u(rng)), -std::pow(10.0, 3 * u(rng)), i % 4 == 0 ? 0.0 : -30 * u(rng));
    comps.emplace_back(k, test::random_basis(rng));
    lw.push_back(i == 5 ? -3000.0 : -3 * u(rng));  // one weight far below the double range
  }
  comps.push_back(Bingham::uniform());
  lw.push_back(-2);
  lw.push_back(kMinusInf);  // a zero-weight component is dropped from the cache
  comps.emplace_back(Eigen::Vector3d(-5, -5, -5), test::random_basis(rng));
  const BinghamMixture m = BinghamMixture::from_log_weights(lw, comps);
  CHECK(m.weight(5) == 0.0);  // underflows as a weight ...
  CHECK(std::isfinite(m.log_weights()[5]));  // ... but is kept in log space
  CHECK(m.log_density_coefficients<T>().size() == 29);

  std::vector<MixtureReferenceComponent> ref_comps;
  for (std::size_t i = 0; i < m.size(); ++i)
    ref_comps.push_back({m.log_weights()[i], m.component(i).parameter_matrix(), m.component(i).log_normalizer()});
  Case c;
  for (const auto& b : comps) c.modes.push_back(b.mode());
  c.components = ref_comps;
  // A quarter of the points near component modes, component 5's (where its e^-3000 weight shows) included.
  const QuaternionArray<T> q = make_points<T>(3001, c, rng);
  std::vector<T> out(q.size());
  m.log_density(q.view(), std::span<T>(out));
  const double eps = std::numeric_limits<T>::epsilon();
  double worst = 0;
  for (std::size_t p = 0; p < q.size(); ++p) {
    const Eigen::Vector4d x = as_double(q, p);
    const double scalar = m.log_density(x);
    const double err = std::abs(double(out[p]) - scalar);
    const double scale = error_scale(ref_comps, x, scalar);
    worst = std::max(worst, err / (eps * scale));
    CHECK(err <= eps * scale);
  }
  MESSAGE("BinghamMixture batch vs scalar: max |err| / (eps_T * scale) = " << worst);
  BinghamMixture empty;
  CHECK_THROWS_AS(empty.log_density(q.view(), std::span<T>(out)), std::logic_error);
}

TEST_CASE("BinghamMixture scatter is the weighted sum of component scatters") {
  std::mt19937_64 rng(7401);
  const BinghamMixture m({0.25, 0.75}, {Bingham({-40, -10, -1}, test::random_basis(rng)), Bingham::uniform()});
  // Independent: a direct integral of x x^T BMM(x) over S^3.
  Eigen::Matrix4d S = Eigen::Matrix4d::Zero();
  for (int i = 0; i < 4; ++i)
    for (int j = i; j < 4; ++j)
      S(i, j) = S(j, i) = test::integrate_sphere([&](const Eigen::Vector4d& x) { return x[i] * x[j] * std::exp(m.log_density(x)); });
  CHECK((m.scatter() - S).cwiseAbs().maxCoeff() < 1e-11);
}

TEST_CASE("mixed-precision kernel (double particles, float arithmetic) vs the double reference") {
  std::mt19937_64 rng(7003);
  const double eps = std::numeric_limits<float>::epsilon();
  double worst = 0;
  std::size_t points = 0;
  for (std::size_t N : {1, 28, 40}) {
    for (Kind kind : {Kind::plain, Kind::with_uniform_and_great_circles, Kind::underflowing_weights}) {
      const Case c = make_case(N, kind, rng);
      const MixtureCoefficients<float> k = coefficients_of<float>(c.components);
      // Sizes around the 512-particle sub-ranges, the 2048-particle TBB chunks and register tails.
      for (std::size_t n : {0, 1, 17, 511, 513, 2049, 5000}) {
        const QuaternionArray<double> q = make_points<double>(n, c, rng);
        std::vector<double> out(n, 12345.0), ref(n);
        mixture_log_density_mixed(k, q.view(), out);
        mixture_log_density_reference<double>(c.components, q.view(), ref);
        for (std::size_t p = 0; p < n; ++p) {
          const double scale = error_scale(c.components, as_double(q, p), ref[p]) / 4 * 5;  // 5 sum p_i(...)
          const double err = std::abs(out[p] - ref[p]);
          worst = std::max(worst, err / (eps * scale));
          ++points;
          if (!(err <= eps * scale)) {
            CAPTURE(N);
            CAPTURE(n);
            CAPTURE(p);
            CHECK(err <= eps * scale);
          }
        }
        // Bit-identical on 1 and 2 threads.
        std::vector<double> one(n), two(n);
        tbb::task_arena(1).execute([&] { mixture_log_density_mixed(k, q.view(), one); });
        tbb::task_arena(2).execute([&] { mixture_log_density_mixed(k, q.view(), two); });
        CHECK(one == two);
      }
    }
  }
  MESSAGE("mixed precision: max |err| / (eps_f * scale) over " << points << " points: " << worst);
  CHECK(points > 0);
  // Arguments: sizes and aliasing are checked as in the pure kernels.
  const Case c = make_case(3, Kind::plain, rng);
  const MixtureCoefficients<float> k = coefficients_of<float>(c.components);
  QuaternionArray<double> q = make_points<double>(8, c, rng);
  std::vector<double> short_out(7);
  CHECK_THROWS_WITH_AS(mixture_log_density_mixed(k, q.view(), short_out), doctest::Contains("'out' has 7"),
                       std::invalid_argument);
}
