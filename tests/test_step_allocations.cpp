// The filters' step path allocates no heap memory after the first step (for embedding in
// latency-sensitive robot code). Proved with the counting allocators of counting_allocator.hpp: every
// global operator new and — outside sanitizer builds — malloc & co., oneTBB's included.
// Set BMM_ALLOCATION_TRACE=1 to print a backtrace of every counted allocation (for finding one).
#include "bmm/engine/filters.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/experiments/synthetic.hpp"

#include "counting_allocator.hpp"

#include <doctest/doctest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <numbers>
#include <utility>
#include <vector>

namespace {

/// One view measurement as a perception stage delivers it: the camera orientation and the class
/// probabilities (peaked on the true view, the rest sharing 20%).
struct ViewMeasurement {
  bmm::Quaternion camera;
  std::vector<double> probabilities;
};

/// One object seen from changing cameras.
std::vector<ViewMeasurement> view_sequence(const std::vector<Eigen::Vector3d>& directions, int steps) {
  const bmm::Quaternion truth = bmm::Quaternion(0.9, 0.1, -0.3, 0.2).normalized();
  std::vector<ViewMeasurement> z;
  for (int t = 0; t < steps; ++t) {
    const int view = (5 * t) % static_cast<int>(directions.size());
    // The camera looks at the object along -c with c = R_obj d (the convention of sequence.hpp).
    const Eigen::Vector3d c = truth.rotate(directions[view]);
    ViewMeasurement m;
    m.camera = bmm::shortest_arc(Eigen::Vector3d(0, 0, 1), -c);  // -R_cam e_z = c
    m.probabilities.assign(directions.size(), 0.2 / (directions.size() - 1));
    m.probabilities[view] = 0.8;
    z.push_back(m);
  }
  return z;
}

/// The control loop under test: build the measurement mixture in place, fuse it. Counts the heap
/// allocations of every iteration after the first.
void check_loop(bmm::OrientationFilter& filter, const bmm::ViewClassificationModel& model,
                const std::vector<ViewMeasurement>& z) {
  bmm::BinghamMixture likelihood;
  for (std::size_t t = 0; t < z.size(); ++t) {
    CAPTURE(t);
    long count = 0;
    {
      AllocationCounter counter;
      model.measurement_mixture(z[t].camera, z[t].probabilities, likelihood);
      filter.step(likelihood);
      count = counter.count();
    }
    if (t > 0) CHECK(count == 0);
  }
}

/// After the loop: reset() and reset(prior) with a prior of at most prior_capacity() components
/// allocate nothing, and the loop after them allocates nothing either (from its first step on).
void check_reset(bmm::OrientationFilter& filter, const bmm::ViewClassificationModel& model,
                 const std::vector<ViewMeasurement>& z) {
  bmm::BinghamMixture prior = filter.posterior();  // a prior the filter's storage holds
  REQUIRE(prior.size() <= filter.prior_capacity());
  bmm::BinghamMixture likelihood;
  model.measurement_mixture(z[0].camera, z[0].probabilities, likelihood);  // its storage, for the loop below
  long count = 0;
  {
    AllocationCounter counter;
    filter.reset();
    filter.reset(prior);
    for (const ViewMeasurement& m : z) {
      model.measurement_mixture(m.camera, m.probabilities, likelihood);
      filter.step(likelihood);
    }
    filter.reset();
    count = counter.count();
  }
  CHECK(count == 0);
  CHECK(filter.steps() == 0);
}

/// A moving object's loop: a prediction before every step after the first (reset() first, so the
/// first step is one of a used filter) allocates nothing either, the first prediction included.
void check_prediction_loop(bmm::OrientationFilter& filter, const bmm::ViewClassificationModel& model,
                           const std::vector<ViewMeasurement>& z) {
  const bmm::Bingham noise = bmm::gaussian_noise(-500);
  const bmm::Quaternion u = bmm::Quaternion(0.999, 0.01, 0.02, 0.03).normalized();
  bmm::BinghamMixture likelihood;
  model.measurement_mixture(z[0].camera, z[0].probabilities, likelihood);
  filter.reset();
  for (std::size_t t = 0; t < z.size(); ++t) {
    CAPTURE(t);
    long count = 0;
    {
      AllocationCounter counter;
      if (t > 0) filter.predict(u, noise);
      model.measurement_mixture(z[t].camera, z[t].probabilities, likelihood);
      filter.step(likelihood);
      count = counter.count();
    }
    CHECK(count == 0);
  }
}

}  // namespace

TEST_CASE("a control loop (measurement mixture in place, SMC or M+R step, prediction) allocates nothing after its first step, nor after reset") {
  const std::vector<Eigen::Vector3d> directions = bmm::training_view_directions();  // the paper's 28
  bmm::ViewModelOptions vo;
  vo.directions = directions;
  const bmm::ViewClassificationModel model(vo);
  const std::vector<ViewMeasurement> z = view_sequence(directions, 12);

  for (const int threads : {1, 2}) {
    CAPTURE(threads);
    SUBCASE("SMC") {
      bmm::SmcOptions o;
      o.particles = 20000;
      o.threads = threads;
      o.seed = 7;
      bmm::SmcFilter filter(o);
      check_loop(filter, model, z);
      CHECK(std::isfinite(filter.posterior().log_density(bmm::Quaternion(1, 0, 0, 0))));
      check_reset(filter, model, z);
      check_prediction_loop(filter, model, z);
    }
    SUBCASE("M+R") {
      bmm::MultiplyReduceOptions o;
      o.n_max = 10;
      o.threads = threads;
      bmm::MultiplyReduceFilter filter(o);
      check_loop(filter, model, z);
      CHECK(filter.posterior().size() <= 10);
      check_reset(filter, model, z);
      check_prediction_loop(filter, model, z);
    }
  }
}

TEST_CASE("M+R with a measurement capacity allocates nothing from its first step on, for measurements up to it") {
  const std::vector<Eigen::Vector3d> directions = bmm::training_view_directions();  // 28 components
  bmm::ViewModelOptions vo;
  vo.directions = directions;
  const bmm::ViewClassificationModel model(vo);
  const std::vector<ViewMeasurement> z = view_sequence(directions, 8);
  bmm::GaussianModelOptions go;
  go.kappa = -50;
  const bmm::GaussianMeasurementModel small(go);  // 2 components
  for (const std::pair<int, std::size_t>& run : {std::pair<int, std::size_t>{1, 10}, {2, 10}, {2, 50}}) {
    const int threads = run.first;
    const std::size_t n_max = run.second;  // 50: the first step copies the product (no reduction)
    CAPTURE(threads);
    CAPTURE(n_max);
    bmm::MultiplyReduceOptions o;
    o.n_max = n_max;
    o.threads = threads;
    o.measurement_capacity = directions.size();
    bmm::MultiplyReduceFilter filter(o);
    bmm::BinghamMixture likelihood, one;
    likelihood.reserve(directions.size());
    one.reserve(2);
    long count = 0;
    {
      AllocationCounter counter;
      for (std::size_t t = 0; t < z.size(); ++t) {
        model.measurement_mixture(z[t].camera, z[t].probabilities, likelihood);
        filter.step(likelihood);
        small.measurement_mixture(z[t].camera, one);  // smaller measurements in between
        filter.step(one);
      }
      count = counter.count();
    }
    CHECK(count == 0);
    CHECK(filter.steps() == 2 * z.size());
    // A larger measurement than the capacity still works (it reserves, once).
    std::vector<double> w(likelihood.weights().begin(), likelihood.weights().end());
    std::vector<bmm::Bingham> c(likelihood.components().begin(), likelihood.components().end());
    for (int i = 0; i < 4; ++i) {
      w.push_back(0.01);
      c.push_back(bmm::gaussian_noise(-20 - i));
    }
    filter.step(bmm::BinghamMixture::from_unnormalized(w, c));
    CHECK(filter.posterior().size() <= n_max);
  }
  bmm::MultiplyReduceOptions too_large;
  too_large.n_max = 1 << 20;
  too_large.measurement_capacity = 1 << 10;  // 2^30 product components
  CHECK(too_large.validate().find("measurement_capacity") != std::string::npos);
  CHECK_THROWS_AS(bmm::MultiplyReduceFilter{too_large}, std::invalid_argument);
}

TEST_CASE("after MapEstimator::reserve, estimate allocates nothing from its first call on, for mixtures up to the reserved size") {
  const std::vector<Eigen::Vector3d> directions = bmm::training_view_directions();
  bmm::ViewModelOptions vo;
  vo.directions = directions;
  const bmm::ViewClassificationModel model(vo);
  const std::vector<ViewMeasurement> z = view_sequence(directions, 3);
  std::vector<bmm::BinghamMixture> mixtures;
  for (const ViewMeasurement& m : z) mixtures.push_back(model.measurement_mixture(m.camera, m.probabilities));
  mixtures.push_back(bmm::BinghamMixture({1.0}, {bmm::gaussian_noise(-30)}));
  bmm::MapOptions mo;
  mo.samples = 20000;
  bmm::MapEstimator warm(mo), cold(mo);
  warm.reserve(directions.size());
  long count = 0;
  std::vector<bmm::MapEstimate> got;
  got.reserve(mixtures.size());
  {
    AllocationCounter counter;
    for (std::size_t i = 0; i < mixtures.size(); ++i) got.push_back(warm.estimate(mixtures[i], i));
    count = counter.count();
  }
  CHECK(count == 0);
  for (std::size_t i = 0; i < mixtures.size(); ++i) {  // and the same estimates as without reserve()
    const bmm::MapEstimate e = cold.estimate(mixtures[i], i);
    CHECK(e.mode.wxyz() == got[i].mode.wxyz());
    CHECK(e.log_density == got[i].log_density);
  }
}

TEST_CASE("the counting allocator counts") {
  // The test above is only meaningful if an allocation is seen: a vector, and a C malloc.
  long count = 0;
  {
    AllocationCounter counter;
    std::vector<double> v(1000, 1.0);
    CHECK(v.size() == 1000);
    count = counter.count();
  }
  CHECK(count >= 1);
#if BMM_COUNT_MALLOC
  {
    AllocationCounter counter;
    void* volatile p = std::malloc(64);
    std::free(p);
    count = counter.count();
  }
  CHECK(count == 1);
#endif
}

#if BMM_COUNT_MALLOC
TEST_CASE("the heap-bytes tracker sees a block's bytes while it is held, and its release") {
  // bench_latency's memory figures come from it: a 3 MB block (from the mmap'ed range), a 1000-byte
  // one, each between its size and its size plus the allocator's slack (one page for the large one).
  constexpr long kLarge = 3L << 20, kSmall = 1000, kPage = 4096;
  for (const long bytes : {kLarge, kSmall}) {
    const HeapPeak heap;
    long held = 0;
    {
      std::vector<unsigned char> v(static_cast<std::size_t>(bytes), 1);
      held = heap.held();
      CHECK(v.back() == 1);
    }
    CHECK(held >= bytes);
    CHECK(held <= bytes + (bytes == kLarge ? kPage : 64));
    CHECK(heap.peak() >= bytes);
    CHECK(heap.peak() <= bytes + (bytes == kLarge ? kPage : 64));
    CHECK(heap.held() == 0);
  }
}
#endif
