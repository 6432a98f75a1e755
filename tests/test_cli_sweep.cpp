// bmm sweep: on `bmm synth` output, the CSV has one row per parametrization with the documented
// columns, its metrics equal the filters and MAP estimates run here with the library, the table is the
// same for --threads 1 and 2 and — if an MPI launcher is installed and bmm is built with MPI — for
// `mpirun -n 2`; errors are one line, exit 2.
#include "cli_process.hpp"
#include "skip.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/experiments/sweep.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <sys/wait.h>

using namespace bmm;
using bmm::test::run_bmm;
using bmm::test::slurp;
using bmm::test::TempDir;

namespace {

// 2 SMC (M = 3000) + 2 M+R (N_max = 1) runs: p_G (.95, .05), kappa -60 and -27.
constexpr const char* kConfig =
    R"({"particles": [3000], "n_max": [1], "gaussian_alpha": [[0.95, 0.05]], "kappa": [-60, -27],
        "baselines": false, "map_samples": 5000})";

std::vector<std::vector<std::string>> parse_csv(const std::string& text) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> fields;
    std::string field;
    std::istringstream l(line);
    while (std::getline(l, field, ',')) fields.push_back(field);
    if (!line.empty() && line.back() == ',') fields.push_back("");
    rows.push_back(fields);
  }
  return rows;
}

Quaternion truth_of(const std::string& truth_json) {
  const auto j = nlohmann::json::parse(truth_json);
  const auto& o = j["orientation"];
  return Quaternion(o[0].get<double>(), o[1].get<double>(), o[2].get<double>(), o[3].get<double>());
}

// The avg. MAP error over the last ten views of one run, computed here with the library (the sweep's
// documented seeds: stream_seed(seed, index, sequence, 0) for SMC, (..., 1 + t) for the MAP of view t).
double direct_avg_error(const std::string& fusion, double kappa, std::size_t index, const io::RotationSequence& seq,
                        const Quaternion& truth) {
  const GaussianMeasurementModel model(GaussianModelOptions{.kappa = kappa, .alpha = {0.95, 0.05}});
  std::unique_ptr<OrientationFilter> filter;
  if (fusion == "smc") {
    SmcOptions o;
    o.particles = 3000;
    o.seed = stream_seed(0, index, 0, 0);
    filter = std::make_unique<SmcFilter>(o);
  } else {
    MultiplyReduceOptions o;
    o.n_max = 1;
    filter = std::make_unique<MultiplyReduceFilter>(o);
  }
  MapOptions mo;
  mo.samples = 5000;
  MapEstimator map(mo);
  const std::size_t n = seq.orientations.size();
  double sum = 0;
  for (std::size_t t = 0; t < n; ++t) {
    filter->step(model.measurement_mixture(seq.orientations[t]));
    if (t + 10 >= n) sum += angular_distance_deg(map.estimate(filter->posterior(), stream_seed(0, index, 0, 1 + t)).mode, truth);
  }
  return sum / 10;
}

// An executable named `name` on PATH, or "".
std::string find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (!path) return {};
  std::istringstream dirs(path);
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const std::string candidate = dir + "/" + name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return {};
}

// mpirun's path, ready to run as root and under ASan; empty, with the reason in `*skip_reason`, if
// the test cannot run here: no launcher, or a bmm built without MPI.
std::string prepare_mpirun(const TempDir& dir, std::string* skip_reason) {
  const std::string mpirun = find_on_path("mpirun");
  const auto help = run_bmm(dir, {"sweep", "--help"});
  if (mpirun.empty() || help.out.find("built with MPI") == std::string::npos) {
    *skip_reason = mpirun.empty() ? "no mpirun on PATH" : "bmm is built without MPI";
    return {};
  }
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  // Open MPI does not free its own allocations at MPI_Finalize; in the ASan build LeakSanitizer would
  // report those (inside libmpi, not ours) and fail the run. Leak checking stays on everywhere else.
  if (const char* asan = std::getenv("ASAN_OPTIONS")) {
    const std::string options = std::string(asan) + ":detect_leaks=0";
    ::setenv("ASAN_OPTIONS", options.c_str(), 1);
  }
  return mpirun;
}

}  // namespace

TEST_CASE("bmm sweep: CSV rows and columns, metrics equal a direct computation, same for 1 and 2 threads") {
  TempDir dir;
  REQUIRE(run_bmm(dir, {"synth", "valve", "--seed", "2", "--out-dir", dir.file("valve")}).status == 0);
  const std::string config = dir.write("grid.json", kConfig);

  const auto r1 = run_bmm(dir, {"sweep", dir.file("valve"), "--config", config, "--threads", "1", "--csv",
                                dir.file("t1.csv"), "--markdown", dir.file("t1.md")});
  REQUIRE_MESSAGE(r1.status == 0, r1.err);
  CHECK(r1.out.empty());  // tables went to the files
  const auto r2 = run_bmm(dir, {"sweep", dir.file("valve") + "/sequence.csv", "--truth-file",
                                dir.file("valve") + "/truth.json", "--config", config, "--threads", "2", "--csv",
                                dir.file("t2.csv")});
  REQUIRE_MESSAGE(r2.status == 0, r2.err);
  const std::string csv = slurp(dir.file("t1.csv"));
  CHECK(csv == slurp(dir.file("t2.csv")));

  const auto rows = parse_csv(csv);
  REQUIRE(rows.size() == 1 + 4);
  const std::vector<std::string> header = {"rank", "index", "fusion", "particles", "n_max", "product_weights",
                                           "model", "alpha", "kappa", "avg_map_deg", "max_map_deg", "below_1",
                                           "below_3", "below_5", "errors"};
  CHECK(rows[0] == header);
  const io::RotationSequence seq = io::read_rotation_sequence_csv(dir.file("valve") + "/sequence.csv");
  const Quaternion truth = truth_of(slurp(dir.file("valve") + "/truth.json"));
  std::map<std::string, int> fusions;
  double previous = 0;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const auto& row = rows[r];
    REQUIRE(row.size() == header.size());
    CAPTURE(csv);
    CHECK(row[0] == std::to_string(r));
    ++fusions[row[2]];
    CHECK(row[6] == "gaussian");
    CHECK(row[7] == "0.95;0.05");
    CHECK(row[14] == "10");
    const double avg = std::strtod(row[9].c_str(), nullptr);
    CHECK(avg >= previous);  // ranked
    previous = avg;
    const std::size_t index = std::stoul(row[1]);
    const double kappa = std::strtod(row[8].c_str(), nullptr);
    // The same runs and MAP estimates as here (the truth is normalized on the way, hence rounding).
    CHECK(avg == doctest::Approx(direct_avg_error(row[2], kappa, index, seq, truth)).epsilon(1e-12));
    const double below1 = std::strtod(row[11].c_str(), nullptr), below5 = std::strtod(row[13].c_str(), nullptr);
    CHECK(below1 <= below5);
  }
  CHECK(fusions["smc"] == 2);
  CHECK(fusions["mr"] == 2);
  const std::string md = slurp(dir.file("t1.md"));
  CHECK(md.rfind("| rank | avg. MAP | max. MAP |", 0) == 0);
  CHECK(std::count(md.begin(), md.end(), '\n') == 2 + 4);

  // Without --csv/--markdown the Markdown goes to stdout; --top cuts it.
  const auto r3 = run_bmm(dir, {"sweep", dir.file("valve"), "--config", config, "--top", "2"});
  REQUIRE_MESSAGE(r3.status == 0, r3.err);
  std::size_t end = 0;
  for (int line = 0; line < 4; ++line) end = md.find('\n', end) + 1;  // header, rule, 2 rows
  CHECK(r3.out == md.substr(0, end));
}

TEST_CASE("bmm sweep under mpirun -n 2: byte-identical CSV") {
  TempDir dir;
  std::string skip_reason;
  const std::string mpirun = prepare_mpirun(dir, &skip_reason);
  if (mpirun.empty()) BMM_SKIP(skip_reason);
  REQUIRE(run_bmm(dir, {"synth", "filter", "--seed", "3", "--out-dir", dir.file("filter")}).status == 0);
  REQUIRE(run_bmm(dir, {"synth", "control", "--seed", "3", "--out-dir", dir.file("control")}).status == 0);
  // Baselines on (histogram on a small grid), product weights both ways: 2 SMC + 4 M+R + raw, average
  // + 2 histogram rows.
  const std::string config = dir.write(
      "grid.json", R"({"particles": [3000], "n_max": [1], "product_weights": ["exact", "dropped"],
                       "gaussian_alpha": [[0.95, 0.05]], "kappa": [-60, -27], "map_samples": 5000,
                       "histogram_rotations": 20000})");
  const std::vector<std::string> args = {"sweep", dir.file("filter"), dir.file("control"), "--config", config,
                                         "--seed", "9", "--csv"};
  auto single = args;
  single.push_back(dir.file("single.csv"));
  REQUIRE(run_bmm(dir, single).status == 0);

  std::string command = mpirun + " -n 2 --oversubscribe " + BMM_CLI_PATH;
  for (const auto& a : args) command += " '" + a + "'";
  command += " '" + dir.file("mpi.csv") + "' > '" + dir.file("mpi.out") + "' 2> '" + dir.file("mpi.err") + "'";
  const int status = std::system(command.c_str());
  REQUIRE_MESSAGE(status == 0, slurp(dir.file("mpi.err")));
  const std::string a = slurp(dir.file("single.csv")), b = slurp(dir.file("mpi.csv"));
  CHECK(std::count(a.begin(), a.end(), '\n') == 1 + 10);
  CHECK(a == b);
}

TEST_CASE("bmm sweep under mpirun: a setup error on one rank only ends every rank with exit 2") {
  // A file missing on one node: rank 0 or rank 1 alone fails to read its input. Open MPI's MPMD form
  // (`mpirun -n 1 A : -n 1 B`) gives the two ranks different arguments. Before the ranks agreed on
  // setup failures, the healthy rank went on and waited in the gather for ever (`timeout` ends that).
  TempDir dir;
  std::string skip_reason;
  const std::string mpirun = prepare_mpirun(dir, &skip_reason);
  if (mpirun.empty()) BMM_SKIP(skip_reason);
  REQUIRE(run_bmm(dir, {"synth", "control", "--seed", "3", "--out-dir", dir.file("control")}).status == 0);
  const std::string config = dir.write("grid.json", kConfig);
  const std::string good = std::string(BMM_CLI_PATH) + " sweep '" + dir.file("control") + "' --config '" + config +
                           "' --threads 1 --csv '" + dir.file("out.csv") + "'";
  const std::string bad = std::string(BMM_CLI_PATH) + " sweep '" + dir.file("missing") + "' --config '" + config +
                          "' --threads 1 --csv '" + dir.file("out.csv") + "'";
  for (const int failing : {0, 1}) {
    CAPTURE(failing);
    std::remove(dir.file("out.csv").c_str());
    const std::string command = "timeout 300 " + mpirun + " --oversubscribe -n 1 " + (failing == 0 ? bad : good) +
                                " : -n 1 " + (failing == 0 ? good : bad) + " > '" + dir.file("mpi.out") + "' 2> '" +
                                dir.file("mpi.err") + "'";
    const int status = std::system(command.c_str());
    const std::string err = slurp(dir.file("mpi.err"));
    CAPTURE(err);
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 2);  // 124 would be timeout's: a hang
    CHECK(err.find("bmm sweep: error: ") != std::string::npos);
    CHECK(err.find("missing") != std::string::npos);
    if (failing == 1) CHECK(err.find("rank 1: ") != std::string::npos);
    CHECK(slurp(dir.file("mpi.out")).empty());
    CHECK(!std::filesystem::exists(dir.file("out.csv")));
  }
}

TEST_CASE("bmm sweep: errors are one line, exit 2") {
  TempDir dir;
  REQUIRE(run_bmm(dir, {"synth", "valve", "--seed", "1", "--out-dir", dir.file("valve")}).status == 0);
  const auto expect_error = [&](const std::vector<std::string>& args, const std::string& part) {
    const auto r = run_bmm(dir, args);
    CAPTURE(r.err);
    CHECK(r.status == 2);
    CHECK(r.out.empty());
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK(r.err.rfind("bmm sweep: error: ", 0) == 0);
    CHECK(r.err.find(part) != std::string::npos);
  };
  expect_error({"sweep", dir.file("valve"), "--config", dir.write("bad.json", R"({"kapa": [-60]})")},
               "field \"kapa\": unknown field");
  expect_error({"sweep", dir.file("valve"), "--table", "2"}, "--table: '2' is not 1 or 3");
  expect_error({"sweep"}, "SEQUENCE is required");
  expect_error({"sweep", dir.file("valve") + "/sequence.csv", "--truth", "1,0,0,0", "--truth-file", "x.json"},
               "exclude each other");
  const std::string lone = dir.write("lone.csv", slurp(dir.file("valve") + "/sequence.csv"));
  expect_error({"sweep", lone}, "no truth given");
  expect_error({"sweep", dir.file("valve"), "--truth", "1,0,0"}, "--truth");
  expect_error({"sweep", dir.file("valve"), "--csv", dir.path.string()}, "is a directory");
}
