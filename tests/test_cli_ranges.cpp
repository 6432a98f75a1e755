// The documented range of each CLI value holds end to end: a run at each bound of each
// range completes (exit 0, finite output), and a value just beyond the bound is refused up front
// (exit 2, one line naming the flag, nothing on stdout). Runs are small (few views, particles, grid
// rotations). Ranges: docs/cli.md, the --help texts.
#include <doctest/doctest.h>
#include "cli_process.hpp"

#include <string>
#include <vector>

namespace {

using bmm::test::bmm_ok;
using bmm::test::check_fails;
using bmm::test::command_line;
using bmm::test::run_bmm;
using bmm::test::TempDir;

// No "nan" or "inf" anywhere in the output (CSV, JSON lines, JSON), and something was written.
void check_finite(const std::string& out, const std::vector<std::string>& args) {
  INFO(command_line(args));
  CHECK_FALSE(out.empty());
  for (const char* bad : {"nan", "NaN", "inf", "Inf", "null,\"summary\""}) CHECK(out.find(bad) == std::string::npos);
}

std::string run_ok(const TempDir& dir, const std::vector<std::string>& args) {
  const std::string out = bmm_ok(dir, args);
  check_finite(out, args);
  return out;
}

// A data set written by bmm synth (few views), shared by the fuse cases of one test.
struct Data {
  TempDir dir;
  std::string valve, filter, bunny_dirs, bunny_seq;
  Data() {
    bmm_ok(dir, {"synth", "valve", "--views", "6", "--out-dir", dir.file("valve")});
    bmm_ok(dir, {"synth", "filter", "--out-dir", dir.file("filter")});
    bmm_ok(dir, {"synth", "bunny", "--views", "4", "--sequences", "1", "--out-dir", dir.file("bunny")});
    valve = dir.file("valve/sequence.csv");
    filter = dir.file("filter/sequence.csv");
    bunny_dirs = dir.file("bunny/directions.csv");
    bunny_seq = dir.file("bunny/seq_00.csv");
  }
};

}  // namespace

TEST_CASE("fuse --kappa and --view-kappa: -1e12 <= k < 0 holds for every filter and model") {
  const Data d;
  // -1e12 on every view: the products of such views have concentrations beyond -1e12, which the
  // normalizer must take (it has no range limit).
  for (const char* kappa : {"-1e12", "-1e-12"}) {
    CAPTURE(kappa);
    for (const std::vector<std::string>& filter :
         {std::vector<std::string>{"--filter", "mr", "--nmax", "2"}, {"--filter", "smc", "--particles", "50"},
          {"--filter", "histogram", "--grid", "200"}}) {
      std::vector<std::string> a = {"fuse", d.valve, "--model", "gaussian", "--kappa", kappa};
      a.insert(a.end(), filter.begin(), filter.end());
      run_ok(d.dir, a);
      a = {"fuse", d.filter, "--model", "symmetric", "--kappa", kappa, "--json"};
      a.insert(a.end(), filter.begin(), filter.end());
      run_ok(d.dir, a);
      a = {"fuse", d.bunny_seq, "--model", "views", "--directions", d.bunny_dirs, "--view-kappa", kappa};
      a.insert(a.end(), filter.begin(), filter.end());
      run_ok(d.dir, a);
    }
  }
  for (const char* kappa : {"-1.0000001e12", "0", "1e-300", "-inf", "nan"}) {
    CAPTURE(kappa);
    check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--kappa", kappa}, "bmm fuse: error: ", {"--kappa"});
    check_fails(d.dir, {"fuse", d.bunny_seq, "--model", "views", "--directions", d.bunny_dirs, "--view-kappa", kappa},
                "bmm fuse: error: ", {"--view-kappa"});
  }
}

TEST_CASE("fuse --symmetry-axis: any finite non-zero axis, however large or small, zero and NaN refused") {
  const Data d;
  const std::string reference =
      run_ok(d.dir, {"fuse", d.filter, "--model", "symmetric", "--filter", "mr", "--symmetry-axis", "0,0,1"});
  for (const char* axis : {"0,0,1e300", "0,0,1.7976931348623157e308", "0,0,1e-300", "0,0,4.9e-324"}) {
    CAPTURE(axis);
    // An axis along z, whatever its length, is the default axis: the same output bit for bit.
    CHECK(run_ok(d.dir, {"fuse", d.filter, "--model", "symmetric", "--filter", "mr", "--symmetry-axis", axis}) ==
          reference);
  }
  // Large components off an axis: normalized without overflow (no error blaming --kappa/--alpha).
  run_ok(d.dir, {"fuse", d.filter, "--model", "symmetric", "--filter", "mr", "--symmetry-axis", "1e300,1e300,0"});
  run_ok(d.dir, {"fuse", d.filter, "--model", "symmetric", "--filter", "mr", "--symmetry-axis", "-1e308,1e308,1e308"});
  for (const char* axis : {"0,0,0", "nan,0,1", "0,inf,1", "1,2"})
    check_fails(d.dir, {"fuse", d.filter, "--model", "symmetric", "--symmetry-axis", axis}, "bmm fuse: error: ",
                {"--symmetry-axis"});
}

TEST_CASE("fuse counts at their bounds: --folds 1..1000, --particles >= 2, --nmax/--grid >= 1, --threads 0..1024, "
          "--seed 0..2^64-1") {
  const Data d;
  for (const char* folds : {"1", "1000"})
    run_ok(d.dir, {"fuse", d.valve, "--model", "symmetric", "--filter", "mr", "--folds", folds});
  for (const char* folds : {"0", "1001"})
    check_fails(d.dir, {"fuse", d.valve, "--model", "symmetric", "--folds", folds}, "bmm fuse: error: ", {"--folds"});
  // SMC needs two particles (SmcOptions); docs/cli.md says so.
  run_ok(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "smc", "--particles", "2"});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "smc", "--particles", "1"},
              "bmm fuse: error: ", {"--particles", ">= 2"});
  run_ok(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "mr", "--nmax", "1"});
  run_ok(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "histogram", "--grid", "1"});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "smc", "--particles", "0"},
              "bmm fuse: error: ", {"--particles"});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "mr", "--nmax", "0"}, "bmm fuse: error: ",
              {"--nmax"});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "histogram", "--grid", "0"},
              "bmm fuse: error: ", {"--grid"});
  for (const char* threads : {"0", "1", "1024"}) {
    // More threads than cores may make oneTBB warn on stderr: here only
    // that the run completes with finite output.
    const std::vector<std::string> a = {"fuse", d.valve, "--model", "gaussian", "--particles", "20",
                                        "--threads", threads};
    const bmm::test::Run r = run_bmm(d.dir, a);
    CHECK(r.status == 0);
    check_finite(r.out, a);
  }
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--threads", "1025"}, "bmm fuse: error: ", {"--threads"});
  for (const char* seed : {"0", "18446744073709551615"})
    run_ok(d.dir, {"fuse", d.valve, "--model", "gaussian", "--particles", "20", "--seed", seed});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--seed", "18446744073709551616"}, "bmm fuse: error: ",
              {"--seed"});
  check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--seed", "-1"}, "bmm fuse: error: ", {"--seed"});
}

TEST_CASE("fuse --alpha at its bounds: weights 0 and 1, sums off by at most 2%") {
  const Data d;
  for (const char* alpha : {"1,0", "0,1"})
    run_ok(d.dir, {"fuse", d.valve, "--model", "gaussian", "--filter", "mr", "--alpha", alpha});
  // Sums at the 2% bounds, divided by the sum with a note; 0.99,0.03 sums to 1.02 as typed (a few ulps
  // above it in binary) and must be accepted.
  for (const char* alpha : {"0.99,0.03", "0.97,0.01", "1.01,0.01", "0.48,0.5"}) {
    const std::vector<std::string> a = {"fuse", d.valve, "--model", "gaussian", "--filter", "mr", "--alpha", alpha};
    const bmm::test::Run r = run_bmm(d.dir, a);
    INFO(command_line(a), "\nstderr: ", r.err);
    CHECK(r.status == 0);
    CHECK(r.err.rfind("bmm fuse: note: --alpha sums to ", 0) == 0);
    check_finite(r.out, a);
  }
  run_ok(d.dir, {"fuse", d.valve, "--model", "symmetric", "--filter", "mr", "--folds", "1", "--alpha", "1,0"});
  for (const char* alpha : {"-0.01,1.01", "0.9,0.2", "0.9,0.07", "1,nan"})
    check_fails(d.dir, {"fuse", d.valve, "--model", "gaussian", "--alpha", alpha}, "bmm fuse: error: ", {"--alpha"});
}

TEST_CASE("synth: --views 1..10^6 (cheap end), --sequences 1..1000, --outlier-fraction 0 <= f < 1, "
          "--outlier-scale 1..20, --seed 0..2^64-1") {
  TempDir dir;
  run_ok(dir, {"synth", "valve", "--views", "1", "--out-dir", dir.file("v1")});
  run_ok(dir, {"synth", "filter", "--views", "11", "--out-dir", dir.file("f11")});
  run_ok(dir, {"synth", "bunny", "--views", "1", "--sequences", "1000", "--out-dir", dir.file("b1000")});
  CHECK(std::filesystem::exists(dir.path / "b1000" / "seq_999.csv"));
  check_fails(dir, {"synth", "valve", "--views", "0", "--out-dir", dir.file("x")}, "bmm synth: error: ", {"--views"});
  check_fails(dir, {"synth", "valve", "--views", "1000001", "--out-dir", dir.file("x")}, "bmm synth: error: ",
              {"--views"});
  check_fails(dir, {"synth", "filter", "--views", "10", "--out-dir", dir.file("x")}, "bmm synth: error: ", {"--views"});
  check_fails(dir, {"synth", "bunny", "--sequences", "0", "--out-dir", dir.file("x")}, "bmm synth: error: ",
              {"--sequences"});
  check_fails(dir, {"synth", "bunny", "--sequences", "1001", "--out-dir", dir.file("x")}, "bmm synth: error: ",
              {"--sequences"});
  int n = 0;
  for (const char* e : {"0", "0.999999"}) {
    const std::string out = dir.file(std::string("e").append(std::to_string(n++)));
    run_ok(dir, {"synth", "valve", "--noise", "heavy", "--outlier-fraction", e, "--out-dir", out});
    check_finite(bmm::test::slurp(out + "/sequence.csv"), {"synth", e});
  }
  for (const char* s : {"1", "20"}) {
    const std::string out = dir.file(std::string("s").append(std::to_string(n++)));
    run_ok(dir, {"synth", "valve", "--noise", "heavy", "--outlier-scale", s, "--out-dir", out});
    check_finite(bmm::test::slurp(out + "/sequence.csv"), {"synth", s});
  }
  for (const char* e : {"1", "-1e-9", "nan"})
    check_fails(dir, {"synth", "valve", "--noise", "heavy", "--outlier-fraction", e, "--out-dir", dir.file("x")},
                "bmm synth: error: ", {"--outlier-fraction"});
  for (const char* s : {"0.999", "20.001", "inf"})
    check_fails(dir, {"synth", "valve", "--noise", "heavy", "--outlier-scale", s, "--out-dir", dir.file("x")},
                "bmm synth: error: ", {"--outlier-scale"});
  run_ok(dir, {"synth", "mug", "--views", "2", "--sequences", "1", "--seed", "18446744073709551615", "--out-dir",
               dir.file("seedmax")});
  check_fails(dir, {"synth", "valve", "--seed", "18446744073709551616", "--out-dir", dir.file("x")},
              "bmm synth: error: ", {"--seed"});
  CHECK_FALSE(std::filesystem::exists(dir.path / "x"));
}

TEST_CASE("fit --min-kappa in -1e12 <= k < 0, egi --point any finite non-zero vector, -n from 1") {
  TempDir dir;
  for (const char* k : {"-1e12", "-1e-12"})
    run_ok(dir, {"fit", "--moments", "0,0,0,1", "--min-kappa", k});
  for (const char* k : {"-1.0000001e12", "0", "nan"})
    check_fails(dir, {"fit", "--moments", "0,0,0,1", "--min-kappa", k}, "bmm fit: error: ", {"--min-kappa"});
  const std::string b = dir.write("b.json", R"({"kappa": [-3, -2, -1], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  for (const char* p : {"1e300,1e300,1e300", "1.7976931348623157e308,0,0", "1e-300,0,0", "0,4.9e-324,0"}) {
    CAPTURE(p);
    const bmm::test::Run r = run_bmm(dir, {"egi", b, "-o", dir.file("e.png"), "-n", "1", "--point", p});
    CHECK(r.status == 0);
    CHECK(r.err.empty());
    CHECK(std::filesystem::file_size(dir.path / "e.png") > 0);
  }
  for (const char* p : {"0,0,0", "nan,1,1", "1,inf,1"})
    check_fails(dir, {"egi", b, "-o", dir.file("x.png"), "--point", p}, "bmm egi: error: ", {"--point"});
  check_fails(dir, {"egi", b, "-o", dir.file("x.png"), "-n", "0"}, "bmm egi: error: ", {"-n"});
  CHECK_FALSE(std::filesystem::exists(dir.path / "x.png"));
}

TEST_CASE("normconst --kappa in -1e12..0, sample at -1e12 and its --burn-in 0..10^6, --thinning 1..10^4, "
          "products at -1e12") {
  TempDir dir;
  for (const char* k : {"-1e12,-1e12,-1e12", "0,0,0", "-1e12,0,-1e-300"})
    run_ok(dir, {"normconst", "--kappa", k, "--hessian"});
  for (const char* k : {"-1.0000001e12,0,0", "1e-300,0,0", "0,nan,0"})
    check_fails(dir, {"normconst", "--kappa", k}, "bmm normconst: error: ", {"--kappa"});
  const std::string b = dir.write(
      "b.json", R"({"kappa": [-1e12, -1e12, -1e12], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  run_ok(dir, {"sample", b, "-n", "1"});
  run_ok(dir, {"sample", b, "-n", "2", "--method", "mh", "--burn-in", "0", "--thinning", "1"});
  run_ok(dir, {"sample", b, "-n", "1", "--method", "mh", "--burn-in", "1000000"});
  run_ok(dir, {"sample", b, "-n", "2", "--method", "mh", "--burn-in", "0", "--thinning", "10000"});
  check_fails(dir, {"sample", b, "-n", "1", "--method", "mh", "--burn-in", "1000001"}, "bmm sample: error: ",
              {"--burn-in"});
  for (const char* t : {"0", "10001"})
    check_fails(dir, {"sample", b, "-n", "1", "--method", "mh", "--thinning", t}, "bmm sample: error: ", {"--thinning"});
  // The product of two -1e12 Binghams has -2e12 concentrations: saturated at -1e12, not an error.
  run_ok(dir, {"product", b, b});
  run_ok(dir, {"kl", b, b});
  run_ok(dir, {"entropy", b});
}

TEST_CASE("egi and plot: an image too small for its frame names --width/--height") {
  TempDir dir;
  const std::string b = dir.write(
      "b.json", R"({"kappa": [-3, -2, -1], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})");
  check_fails(dir, {"egi", b, "-o", dir.file("x.png"), "-n", "1", "--width", "1", "--height", "1"},
              "bmm egi: error: ", {"--width/--height", "at least"});
  CHECK_FALSE(std::filesystem::exists(dir.path / "x.png"));
  const bmm::test::Run r = run_bmm(dir, {"egi", b, "-o", dir.file("e.png"), "-n", "1", "--bins", "1,1"});
  CHECK(r.status == 0);
  // Checked up front: before the input is read (a missing file is not what is reported) or sampled.
  check_fails(dir, {"egi", dir.file("missing.json"), "-o", dir.file("x.png"), "-n", "1000000000", "--width", "100"},
              "bmm egi: error: ", {"--width/--height", "too small"});
  check_fails(dir, {"plot-errors", dir.file("missing.csv"), "-o", dir.file("p.png"), "--height", "20"},
              "bmm plot-errors: error: ", {"--width/--height", "too small"});
  CHECK_FALSE(std::filesystem::exists(dir.path / "p.png"));
}

TEST_CASE("sweep: a config at the ends of its ranges runs, --threads 0..1024") {
  TempDir dir;
  bmm_ok(dir, {"synth", "valve", "--views", "4", "--out-dir", dir.file("valve")});
  // Every BMM filter and baseline at kappa -1e12 and -1e-12, p_S with one fold about a huge axis.
  dir.write("grid.json", R"({"particles": [2], "n_max": [1], "gaussian_alpha": [[1, 0], [0, 1]],
    "symmetric_alpha": [[0.9, 0.1]], "symmetry_folds": 1, "symmetry_axis": [1e300, 1e300, 0],
    "kappa": [-1e12, -1e-12], "late_views": 1, "map_samples": 16, "histogram_rotations": 1})");
  for (const char* threads : {"0", "1", "1024"}) {
    const std::vector<std::string> a = {"sweep", dir.file("valve"), "--config", dir.file("grid.json"),
                                        "--csv", dir.file("t.csv"), "--threads", threads};
    const bmm::test::Run r = run_bmm(dir, a);
    INFO(command_line(a), "\nstderr: ", r.err);
    CHECK(r.status == 0);
    check_finite(bmm::test::slurp(dir.path / "t.csv"), a);
  }
  check_fails(dir, {"sweep", dir.file("valve"), "--threads", "1025"}, "bmm sweep: error: ", {"--threads"});
  dir.write("bad.json", R"({"kappa": [-1.0000001e12]})");
  check_fails(dir, {"sweep", dir.file("valve"), "--config", dir.file("bad.json")}, "bmm sweep: error: ", {"kappa"});
  dir.write("bad2.json", R"({"symmetry_axis": [0, 0, 0]})");
  check_fails(dir, {"sweep", dir.file("valve"), "--config", dir.file("bad2.json")}, "bmm sweep: error: ",
              {"symmetry_axis"});
}
