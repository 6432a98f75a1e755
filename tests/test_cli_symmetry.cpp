// Symmetry groups through the command line: `bmm synth filter --symmetry-group`, `bmm fuse
// --symmetry-group / --symmetry-rotations / --symmetry continuous`, and their refusals.
//
// Independent references: synth's measurements are checked against their definition
// z_t = w_t o q o s_t (the printed noise angle is the angle of z_t o s_t* against q); the fused MAP is
// compared with the truth modulo the group by the test's own minimum over the group; a cylinder's
// sequence is generated here (z_t = w_t o q o r_t, r_t a random turn about the axis) and only the
// axis direction R_q a is identifiable, so that is what is compared.
#include "bmm/io/sequence.hpp"
#include "bmm/kernels/quaternion.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/sampling.hpp"
#include "bmm/models/symmetry_group.hpp"
#include "test_support.hpp"

#include "cli_process.hpp"
#include "fuse_output.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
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

Quaternion json_quaternion(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()};
}

double error_modulo_deg(const Quaternion& q, const Quaternion& truth, const std::vector<Quaternion>& group) {
  double best = 180;
  for (const Quaternion& s : group) best = std::min(best, angle_deg((q * s).normalized(), truth));
  return best;
}

std::string rotations_csv(const std::vector<Quaternion>& g) {
  std::string text = "w,x,y,z\n";
  for (const Quaternion& q : g) text += format17(q.w) + "," + format17(q.x) + "," + format17(q.y) + "," + format17(q.z) + "\n";
  return text;
}

}  // namespace

TEST_CASE("synth filter --symmetry-group O: flips by group elements - fuse --symmetry-group O finds the truth modulo O") {
  TempDir dir;
  const std::string out = dir.file("o");
  bmm_ok(dir, {"synth", "filter", "--out-dir", out, "--symmetry-group", "O", "--seed", "5"});
  std::ifstream in(out + "/truth.json");
  const nlohmann::json truth = nlohmann::json::parse(in);
  const Quaternion q = json_quaternion(truth["orientation"]);
  const nlohmann::json& generator = truth["generator"];
  CHECK(generator["symmetry_group"] == "O");
  std::vector<Quaternion> group;
  for (const auto& s : generator["symmetry_rotations"]) group.push_back(json_quaternion(s));
  const std::vector<Quaternion> expected = bmm::symmetry_group("O", Eigen::Vector3d::UnitZ(), Eigen::Vector3d::UnitX());
  REQUIRE(group.size() == 24);
  for (std::size_t k = 0; k < group.size(); ++k) CHECK(angle_deg(group[k], expected[k]) < 1e-9);

  const bmm::io::RotationSequence seq = bmm::io::read_rotation_sequence_csv(out + "/sequence.csv");
  const nlohmann::json& m = truth["measurements"];
  REQUIRE(m.size() == seq.orientations.size());
  int flips = 0;
  for (std::size_t t = 0; t < m.size(); ++t) {
    const auto k = m[t]["flip_element"].get<std::size_t>();
    REQUIRE(k < group.size());
    flips += k != 0;
    // z_t o s_t* = w_t o q: its angle to q is the noise angle.
    const Quaternion unflipped = (seq.orientations[t] * group[k].conjugate()).normalized();
    CHECK(std::abs(angle_deg(unflipped, q) - m[t]["noise_deg"].get<double>()) < 1e-6);
    CHECK(std::abs(m[t]["flip_deg"].get<double>() - angle_deg(group[k], Quaternion{})) < 1e-9);
  }
  CHECK(flips == 7);

  // The group given by name and as a file: the same run, bit for bit.
  const std::string file = dir.write("o.csv", rotations_csv(expected));
  for (const std::string filter : {"smc", "mr"}) {
    const std::vector<std::string> base = {"fuse", out + "/sequence.csv", "--model", "symmetric", "--filter", filter,
                                           "--particles", "20000", "--seed", "3"};
    std::vector<std::string> by_name = base, by_file = base;
    if (filter == "mr") by_name.erase(by_name.begin() + 6, by_name.begin() + 8), by_file = by_name;
    by_name.insert(by_name.end(), {"--symmetry-group", "O"});
    by_file.insert(by_file.end(), {"--symmetry-rotations", file});
    const std::string a = bmm_ok(dir, by_name);
    CHECK(a == bmm_ok(dir, by_file));
    const std::vector<Estimate> e = parse_csv(a, false);
    REQUIRE(e.size() == 20);
    double sum = 0;
    for (std::size_t t = 10; t < 20; ++t) sum += error_modulo_deg(e[t].q, q, expected);
    CAPTURE(filter);
    CHECK(sum / 10 < 4.0);
  }
}

TEST_CASE("fuse --symmetry continuous: a cylinder's axis is found - D1 adds the end flip") {
  TempDir dir;
  std::mt19937_64 rng(41);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> turn(-std::numbers::pi, std::numbers::pi);
  const Eigen::Vector3d a = Eigen::Vector3d(1, 2, 2).normalized();
  Eigen::Vector3d b(2, -1, 0);
  b.normalize();  // perpendicular to a
  const Quaternion q = random_rotation(rng);
  const bmm::QuaternionArray<double> noise = bmm::sample(bmm::gaussian_noise(-400), 20, 7);
  bmm::io::RotationSequence seq;
  for (std::size_t t = 0; t < 20; ++t) {
    const double h = turn(rng) / 2;
    Quaternion z = noise[t] * q * Quaternion{std::cos(h), std::sin(h) * a.x(), std::sin(h) * a.y(), std::sin(h) * a.z()};
    if (t % 3 == 2) z = z * Quaternion{0, b.x(), b.y(), b.z()};  // the other end up
    seq.views.push_back(t);
    seq.orientations.push_back(z.normalized());
  }
  const std::string path = dir.file("cylinder.csv");
  bmm::io::write_rotation_sequence_csv(fs::path(path), seq);
  const std::string axis = "1,2,2";
  const Eigen::Vector3d true_axis = q.rotate(a);
  for (const std::string filter : {"smc", "mr"}) {
    CAPTURE(filter);
    const std::vector<Estimate> e = parse_csv(
        bmm_ok(dir, {"fuse", path, "--model", "symmetric", "--filter", filter, "--symmetry", "continuous",
                     "--symmetry-axis", axis, "--symmetry-group", "D1", "--symmetry-second-axis", "2,-1,0",
                     "--kappa", "-120", "--alpha", "0.6,0.3,0.1"}),
        false);
    REQUIRE(e.size() == 20);
    for (std::size_t t = 10; t < 20; ++t) {
      // Up to the end flip: the axis or its opposite.
      const double c = std::abs(e[t].q.rotate(a).dot(true_axis));
      CHECK(std::acos(std::min(1.0, c)) * 180 / std::numbers::pi < 5.0);
    }
  }
  // Without the end flip: component count 2 (C1 and the uniform).
  bmm_ok(dir, {"fuse", path, "--model", "symmetric", "--filter", "mr", "--symmetry", "continuous", "--symmetry-axis", axis,
               "--alpha", "0.9,0.1"});
}

TEST_CASE("fuse --symmetry-rotations: a set that is not a group exits 2 naming the missing product") {
  TempDir dir;
  const std::string seq = dir.write("s.csv", "view,w,x,y,z\n0,1,0,0,0\n1,1,0,0,0\n");
  const std::vector<std::string> base = {"fuse", seq, "--model", "symmetric", "--filter", "mr"};
  const auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = base;
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  };
  const std::string missing = dir.write("missing.csv", "w,x,y,z\n1,0,0,0\n0,1,0,0\n0,0,1,0\n");
  check_fails(dir, with({"--symmetry-rotations", missing}), kFuseError,
              {"--symmetry-rotations", "missing.csv", "not a rotation group",
               "[1] o [2] = (0, 0, 0, 1) is not one of its rotations"});
  const std::string no_identity = dir.write("noid.csv", "w,x,y,z\n0,0,0,1\n1,0,0,0\n");
  check_fails(dir, with({"--symmetry-rotations", no_identity}), kFuseError, {"element [0]", "is not the identity"});
  const std::string twice = dir.write("twice.csv", "w,x,y,z\n1,0,0,0\n0,0,0,1\n0,0,0,-1\n");
  check_fails(dir, with({"--symmetry-rotations", twice}), kFuseError, {"elements [1] and [2] are the same rotation"});
  const std::string not_unit = dir.write("nu.csv", "w,x,y,z\n1,0,0,0\n0,0,0,1.1\n");
  check_fails(dir, with({"--symmetry-rotations", not_unit}), kFuseError, {"nu.csv:3", "norm"});
  const std::string d2 = dir.write("d2.csv", "w,x,y,z\n1,0,0,0\n0,1,0,0\n0,0,1,0\n0,0,0,1\n");
  bmm_ok(dir, with({"--symmetry-rotations", d2}));
  check_fails(dir, with({"--symmetry-rotations", d2, "--alpha", "0.5,0.5"}), kFuseError,
              {"--alpha: expected 5 weights", "--symmetry-rotations", "(order 4)"});
  check_fails(dir, with({"--symmetry-rotations", d2, "--symmetry-axis", "0,0,1"}), kFuseError,
              {"--symmetry-axis and --symmetry-rotations", "exclude each other"});
  check_fails(dir, with({"--symmetry-rotations", dir.file("absent.csv")}), kFuseError, {"absent.csv"});
  std::string many = "w,x,y,z\n";
  for (int i = 0; i < 2001; ++i) many += "1,0,0,0\n";
  check_fails(dir, with({"--symmetry-rotations", dir.write("many.csv", many)}), kFuseError,
              {"2001 elements are too many (at most 2000"});
}

TEST_CASE("fuse symmetry flags: conflicts, unknown groups and frames are refused naming the flag") {
  TempDir dir;
  const std::string seq = dir.write("s.csv", "view,w,x,y,z\n0,1,0,0,0\n");
  const auto fails = [&](std::vector<std::string> extra, std::vector<std::string> words, const std::string& model = "symmetric") {
    std::vector<std::string> args = {"fuse", seq, "--model", model, "--filter", "mr"};
    args.insert(args.end(), extra.begin(), extra.end());
    check_fails(dir, args, kFuseError, words);
  };
  fails({"--symmetry-group", "Q"}, {"--symmetry-group Q", "is not known", "C<n>, D<n>"});
  fails({"--symmetry-group", "D0"}, {"is not known"});
  fails({"--symmetry-group", "O", "--folds", "4"}, {"--folds and --symmetry-group exclude each other"});
  fails({"--symmetry-group", "C4", "--symmetry-second-axis", "1,0,0"}, {"--symmetry-second-axis does not apply", "cyclic"});
  fails({"--symmetry-second-axis", "1,0,0"}, {"--symmetry-second-axis applies to --symmetry-group"});
  fails({"--symmetry-group", "D2", "--symmetry-second-axis", "1,0,1"}, {"--symmetry-group D2", "not perpendicular"});
  fails({"--symmetry-group", "T", "--symmetry-second-axis", "0,0,0"}, {"--symmetry-second-axis", "zero"});
  fails({"--symmetry-group", "O", "--alpha", "0.9,0.1"}, {"expected 25 weights", "--symmetry-group O (order 24)"});
  fails({"--symmetry", "discrete"}, {"--symmetry: 'discrete' is not continuous"});
  fails({"--symmetry", "continuous", "--folds", "3"}, {"--folds does not apply to --symmetry continuous"});
  fails({"--symmetry", "continuous", "--symmetry-group", "C2"}, {"differ by a rotation about continuous_axis"});
  fails({"--symmetry-group", "O"}, {"--symmetry-group applies to --model symmetric only"}, "gaussian");
  fails({"--symmetry", "continuous"}, {"--symmetry applies to --model symmetric only"}, "gaussian");
  // The default weights for a group of order 24 sum to one: the run succeeds, and so does I's.
  bmm_ok(dir, {"fuse", seq, "--model", "symmetric", "--filter", "mr", "--symmetry-group", "O"});
  bmm_ok(dir, {"fuse", seq, "--model", "symmetric", "--filter", "smc", "--particles", "1000", "--symmetry-group", "I",
               "--symmetry-axis", "0,1,0", "--symmetry-second-axis", "0,0,1"});
}

TEST_CASE("synth --symmetry-group: refused for the objects without flips and for the trivial group") {
  TempDir dir;
  check_fails(dir, {"synth", "valve", "--out-dir", dir.file("v"), "--symmetry-group", "D2"}, kSynthError,
              {"--symmetry-group applies to filter only"});
  check_fails(dir, {"synth", "filter", "--out-dir", dir.file("f"), "--symmetry-group", "C1"}, kSynthError,
              {"trivial group has no flips"});
  check_fails(dir, {"synth", "filter", "--out-dir", dir.file("f"), "--symmetry-group", "Z"}, kSynthError,
              {"--symmetry-group", "is not known"});
  CHECK(!fs::exists(dir.file("f")));
}
