// `bmm synth`, run as a separate process: the files appear, the io readers parse them back, they
// agree with truth.json and the stdout summary, the same seed gives the same bytes, `bmm fuse`
// consumes them, --noise selects the documented law, every bad invocation exits 2 with one error line
// and writes nothing, and a failure while installing the files leaves the old ones as they were.
#include "cli_process.hpp"

#include "bmm/io/sequence.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/experiments/synthetic.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <map>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

using bmm::Quaternion;
using bmm::test::Run;
using bmm::test::slurp;
using bmm::test::TempDir;
namespace fs = std::filesystem;

namespace {

Quaternion quaternion_of(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()};
}

std::string truth_flag(const Quaternion& q) {
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, "%.17g,%.17g,%.17g,%.17g", q.w, q.x, q.y, q.z);
  return buffer;
}

// The error_deg column of `bmm fuse ... --truth` output (CSV view,w,x,y,z,error_deg).
std::vector<double> fuse_errors(const std::string& out) {
  std::istringstream in(out);
  std::string line;
  std::getline(in, line);
  REQUIRE(line == "view,w,x,y,z,error_deg");
  std::vector<double> errors;
  while (std::getline(in, line)) errors.push_back(std::stod(line.substr(line.rfind(',') + 1)));
  return errors;
}

double mean_of_last(const std::vector<double>& v, std::size_t n) {
  double sum = 0;
  for (std::size_t i = v.size() - n; i < v.size(); ++i) sum += v[i];
  return sum / static_cast<double>(n);
}

std::size_t entries(const fs::path& dir) {
  std::size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(dir)) ++n;
  return n;
}

// Every file of a directory (names, hidden ones included) with its bytes.
std::map<std::string, std::string> snapshot(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) files[e.path().filename().string()] = slurp(e.path().string());
  return files;
}

// Sets an environment variable for the processes spawned in its lifetime.
struct ScopedEnv {
  const char* name;
  ScopedEnv(const char* n, const char* value) : name(n) { setenv(name, value, 1); }
  ~ScopedEnv() { unsetenv(name); }
};

}  // namespace

TEST_CASE("bmm synth valve/filter: sequence.csv and truth.json, read back by the io readers") {
  TempDir dir;
  for (const std::string object : {"valve", "control", "filter"}) {
    CAPTURE(object);
    const std::string out = dir.file(object);
    const Run r = bmm::test::run_bmm(dir, {"synth", object, "--seed", "3", "--out-dir", out});
    REQUIRE_MESSAGE(r.status == 0, r.err);
    CHECK(r.err.empty());
    const auto summary = nlohmann::json::parse(r.out);
    CHECK(summary["object"] == object);
    CHECK(summary["files"] == nlohmann::json::array({"sequence.csv", "truth.json"}));
    CHECK(entries(out) == 2);  // no temporaries left

    const bmm::io::RotationSequence seq = bmm::io::read_rotation_sequence_csv(out + "/sequence.csv");
    REQUIRE(seq.size() == 20);
    const auto truth = nlohmann::json::parse(slurp(out + "/truth.json"));
    const Quaternion q = quaternion_of(truth["orientation"]);
    CHECK(q == quaternion_of(summary["truth"]));
    CHECK(truth["generator"]["error_quantile_deg"] == (object == "filter" ? 6.9 : 4.4));
    // The default noise is the gaussian law: every view of scale 1.
    CHECK(summary["noise"] == "gaussian");
    CHECK(truth["generator"]["noise"] == "gaussian");
    CHECK(truth["generator"]["sigma_deg"].get<double>() == bmm::tangent_noise_sigma(object == "filter" ? 6.9 : 4.4, 0.68));
    for (const auto& m : truth["measurements"]) CHECK(m["noise_scale"] == 1.0);
    int flips = 0, late = 0;
    for (std::size_t t = 0; t < 20; ++t) {
      CHECK(seq.views[t] == t);
      const auto& m = truth["measurements"][t];
      CHECK(m["view"] == t);
      CHECK(bmm::angular_distance_deg(seq.orientations[t], q) == doctest::Approx(m["error_deg"].get<double>()).epsilon(1e-12));
      if (m["flip_deg"].get<double>() != 0) ++flips, late += t >= 10;
    }
    CHECK(flips == (object == "filter" ? 7 : 0));
    CHECK(late == (object == "filter" ? 6 : 0));
  }
  // Fewer views: valve down to one, the filter down to 11 (its flips need the last ten and one more).
  const Run one = bmm::test::run_bmm(dir, {"synth", "valve", "--views", "1", "--out-dir", dir.file("one")});
  REQUIRE_MESSAGE(one.status == 0, one.err);
  CHECK(bmm::io::read_rotation_sequence_csv(dir.file("one/sequence.csv")).size() == 1);
  const Run eleven = bmm::test::run_bmm(dir, {"synth", "filter", "--views", "11", "--out-dir", dir.file("eleven")});
  REQUIRE_MESSAGE(eleven.status == 0, eleven.err);
  CHECK(bmm::io::read_rotation_sequence_csv(dir.file("eleven/sequence.csv")).size() == 11);
}

TEST_CASE("bmm synth bunny/mug: directions.csv, seq_XX.csv, truth.json") {
  TempDir dir;
  const std::string out = dir.file("mug");
  const Run r = bmm::test::run_bmm(dir, {"synth", "mug", "--seed", "2", "--sequences", "3", "--views", "4", "--out-dir", out});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const auto summary = nlohmann::json::parse(r.out);
  CHECK(summary["files"] == nlohmann::json::array({"directions.csv", "seq_00.csv", "seq_01.csv", "seq_02.csv", "truth.json"}));
  CHECK(entries(out) == 5);
  const auto directions = bmm::io::read_directions_csv(out + "/directions.csv");
  REQUIRE(directions.size() == 28);
  const auto truth = nlohmann::json::parse(slurp(out + "/truth.json"));
  REQUIRE(truth["sequences"].size() == 3);
  CHECK(truth["generator"]["symmetry_confusion"] == 0.4);
  for (std::size_t s = 0; s < 3; ++s) {
    const auto& entry = truth["sequences"][s];
    const std::string name = entry["file"];
    CHECK(name == "seq_0" + std::to_string(s) + ".csv");
    const bmm::io::ViewSequence seq = bmm::io::read_view_sequence_csv(out + "/" + name);
    REQUIRE(seq.size() == 4);
    CHECK(seq.direction_count == 28);
    const Quaternion q = quaternion_of(entry["orientation"]);
    CHECK(q == quaternion_of(summary["truth"][s]));
    for (std::size_t i = 0; i < 4; ++i) {
      const auto& v = entry["views"][i];
      const Eigen::Vector3d d(v["direction"][0].get<double>(), v["direction"][1].get<double>(), v["direction"][2].get<double>());
      // The camera looks at the object from d: -R_cam e_z = R_q d.
      CHECK((bmm::direction_to_camera(seq.cameras[i]) - q.rotate(d)).norm() < 1e-12);
      const std::size_t nearest = v["nearest"];
      for (std::size_t k = 0; k < 28; ++k) CHECK(d.dot(directions[nearest]) >= d.dot(directions[k]));
    }
  }
  // Many sequences: the names get as many digits as the last index needs (at least two).
  const Run wide = bmm::test::run_bmm(dir, {"synth", "bunny", "--sequences", "101", "--views", "1", "--out-dir", dir.file("wide")});
  REQUIRE_MESSAGE(wide.status == 0, wide.err);
  CHECK(fs::exists(dir.file("wide/seq_000.csv")));
  CHECK(fs::exists(dir.file("wide/seq_100.csv")));
}

TEST_CASE("bmm synth --noise: gaussian and heavy laws, the outlier flags, the 68% contract") {
  TempDir dir;
  const auto synth = [&](const std::string& name, std::vector<std::string> extra) {
    std::vector<std::string> args = {"synth", "valve", "--seed", "5", "--out-dir", dir.file(name)};
    args.insert(args.end(), extra.begin(), extra.end());
    const Run r = bmm::test::run_bmm(dir, args);
    REQUIRE_MESSAGE(r.status == 0, r.err);
    return nlohmann::json::parse(slurp(dir.file(name + "/truth.json")));
  };
  const auto gaussian = synth("gaussian", {}), explicit_gaussian = synth("explicit", {"--noise", "gaussian"});
  const auto heavy = synth("heavy", {"--noise", "heavy"});
  // The default is --noise gaussian, byte for byte.
  CHECK(slurp(dir.file("gaussian/sequence.csv")) == slurp(dir.file("explicit/sequence.csv")));
  CHECK(gaussian == explicit_gaussian);
  // heavy: 0.15 of the views with sigma x 5, recorded per view; sigma from the scale-mixture calibration.
  CHECK(heavy["generator"]["noise"] == "heavy");
  CHECK(heavy["generator"]["outlier_fraction"] == 0.15);
  CHECK(heavy["generator"]["outlier_scale"] == 5.0);
  CHECK(heavy["generator"]["sigma_deg"].get<double>() == bmm::heavy_noise_sigma(4.4, 0.68, 0.15, 5));
  for (const auto& m : heavy["measurements"]) CHECK((m["noise_scale"] == 1.0 || m["noise_scale"] == 5.0));
  // gaussian: sigma = 4.4 / chi3^-1(0.68), every view of scale 1, no outlier fields.
  CHECK(gaussian["generator"]["noise"] == "gaussian");
  CHECK(gaussian["generator"]["sigma_deg"].get<double>() == doctest::Approx(4.4 / bmm::maxwell_quantile(0.68)).epsilon(1e-15));
  CHECK_FALSE(gaussian["generator"].contains("outlier_fraction"));
  // One seed: the same truth and noise axes; each heavy error is the gaussian one times c_t sigma_h / sigma_g.
  CHECK(heavy["orientation"] == gaussian["orientation"]);
  const double ratio = heavy["generator"]["sigma_deg"].get<double>() / gaussian["generator"]["sigma_deg"].get<double>();
  for (std::size_t t = 0; t < 20; ++t) {
    const auto &h = heavy["measurements"][t], &g = gaussian["measurements"][t];
    CHECK(g["noise_scale"] == 1.0);
    CHECK(h["error_deg"].get<double>() ==
          doctest::Approx(g["error_deg"].get<double>() * h["noise_scale"].get<double>() * ratio).epsilon(1e-9));
  }
  // Custom outlier parameters are used and recorded.
  const auto custom = synth("custom", {"--noise", "heavy", "--outlier-fraction", "0.5", "--outlier-scale", "3"});
  CHECK(custom["generator"]["outlier_fraction"] == 0.5);
  CHECK(custom["generator"]["outlier_scale"] == 3.0);
  CHECK(custom["generator"]["sigma_deg"].get<double>() == bmm::heavy_noise_sigma(4.4, 0.68, 0.5, 3));
  for (const auto& m : custom["measurements"]) CHECK((m["noise_scale"] == 1.0 || m["noise_scale"] == 3.0));

  // The contract through the tool: 5,000 heavy views, fraction below 4.4 deg within 4 binomial sd
  // (sd sqrt(.68 .32 / 5000) = 0.0066) of 0.68, outlier views within 4 sd (0.0050) of 0.15.
  const auto many = synth("many", {"--noise", "heavy", "--views", "5000"});
  double below = 0, outliers = 0;
  for (const auto& m : many["measurements"]) {
    below += m["error_deg"].get<double>() <= 4.4;
    outliers += m["noise_scale"] == 5.0;
  }
  below /= 5000, outliers /= 5000;
  MESSAGE("heavy valve, 5000 views: " << below << " below 4.4 deg, " << outliers << " outlier views");
  CHECK(std::abs(below - 0.68) <= 4 * std::sqrt(0.68 * 0.32 / 5000));
  CHECK(std::abs(outliers - 0.15) <= 4 * std::sqrt(0.15 * 0.85 / 5000));
}

TEST_CASE("bmm synth: the same seed gives the same bytes, another seed other data") {
  TempDir dir;
  for (const std::string object : {"filter", "bunny"}) {
    const auto files = object == "filter" ? std::vector<std::string>{"sequence.csv", "truth.json"}
                                          : std::vector<std::string>{"directions.csv", "seq_00.csv", "seq_19.csv", "truth.json"};
    const std::string a = dir.file(object + "-a"), b = dir.file(object + "-b"), c = dir.file(object + "-c");
    REQUIRE(bmm::test::run_bmm(dir, {"synth", object, "--seed", "7", "--out-dir", a}).status == 0);
    REQUIRE(bmm::test::run_bmm(dir, {"synth", object, "--seed", "7", "--out-dir", b}).status == 0);
    REQUIRE(bmm::test::run_bmm(dir, {"synth", object, "--seed", "8", "--out-dir", c}).status == 0);
    for (const auto& f : files) {
      CAPTURE(f);
      CHECK(slurp(a + "/" + f) == slurp(b + "/" + f));
      if (f != "directions.csv") CHECK(slurp(a + "/" + f) != slurp(c + "/" + f));
    }
    // Running again into the same directory replaces the files with the same bytes.
    REQUIRE(bmm::test::run_bmm(dir, {"synth", object, "--seed", "7", "--out-dir", a}).status == 0);
    for (const auto& f : files) CHECK(slurp(a + "/" + f) == slurp(b + "/" + f));
  }
}

TEST_CASE("bmm synth output is consumed by bmm fuse") {
  TempDir dir;
  // valve with p_G (kappa -120, M+R to one component): 20 measurements with sigma = 2.35 degrees.
  REQUIRE(bmm::test::run_bmm(dir, {"synth", "valve", "--seed", "1", "--out-dir", dir.file("valve")}).status == 0);
  const auto valve = nlohmann::json::parse(slurp(dir.file("valve/truth.json")));
  const Run fv = bmm::test::run_bmm(dir, {"fuse", dir.file("valve/sequence.csv"), "--model", "gaussian", "--kappa", "-120",
                                          "--filter", "mr", "--nmax", "1", "--truth",
                                          truth_flag(quaternion_of(valve["orientation"]))});
  REQUIRE_MESSAGE(fv.status == 0, fv.err);
  const auto ev = fuse_errors(fv.out);
  REQUIRE(ev.size() == 20);
  // The mean of 10-20 measurements: its error is about sigma sqrt(3 / t) ~ 1 degree; 3 is far off.
  MESSAGE("valve: MAP error after view 1 " << ev[0] << ", mean over the last ten " << mean_of_last(ev, 10));
  CHECK(mean_of_last(ev, 10) < 3);

  // bunny, one sequence of 20 views, view model with SMC (fewer particles for the test's time).
  REQUIRE(bmm::test::run_bmm(dir, {"synth", "bunny", "--seed", "1", "--sequences", "1", "--out-dir", dir.file("bunny")}).status == 0);
  const auto bunny = nlohmann::json::parse(slurp(dir.file("bunny/truth.json")));
  const Run fb = bmm::test::run_bmm(dir, {"fuse", dir.file("bunny/seq_00.csv"), "--model", "views", "--directions",
                                          dir.file("bunny/directions.csv"), "--particles", "20000", "--truth",
                                          truth_flag(quaternion_of(bunny["sequences"][0]["orientation"]))});
  REQUIRE_MESSAGE(fb.status == 0, fb.err);
  const auto eb = fuse_errors(fb.out);
  REQUIRE(eb.size() == 20);
  MESSAGE("bunny: MAP error after view 1 " << eb[0] << ", mean over the last ten " << mean_of_last(eb, 10));
  // One view leaves a free rotation about the viewing axis (errors up to 180); twenty pin it down.
  CHECK(mean_of_last(eb, 10) < 20);
}

TEST_CASE("bmm synth: bad invocations exit 2 with one line and write nothing") {
  TempDir dir;
  const std::string out = dir.file("out");
  const auto check_fails = [&](const std::vector<std::string>& args, const std::string& words) {
    CAPTURE(words);
    const Run r = bmm::test::run_bmm(dir, args);
    CHECK(r.status == 2);
    CHECK(r.out.empty());
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_MESSAGE(r.err.find(words) != std::string::npos, r.err);
    CHECK_FALSE(fs::exists(out));
  };
  check_fails({"synth", "teapot", "--out-dir", out}, "'teapot' is not one of valve, control, filter, bunny, mug");
  check_fails({"synth", "valve"}, "--out-dir DIR is required");
  check_fails({"synth", "--out-dir", out}, "OBJECT");
  check_fails({"synth", "valve", "--out-dir", out, "--seed", "x"}, "--seed: 'x' is not a non-negative integer");
  check_fails({"synth", "valve", "--out-dir", out, "--views", "0"}, "--views: must be >= 1");
  check_fails({"synth", "valve", "--out-dir", out, "--views", "2000000"}, "--views: 2000000 is too large");
  check_fails({"synth", "valve", "--out-dir", out, "--sequences", "3"}, "--sequences applies to bunny and mug only");
  check_fails({"synth", "filter", "--out-dir", out, "--views", "10"}, "--views 10: the filter needs at least 11 views");
  check_fails({"synth", "mug", "--out-dir", out, "--sequences", "0"}, "--sequences: must be >= 1");
  check_fails({"synth", "mug", "--out-dir", out, "--bogus"}, "--bogus");
  check_fails({"synth", "valve", "--out-dir", out, "--noise", "cauchy"}, "--noise: 'cauchy' is not one of gaussian, heavy");
  check_fails({"synth", "valve", "--out-dir", out, "--noise", "gaussian", "--outlier-scale", "3"},
              "--outlier-scale applies to --noise heavy only");
  check_fails({"synth", "valve", "--out-dir", out, "--outlier-fraction", "0.2"}, "--outlier-fraction applies to --noise heavy only");
  check_fails({"synth", "valve", "--out-dir", out, "--noise", "heavy", "--outlier-fraction", "1"},
              "--outlier-fraction: 1 must be in [0, 1)");
  check_fails({"synth", "valve", "--out-dir", out, "--noise", "heavy", "--outlier-fraction", "x"}, "--outlier-fraction");
  check_fails({"synth", "filter", "--out-dir", out, "--noise", "heavy", "--outlier-scale", "0.5"},
              "--outlier-scale: 0.5 must be in [1, 20]");
  check_fails({"synth", "mug", "--out-dir", out, "--noise", "heavy"}, "--noise applies to valve, control and filter only");
  // A nested directory that cannot be made: its parent is a file. Nothing is created.
  const std::string file = dir.write("plain", "x");
  const Run nested = bmm::test::run_bmm(dir, {"synth", "valve", "--out-dir", file + "/sub"});
  CHECK(nested.status == 2);
  CHECK(slurp(file) == "x");
  const Run onto_file = bmm::test::run_bmm(dir, {"synth", "valve", "--out-dir", file});
  CHECK(onto_file.status == 2);
  CHECK(onto_file.err.find("exists and is not a directory") != std::string::npos);

  // A failure after generation: one target is a directory. No file appears, no temporary is left,
  // and a directory this run created is removed again.
  fs::create_directories(dir.path / "busy" / "truth.json");
  const Run busy = bmm::test::run_bmm(dir, {"synth", "filter", "--out-dir", dir.file("busy")});
  CHECK(busy.status == 2);
  CHECK(busy.err.find("truth.json: is a directory") != std::string::npos);
  CHECK(entries(dir.path / "busy") == 1);
  fs::create_directories(dir.path / "blocked" / "x" / "seq_02.csv");
  const Run blocked = bmm::test::run_bmm(dir, {"synth", "bunny", "--out-dir", dir.file("blocked/x")});
  CHECK(blocked.status == 2);
  CHECK(entries(dir.path / "blocked" / "x") == 1);
}

TEST_CASE("bmm synth: all files or none when an install rename fails midway") {
  TempDir dir;
  // Old data (seed 1) in place; a run with seed 2 fails on its second install (truth.json) after the
  // first (sequence.csv) was installed: the roll-back restores the old bytes, nothing else is left.
  const std::string filter = dir.file("filter");
  REQUIRE(bmm::test::run_bmm(dir, {"synth", "filter", "--seed", "1", "--out-dir", filter}).status == 0);
  const auto before = snapshot(filter);
  REQUIRE(before.size() == 2);
  {
    ScopedEnv fail("BMM_SYNTH_TEST_FAIL_INSTALL", "2");
    const Run r = bmm::test::run_bmm(dir, {"synth", "filter", "--seed", "2", "--out-dir", filter});
    CHECK(r.status == 2);
    CHECK(r.out.empty());
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_MESSAGE(r.err.find("truth.json: cannot write") != std::string::npos, r.err);
  }
  CHECK(snapshot(filter) == before);
  // Without the fault the same run replaces both files.
  REQUIRE(bmm::test::run_bmm(dir, {"synth", "filter", "--seed", "2", "--out-dir", filter}).status == 0);
  CHECK(snapshot(filter) != before);
  CHECK(entries(filter) == 2);

  // More files than before: the new seq_02.csv (absent before) and the old ones are rolled back, a
  // file that is not ours stays; failing at the last install (truth.json, the fifth).
  const std::string bunny = dir.file("bunny");
  REQUIRE(bmm::test::run_bmm(dir, {"synth", "bunny", "--sequences", "2", "--views", "3", "--out-dir", bunny}).status == 0);
  dir.write("bunny/notes.txt", "mine");
  const auto bunny_before = snapshot(bunny);
  REQUIRE(bunny_before.size() == 5);
  {
    ScopedEnv fail("BMM_SYNTH_TEST_FAIL_INSTALL", "5");
    const Run r = bmm::test::run_bmm(dir, {"synth", "bunny", "--seed", "9", "--sequences", "3", "--views", "3", "--out-dir", bunny});
    CHECK(r.status == 2);
    CHECK_MESSAGE(r.err.find("truth.json: cannot write") != std::string::npos, r.err);
  }
  CHECK(snapshot(bunny) == bunny_before);

  // A fresh directory and the first install failing: the directory is removed again.
  {
    ScopedEnv fail("BMM_SYNTH_TEST_FAIL_INSTALL", "1");
    const Run r = bmm::test::run_bmm(dir, {"synth", "valve", "--out-dir", dir.file("fresh/sub")});
    CHECK(r.status == 2);
  }
  CHECK_FALSE(fs::exists(dir.file("fresh")));
}
