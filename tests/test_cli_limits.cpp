// The size limits of the bmm tool (tools/cli/limits.hpp, docs/cli.md "Limits"): every flag that sizes
// an allocation or the run's work is refused up front — exit 2, one line naming the flag, nothing on
// stdout, no output file — when it is above its documented maximum or when the run's memory
// estimate is above the memory limit (lowered here with BMM_MEMORY_LIMIT); the estimate is an upper
// bound of the measured peak RSS (wait4's ru_maxrss of the child); and a successful run prints
// nothing on stderr whatever --threads asks for (no oneTBB warning).
#include <doctest/doctest.h>
#include "cli_process.hpp"

#include "bmm/engine/filters.hpp"
#include "bmm/experiments/sweep.hpp"
#include "bmm/experiments/egi.hpp"
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "bmm/experiments/synthetic.hpp"

#include <oneapi/tbb/global_control.h>

#include <stdexcept>

#include <filesystem>
#include <string>
#include <vector>

namespace {

using bmm::test::check_fails;
using bmm::test::command_line;
using bmm::test::Run;
using bmm::test::run_bmm;
using bmm::test::TempDir;
namespace fs = std::filesystem;

const std::string kBingham = R"({"kappa": [-3, -2, -1], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})";
const std::string kSequence =
    "view,w,x,y,z\n0,0.4825914697365663,0.50855353806930159,-0.49002175553638477,0.51803228794712786\n"
    "1,-0.50362677671358114,-0.4979696719906207,0.49756721078741672,-0.50081248617009622\n"
    "2,0.54254603998764583,0.46575396720278328,-0.49090317796219562,0.49772593502369289\n";
const std::string kErrors = "view,error_deg\n0,3.5\n1,2.5\n2,1.25\n";
const std::string kTruth = "--truth=0.5,0.5,-0.5,0.5";
const std::string kLowLimit = "BMM_MEMORY_LIMIT=100000000";  // 100 MB

struct Files {
  TempDir dir;
  std::string bingham = dir.write("B.json", kBingham);
  std::string seq = dir.write("seq.csv", kSequence);
  std::string errors = dir.write("errors.csv", kErrors);
  std::string png = dir.file("out.png");
  std::string out_dir = dir.file("synth-out");
  std::string csv = dir.file("table.csv");
  std::string config(const std::string& json) const { return dir.write("grid.json", json); }
};

// A refused run: check_fails (exit 2, one printable line with the words, empty stdout) and no output.
void refused(const Files& f, const std::vector<std::string>& args, const std::string& command,
             const std::vector<std::string>& words, const std::vector<std::string>& env = {}) {
  const Run r = run_bmm(f.dir, args, "", "/dev/null", {.env = env});
  INFO(command_line(args), " with ", (env.empty() ? std::string("the default limit") : env[0]), "\nstderr: ", r.err);
  CHECK(r.status == 2);
  CHECK(r.out.empty());
  CHECK(r.err.rfind("bmm " + command + ": error: ", 0) == 0);
  CHECK(bmm::test::printable_line(r.err));
  CHECK(r.err.find('\n') == r.err.size() - 1);
  for (const auto& w : words) CHECK_MESSAGE(r.err.find(w) != std::string::npos, "expected '" << w << "'");
  for (const auto& p : {f.png, f.out_dir, f.csv}) CHECK_MESSAGE(!fs::exists(p), "output left behind: " << p);
}

// Success: exit 0, empty stderr, something on stdout (left in a file, not read: it can be large).
void succeeds(const Files& f, const std::vector<std::string>& args, const std::vector<std::string>& env = {}) {
  const std::string out = f.dir.file("success.out");
  const Run r = run_bmm(f.dir, args, out, "/dev/null", {.env = env});
  INFO(command_line(args), "\nstderr: ", r.err);
  CHECK(r.status == 0);
  CHECK(r.err.empty());
  CHECK(fs::file_size(out) > 0);
}

std::string sweep_config(const std::string& fields) {
  return R"({"particles": [], "n_max": [], "kappa": [-60], "gaussian_alpha": [[0.95, 0.05]], )" + fields + "}";
}

}  // namespace

// First in the file: posix_spawn starts the child in this process's memory, and Linux keeps the larger of
// that memory's high-water mark and the tool's own in the child's ru_maxrss, so this process must still
// be small (its outputs go to /dev/null): the measured peak can only be too high, never too low.
TEST_CASE("the memory estimate is an upper bound of the measured peak RSS") {
  Files f;
  const std::string config =
      f.config(R"({"particles": [20000], "n_max": [1, 10], "kappa": [-60, -120], "gaussian_alpha": [[0.95, 0.05]], )"
               R"("histogram_rotations": 200000, "map_samples": 20000})");
  const std::vector<std::vector<std::string>> runs = {
      {"fuse", f.seq, "--model", "gaussian", "--particles", "1000"},
      {"fuse", f.seq, "--model", "gaussian", "--particles", "300000"},
      {"fuse", f.seq, "--model", "symmetric", "--filter", "mr", "--nmax", "50"},
      {"fuse", f.seq, "--model", "gaussian", "--filter", "histogram", "--grid", "1000000"},
      {"fuse", f.seq, "--filter", "average"},
      {"sample", f.bingham, "-n", "1000000"},
      {"egi", f.bingham, "-o", f.png, "-n", "300000", "--bins", "2048,1024", "--width", "2000", "--height", "1000"},
      {"plot-errors", f.errors, "-o", f.png, "--width", "3000", "--height", "2000"},
      {"synth", "valve", "--out-dir", f.out_dir, "--views", "50000"},
      {"synth", "bunny", "--out-dir", f.out_dir, "--views", "1000", "--sequences", "20"},
      {"sweep", f.seq, kTruth, "--config", config, "--threads", "2"},
  };
  for (const auto& args : runs) {
    const Run r = run_bmm(f.dir, args, "/dev/null", "/dev/null", {.env = {"BMM_PRINT_MEMORY_ESTIMATE=1"}});
    INFO(command_line(args), "\nstderr: ", r.err);
    REQUIRE(r.status == 0);
    const std::string key = ": memory estimate: ";
    const auto at = r.err.find(key);
    REQUIRE(at != std::string::npos);
    const double estimate = std::stod(r.err.substr(at + key.size()));
    const double peak = 1024.0 * static_cast<double>(r.peak_rss_kib);
    INFO("estimate ", estimate, " bytes, peak RSS ", peak, " bytes");
    CHECK(peak > 0);
    if (!bmm::test::kSanitized) CHECK(peak <= estimate);  // (sanitizers' shadow memory is not the program's)
  }
}

TEST_CASE("every size flag above its documented maximum is refused up front, naming the flag") {
  Files f;
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--particles", "100000001"}, "fuse", {"--particles", "at most 100000000"});
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--particles", "2147483648"}, "fuse", {"--particles"});
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "mr", "--nmax", "10001"}, "fuse", {"--nmax", "at most 10000"});
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "mr", "--nmax", "1000000"}, "fuse", {"--nmax"});
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "histogram", "--grid", "10000001"}, "fuse",
          {"--grid", "at most 10000000"});
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--threads", "1025"}, "fuse", {"--threads", "at most 1024"});
  refused(f, {"sample", f.bingham, "-n", "1000000001"}, "sample", {"-n", "at most 1000000000"});
  refused(f, {"sample", f.bingham, "-n", "1000000000000000"}, "sample", {"-n"});
  refused(f, {"sample", f.bingham, "-n", "10", "--method", "mh", "--burn-in", "1000001"}, "sample", {"--burn-in", "at most 1000000"});
  refused(f, {"sample", f.bingham, "-n", "10", "--method", "mh", "--thinning", "10001"}, "sample", {"--thinning", "at most 10000"});
  refused(f, {"sample", f.bingham, "-n", "1000001", "--method", "mh", "--thinning", "10000"}, "sample",
          {"-n x --thinning", "at most 10^10"});
  refused(f, {"egi", f.bingham, "-o", f.png, "-n", "1000000001"}, "egi", {"-n", "at most 1000000000"});
  refused(f, {"egi", f.bingham, "-o", f.png, "--bins", "8193,1"}, "egi", {"--bins", "at most 8192"});
  refused(f, {"egi", f.bingham, "-o", f.png, "--bins", "8192,8193"}, "egi", {"--bins", "at most 8192"});
  refused(f, {"egi", f.bingham, "-o", f.png, "--width", "8193"}, "egi", {"--width", "at most 8192"});
  refused(f, {"egi", f.bingham, "-o", f.png, "--height", "8193"}, "egi", {"--height", "at most 8192"});
  refused(f, {"plot-errors", f.errors, "-o", f.png, "--width", "8193"}, "plot-errors", {"--width", "at most 8192"});
  refused(f, {"plot-errors", f.errors, "-o", f.png, "--height", "8193"}, "plot-errors", {"--height", "at most 8192"});
  refused(f, {"synth", "valve", "--out-dir", f.out_dir, "--views", "1000001"}, "synth", {"--views", "at most 1000000"});
  refused(f, {"synth", "bunny", "--out-dir", f.out_dir, "--sequences", "1001"}, "synth", {"--sequences", "at most 1000"});
  // sweep: the config's grid sizes (the expanded grid is never built).
  std::string kappas;
  for (int i = 0; i < 400; ++i) kappas.append(i ? "," : "").append(std::to_string(-1 - i));
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config",
              f.config(R"({"particles": [1000, 2000], "n_max": [1, 2, 3], "gaussian_alpha": [)" +
                       [] { std::string a; for (int i = 0; i < 100; ++i) a.append(i ? "," : "").append("[0.9, 0.1]"); return a; }() +
                       R"(], "kappa": [)" + kappas + "]}")},
          "sweep", {"grid.json", "240002 runs", "at most 100000"});
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("map_samples": 10000001, "particles": [10])"))},
          "sweep", {"map_samples", "at most 10000000"});
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("histogram_rotations": 10000001)"))},
          "sweep", {"histogram_rotations", "at most 10000000"});
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("particles": [100000001])"))},
          "sweep", {"particles", "100000001"});
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("n_max": [10001])"))},
          "sweep", {"n_max", "10001"});
}

TEST_CASE("a run whose memory estimate is above BMM_MEMORY_LIMIT is refused up front, naming the flag and both sizes") {
  Files f;
  const std::vector<std::string> low = {kLowLimit};
  const std::vector<std::string> words = {"needs ~", "at most ~100 MB (BMM_MEMORY_LIMIT)"};
  auto with = [&](std::vector<std::string> w) {
    w.insert(w.end(), words.begin(), words.end());
    return w;
  };
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--particles", "1000000"}, "fuse", with({"--particles 1000000"}), low);
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "mr", "--nmax", "10000"}, "fuse", with({"--nmax 10000"}), low);
  refused(f, {"fuse", f.seq, "--model", "symmetric", "--folds", "1000", "--filter", "mr", "--nmax", "10"}, "fuse",
          with({"--nmax 10 (x 1001 measurement components)"}), low);
  refused(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "histogram", "--grid", "10000000"}, "fuse",
          with({"--grid 10000000"}), low);
  refused(f, {"sample", f.bingham, "-n", "10000000"}, "sample", with({"-n 10000000"}), low);
  refused(f, {"egi", f.bingham, "-o", f.png, "-n", "10000000"}, "egi", with({"-n 10000000"}), low);
  refused(f, {"egi", f.bingham, "-o", f.png, "--bins", "8192,8192"}, "egi", with({"--bins"}), low);
  refused(f, {"egi", f.bingham, "-o", f.png, "--width", "8192", "--height", "8192"}, "egi", with({"--width x --height"}), low);
  refused(f, {"plot-errors", f.errors, "-o", f.png, "--width", "8192", "--height", "8192"}, "plot-errors",
          with({"--width x --height 8192 x 8192"}), low);
  refused(f, {"synth", "valve", "--out-dir", f.out_dir, "--views", "1000000"}, "synth", with({"--views 1000000"}), low);
  refused(f, {"synth", "mug", "--out-dir", f.out_dir, "--views", "1000", "--sequences", "1000"}, "synth",
          with({"--views x --sequences 1000 x 1000"}), low);
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("particles": [1000000])"))},
          "sweep", with({"\"particles\" 1000000"}), low);
  refused(f, {"sweep", f.seq, kTruth, "--csv", f.csv, "--config", f.config(sweep_config(R"("histogram_rotations": 10000000)"))},
          "sweep", with({"\"histogram_rotations\" 10000000"}), low);
  // The default limit (half of the machine's memory) refuses what no machine of this kind holds.
  refused(f, {"synth", "bunny", "--out-dir", f.out_dir, "--views", "1000000", "--sequences", "1000"}, "synth",
          {"--views x --sequences", "TB", "BMM_MEMORY_LIMIT sets it"});
}

TEST_CASE("BMM_MEMORY_LIMIT must be a decimal number of bytes") {
  Files f;
  for (const std::string v : {"abc", "0", "-5", "1e9", "12GB", " 100", ""})
    refused(f, {"sample", f.bingham, "-n", "10"}, "sample", {"BMM_MEMORY_LIMIT", "decimal integer"}, {"BMM_MEMORY_LIMIT=" + v});
  // A generous limit lets the run go.
  succeeds(f, {"sample", f.bingham, "-n", "10"}, {"BMM_MEMORY_LIMIT=100000000000"});
}

TEST_CASE("large sizes under a lowered limit, and the maxima that run fast, succeed") {
  Files f;
  const std::vector<std::string> low = {kLowLimit};
  succeeds(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "histogram", "--grid", "1000000"}, low);
  succeeds(f, {"fuse", f.seq, "--model", "gaussian", "--particles", "200000", "--threads", "2"}, low);
  succeeds(f, {"sample", f.bingham, "-n", "1000000"}, low);
  succeeds(f, {"egi", f.bingham, "-o", f.png, "-n", "1000", "--bins", "8192,1", "--width", "8192", "--height", "200"}, low);
  fs::remove(f.png);
  succeeds(f, {"plot-errors", f.errors, "-o", f.png, "--width", "8192", "--height", "200"}, low);
  fs::remove(f.png);
  succeeds(f, {"synth", "bunny", "--out-dir", f.out_dir, "--views", "1", "--sequences", "1000"}, low);
  CHECK(fs::exists(fs::path(f.out_dir) / "seq_999.csv"));
}

TEST_CASE("stderr is empty on success with more threads than cores (no oneTBB warning)") {
  Files f;
  succeeds(f, {"fuse", f.seq, "--model", "gaussian", "--particles", "1000", "--threads", "64"});
  succeeds(f, {"fuse", f.seq, "--model", "gaussian", "--filter", "mr", "--threads", "64"});
  // The same output as on one thread.
  const Run one = run_bmm(f.dir, {"fuse", f.seq, "--model", "gaussian", "--particles", "1000", "--threads", "1"});
  const Run many = run_bmm(f.dir, {"fuse", f.seq, "--model", "gaussian", "--particles", "1000", "--threads", "64"});
  CHECK(one.status == 0);
  CHECK(many.status == 0);
  CHECK(many.err.empty());
  CHECK(one.out == many.out);
  const std::string config =
      f.config(R"({"particles": [1000], "n_max": [1], "kappa": [-60], "gaussian_alpha": [[0.95, 0.05]], )"
               R"("histogram_rotations": 1000, "map_samples": 1000})");
  succeeds(f, {"sweep", f.seq, kTruth, "--config", config, "--threads", "64"});
}


TEST_CASE("library options reject sizes whose buffers would not fit size_t, naming the option") {
  bmm::MultiplyReduceOptions mr;
  mr.n_max = bmm::MultiplyReduceOptions::kMaxNmax;
  CHECK(mr.IsValid());
  mr.n_max = bmm::MultiplyReduceOptions::kMaxNmax + 1;
  CHECK(mr.validate().find("n_max") != std::string::npos);
  CHECK_THROWS_AS(bmm::MultiplyReduceFilter{mr}, std::invalid_argument);

  bmm::EgiOptions egi;
  egi.samples = SIZE_MAX;
  CHECK(egi.validate().find("samples") != std::string::npos);
  bmm::MapOptions map;
  map.samples = SIZE_MAX;
  CHECK(map.validate().find("MapOptions.samples") != std::string::npos);
  CHECK_THROWS_AS(bmm::sample(bmm::Bingham::uniform(), SIZE_MAX, 0), std::invalid_argument);

  bmm::RotationExperimentOptions rotations;
  rotations.views = bmm::kMaxSyntheticViews + 1;
  CHECK(rotations.validate().find("views") != std::string::npos);
  bmm::ViewExperimentOptions views;
  views.views = std::size_t{1} << 30;
  views.sequences = std::size_t{1} << 20;  // 2^50 views in all
  CHECK(views.validate().find("views x sequences") != std::string::npos);
  views.views = std::size_t{1} << 62;  // the product would wrap
  views.sequences = 4;
  CHECK(!views.IsValid());

  bmm::SweepGrid grid;
  CHECK(bmm::parametrization_count(grid) == 72 + 20);
  CHECK(bmm::parametrization_count(bmm::table3_grid()) == 168 + 44);
}

TEST_CASE("arena_threads: the requested count, at most the allowed parallelism") {
  const int cores = static_cast<int>(
      oneapi::tbb::global_control::active_value(oneapi::tbb::global_control::max_allowed_parallelism));
  CHECK(bmm::arena_threads(1) == 1);
  CHECK(bmm::arena_threads(0) == cores);
  CHECK(bmm::arena_threads(64 * cores) == cores);
  {
    const oneapi::tbb::global_control more(oneapi::tbb::global_control::max_allowed_parallelism, 3 * cores);
    CHECK(bmm::arena_threads(64 * cores) == 3 * cores);  // a host that allows more gets more
  }
  bmm::SmcOptions o;
  o.particles = 1000;
  o.threads = 64 * cores;
  bmm::SmcFilter f(o);
  f.step(bmm::GaussianMeasurementModel{}.measurement_mixture(bmm::Quaternion(0.5, 0.5, 0.5, 0.5)));
  CHECK(f.last_summary().threads_requested == 64 * cores);
  CHECK(f.last_summary().threads_used == cores);
}
