// `bmm fuse`, run as a separate process (posix_spawn) on sequences generated here from a seed.
//
// Independent references:
//   - p_G with alpha ~ 1 and no outliers: the posterior after views 0..t is dominated by
//     prod_s B(q; z_s) ~ exp(kappa sum_s (1 - (z_s . q)^2)), whose mode is the principal eigenvector
//     of the measurement scatter sum_s z_s z_s^T (the chordal mean): the MAP must lie near it.
//   - view classification: a single view constrains q to the circle R_q d = c (the MAP must map the
//     training direction d to the camera direction c); two non-parallel views pin q down.
//   - error_deg is recomputed from the printed quaternion as 2 acos(|q . truth|).
// Bad input must give exit 2, one stderr line, and no output beyond complete lines (for the errors
// found before fusing: nothing at all).
#include "bmm/io/sequence.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "skip.hpp"
#include "test_support.hpp"

#include "cli_process.hpp"
#include "fuse_output.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using namespace bmm::test;  // run_bmm, check_fails, parse_csv, ... (cli_process.hpp, fuse_output.hpp)

// Every error of fuse before fusing starts so.
const std::string kFuseError = "bmm fuse: error: ";

double mean_error_last(const std::vector<Estimate>& estimates, std::size_t last) {
  REQUIRE(estimates.size() >= last);
  double sum = 0;
  for (std::size_t i = estimates.size() - last; i < estimates.size(); ++i) sum += estimates[i].error_deg;
  return sum / static_cast<double>(last);
}

// --- generated sequences -------------------------------------------------------------------------------

using bmm::test::random_rotation;

constexpr std::size_t kViews = 20;
constexpr double kNoiseKappa = -1200;  // 68% of the noise within ~4 degrees

// z_t = w_t o q o s_t, w_t ~ gaussian_noise(-1200), s_t the identity except at `flips` (view -> s).
bmm::io::RotationSequence rotation_sequence(const bmm::Quaternion& truth, std::uint64_t seed,
                                            const std::vector<std::pair<std::size_t, bmm::Quaternion>>& flips = {}) {
  const bmm::QuaternionArray<double> noise = bmm::sample(bmm::gaussian_noise(kNoiseKappa), kViews, seed);
  bmm::io::RotationSequence seq;
  for (std::size_t t = 0; t < kViews; ++t) {
    bmm::Quaternion z = noise[t] * truth;
    for (const auto& [view, s] : flips)
      if (view == t) z = z * s;
    seq.views.push_back(t);
    seq.orientations.push_back(z.normalized());
  }
  return seq;
}

// The chordal mean of z_0..z_t: principal eigenvector of sum z z^T.
bmm::Quaternion chordal_mean(const bmm::io::RotationSequence& seq, std::size_t t) {
  Eigen::Matrix4d S = Eigen::Matrix4d::Zero();
  for (std::size_t s = 0; s <= t; ++s) S += seq.orientations[s].wxyz() * seq.orientations[s].wxyz().transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(S);
  return bmm::Quaternion::from_wxyz(eig.eigenvectors().col(3));
}

const bmm::Quaternion& truth_orientation() {
  static const bmm::Quaternion q = [] {
    std::mt19937_64 rng(20240611);
    return random_rotation(rng);
  }();
  return q;
}

}  // namespace

TEST_CASE("fuse p_G: header, one line per view, MAP near the chordal mean, error as small as the chordal mean's") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const bmm::io::RotationSequence seq = rotation_sequence(truth, 11);
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string t = quaternion_arg(truth);

  struct Case {
    std::vector<std::string> flags;
    double mean_tolerance_deg;  // largest distance of the MAP to the chordal mean, views 5..19; < 0: not checked
  };
  // - M+R with N_max = 4 keeps the exact posterior's dominant term prod_s B(q; z_s) unreduced (the
  //   terms with uniform factors carry weights ~1e-4 and only those are merged), so its MAP is the
  //   chordal mean up to the MAP search's refinement: 0.001 degrees.
  // - M+R with N_max = 1 (the brief's and Table II's best setting) merges the first measurement with its
  //   uniform component into one broad Bingham (kappa ~ -25 instead of -60), so it down-weights view 0
  //   and is not the chordal mean; only the error is checked.
  // - SMC: Monte Carlo error. The first step weights 20,000 uniform particles by a kappa = -60
  //   likelihood: ESS / M = F(kappa)^2 / (2 pi^2 F(2 kappa)) ~ 3.4e-3, i.e. ~70 effective particles,
  //   so the first fitted posterior's mode is off by ~ (posterior spread ~4 deg) / sqrt(70) ~ 0.5 deg,
  //   which later views only dilute; 1 degree is twice that.
  const std::vector<Case> cases = {
      {{"--filter", "mr", "--nmax", "1"}, -1},
      {{"--filter", "mr", "--nmax", "4"}, 0.001},
      {{"--filter", "smc", "--particles", "20000"}, 1.0},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"fuse", path, "--model", "gaussian", "--truth", t};
    args.insert(args.end(), c.flags.begin(), c.flags.end());
    INFO(command_line(args));
    const std::vector<Estimate> estimates = parse_csv(bmm_ok(dir, args), true);
    check_estimates(estimates, seq.views, truth);
    const double mean = mean_error_last(estimates, 10);
    double worst = 0;
    for (std::size_t i = 5; i < estimates.size(); ++i)
      worst = std::max(worst, angle_deg(estimates[i].q, chordal_mean(seq, i)));
    MESSAGE(command_line(args), ": mean error over the last ten views ", mean, " deg; MAP to chordal mean <= ", worst,
            " deg");
    // The chordal mean is the exact posterior's mode up to the outlier terms; its own error is this
    // noise realization's floor (~1 degree, over 2 in ~1% of seeds), so the bound is relative to it:
    // every filter within 1 degree of it on average (M+R with N_max = 1 discounts view 0, see above).
    double chordal_error = 0;
    for (std::size_t i = kViews - 10; i < kViews; ++i) chordal_error += angle_deg(chordal_mean(seq, i), truth) / 10;
    CHECK(mean < chordal_error + 1.0);
    if (c.mean_tolerance_deg > 0) CHECK(worst < c.mean_tolerance_deg);
    // Better than the single measurements (noise ~4 degrees): the fusion works.
    double measurement_error = 0;
    for (std::size_t i = kViews - 10; i < kViews; ++i) measurement_error += angle_deg(seq.orientations[i], truth) / 10;
    CHECK(mean < measurement_error);
  }

  // Without --truth: no error column, same quaternions.
  const std::vector<Estimate> with_truth =
      parse_csv(bmm_ok(dir, {"fuse", path, "--model", "gaussian", "--filter", "mr", "--nmax", "1", "--truth", t}), true);
  const std::vector<Estimate> without =
      parse_csv(bmm_ok(dir, {"fuse", path, "--model", "gaussian", "--filter", "mr", "--nmax", "1"}), false);
  REQUIRE(without.size() == with_truth.size());
  for (std::size_t i = 0; i < without.size(); ++i) CHECK(without[i].q == with_truth[i].q);

  // Standard input works as the sequence.
  const Run from_stdin = run_bmm(dir, {"fuse", "-", "--model", "gaussian", "--filter", "mr", "--nmax", "1"}, "", path);
  CHECK(from_stdin.status == 0);
  CHECK(parse_csv(from_stdin.out, false).size() == kViews);
}

TEST_CASE("fuse --json: one object per view with the MAP and the step summary") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const bmm::io::RotationSequence seq = rotation_sequence(truth, 12);
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string t = quaternion_arg(truth);

  for (const std::string filter : {"smc", "mr"}) {
    std::vector<std::string> args = {"fuse", path, "--model", "gaussian", "--filter", filter, "--truth", t,
                                     "--threads", "2"};
    if (filter == "smc") args.insert(args.end(), {"--particles", "20000"});
    else args.insert(args.end(), {"--nmax", "3"});
    INFO(command_line(args));
    const std::vector<Estimate> csv = parse_csv(bmm_ok(dir, args), true);
    args.push_back("--json");
    const std::vector<std::string> lines = json_lines(bmm_ok(dir, args), kViews);
    std::size_t previous_components = 1;  // the uniform first prior
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const json j = json::parse(lines[i]);
      INFO(lines[i]);
      CHECK(j["view"].get<std::uint64_t>() == seq.views[i]);
      const bmm::Quaternion q{j["w"].get<double>(), j["x"].get<double>(), j["y"].get<double>(), j["z"].get<double>()};
      CHECK(q == csv[i].q);  // the same estimate as the CSV run, bit for bit
      CHECK(j["error_deg"].get<double>() == csv[i].error_deg);
      CHECK(std::isfinite(j["log_density"].get<double>()));
      const json& s = j["summary"];
      CHECK(s["step"].get<std::size_t>() == i + 1);
      CHECK(s["seconds"].get<double>() >= 0);
      CHECK(s["map_seconds"].get<double>() >= 0);
      CHECK(s["threads_requested"].get<int>() == 2);
      CHECK(s["threads_used"].get<int>() == std::min(2, bmm::test::allowed_threads()));  // 1 on one core
      const std::size_t components = s["components"].get<std::size_t>();
      CHECK(components >= 1);
      if (filter == "smc") {
        for (const char* stage : {"weighting_seconds", "resampling_seconds", "fit_seconds", "sampling_seconds"})
          CHECK_MESSAGE(s[stage].get<double>() >= 0, stage);
        CHECK(s["product_seconds"].is_null());
        CHECK(s["reduction_seconds"].is_null());
        CHECK(s["components_before_reduction"].is_null());
        // (sum w)^2 / sum w^2 of 20,000 weights lies in [1, 20000].
        const double ess = s["effective_sample_size"].get<double>();
        CHECK(ess >= 1);
        CHECK(ess <= 20000 * (1 + 1e-12));
      } else {
        CHECK(s["product_seconds"].get<double>() >= 0);
        CHECK(s["reduction_seconds"].get<double>() >= 0);
        CHECK(s["effective_sample_size"].is_null());
        CHECK(s["weighting_seconds"].is_null());
        // N x 2 components before the reduction (p_G has 2), at most N_max = 3 after.
        CHECK(s["components_before_reduction"].get<std::size_t>() == previous_components * 2);
        CHECK(components <= 3);
        previous_components = components;
      }
    }
  }
}

TEST_CASE("fuse p_S: a 4-fold symmetric object seen +-90/180 degrees off in 7 of 20 views") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::vector<bmm::Quaternion> group = bmm::rotation_group(Eigen::Vector3d::UnitZ(), 4);  // 0, +90, -90, 180
  const std::vector<std::pair<std::size_t, bmm::Quaternion>> flips = {
      {3, group[1]}, {7, group[3]}, {11, group[2]}, {12, group[1]}, {14, group[3]}, {16, group[2]}, {18, group[1]}};
  const bmm::io::RotationSequence seq = rotation_sequence(truth, 13, flips);
  // The flipped measurements are far off, the others within the noise.
  for (const auto& [view, s] : flips) CHECK(angle_deg(seq.orientations[view], truth) > 60);
  const std::string path = dir.file("flipped.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string t = quaternion_arg(truth);

  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--filter", "smc", "--particles", "20000"},
        std::vector<std::string>{"--filter", "mr", "--nmax", "5"}}) {
    std::vector<std::string> args = {"fuse", path, "--model", "symmetric", "--truth", t};
    args.insert(args.end(), flags.begin(), flags.end());
    INFO(command_line(args));
    const std::vector<Estimate> estimates = parse_csv(bmm_ok(dir, args), true);
    check_estimates(estimates, seq.views, truth);
    const double mean = mean_error_last(estimates, 10);
    MESSAGE(command_line(args), ": mean error over the last ten views ", mean, " deg");
    CHECK(mean < 2.0);
    // After the first five views (one flipped) the estimate never follows a flipped measurement. (Before,
    // SMC may: view 0 alone has four modes, and with ~70 effective particles of 20,000 the fitted
    // components of the small modes can be narrower, i.e. higher, than the true one's.)
    std::ostringstream errors;
    for (const Estimate& e : estimates) errors << ' ' << e.error_deg;
    MESSAGE("errors:", errors.str());
    for (std::size_t i = 5; i < estimates.size(); ++i) {
      INFO("view ", estimates[i].view);
      CHECK(estimates[i].error_deg < 5);
    }  // never follows a flipped measurement
  }

  // Table III's first vector sums to 1.01: divided by the sum, with one note line on stderr.
  const Run r = run_bmm(dir, {"fuse", path, "--model", "symmetric", "--filter", "mr", "--nmax", "5", "--alpha",
                              ".25,.22,.22,.22,.1", "--truth", t});
  CHECK(r.status == 0);
  CHECK(r.err.rfind("bmm fuse: note: ", 0) == 0);
  CHECK(r.err.find("1.01") != std::string::npos);
  CHECK(r.err.find('\n') == r.err.size() - 1);
  CHECK(parse_csv(r.out, true).size() == kViews);
  // Within 1e-6 of 1: no note; the same as giving the normalized vector.
  const std::string normalized = bmm_ok(dir, {"fuse", path, "--model", "symmetric", "--filter", "mr", "--nmax", "5",
                                              "--alpha", format17(.25 / 1.01) + "," + format17(.22 / 1.01) + "," +
                                                             format17(.22 / 1.01) + "," + format17(.22 / 1.01) + "," +
                                                             format17(.1 / 1.01),
                                              "--truth", t});
  const std::vector<Estimate> a = parse_csv(r.out, true), b = parse_csv(normalized, true);
  for (std::size_t i = 0; i < a.size(); ++i) CHECK(angle_deg(a[i].q, b[i].q) < 1e-6);
}

TEST_CASE("fuse views: one view leaves a circle, two non-parallel views fix the orientation") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  // Six axis directions (object frame, object to camera).
  const std::vector<Eigen::Vector3d> directions = {Eigen::Vector3d::UnitX(),  -Eigen::Vector3d::UnitX(),
                                                   Eigen::Vector3d::UnitY(),  -Eigen::Vector3d::UnitY(),
                                                   Eigen::Vector3d::UnitZ(),  -Eigen::Vector3d::UnitZ()};
  const std::vector<std::size_t> seen = {0, 4, 2, 1, 5, 3, 0, 4};  // +x, then +z (perpendicular), ...
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> roll(0, 2 * std::numbers::pi);
  bmm::io::ViewSequence seq;
  seq.direction_count = directions.size();
  std::vector<Eigen::Vector3d> camera_directions;
  for (std::size_t t = 0; t < seen.size(); ++t) {
    // The camera sees the object from d: c = R_q d, and the optical axis R_cam e_z = -c (any roll).
    const Eigen::Vector3d c = truth.rotate(directions[seen[t]]);
    const double r = roll(rng);
    const bmm::Quaternion camera =
        bmm::shortest_arc(Eigen::Vector3d::UnitZ(), -c) * bmm::Quaternion(std::cos(r / 2), 0, 0, std::sin(r / 2));
    REQUIRE((bmm::direction_to_camera(camera) - c).norm() < 1e-12);
    seq.views.push_back(10 + 2 * t);  // gaps are allowed
    seq.cameras.push_back(camera);
    camera_directions.push_back(c);
    // A peaked classifier: 0.9 on the true direction, 0.02 on each other one.
    for (std::size_t d = 0; d < directions.size(); ++d) seq.probabilities.push_back(d == seen[t] ? 0.9 : 0.02);
  }
  const std::string path = dir.file("views.csv");
  const std::string dirs = dir.file("dirs.csv");
  bmm::io::write_view_sequence_csv(fs::path(path), seq);
  bmm::io::write_directions_csv(fs::path(dirs), directions);
  const std::string t = quaternion_arg(truth);

  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--filter", "mr"}, std::vector<std::string>{"--filter", "smc", "--particles", "20000"}}) {
    std::vector<std::string> args = {"fuse", path, "--model", "views", "--directions", dirs, "--truth", t};
    args.insert(args.end(), flags.begin(), flags.end());
    INFO(command_line(args));
    const std::vector<Estimate> estimates = parse_csv(bmm_ok(dir, args), true);
    check_estimates(estimates, seq.views, truth);
    // After one view the orientation is known up to the rotation about the viewing axis: the MAP maps
    // d to c, at any angle about it.
    const Eigen::Vector3d mapped = estimates[0].q.rotate(directions[seen[0]]);
    const double off_circle_deg = std::acos(std::min(1.0, mapped.dot(camera_directions[0]))) * 180 / std::numbers::pi;
    MESSAGE(command_line(args), ": view 1 error ", estimates[0].error_deg, " deg (", off_circle_deg,
            " deg off the circle), view 2 error ", estimates[1].error_deg, ", last ", estimates.back().error_deg);
    CHECK(std::isfinite(estimates[0].error_deg));
    CHECK(off_circle_deg < 5);
    // The second view (+z, perpendicular to +x) removes that freedom.
    CHECK(estimates[1].error_deg < estimates[0].error_deg);
    CHECK(estimates[1].error_deg < 10);
    CHECK(estimates.back().error_deg < 5);
  }
}

TEST_CASE("fuse: the same output on 1 and on 2 threads") {
  if (bmm::test::allowed_threads() < 2) BMM_SKIP("this process may use only 1 thread: 2 threads would run as 1");
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), rotation_sequence(truth, 14));
  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--filter", "smc", "--particles", "20000", "--seed", "5"},
        std::vector<std::string>{"--filter", "mr", "--nmax", "5", "--seed", "5"}}) {
    std::vector<std::string> args = {"fuse", path, "--model", "symmetric", "--truth", quaternion_arg(truth)};
    args.insert(args.end(), flags.begin(), flags.end());
    std::vector<std::string> one = args, two = args;
    one.insert(one.end(), {"--threads", "1"});
    two.insert(two.end(), {"--threads", "2"});
    INFO(command_line(args));
    const std::string out1 = bmm_ok(dir, one);
    CHECK(parse_csv(out1, true).size() == kViews);
    CHECK(out1 == bmm_ok(dir, two));
  }
  // A different seed draws different particles and MAP samples.
  const std::string s0 = bmm_ok(dir, {"fuse", path, "--model", "gaussian", "--particles", "20000", "--seed", "0"});
  const std::string s1 = bmm_ok(dir, {"fuse", path, "--model", "gaussian", "--particles", "20000", "--seed", "1"});
  CHECK(s0 != s1);
}

TEST_CASE("fuse: bad input exits 2 with one line naming the problem") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::string seq = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(seq), rotation_sequence(truth, 15));
  const std::string dirs = dir.write("dirs.csv", "x,y,z\n1,0,0\n0,1,0\n0,0,1\n");
  const std::string views3 = dir.write("views3.csv", "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1,p_2\n0,1,0,0,0,1,0,0\n");
  const std::string views2 = dir.write("views2.csv", "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n0,1,0,0,0,0.5,0.5\n");
  const std::string malformed = dir.write("malformed.csv", "view,w,x,y,z\n0,1,0,0,0\n1,1,0,abc,0\n2,1,0,0,0\n");
  const std::string g = "gaussian";

  check_fails(dir, {"fuse", seq, "--model", g, "--bogus"}, kFuseError, {"--bogus"});
  check_fails(dir, {"fuse", seq}, kFuseError, {"--model is required"});
  check_fails(dir, {"fuse", "--model", g}, kFuseError, {"SEQUENCE.csv", "required"});
  check_fails(dir, {"fuse", seq, "--model", "kalman"}, kFuseError, {"--model", "'kalman'"});
  check_fails(dir, {"fuse", seq, "--model", g, "--filter", "pf"}, kFuseError, {"--filter", "'pf'"});
  check_fails(dir, {"fuse", seq, "--model", g, "--alpha", "0.9,0.05,0.05"}, kFuseError,
              {"--alpha", "expected 2", "got 3"});
  check_fails(dir, {"fuse", seq, "--model", "symmetric", "--alpha", "0.9,0.1"}, kFuseError,
              {"--alpha", "expected 5", "got 2"});
  check_fails(dir, {"fuse", seq, "--model", "symmetric", "--folds", "2", "--alpha", "0.5,0.2,0.2,0.1"}, kFuseError,
              {"--alpha", "expected 3", "got 4"});
  check_fails(dir, {"fuse", seq, "--model", g, "--alpha", "0.9,0.2"}, kFuseError, {"--alpha", "sum to 1.1"});
  check_fails(dir, {"fuse", seq, "--model", g, "--alpha", "1.1,-0.1"}, kFuseError, {"--alpha", "item 2", "negative"});
  check_fails(dir, {"fuse", seq, "--model", g, "--alpha", "0.9,x"}, kFuseError, {"--alpha", "'x' is not a number"});
  check_fails(dir, {"fuse", views3, "--model", "views"}, kFuseError, {"--directions", "required"});
  check_fails(dir, {"fuse", views2, "--model", "views", "--directions", dirs}, kFuseError,
              {"2 class probabilities", "3 directions"});
  check_fails(dir, {"fuse", views3, "--model", "views", "--directions", dirs, "--alpha", "1"}, kFuseError,
              {"--alpha", "views"});
  check_fails(dir, {"fuse", views3, "--model", "views", "--directions", dirs, "--kappa", "-60"}, kFuseError,
              {"--kappa", "--view-kappa"});
  check_fails(dir, {"fuse", malformed, "--model", g}, kFuseError, {"malformed.csv:3", "column \"y\"", "'abc'"});
  check_fails(dir, {"fuse", seq, "--model", g, "--filter", "mr", "--particles", "100"}, kFuseError,
              {"--particles", "smc"});
  check_fails(dir, {"fuse", seq, "--model", g, "--nmax", "5"}, kFuseError, {"--nmax", "mr"});
  check_fails(dir, {"fuse", seq, "--model", g, "--directions", dirs}, kFuseError, {"--directions", "views"});
  check_fails(dir, {"fuse", seq, "--model", g, "--view-kappa", "-27"}, kFuseError, {"--view-kappa", "views"});
  check_fails(dir, {"fuse", seq, "--model", g, "--folds", "4"}, kFuseError, {"--folds", "symmetric"});
  check_fails(dir, {"fuse", seq, "--model", g, "--symmetry-axis", "0,0,1"}, kFuseError,
              {"--symmetry-axis", "symmetric"});
  check_fails(dir, {"fuse", seq, "--model", g, "--kappa", "0"}, kFuseError, {"--kappa", "< 0"});
  check_fails(dir, {"fuse", seq, "--model", g, "--kappa", "-6x"}, kFuseError, {"--kappa", "'-6x'"});
  check_fails(dir, {"fuse", seq, "--model", g, "--truth", "1,0,0"}, kFuseError, {"--truth", "expected 4"});
  check_fails(dir, {"fuse", seq, "--model", g, "--truth", "1,0,0,1"}, kFuseError, {"--truth", "norm"});
  check_fails(dir, {"fuse", seq, "--model", g, "--seed", "-1"}, kFuseError, {"--seed"});
  check_fails(dir, {"fuse", seq, "--model", g, "--threads", "1.5"}, kFuseError, {"--threads"});
  check_fails(dir, {"fuse", seq, "--model", g, "--particles", "0"}, kFuseError, {"--particles", ">= 1"});
  check_fails(dir, {"fuse", seq, "--model", "symmetric", "--symmetry-axis", "0,0,0"}, kFuseError,
              {"--symmetry-axis", "zero"});
  check_fails(dir, {"fuse", seq, "--model", "symmetric", "--folds", "0"}, kFuseError, {"--folds", ">= 1"});
  // The wrong sequence format for the model, with a hint.
  check_fails(dir, {"fuse", views3, "--model", g}, kFuseError, {"views3.csv:1", "header", "--model views"});
  check_fails(dir, {"fuse", seq, "--model", "views", "--directions", dirs}, kFuseError,
              {"seq.csv:1", "header", "--model gaussian"});
  check_fails(dir, {"fuse", dir.file("missing.csv"), "--model", g}, kFuseError, {"missing.csv", "cannot open"});

  // A failed write is reported, not lost.
  const Run full = run_bmm(dir, {"fuse", seq, "--model", g, "--filter", "mr", "--nmax", "1"}, "/dev/full");
  CHECK(full.status == 2);
  CHECK(full.err == "bmm fuse: error: cannot write to standard output\n");
}
