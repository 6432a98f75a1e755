// The sweep (bmm/experiments/sweep.hpp): the grids of Tables I and III (sizes, order, values), the config
// reader (defaults, overrides, errors naming the field), the Table II metrics against a hand
// computation, late_map_errors against filters and MAP estimates run here directly, and run_sweep's
// independence of the thread count and of the split of the grid (what MPI ranks do).
#include "bmm/experiments/sweep.hpp"
#include "bmm/engine/filters.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/experiments/synthetic.hpp"

#include "error_of.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

using namespace bmm;

namespace {

SweepSequence synthetic(RotationObject object, std::uint64_t seed, std::size_t views = 12) {
  RotationExperimentOptions o = paper_rotation_options(object);
  o.seed = seed;
  o.views = views;
  if (o.flips == 0) o.late_views = std::min<std::size_t>(o.late_views, views);
  const RotationExperiment e = generate_rotation_experiment(o);
  return {std::string(object_name(object)), e.truth, e.measurements};
}

// A small, fast grid: 2 SMC + 2 M+R (exact and dropped) x 1 alpha x 2 kappa = 8, plus 2 + 2 baselines.
SweepGrid small_grid() {
  SweepGrid g;
  g.particles = {2000};
  g.n_max = {2};
  g.product_weights = {true, false};
  g.gaussian_alpha = {{0.95, 0.05}};
  g.kappa = {-120, -27};
  return g;
}

SweepOptions small_options() {
  SweepOptions o;
  o.late_views = 4;
  o.map.samples = 3000;
  o.histogram.rotations = 20000;
  return o;
}

using bmm::test::invalid_argument_of;

}  // namespace

TEST_CASE("Table I and Table III grids: 72 and 168 BMM parametrizations in the documented order") {
  const std::vector<Parametrization> t1 = parametrizations(table1_grid());
  // 72 BMM rows, raw, average, and a histogram row per (alpha, kappa): 18.
  REQUIRE(t1.size() == 72 + 2 + 18);
  std::size_t smc = 0, mr = 0;
  for (std::size_t i = 0; i < 72; ++i) {
    smc += t1[i].fusion == SweepFusion::smc;
    mr += t1[i].fusion == SweepFusion::mr;
    CHECK(t1[i].model == SweepModel::gaussian);
  }
  CHECK(smc == 18);
  CHECK(mr == 54);
  CHECK(t1[0].particles == 100000);
  CHECK(t1[0].alpha == std::vector<double>{0.9, 0.1});
  CHECK(t1[0].kappa == -900);
  CHECK(t1[5].kappa == -27);
  CHECK(t1[6].alpha == std::vector<double>{0.95, 0.05});
  CHECK(t1[18].fusion == SweepFusion::mr);
  CHECK(t1[18].n_max == 1);
  CHECK(t1[71].n_max == 10);
  CHECK(t1[71].alpha == std::vector<double>{0.99, 0.01});
  CHECK(t1[72].fusion == SweepFusion::raw);
  CHECK(t1[73].fusion == SweepFusion::average);
  CHECK(t1[74].fusion == SweepFusion::histogram);

  const std::vector<Parametrization> t3 = parametrizations(table3_grid());
  REQUIRE(t3.size() == 168 + 2 + 42);
  std::size_t symmetric = 0;
  for (std::size_t i = 0; i < 168; ++i) symmetric += t3[i].model == SweepModel::symmetric;
  CHECK(symmetric == 4 * 4 * 6);
  CHECK(t3[18].alpha == std::vector<double>{0.25, 0.22, 0.22, 0.22, 0.1});  // first p_S row of SMC

  SweepGrid no_baselines = table3_grid();
  no_baselines.baselines = false;
  CHECK(parametrizations(no_baselines).size() == 168);
  no_baselines.product_weights = {true, false};
  CHECK(parametrizations(no_baselines).size() == 168 + 3 * 42);
}

TEST_CASE("read_sweep_config: every field optional, unknown fields and bad values named") {
  SweepOptions o;
  int table = 0;
  const SweepGrid same = read_sweep_config("{}", "grid.json", table1_grid(), &o, &table);
  CHECK(parametrizations(same).size() == parametrizations(table1_grid()).size());
  CHECK(table == 0);

  const SweepGrid g = read_sweep_config(
      R"({"table": 3, "particles": [500], "n_max": [1], "product_weights": ["exact", "dropped"], "kappa": [-60],
          "gaussian_alpha": [[0.9, 0.1]], "baselines": false, "late_views": 5, "map_samples": 1000,
          "map_refine": false, "histogram_rotations": 777, "symmetry_axis": [0, 0, 2]})",
      "grid.json", table1_grid(), &o, &table);
  CHECK(table == 3);
  CHECK(g.symmetric_alpha.size() == 4);  // from Table III
  CHECK(g.particles == std::vector<std::size_t>{500});
  CHECK(g.product_weights == std::vector<bool>{true, false});
  CHECK(parametrizations(g).size() == (1 + 2) * (1 + 4) * 1);
  CHECK(o.late_views == 5);
  CHECK(o.map.samples == 1000);
  CHECK(!o.map.refine);
  CHECK(o.histogram.rotations == 777);

  const auto bad = [](const char* json) { return invalid_argument_of([&] { read_sweep_config(json, "grid.json", table1_grid()); }); };
  CHECK(bad(R"({"kapa": [-1]})").find("grid.json: field \"kapa\": unknown field") == 0);
  CHECK(bad(R"({"kappa": -60})").find("field \"kappa\": expected an array") != std::string::npos);
  CHECK(bad(R"({"kappa": [5]})").find("field \"kappa\"") != std::string::npos);
  CHECK(bad(R"({"n_max": [0]})").find("field \"n_max\"") != std::string::npos);
  CHECK(bad(R"({"particles": [1.5]})").find("field \"particles[0]\"") != std::string::npos);
  CHECK(bad(R"({"gaussian_alpha": [[0.5, 0.2]]})").find("field \"gaussian_alpha\"") != std::string::npos);
  CHECK(bad(R"({"symmetric_alpha": [[0.5, 0.5]]})").find("symmetry_folds + 1") != std::string::npos);
  CHECK(bad(R"({"product_weights": ["approx"]})").find("field \"product_weights\"") != std::string::npos);
  CHECK(bad(R"({"table": 2})").find("field \"table\"") != std::string::npos);
  CHECK(bad(R"({"late_views": 0})").find("field \"late_views\"") != std::string::npos);
  CHECK(bad("[1]").find("expected a JSON object") != std::string::npos);
  CHECK(bad("{").find("not valid JSON") != std::string::npos);
}

TEST_CASE("sweep_metrics: Table II's metrics by hand") {
  const std::vector<std::vector<double>> e = {{0.5, 2.0, 4.0, 6.0}, {0.9, 1.0}};
  const SweepMetrics m = sweep_metrics(e);
  CHECK(m.avg_map_deg == doctest::Approx(((0.5 + 2 + 4 + 6) / 4 + (0.9 + 1.0) / 2) / 2));
  CHECK(m.max_map_deg == 6.0);
  CHECK(m.below_1 == doctest::Approx(2.0 / 6));  // 0.5, 0.9 (1.0 is not below 1)
  CHECK(m.below_3 == doctest::Approx(4.0 / 6));
  CHECK(m.below_5 == doctest::Approx(5.0 / 6));
  CHECK(m.errors == 6);
  const SweepMetrics back = SweepMetrics::from_doubles(m.to_doubles());
  CHECK(back.avg_map_deg == m.avg_map_deg);
  CHECK(back.errors == m.errors);
  CHECK_THROWS_AS(sweep_metrics(std::vector<std::vector<double>>{}), std::invalid_argument);
}

TEST_CASE("late_map_errors: the filters and MAP estimates run directly give the same errors") {
  const SweepSequence seq = synthetic(RotationObject::valve, 5);
  const SweepGrid grid = small_grid();
  const std::vector<Parametrization> all = parametrizations(grid);
  const SweepOptions options = small_options();
  const QuaternionArray<double> rotations = rotation_grid(options.histogram.rotations);
  const GaussianMeasurementModel model(GaussianModelOptions{.kappa = -27, .alpha = {0.95, 0.05}});
  const std::size_t first = seq.measurements.size() - options.late_views;

  for (std::size_t index = 0; index < all.size(); ++index) {
    const Parametrization& p = all[index];
    if (p.fusion != SweepFusion::smc && p.fusion != SweepFusion::mr) continue;
    if (p.kappa != -27) continue;
    CAPTURE(index);
    std::unique_ptr<OrientationFilter> filter;
    if (p.fusion == SweepFusion::smc) {
      SmcOptions o;
      o.particles = p.particles;
      o.seed = stream_seed(options.seed, index, 3, 0);
      filter = std::make_unique<SmcFilter>(o);  // all cores: the result does not depend on it
    } else {
      MultiplyReduceOptions o;
      o.n_max = p.n_max;
      o.exact_product_weights = p.exact_product_weights;
      filter = std::make_unique<MultiplyReduceFilter>(o);
    }
    MapEstimator map(options.map);
    std::vector<double> expected;
    for (std::size_t t = 0; t < seq.measurements.size(); ++t) {
      filter->step(model.measurement_mixture(seq.measurements[t]));
      if (t >= first)
        expected.push_back(angular_distance_deg(map.estimate(filter->posterior(), stream_seed(options.seed, index, 3, 1 + t)).mode,
                                                seq.truth));
    }
    CHECK(late_map_errors(p, index, seq, 3, options, rotations, grid) == expected);
  }

  // Raw: the late measurements' own errors.
  Parametrization raw;
  raw.fusion = SweepFusion::raw;
  raw.model = SweepModel::none;
  const std::vector<double> r = late_map_errors(raw, 0, seq, 0, options, rotations, grid);
  REQUIRE(r.size() == options.late_views);
  for (std::size_t j = 0; j < r.size(); ++j)
    CHECK(r[j] == doctest::Approx(angular_distance_deg(seq.measurements[first + j], seq.truth)).epsilon(1e-12));
}

TEST_CASE("run_sweep: same metrics for 1 and 2 threads and for any split of the grid") {
  const std::vector<SweepSequence> seqs = {synthetic(RotationObject::valve, 1), synthetic(RotationObject::filter, 1)};
  const SweepGrid grid = small_grid();
  const std::vector<Parametrization> all = parametrizations(grid);
  SweepOptions one = small_options();
  one.threads = 1;
  std::size_t calls = 0;
  one.progress = [&](std::size_t done, std::size_t total) {
    ++calls;
    CHECK(done <= total);
    CHECK(total == all.size() * seqs.size());
  };
  const std::vector<SweepMetrics> a = run_sweep(all, {}, seqs, grid, one);
  CHECK(calls == all.size() * seqs.size());
  SweepOptions two = small_options();
  two.threads = 2;
  const std::vector<SweepMetrics> b = run_sweep(all, {}, seqs, grid, two);
  // Two "ranks": even and odd indices.
  std::vector<std::size_t> even, odd;
  for (std::size_t i = 0; i < all.size(); ++i) (i % 2 ? odd : even).push_back(i);
  const std::vector<SweepMetrics> e = run_sweep(all, even, seqs, grid, two);
  const std::vector<SweepMetrics> o = run_sweep(all, odd, seqs, grid, two);
  REQUIRE(a.size() == all.size());
  for (std::size_t i = 0; i < all.size(); ++i) {
    CAPTURE(i);
    CHECK(a[i].to_doubles() == b[i].to_doubles());
    CHECK(a[i].to_doubles() == (i % 2 ? o[i / 2] : e[i / 2]).to_doubles());
    CHECK(a[i].errors == 2 * one.late_views);
  }
  const std::vector<SweepRow> rows = rank_rows(all, a);
  for (std::size_t r = 1; r < rows.size(); ++r) CHECK(rows[r - 1].metrics.avg_map_deg <= rows[r].metrics.avg_map_deg);
  const std::string csv = format_sweep_csv(rows);
  CHECK(csv.rfind("rank,index,fusion,particles,n_max,product_weights,model,alpha,kappa,avg_map_deg,", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == static_cast<long>(all.size() + 1));
  const std::string md = format_sweep_markdown(rows, 3);
  CHECK(std::count(md.begin(), md.end(), '\n') == 2 + 3);

  SweepOptions bad = small_options();
  bad.late_views = 0;
  CHECK_THROWS_AS(run_sweep(all, {}, seqs, grid, bad), std::invalid_argument);
  CHECK_THROWS_AS(run_sweep(all, std::vector<std::size_t>{all.size()}, seqs, grid, one), std::invalid_argument);
}
