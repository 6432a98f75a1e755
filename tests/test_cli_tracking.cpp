// A moving object through the command line: `bmm fuse` with the motion columns u_w,u_x,u_y,u_z,
// --process-kappa and --truth-file, and `bmm synth --motion`.
//
// Independent references:
//   - the sequences fused here are generated in the test (x_t = u_t o x_{t-1}, u_t 10 degrees about a
//     new random axis each view, z_t = w_t o x_t with 4-degree noise): the tracked MAP must stay near
//     x_t, while the static filters (the same file without the motion columns) fall behind by about a
//     step's angle;
//   - error_deg is recomputed from the printed quaternion and the view's own truth;
//   - synth's path is checked against its definition x_t = n_t o u_t o x_{t-1}: without process noise
//     exactly, with it by the second moment of the implied n_t against the Bingham's (Monte Carlo
//     mean within 5 standard errors).
#include "bmm/io/sequence.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/bingham.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "test_support.hpp"

#include "cli_process.hpp"
#include "fuse_output.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using bmm::Quaternion;

namespace {

using namespace bmm::test;

const std::string kFuseError = "bmm fuse: error: ";
const std::string kSynthError = "bmm synth: error: ";
constexpr std::size_t kViews = 24;
constexpr double kStepDeg = 10;

struct Moving {
  bmm::io::RotationSequence sequence;  // with motions
  bmm::io::RotationSequence truth;     // view, x_t
};

Quaternion about(const Eigen::Vector3d& axis, double deg) {
  const double h = deg * std::numbers::pi / 360;
  const Eigen::Vector3d a = axis.normalized() * std::sin(h);
  return {std::cos(h), a.x(), a.y(), a.z()};
}

Moving tumbling_sequence(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal;
  const bmm::QuaternionArray<double> noise = bmm::sample(bmm::gaussian_noise(-1200), kViews, seed);
  Moving m;
  Quaternion x = random_rotation(rng);
  for (std::size_t t = 0; t < kViews; ++t) {
    Quaternion u;
    if (t > 0) {
      u = about(Eigen::Vector3d(normal(rng), normal(rng), normal(rng)), kStepDeg);
      x = (u * x).normalized();
    }
    m.sequence.views.push_back(t);
    m.sequence.orientations.push_back((noise[t] * x).normalized());
    m.sequence.motions.push_back(u);
    m.truth.views.push_back(t);
    m.truth.orientations.push_back(x);
  }
  return m;
}

double mean_error_after(const std::vector<Estimate>& e, std::size_t first) {
  double sum = 0;
  for (std::size_t i = first; i < e.size(); ++i) sum += e[i].error_deg;
  return sum / static_cast<double>(e.size() - first);
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST_CASE("fuse follows a tumbling object with the motion columns, and loses it without them") {
  TempDir dir;
  const Moving m = tumbling_sequence(31);
  const std::string moving = dir.file("moving.csv"), truth = dir.file("truth.csv");
  bmm::io::RotationSequence still = m.sequence;
  still.motions.clear();
  const std::string static_path = dir.file("static.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(moving), m.sequence);
  bmm::io::write_rotation_sequence_csv(fs::path(static_path), still);
  bmm::io::write_rotation_sequence_csv(fs::path(truth), m.truth);
  for (const std::vector<std::string>& filter :
       {std::vector<std::string>{"--filter", "smc", "--particles", "20000"}, std::vector<std::string>{"--filter", "mr"}}) {
    std::vector<std::string> tracked = {"fuse", moving, "--model", "gaussian", "--process-kappa", "-2000",
                                        "--truth-file", truth, "--seed", "2"};
    std::vector<std::string> fixed = {"fuse", static_path, "--model", "gaussian", "--truth-file", truth, "--seed", "2"};
    tracked.insert(tracked.end(), filter.begin(), filter.end());
    fixed.insert(fixed.end(), filter.begin(), filter.end());
    INFO(command_line(tracked));
    const std::vector<Estimate> with_motion = parse_csv(bmm_ok(dir, tracked), true);
    const std::vector<Estimate> without = parse_csv(bmm_ok(dir, fixed), true);
    REQUIRE(with_motion.size() == kViews);
    REQUIRE(without.size() == kViews);
    for (std::size_t t = 0; t < kViews; ++t) {
      CHECK(std::abs(with_motion[t].error_deg - angle_deg(with_motion[t].q, m.truth.orientations[t])) < 1e-6);
      CHECK(std::abs(without[t].error_deg - angle_deg(without[t].q, m.truth.orientations[t])) < 1e-6);
    }
    // 4-degree measurements fused over many views: well below one view's noise once tracked; the
    // static posterior lags behind a 10-degree-per-view motion by several degrees.
    const double tracked_error = mean_error_after(with_motion, 5), static_error = mean_error_after(without, 5);
    CAPTURE(tracked_error);
    CAPTURE(static_error);
    CHECK(tracked_error < 3.0);
    for (std::size_t t = 5; t < kViews; ++t) CHECK(with_motion[t].error_deg < 8.0);
    CHECK(static_error > 2 * tracked_error);
    CHECK(static_error > 5.0);
  }
}

TEST_CASE("fuse --json: predict_seconds only when the run predicts") {
  TempDir dir;
  const Moving m = tumbling_sequence(32);
  const std::string moving = dir.file("moving.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(moving), m.sequence);
  bmm::io::RotationSequence still = m.sequence;
  still.motions.clear();
  const std::string static_path = dir.file("static.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(static_path), still);
  const auto summaries = [&](const std::vector<std::string>& args) {
    std::vector<nlohmann::json> out;
    for (const std::string& line : json_lines(bmm_ok(dir, args), kViews)) out.push_back(nlohmann::json::parse(line)["summary"]);
    return out;
  };
  for (const auto& s : summaries({"fuse", moving, "--model", "gaussian", "--filter", "mr", "--json"})) {
    REQUIRE(s.contains("predict_seconds"));
    CHECK(s["predict_seconds"].get<double>() >= 0);
  }
  for (const auto& s : summaries({"fuse", static_path, "--model", "gaussian", "--filter", "mr", "--process-kappa", "-500", "--json"}))
    CHECK(s.contains("predict_seconds"));
  for (const auto& s : summaries({"fuse", static_path, "--model", "gaussian", "--filter", "mr", "--json"}))
    CHECK(!s.contains("predict_seconds"));
}

TEST_CASE("fuse with motion: bad flags, truth files and filters that cannot predict exit 2 naming the problem") {
  TempDir dir;
  const Moving m = tumbling_sequence(33);
  const std::string moving = dir.file("moving.csv"), truth = dir.file("truth.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(moving), m.sequence);
  bmm::io::write_rotation_sequence_csv(fs::path(truth), m.truth);
  const std::string short_truth = dir.write("short.csv", "view,w,x,y,z\n0,1,0,0,0\n1,1,0,0,0\n");
  const std::string g = "gaussian";
  check_fails(dir, {"fuse", moving, "--model", g, "--process-kappa", "0"}, kFuseError, {"--process-kappa", "< 0"});
  check_fails(dir, {"fuse", moving, "--model", g, "--process-kappa", "5"}, kFuseError, {"--process-kappa", "< 0"});
  check_fails(dir, {"fuse", moving, "--model", g, "--process-kappa", "-1e13"}, kFuseError,
              {"--process-kappa", "supported range"});
  check_fails(dir, {"fuse", moving, "--model", g, "--process-kappa", "x"}, kFuseError, {"--process-kappa", "'x'"});
  check_fails(dir, {"fuse", moving, "--filter", "raw", "--process-kappa", "-100"}, kFuseError,
              {"--process-kappa", "smc and mr only"});
  check_fails(dir, {"fuse", moving, "--filter", "histogram", "--model", g, "--process-kappa", "-100"}, kFuseError,
              {"--process-kappa", "no prediction step"});
  check_fails(dir, {"fuse", moving, "--filter", "average"}, kFuseError, {"motion columns", "--filter average"});
  check_fails(dir, {"fuse", moving, "--filter", "histogram", "--model", g}, kFuseError,
              {"motion columns", "--filter histogram", "use smc or mr"});
  check_fails(dir, {"fuse", moving, "--model", g, "--truth-file", short_truth}, kFuseError,
              {"--truth-file", "short.csv", "no row for view 2"});
  check_fails(dir, {"fuse", moving, "--model", g, "--truth-file", truth, "--truth", "1,0,0,0"}, kFuseError,
              {"--truth", "--truth-file", "exclude"});
  check_fails(dir, {"fuse", moving, "--model", g, "--truth-file", dir.file("none.csv")}, kFuseError,
              {"none.csv", "cannot open"});
  const std::string bad_u = dir.write("bad_u.csv", "view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0,1,0,0,0\n1,1,0,0,0,1,1,0,0\n");
  check_fails(dir, {"fuse", bad_u, "--model", g}, kFuseError, {"bad_u.csv:3", "motion quaternion", "norm"});
  // raw takes each measurement as it is, moving or not.
  const std::vector<Estimate> raw =
      parse_csv(bmm_ok(dir, {"fuse", moving, "--filter", "raw", "--truth-file", truth}), true);
  REQUIRE(raw.size() == kViews);
  for (std::size_t t = 0; t < kViews; ++t)
    CHECK(angle_deg(raw[t].q, m.sequence.orientations[t]) < 1e-6);
}

TEST_CASE("synth --motion writes u columns and a per-view truth that follow x_t = n_t o u_t o x_(t-1)") {
  TempDir dir;
  for (const std::string motion : {"spin", "tumble"}) {
    const std::string out = dir.file(motion);
    bmm_ok(dir, {"synth", "valve", "--out-dir", out, "--motion", motion, "--step-deg", "5,15", "--seed", "4"});
    const bmm::io::RotationSequence seq = bmm::io::read_rotation_sequence_csv(out + "/sequence.csv");
    const bmm::io::RotationSequence truth = bmm::io::read_rotation_sequence_csv(out + "/truth.csv");
    REQUIRE(seq.motions.size() == 20);
    REQUIRE(truth.size() == 20);
    CHECK(truth.motions.empty());
    CHECK(angle_deg(seq.motions[0], Quaternion{}) == 0);
    Eigen::Vector3d first_axis = Eigen::Vector3d::Zero();
    for (std::size_t t = 1; t < 20; ++t) {
      const Quaternion& u = seq.motions[t];
      const double step = angle_deg(u, Quaternion{});
      CHECK(step >= 5 - 1e-9);
      CHECK(step <= 15 + 1e-9);
      // No process noise: x_t = u_t o x_(t-1) exactly (up to the printed digits).
      CHECK(angle_deg(truth.orientations[t], u * truth.orientations[t - 1]) < 1e-9);
      const Eigen::Vector3d axis = Eigen::Vector3d(u.x, u.y, u.z).normalized() * (u.w < 0 ? -1 : 1);
      if (t == 1) first_axis = axis;
      if (motion == "spin") CHECK((axis - first_axis).norm() < 1e-9);
      if (motion == "tumble" && t > 1) CHECK((axis - first_axis).norm() > 1e-6);
    }
    // The measurements are the static generator's noise about x_t: a few degrees off it.
    for (std::size_t t = 0; t < 20; ++t) CHECK(angle_deg(seq.orientations[t], truth.orientations[t]) < 20);
    const nlohmann::json truth_json = nlohmann::json::parse(read_file(out + "/truth.json"));
    CHECK(truth_json["generator"]["motion"]["kind"] == motion);
    CHECK(truth_json["measurements"][3]["orientation"][0].get<double>() == truth.orientations[3].w);
  }
}

TEST_CASE("synth bunny --motion: each camera sees x_i from its direction, and fuse tracks the moving bunny") {
  TempDir dir;
  const std::string out = dir.file("moving"), still = dir.file("still");
  bmm_ok(dir, {"synth", "bunny", "--out-dir", out, "--motion", "tumble", "--sequences", "4", "--seed", "6"});
  bmm_ok(dir, {"synth", "bunny", "--out-dir", still, "--sequences", "4", "--seed", "6"});
  const nlohmann::json truth = nlohmann::json::parse(read_file(out + "/truth.json"));
  CHECK(truth["generator"]["motion"]["kind"] == "tumble");
  const auto json_q = [](const nlohmann::json& j) {
    return Quaternion{j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()};
  };
  double tracked_sum = 0, static_sum = 0;
  std::size_t counted = 0;
  for (std::size_t s = 0; s < 4; ++s) {
    const std::string name = "seq_0" + std::to_string(s);
    const bmm::io::ViewSequence seq = bmm::io::read_view_sequence_csv(out + "/" + name + ".csv");
    const bmm::io::ViewSequence fixed = bmm::io::read_view_sequence_csv(still + "/" + name + ".csv");
    const bmm::io::RotationSequence x = bmm::io::read_rotation_sequence_csv(out + "/" + name + "_truth.csv");
    const nlohmann::json& entry = truth["sequences"][s];
    CHECK(entry["truth_file"] == name + "_truth.csv");
    REQUIRE(seq.motions.size() == 20);
    REQUIRE(x.size() == 20);
    CHECK(seq.probabilities == fixed.probabilities);  // the static sequence's classifier outputs
    for (std::size_t i = 0; i < 20; ++i) {
      const nlohmann::json& v = entry["views"][i];
      const Eigen::Vector3d d(v["direction"][0].get<double>(), v["direction"][1].get<double>(), v["direction"][2].get<double>());
      // The camera looks at the object from d: -R_cam e_z = R_{x_i} d.
      const Eigen::Vector3d c = -seq.cameras[i].rotate(Eigen::Vector3d::UnitZ());
      CHECK((c - x.orientations[i].rotate(d)).norm() < 1e-12);
      CHECK(angle_deg(json_q(v["orientation"]), x.orientations[i]) < 1e-9);
      if (i > 0) CHECK(angle_deg(x.orientations[i], seq.motions[i] * x.orientations[i - 1]) < 1e-9);
    }
    const std::string directions = out + "/directions.csv", seq_path = out + "/" + name + ".csv";
    const std::string truth_path = out + "/" + name + "_truth.csv";
    const std::vector<Estimate> tracked = parse_csv(
        bmm_ok(dir, {"fuse", seq_path, "--model", "views", "--directions", directions, "--filter", "mr", "--truth-file",
                     truth_path}),
        true);
    bmm::io::ViewSequence unmoved = seq;  // the same views without the motion columns
    unmoved.motions.clear();
    const std::string unmoved_path = dir.file(name + "_static.csv");
    bmm::io::write_view_sequence_csv(fs::path(unmoved_path), unmoved);
    const std::vector<Estimate> lagging = parse_csv(
        bmm_ok(dir, {"fuse", unmoved_path, "--model", "views", "--directions", directions, "--filter", "mr", "--truth-file",
                     truth_path}),
        true);
    for (std::size_t i = 10; i < 20; ++i) {
      tracked_sum += tracked[i].error_deg;
      static_sum += lagging[i].error_deg;
      ++counted;
    }
  }
  // The moving object's views fused with the motion: near the truth; the same views fused as if the
  // object stood still (the file without the u columns) fall far behind.
  const double tracked_mean = tracked_sum / static_cast<double>(counted), static_mean = static_sum / static_cast<double>(counted);
  MESSAGE("moving bunny, views 10-19 of 4 sequences, M+R: tracked " << tracked_mean << " deg, static " << static_mean << " deg");
  CHECK(tracked_mean < 15.0);
  CHECK(static_mean > 2 * tracked_mean);
}

TEST_CASE("synth --process-kappa: the implied process noise has the Bingham's second moment") {
  // n_t = x_t o x_(t-1)* o u_t* for 2000 views; E[1 - (n . 1)^2] = 3 m_1 for n ~ B(KP (1,1,1), I),
  // m_1 = d log F / d k_1 (the normalizer's, independent of the sampler). Critical value: 5 standard
  // errors of the Monte Carlo mean (false alarm below 1e-6).
  TempDir dir;
  const double kp = -2000;
  const std::string out = dir.file("noisy");
  bmm_ok(dir, {"synth", "control", "--out-dir", out, "--motion", "tumble", "--process-kappa", "-2000", "--views", "2000",
               "--seed", "9"});
  const bmm::io::RotationSequence seq = bmm::io::read_rotation_sequence_csv(out + "/sequence.csv");
  const bmm::io::RotationSequence truth = bmm::io::read_rotation_sequence_csv(out + "/truth.csv");
  REQUIRE(truth.size() == 2000);
  double sum = 0, sum_sq = 0;
  for (std::size_t t = 1; t < truth.size(); ++t) {
    const Quaternion n = truth.orientations[t] * truth.orientations[t - 1].conjugate() * seq.motions[t].conjugate();
    const double v = 1 - n.w * n.w / n.squared_norm();
    sum += v;
    sum_sq += v * v;
  }
  const double count = static_cast<double>(truth.size() - 1), mean = sum / count;
  const double standard_error = std::sqrt((sum_sq / count - mean * mean) / count);
  const double expected = 1 - bmm::gaussian_noise(kp).moments()[3];
  CAPTURE(mean);
  CAPTURE(expected);
  CHECK(std::abs(mean - expected) <= 5 * standard_error);
}

TEST_CASE("synth --motion: bad flags exit 2 and write nothing") {
  TempDir dir;
  const std::string out = dir.file("out");
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--motion", "wobble"}, kSynthError, {"--motion", "'wobble'"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--step-deg", "5,10"}, kSynthError, {"--step-deg", "--motion"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--process-kappa", "-100"}, kSynthError,
              {"--process-kappa", "--motion"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--motion", "spin", "--step-deg", "10,5"}, kSynthError,
              {"--step-deg 10,5", "0 <= min <= max <= 180"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--motion", "spin", "--step-deg", "10"}, kSynthError,
              {"--step-deg", "expected 2"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--motion", "spin", "--process-kappa", "1"}, kSynthError,
              {"--process-kappa 1", "must be 0 (none) or in"});
  check_fails(dir, {"synth", "valve", "--out-dir", out, "--motion", "spin", "--process-kappa", "0"}, kSynthError,
              {"--process-kappa: 0 would be no process noise"});
  check_fails(dir, {"synth", "bunny", "--out-dir", out, "--motion", "roll"}, kSynthError, {"--motion", "'roll'"});
  check_fails(dir, {"synth", "mug", "--out-dir", out, "--step-deg", "5,10"}, kSynthError, {"--step-deg", "--motion"});
  CHECK(!fs::exists(out));
}
