// `bmm fuse --filter raw|average|histogram` (the baselines of paper Fig. 3), run as a separate process
// on sequences generated here from a seed.
//
// Independent references:
//   - raw: the estimate after view t is the measurement z_t as written in the sequence file.
//   - average: Markley's average is the top eigenvector of M_t = sum_{s<=t} z_s z_s^T, found here by
//     power iteration (not the library's eigen solver); for identical measurements (any signs) it is
//     that measurement.
//   - histogram, noise-free p_G / p_S measurements z_t = q (p_S: z_t = q o s_t): the likelihood of
//     every view falls monotonically with the angle to q, so the grid MAP is the grid rotation nearest
//     q, found here by brute force over rotation_grid(G); its error is below the grid spacing
//     2 (pi^2 / G)^(1/3) rad.
//   - histogram log_density after one view is the measurement mixture's own normalized density at the
//     MAP (uniform prior): the grid normalization is a Riemann sum of that density.
//   - error_deg is recomputed from the printed quaternion as 4 asin(|p - s q| / 2).
// Bad flag combinations must exit 2 with one stderr line and no output.
#include "bmm/engine/baselines.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "test_support.hpp"

#include "cli_process.hpp"
#include "fuse_output.hpp"
#include "png_pixels.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numbers>
#include <random>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using namespace bmm::test;  // run_bmm, check_fails, parse_csv, ... (cli_process.hpp, fuse_output.hpp)

// Every error of fuse before fusing starts so.
const std::string kFuseError = "bmm fuse: error: ";

// The grid spacing of G rotations, 2 (pi^2 / G)^(1/3) rad, in degrees (baselines.hpp).
double grid_spacing_deg(std::size_t G) {
  return 2 * std::cbrt(std::numbers::pi * std::numbers::pi / static_cast<double>(G)) * 180 / std::numbers::pi;
}

const bmm::Quaternion& truth_orientation() {
  static const bmm::Quaternion q = [] {
    std::mt19937_64 rng(20261212);
    return bmm::test::random_rotation(rng);
  }();
  return q;
}

constexpr std::size_t kViews = 12;

// z_t = w_t o q o s_t with w_t ~ gaussian_noise(noise_kappa) (noise_kappa 0: no noise), s_t the identity
// except at `flips`, and every other measurement written as -z_t (the same rotation).
bmm::io::RotationSequence rotation_sequence(const bmm::Quaternion& truth, double noise_kappa, std::uint64_t seed,
                                            const std::vector<std::pair<std::size_t, bmm::Quaternion>>& flips = {}) {
  bmm::QuaternionArray<double> noise;
  if (noise_kappa != 0) noise = bmm::sample(bmm::gaussian_noise(noise_kappa), kViews, seed);
  bmm::io::RotationSequence seq;
  for (std::size_t t = 0; t < kViews; ++t) {
    bmm::Quaternion z = noise_kappa != 0 ? noise[t] * truth : truth;
    for (const auto& [view, s] : flips)
      if (view == t) z = z * s;
    z = z.normalized();
    if (t % 2 == 1) z = bmm::Quaternion(-z.w, -z.x, -z.y, -z.z);
    seq.views.push_back(3 + 2 * t);  // gaps are allowed
    seq.orientations.push_back(z);
  }
  return seq;
}

// The top eigenvector of sum_{s<=t} z_s z_s^T by power iteration (M is positive semi-definite; with
// the noise used here the top eigenvalue is ~t+1 and the others ~0.01 (t+1): 200 iterations reach
// machine precision).
bmm::Quaternion power_iteration_average(const std::vector<bmm::Quaternion>& z, std::size_t t) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Zero();
  for (std::size_t s = 0; s <= t; ++s) M += z[s].wxyz() * z[s].wxyz().transpose();
  Eigen::Vector4d v(0.5, 0.5, 0.5, 0.5);
  for (int k = 0; k < 200; ++k) v = (M * v).normalized();
  return bmm::Quaternion::from_wxyz(v);
}

// The grid rotation nearest q, by brute force.
bmm::Quaternion nearest_grid_rotation(const bmm::QuaternionArray<double>& grid, const bmm::Quaternion& q) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < grid.size(); ++k)
    if (std::abs(grid[k].dot(q)) > std::abs(grid[best].dot(q))) best = k;
  return grid[best];
}

}  // namespace

TEST_CASE("fuse raw / average: z_t itself, and the power-iteration average of z_0..z_t") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const bmm::io::RotationSequence seq = rotation_sequence(truth, -400, 21);
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string t = quaternion_arg(truth);

  const std::vector<Estimate> raw = parse_csv(bmm_ok(dir, {"fuse", path, "--filter", "raw", "--truth", t}), true);
  check_estimates(raw, seq.views, truth);
  for (std::size_t i = 0; i < raw.size(); ++i)  // as written, sign included
    CHECK((raw[i].q.wxyz() - seq.orientations[i].wxyz()).norm() < 1e-15);

  const std::vector<Estimate> avg = parse_csv(bmm_ok(dir, {"fuse", path, "--filter", "average", "--truth", t}), true);
  check_estimates(avg, seq.views, truth);
  double raw_late = 0, avg_late = 0;
  for (std::size_t i = 0; i < avg.size(); ++i) {
    INFO("view ", avg[i].view);
    CHECK(angle_deg(avg[i].q, power_iteration_average(seq.orientations, i)) < 1e-6);
    CHECK(avg[i].q.w >= 0);
    if (i >= kViews / 2) raw_late += raw[i].error_deg, avg_late += avg[i].error_deg;
  }
  MESSAGE("mean error over the last six views: raw ", raw_late / 6, " deg, average ", avg_late / 6, " deg");
  // With only noise (~7 deg at kappa -400) averaging helps.
  CHECK(avg_late < raw_late);

  // Without --truth: no error column, the same quaternions.
  const std::vector<Estimate> without = parse_csv(bmm_ok(dir, {"fuse", path, "--filter", "average"}), false);
  REQUIRE(without.size() == avg.size());
  for (std::size_t i = 0; i < without.size(); ++i) CHECK(without[i].q == avg[i].q);

  // The average of identical measurements (written with alternating signs) is that measurement.
  const bmm::io::RotationSequence same = rotation_sequence(truth, 0, 0);
  const std::string same_path = dir.file("same.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(same_path), same);
  const std::vector<Estimate> same_avg =
      parse_csv(bmm_ok(dir, {"fuse", same_path, "--filter", "average", "--truth", t}), true);
  check_estimates(same_avg, same.views, truth);
  for (const Estimate& e : same_avg) {
    CHECK(e.error_deg < 1e-6);
    CHECK(std::abs(std::abs(e.q.dot(truth)) - 1) < 1e-14);
  }
}

TEST_CASE("fuse --json with the baselines: the same estimates, the filters' keys, nulls where a baseline has none") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const bmm::io::RotationSequence seq = rotation_sequence(truth, -400, 22);
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string t = quaternion_arg(truth);
  const std::vector<std::string> keys = {"step", "seconds", "weighting_seconds", "resampling_seconds", "fit_seconds",
                                         "sampling_seconds", "product_seconds", "reduction_seconds", "map_seconds",
                                         "effective_sample_size", "components", "components_before_reduction",
                                         "threads_requested", "threads_used"};
  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--filter", "raw"}, std::vector<std::string>{"--filter", "average"},
        std::vector<std::string>{"--filter", "histogram", "--model", "gaussian", "--grid", "20000"}}) {
    std::vector<std::string> args = {"fuse", path, "--truth", t};
    args.insert(args.end(), flags.begin(), flags.end());
    INFO(command_line(args));
    const bool histogram = flags[1] == "histogram";
    const std::vector<Estimate> csv = parse_csv(bmm_ok(dir, args), true);
    args.push_back("--json");
    const std::vector<std::string> lines = json_lines(bmm_ok(dir, args), kViews);
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const nlohmann::ordered_json j = nlohmann::ordered_json::parse(lines[i]);  // keeps the key order
      INFO(lines[i]);
      CHECK(j["view"].get<std::uint64_t>() == seq.views[i]);
      const bmm::Quaternion q{j["w"].get<double>(), j["x"].get<double>(), j["y"].get<double>(), j["z"].get<double>()};
      CHECK(q == csv[i].q);  // bit for bit
      CHECK(j["error_deg"].get<double>() == csv[i].error_deg);
      CHECK(histogram == j["log_density"].is_number());
      if (!histogram) CHECK(j["log_density"].is_null());
      const nlohmann::ordered_json& s = j["summary"];
      std::vector<std::string> got;
      for (const auto& [key, value] : s.items()) got.push_back(key);
      CHECK(got == keys);  // the filters' key set, in their order
      CHECK(s["step"].get<std::size_t>() == i + 1);
      CHECK(s["seconds"].get<double>() >= 0);
      CHECK(histogram == s["map_seconds"].is_number());
      for (const char* key : {"weighting_seconds", "resampling_seconds", "fit_seconds", "sampling_seconds",
                              "product_seconds", "reduction_seconds", "effective_sample_size", "components",
                              "components_before_reduction", "threads_requested"})
        CHECK_MESSAGE(s[key].is_null(), key);
      CHECK(s["threads_used"].get<int>() == 1);
    }
  }
}

TEST_CASE("fuse histogram, noise-free p_G and p_S: the grid rotation nearest the truth, error below the spacing") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::string t = quaternion_arg(truth);
  const bmm::io::RotationSequence exact = rotation_sequence(truth, 0, 0);
  const std::string exact_path = dir.file("exact.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(exact_path), exact);
  // Four of twelve views flipped by the 4-fold group about z (0, +90, -90, 180).
  const std::vector<bmm::Quaternion> group = bmm::rotation_group(Eigen::Vector3d::UnitZ(), 4);
  const bmm::io::RotationSequence flipped =
      rotation_sequence(truth, 0, 0, {{2, group[1]}, {5, group[3]}, {8, group[2]}, {10, group[1]}});
  const std::string flipped_path = dir.file("flipped.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(flipped_path), flipped);

  struct Case {
    std::string path;
    std::vector<std::string> flags;
    std::size_t grid;  // 0: the default
  };
  const std::size_t default_grid = bmm::HistogramOptions{}.rotations;
  const std::vector<Case> cases = {
      {exact_path, {"--model", "gaussian"}, 0},
      {exact_path, {"--model", "gaussian", "--kappa", "-27", "--alpha", "0.9,0.1"}, 20000},
      {flipped_path, {"--model", "symmetric"}, 20000},
      {flipped_path, {"--model", "symmetric", "--folds", "4", "--kappa", "-120"}, 0},
  };
  for (const Case& c : cases) {
    const std::size_t G = c.grid == 0 ? default_grid : c.grid;
    std::vector<std::string> args = {"fuse", c.path, "--filter", "histogram", "--truth", t};
    args.insert(args.end(), c.flags.begin(), c.flags.end());
    if (c.grid != 0) args.insert(args.end(), {"--grid", std::to_string(c.grid)});
    INFO(command_line(args));
    const std::vector<Estimate> estimates = parse_csv(bmm_ok(dir, args), true);
    check_estimates(estimates, exact.views, truth);
    const bmm::Quaternion nearest = nearest_grid_rotation(bmm::rotation_grid(G), truth);
    MESSAGE(command_line(args), ": error ", estimates.back().error_deg, " deg, nearest grid rotation ",
            angle_deg(nearest, truth), " deg, spacing ", grid_spacing_deg(G), " deg");
    // From the first view on, also for p_S (view 0 alone has the four symmetric modes, of which the
    // truth's is the largest: alpha .45 against .15 for the others).
    for (const Estimate& e : estimates) {
      INFO("view ", e.view);
      CHECK(angle_deg(e.q, nearest) < 1e-9);
      CHECK(e.error_deg < grid_spacing_deg(G));
    }
  }
  // The raw measurement follows the flips: 90 and 180 degrees off in those views.
  const std::vector<Estimate> raw = parse_csv(bmm_ok(dir, {"fuse", flipped_path, "--filter", "raw", "--truth", t}), true);
  CHECK(raw[2].error_deg == doctest::Approx(90).epsilon(1e-9));
  CHECK(raw[5].error_deg == doctest::Approx(180).epsilon(1e-9));
  CHECK(raw[0].error_deg < 1e-6);
}

TEST_CASE("fuse histogram --json: log_density after one view is the measurement's own density at the MAP") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const bmm::io::RotationSequence seq = rotation_sequence(truth, -400, 23);
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string out = bmm_ok(dir, {"fuse", path, "--filter", "histogram", "--model", "gaussian", "--json"});
  const json first = json::parse(split(out, '\n').at(0));
  const bmm::Quaternion q{first["w"].get<double>(), first["x"].get<double>(), first["y"].get<double>(),
                          first["z"].get<double>()};
  // After one view the posterior is the measurement mixture (uniform prior), normalized on S^3.
  const bmm::GaussianMeasurementModel model{bmm::GaussianModelOptions{}};
  const double expected = model.measurement_mixture(seq.orientations[0]).log_density(q);
  const double got = first["log_density"].get<double>();
  MESSAGE("log density at the grid MAP: ", got, " (the measurement's own: ", expected, ")");
  // The grid normalizer is a Riemann sum of a density ~5 degrees wide over cells ~3.7 degrees apart:
  // its error is far below 1% (measured: 1e-5 here); 0.01 is the bound.
  CHECK(std::abs(got - expected) < 0.01);
}

TEST_CASE("fuse histogram with the view model: two non-parallel noise-free views fix the orientation") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::vector<Eigen::Vector3d> directions = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                                   Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY(),
                                                   Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
  const std::vector<std::size_t> seen = {0, 4, 2, 1, 5, 3};
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> roll(0, 2 * std::numbers::pi);
  bmm::io::ViewSequence seq;
  seq.direction_count = directions.size();
  for (std::size_t t = 0; t < seen.size(); ++t) {
    const Eigen::Vector3d c = truth.rotate(directions[seen[t]]);  // object to camera, world frame
    const double r = roll(rng);
    seq.views.push_back(t);
    seq.cameras.push_back(bmm::shortest_arc(Eigen::Vector3d::UnitZ(), -c) *
                          bmm::Quaternion(std::cos(r / 2), 0, 0, std::sin(r / 2)));
    for (std::size_t d = 0; d < directions.size(); ++d) seq.probabilities.push_back(d == seen[t] ? 0.9 : 0.02);
  }
  const std::string path = dir.file("views.csv"), dirs = dir.file("dirs.csv");
  bmm::io::write_view_sequence_csv(fs::path(path), seq);
  bmm::io::write_directions_csv(fs::path(dirs), directions);
  const std::vector<Estimate> estimates = parse_csv(
      bmm_ok(dir, {"fuse", path, "--filter", "histogram", "--model", "views", "--directions", dirs, "--truth",
                   quaternion_arg(truth)}),
      true);
  check_estimates(estimates, seq.views, truth);
  // One view: a circle of orientations (the MAP maps d to c, at some angle about it: within a grid
  // spacing of the circle); from the second view on the grid rotation of largest posterior lies within
  // one spacing of the truth (the posterior's peak; with all six views close to isotropic).
  const double spacing = grid_spacing_deg(bmm::HistogramOptions{}.rotations);
  const Eigen::Vector3d mapped = estimates[0].q.rotate(directions[seen[0]]);
  const double off_circle = std::acos(std::min(1.0, mapped.dot(truth.rotate(directions[seen[0]])))) * 180 / std::numbers::pi;
  MESSAGE("view 0: ", off_circle, " deg off the circle; errors from view 1: ", estimates[1].error_deg, " ... ",
          estimates.back().error_deg, " deg (spacing ", spacing, ")");
  CHECK(off_circle < spacing);
  for (std::size_t i = 1; i < estimates.size(); ++i) {
    INFO("view ", estimates[i].view);
    CHECK(estimates[i].error_deg < spacing);
  }
}

TEST_CASE("fuse baselines: flags that do not apply, bad grids and meaningless combinations exit 2") {
  TempDir dir;
  const std::string seq = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(seq), rotation_sequence(truth_orientation(), -400, 24));
  const std::string dirs = dir.write("dirs.csv", "x,y,z\n1,0,0\n0,1,0\n0,0,1\n");
  const std::string views3 = dir.write("views3.csv", "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1,p_2\n0,1,0,0,0,1,0,0\n");
  const std::string g = "gaussian";

  check_fails(dir, {"fuse", seq, "--filter", "kalman"}, kFuseError,
              {"--filter", "'kalman'", "raw, average, histogram"});
  for (const char* f : {"raw", "average"}) {
    const std::string with = std::string("--filter ") + f;
    check_fails(dir, {"fuse", seq, "--filter", f, "--model", g}, kFuseError, {"--model", with, "no measurement model"});
    check_fails(dir, {"fuse", seq, "--filter", f, "--model", "symmetric"}, kFuseError, {"--model", with});
    check_fails(dir, {"fuse", views3, "--filter", f, "--model", "views", "--directions", dirs},
                kFuseError, {with, "view classification", "histogram"});
    check_fails(dir, {"fuse", seq, "--filter", f, "--kappa", "-60"}, kFuseError, {"--kappa", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--alpha", "0.9,0.1"}, kFuseError, {"--alpha", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--folds", "4"}, kFuseError, {"--folds", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--symmetry-axis", "0,0,1"}, kFuseError, {"--symmetry-axis", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--view-kappa", "-27"}, kFuseError, {"--view-kappa", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--directions", dirs}, kFuseError, {"--directions", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--particles", "100"}, kFuseError, {"--particles", "smc"});
    check_fails(dir, {"fuse", seq, "--filter", f, "--nmax", "1"}, kFuseError, {"--nmax", "mr"});
    check_fails(dir, {"fuse", seq, "--filter", f, "--seed", "1"}, kFuseError, {"--seed", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--threads", "1"}, kFuseError, {"--threads", with});
    check_fails(dir, {"fuse", seq, "--filter", f, "--grid", "1000"}, kFuseError, {"--grid", "histogram only"});
    // A view sequence without --model: rejected on its header, with the reason.
    check_fails(dir, {"fuse", views3, "--filter", f}, kFuseError,
                {"views3.csv:1", "view-classification", "rotation measurements"});
  }
  check_fails(dir, {"fuse", seq, "--filter", "histogram"}, kFuseError, {"--model is required"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--particles", "100"}, kFuseError,
              {"--particles", "smc"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--nmax", "1"}, kFuseError, {"--nmax", "mr"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--seed", "0"},
              kFuseError, {"--seed", "--filter histogram", "random"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--threads", "2"},
              kFuseError, {"--threads", "--filter histogram"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--grid", "0"}, kFuseError, {"--grid", ">= 1"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--grid", "10000001"},
              kFuseError, {"--grid", "too large", "at most 10000000"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--grid", "1e5"}, kFuseError,
              {"--grid", "'1e5'"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", "views"}, kFuseError,
              {"--directions", "required"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--folds", "4"}, kFuseError,
              {"--folds", "symmetric"});
  // The model's own checks apply to the histogram as to the filters.
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--kappa", "0"}, kFuseError,
              {"--kappa", "< 0"});
  check_fails(dir, {"fuse", seq, "--filter", "histogram", "--model", g, "--alpha", "0.9,0.05,0.05"},
              kFuseError, {"--alpha", "expected 2"});
  // --grid with the BMM filters.
  check_fails(dir, {"fuse", seq, "--filter", "smc", "--model", g, "--grid", "1000"}, kFuseError,
              {"--grid", "histogram only"});
  check_fails(dir, {"fuse", seq, "--filter", "mr", "--model", g, "--grid", "1000"}, kFuseError,
              {"--grid", "histogram only"});
  // The truth is checked for the baselines too.
  check_fails(dir, {"fuse", seq, "--filter", "raw", "--truth", "1,0,0,1"}, kFuseError, {"--truth", "norm"});
}

TEST_CASE("plot-errors --legend-below: the baseline curves of fuse, the legend under the plot") {
  TempDir dir;
  const bmm::Quaternion truth = truth_orientation();
  const std::string path = dir.file("seq.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), rotation_sequence(truth, -400, 25));
  const std::string t = quaternion_arg(truth);
  std::vector<std::string> args = {"plot-errors"};
  std::vector<double> late_means;
  for (const std::vector<std::string>& flags :
       {std::vector<std::string>{"--filter", "raw"}, std::vector<std::string>{"--filter", "average"},
        std::vector<std::string>{"--filter", "histogram", "--model", "gaussian", "--grid", "20000"}}) {
    std::vector<std::string> fuse = {"fuse", path, "--truth", t};
    fuse.insert(fuse.end(), flags.begin(), flags.end());
    const std::string csv = dir.write(flags[1] + ".csv", bmm_ok(dir, fuse));
    const std::vector<Estimate> e = parse_csv(bmm::test::slurp(csv), true);
    double sum = 0;
    for (std::size_t i = e.size() - 10; i < e.size(); ++i) sum += e[i].error_deg;
    late_means.push_back(sum / 10);
    args.push_back(csv + ":" + flags[1]);
  }
  const std::string png = dir.file("plot.png");
  args.insert(args.end(), {"--log-y", "--legend-below", "--width", "640", "--height", "400", "-o", png});
  const json summary = json::parse(bmm_ok(dir, args));
  REQUIRE(summary["curves"].size() == 3);
  for (std::size_t k = 0; k < 3; ++k)
    CHECK(summary["curves"][k]["last10_mean_error_deg"].get<double>() == doctest::Approx(late_means[k]).epsilon(1e-12));
  // The PNG's IHDR (bytes 16..23, big-endian width and height): 400 rows of plot, then one legend row
  // of 16 + 4 pixels per curve, 8 of padding inside the box and 8 under it.
  const std::string bytes = bmm::test::slurp(png);
  REQUIRE(bytes.size() > 24);
  const auto be32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(bytes[at + i]);
    return v;
  };
  CHECK(bytes.substr(12, 4) == "IHDR");
  CHECK(be32(16) == 640);
  CHECK(be32(20) == 400 + 3 * 20 + 8 + 8);
  CHECK(summary["height"].get<int>() == 400 + 3 * 20 + 8 + 8);
  // The legend box under the plot, 2 pixels below it and left-aligned with the plot area (100 pixels
  // in): its black left edge, and per curve a swatch in the curve's colour (Tableau's blue, orange,
  // green) and the label to its right.
  const bmm::test::PngPixels pixels = bmm::test::read_png_pixels(png);
  const auto black = [](bmm::test::Colour c) { return c == bmm::test::Colour{0, 0, 0}; };
  const int left = 100, top = 402;
  CHECK(pixels.count(left, top, left, top + 3 * 20 + 8, black) == 3 * 20 + 9);
  CHECK(pixels.count(left, top, left + 40, top, black) == 41);
  const std::vector<bmm::test::Colour> colours = {{31, 119, 180}, {255, 127, 14}, {44, 160, 44}};
  for (int k = 0; k < 3; ++k) {
    CAPTURE(k);
    const int row = top + 6 + 20 * k;
    CHECK(pixels.count(left + 6, row + 7, left + 26, row + 7, [&](bmm::test::Colour c) { return c == colours[k]; }) == 21);
    CHECK(pixels.count(left + 32, row, left + 120, row + 15, bmm::test::dark) > 20);
  }
  // Both legend flags make no sense together.
  args.push_back("--no-legend");
  const Run r = run_bmm(dir, args);
  CHECK(r.status == 2);
  CHECK(r.err.find("--legend-below") != std::string::npos);
}
