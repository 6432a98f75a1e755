// Several filters in one process, one per tracked object, each stepped on its own std::thread: some
// run in one task_arena shared through the options, some in an arena of their own. Every filter's
// posteriors and MAP estimates must be bit-identical to those of the same filter run alone, and the
// run must be free of data races (this file is in the ThreadSanitizer preset).
#include "bmm/engine/filters.hpp"

#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"

#include <doctest/doctest.h>

#include <oneapi/tbb/task_arena.h>

#include <cstdint>
#include <cstdlib>
#include <exception>
#include <latch>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

using namespace bmm;

namespace {

// What a filter run leaves behind, per view: the posterior (weights and components) and the MAP.
struct Trace {
  std::vector<BinghamMixture> posteriors;
  std::vector<MapEstimate> maps;
};

// Each tracked object: its filter kind, its options and its measurement sequence.
struct Object {
  bool smc = true;
  std::uint64_t seed = 0;
  std::size_t n_max = 0;
  bool shared_arena = false;  // run in the shared host arena rather than one of its own
  int threads = 1;            // the own arena's threads (ignored with the shared arena)
  std::vector<BinghamMixture> measurements;
};

// A p_G (even objects) or p_S (odd) measurement sequence of a random truth, seeded by `seed`.
std::vector<BinghamMixture> measurement_sequence(std::uint64_t seed, std::size_t views) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  Quaternion truth(normal(rng), normal(rng), normal(rng), normal(rng));
  truth = truth.normalized();
  const QuaternionArray<double> noise = sample(gaussian_noise(-400), views, seed + 1);
  std::vector<BinghamMixture> out;
  if (seed % 2 == 0) {
    const GaussianMeasurementModel model;
    for (std::size_t t = 0; t < views; ++t) out.push_back(model.measurement_mixture((noise[t] * truth).normalized()));
  } else {
    const SymmetricMeasurementModel model;
    for (std::size_t t = 0; t < views; ++t) out.push_back(model.measurement_mixture((noise[t] * truth).normalized()));
  }
  return out;
}

Trace run(const Object& object, oneapi::tbb::task_arena* shared) {
  std::unique_ptr<OrientationFilter> filter;
  if (object.smc) {
    SmcOptions o;
    o.particles = 20000;
    o.seed = object.seed;
    o.threads = object.threads;
    o.arena = object.shared_arena ? shared : nullptr;
    filter = std::make_unique<SmcFilter>(o);
  } else {
    MultiplyReduceOptions o;
    o.n_max = object.n_max;
    o.threads = object.threads;
    o.arena = object.shared_arena ? shared : nullptr;
    filter = std::make_unique<MultiplyReduceFilter>(o);
  }
  MapOptions mo;
  mo.samples = 5000;
  MapEstimator map(mo);
  Trace trace;
  for (std::size_t t = 0; t < object.measurements.size(); ++t) {
    filter->step(object.measurements[t]);
    trace.posteriors.push_back(filter->posterior());
    trace.maps.push_back(map.estimate(filter->posterior(), object.seed * 1000 + t));
  }
  return trace;
}

bool same_bits(const Bingham& a, const Bingham& b) {
  return a.kappa() == b.kappa() && a.basis() == b.basis() && a.log_normalizer() == b.log_normalizer();
}

// Bit-identical posteriors and MAP estimates, view by view; `what` names the object in the message.
void check_identical(const Trace& together, const Trace& alone, const std::string& what) {
  INFO(what);
  REQUIRE(together.posteriors.size() == alone.posteriors.size());
  for (std::size_t t = 0; t < alone.posteriors.size(); ++t) {
    INFO("view ", t);
    const BinghamMixture& a = together.posteriors[t];
    const BinghamMixture& b = alone.posteriors[t];
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(a.weight(i) == b.weight(i));
      CHECK(same_bits(a.component(i), b.component(i)));
    }
    REQUIRE(a.log_weights().size() == b.log_weights().size());
    for (std::size_t i = 0; i < a.log_weights().size(); ++i) CHECK(a.log_weights()[i] == b.log_weights()[i]);
    const MapEstimate& p = together.maps[t];
    const MapEstimate& q = alone.maps[t];
    CHECK(p.mode.wxyz() == q.mode.wxyz());
    CHECK(p.log_density == q.log_density);
    CHECK(p.best_sample.wxyz() == q.best_sample.wxyz());
  }
}

}  // namespace

TEST_CASE("8 filters on 8 threads, 4 sharing one task_arena: each gives the bits it gives alone") {
  // BMM_TEST_QUICK (the sanitizer presets) shortens the sequences.
  const std::size_t views = std::getenv("BMM_TEST_QUICK") ? 3 : 8;
  std::vector<Object> objects;
  for (std::uint64_t k = 0; k < 8; ++k) {
    Object o;
    o.smc = k < 4;                         // 4 SMC, 4 M+R
    o.seed = 100 + k;                      // even seeds: p_G, odd: p_S
    o.n_max = 3 + k % 3;
    o.shared_arena = k % 2 == 0;           // half of each kind in the shared arena
    o.threads = k % 4 == 1 ? 2 : 1;        // the own arenas: 1 or 2 threads
    o.measurements = measurement_sequence(o.seed, views);
    objects.push_back(std::move(o));
  }

  oneapi::tbb::task_arena shared(2);
  std::vector<Trace> together(objects.size());
  std::vector<std::exception_ptr> errors(objects.size());
  {
    std::latch start(static_cast<std::ptrdiff_t>(objects.size()));  // all filters step at the same time
    std::vector<std::thread> threads;
    for (std::size_t k = 0; k < objects.size(); ++k)
      threads.emplace_back([&, k] {
        start.arrive_and_wait();
        try {
          together[k] = run(objects[k], &shared);
        } catch (...) {
          errors[k] = std::current_exception();
        }
      });
    for (std::thread& t : threads) t.join();
  }
  for (std::size_t k = 0; k < objects.size(); ++k) {
    if (errors[k]) std::rethrow_exception(errors[k]);
    // Alone: the same filter on this thread, with its own 1-thread arena (results do not depend on the
    // thread count nor on the arena).
    Object solo = objects[k];
    solo.shared_arena = false;
    solo.threads = 1;
    const Trace alone = run(solo, nullptr);
    // Different objects, different results: the comparison sees each filter's own bits.
    if (k > 0) CHECK(together[k].maps.back().mode.wxyz() != together[k - 1].maps.back().mode.wxyz());
    check_identical(together[k], alone,
                    std::string(objects[k].smc ? "smc" : "mr") + " object " + std::to_string(k) +
                        (objects[k].shared_arena ? " (shared arena)" : " (own arena)"));
  }
}
