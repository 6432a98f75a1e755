// Sequence CSV readers and writers (io/sequence.hpp): exact round trips of generated sequences, the
// accepted variations (spaces, CRLF, byte-order mark, trailing blank lines, view gaps), and for every
// malformed input an io::Error whose message names the source, the line and the column.
#include "bmm/io/sequence.hpp"

#include "error_of.hpp"
#include "temp_dir.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using bmm::Quaternion;
using namespace bmm::io;

namespace {

using bmm::test::check_contains;
using bmm::test::error_of;
using bmm::test::invalid_argument_of;
using bmm::test::TempDir;

Quaternion random_quaternion(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  return Quaternion{n(rng), n(rng), n(rng), n(rng)}.normalized();
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
bool same_bits(const Quaternion& a, const Quaternion& b) {
  return same_bits(a.w, b.w) && same_bits(a.x, b.x) && same_bits(a.y, b.y) && same_bits(a.z, b.z);
}

RotationSequence random_rotation_sequence(std::mt19937_64& rng, std::size_t n) {
  RotationSequence s;
  std::uniform_int_distribution<int> gap(1, 3);
  std::uint64_t view = 0;
  for (std::size_t i = 0; i < n; ++i) {
    s.views.push_back(view);
    view += gap(rng);  // gaps allowed
    s.orientations.push_back(random_quaternion(rng));
  }
  // Awkward but valid values: negative zero, tiny components, a huge view number.
  s.orientations[0] = Quaternion{-0.0, 1, 0, 0};
  s.orientations[1] = Quaternion{1, 1e-300, -4.9e-324, 0};
  s.views.back() = 18446744073709551615ull;
  return s;
}

ViewSequence random_view_sequence(std::mt19937_64& rng, std::size_t n, std::size_t D) {
  ViewSequence s;
  s.direction_count = D;
  std::uniform_real_distribution<double> u(0, 1);
  for (std::size_t i = 0; i < n; ++i) {
    s.views.push_back(1 + 2 * i);
    s.cameras.push_back(random_quaternion(rng));
    std::vector<double> p(D);
    double sum = 0;
    for (std::size_t d = 0; d < D; ++d) sum += p[d] = D > 1 && d == i % D ? 0.0 : 0.01 + u(rng) * u(rng);  // some exact zeros
    for (double& x : p) s.probabilities.push_back(x / sum);
  }
  return s;
}

}  // namespace

TEST_CASE("rotation sequences round-trip bit for bit, through strings and files") {
  std::mt19937_64 rng(41);
  const RotationSequence seq = random_rotation_sequence(rng, 20);
  const std::string text = format_rotation_sequence_csv(seq);
  CHECK(text.rfind("view,w,x,y,z\n", 0) == 0);
  const RotationSequence back = parse_rotation_sequence_csv(text, "mem");
  REQUIRE(back.size() == seq.size());
  for (std::size_t i = 0; i < seq.size(); ++i) {
    CHECK(back.views[i] == seq.views[i]);
    CHECK(same_bits(back.orientations[i], seq.orientations[i]));
  }
  CHECK(format_rotation_sequence_csv(back) == text);
  CHECK(std::signbit(back.orientations[0].w));

  TempDir dir;
  const fs::path file = dir.path / "rotations.csv";
  write_rotation_sequence_csv(file, seq);
  const RotationSequence from_file = read_rotation_sequence_csv(file);
  REQUIRE(from_file.size() == seq.size());
  for (std::size_t i = 0; i < seq.size(); ++i) CHECK(same_bits(from_file.orientations[i], seq.orientations[i]));
  std::ostringstream stream;
  write_rotation_sequence_csv(stream, seq);
  CHECK(stream.str() == text);
}

TEST_CASE("view-classification sequences round-trip bit for bit, D comes from the header") {
  std::mt19937_64 rng(43);
  for (const std::size_t D : {1u, 3u, 28u}) {
    const ViewSequence seq = random_view_sequence(rng, 20, D);
    const std::string text = format_view_sequence_csv(seq);
    std::string header = "view,cam_w,cam_x,cam_y,cam_z";
    for (std::size_t d = 0; d < D; ++d) header += ",p_" + std::to_string(d);
    CHECK(text.substr(0, text.find('\n')) == header);
    const ViewSequence back = parse_view_sequence_csv(text, "mem");
    CHECK(back.direction_count == D);
    REQUIRE(back.size() == seq.size());
    for (std::size_t i = 0; i < seq.size(); ++i) {
      CHECK(back.views[i] == seq.views[i]);
      CHECK(same_bits(back.cameras[i], seq.cameras[i]));
      const auto p = back.probabilities_of(i), q = seq.probabilities_of(i);
      REQUIRE(p.size() == D);
      for (std::size_t d = 0; d < D; ++d) CHECK(same_bits(p[d], q[d]));
    }
    CHECK(format_view_sequence_csv(back) == text);

    TempDir dir;
    write_view_sequence_csv(dir.path / "views.csv", seq);
    CHECK(format_view_sequence_csv(read_view_sequence_csv(dir.path / "views.csv")) == text);
  }
}

TEST_CASE("directions are read normalized, written unit vectors read back bit for bit") {
  std::mt19937_64 rng(47);
  std::normal_distribution<double> n;
  std::vector<Eigen::Vector3d> dirs;
  for (int i = 0; i < 28; ++i) dirs.push_back(Eigen::Vector3d(n(rng), n(rng), std::abs(n(rng))).normalized());
  const std::string text = format_directions_csv(dirs);
  CHECK(text.rfind("x,y,z\n", 0) == 0);
  const auto back = parse_directions_csv(text, "dirs");
  REQUIRE(back.size() == dirs.size());
  for (std::size_t i = 0; i < dirs.size(); ++i)
    for (int k = 0; k < 3; ++k) CHECK(same_bits(back[i][k], dirs[i][k]));
  TempDir dir;
  write_directions_csv(dir.path / "d.csv", dirs);
  CHECK(read_directions_csv(dir.path / "d.csv").size() == 28);

  // Within 1e-6 of unit length: accepted and normalized.
  const auto loose = parse_directions_csv("x,y,z\n0,0,1.0000009\n0.6,0.8000004,0\n", "dirs");
  CHECK(loose[0] == Eigen::Vector3d(0, 0, 1));
  CHECK(std::abs(loose[1].norm() - 1) < 1e-15);
}

TEST_CASE("accepted variations: spaces, CRLF, byte-order mark, trailing blank lines, '+' signs") {
  const RotationSequence s = parse_rotation_sequence_csv(
      "\xEF\xBB\xBF view , w , x , y , z \r\n 1, 1, 0, 0, 0\r\n5,\t+0.6,0.8,0,0\r\n\r\n\n", "mem");
  REQUIRE(s.size() == 2);
  CHECK(s.views[1] == 5);
  CHECK(s.orientations[1] == Quaternion{0.6, 0.8, 0, 0});
  // Non-unit within the tolerance: kept as written (the models normalize).
  const RotationSequence t = parse_rotation_sequence_csv("view,w,x,y,z\n0,1.0000005,0,0,0\n", "mem");
  CHECK(t.orientations[0].w == 1.0000005);
  const ViewSequence v = parse_view_sequence_csv("view,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n0,1,0,0,0,0.5000004,0.5\n", "mem");
  CHECK(v.probabilities[0] == 0.5000004);
}

TEST_CASE("malformed rotation sequences: file, line and column of the first problem") {
  const auto parse = [](const std::string& text) {
    return error_of<Error>([&] { parse_rotation_sequence_csv(text, "seq.csv"); });
  };
  const std::string h = "view,w,x,y,z\n";
  check_contains(parse(""), {"seq.csv: empty file", "view,w,x,y,z"});
  check_contains(parse(" \n\t\n"), {"seq.csv: empty file"});
  check_contains(parse("\nview,w,x,y,z\n"), {"seq.csv:1: blank line where the header was expected"});
  check_contains(parse("view,w,x,z,y\n1,1,0,0,0\n"), {"seq.csv:1: header: column 4 is 'z'; expected \"y\""});
  check_contains(parse("view,w,x,y\n"), {"seq.csv:1: header: missing column \"z\""});
  check_contains(parse("view,w,x,y,z,weight\n"), {"seq.csv:1: header: unexpected column 6 'weight'"});
  check_contains(parse("w,x,y,z\n"), {"seq.csv:1: header: column 1 is 'w'; expected \"view\""});
  check_contains(parse(h), {"seq.csv: no data rows after the header"});
  check_contains(parse(h + "1,abc,0,0,0\n"), {"seq.csv:2: column \"w\": 'abc' is not a number"});
  check_contains(parse(h + "1,1,0,0,0\n2,1,nan,0,0\n"), {"seq.csv:3: column \"x\": 'nan' is not finite"});
  check_contains(parse(h + "1,1,0,inf,0\n"), {"seq.csv:2: column \"y\": 'inf' is not finite"});
  check_contains(parse(h + "1,1,0,0,1e999\n"), {"seq.csv:2: column \"z\": '1e999' is out of range"});
  check_contains(parse(h + "1,1,0,0,\n"), {"seq.csv:2: column \"z\": empty value"});
  check_contains(parse(h + "1,1,0,0\n"), {"seq.csv:2: column \"z\": missing (expected 5 fields", "got 4"});
  check_contains(parse(h + "1,1,0,0,0,7\n"), {"seq.csv:2: column 6: unexpected extra field '7'"});
  check_contains(parse(h + "1,1,1,0,0\n"),
                 {"seq.csv:2: columns \"w\",\"x\",\"y\",\"z\": quaternion (w, x, y, z) has norm 1.414213562",
                  "within 1e-6"});
  check_contains(parse(h + "1,0,0,0,0\n"), {"seq.csv:2: columns \"w\"", "has norm 0"});
  check_contains(parse(h + "1,1.000002,0,0,0\n"), {"seq.csv:2:", "has norm 1.000002"});
  check_contains(parse(h + "3,1,0,0,0\n3,1,0,0,0\n"),
                 {"seq.csv:3: column \"view\": 3 does not follow 3 (view numbers must increase strictly)"});
  check_contains(parse(h + "3,1,0,0,0\n2,1,0,0,0\n"), {"seq.csv:3: column \"view\": 2 does not follow 3"});
  check_contains(parse(h + "-1,1,0,0,0\n"), {"seq.csv:2: column \"view\": '-1' is not a non-negative integer"});
  check_contains(parse(h + "1.5,1,0,0,0\n"), {"seq.csv:2: column \"view\": '1.5' is not a non-negative integer"});
  check_contains(parse(h + "1,1,0,0,0\n\n2,1,0,0,0\n"), {"seq.csv:3: blank line inside the data"});
  // Line numbers count CRLF lines and ignore the byte-order mark.
  check_contains(parse("\xEF\xBB\xBFview,w,x,y,z\r\n1,1,0,0,0\r\n2,1,0,x,0\r\n"), {"seq.csv:3: column \"y\": 'x'"});
}

TEST_CASE("malformed view-classification sequences: file, line and column") {
  const auto parse = [](const std::string& text) {
    return error_of<Error>([&] { parse_view_sequence_csv(text, "views.csv"); });
  };
  const std::string h = "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1,p_2\n";
  check_contains(parse(""), {"views.csv: empty file", "view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_{D-1}"});
  check_contains(parse("view,cam_w,cam_x,cam_y,cam_z\n"), {"views.csv:1: header: missing column \"p_0\""});
  check_contains(parse("view,cam_w,cam_x\n"), {"views.csv:1: header: missing column \"cam_y\""});
  check_contains(parse("view,w,x,y,z,p_0\n"), {"views.csv:1: header: column 2 is 'w'; expected \"cam_w\""});
  check_contains(parse("view,cam_w,cam_x,cam_y,cam_z,p_1,p_0\n"), {"views.csv:1: header: column 6 is 'p_1'; expected \"p_0\""});
  check_contains(parse("view,cam_w,cam_x,cam_y,cam_z,p_0,p_2\n"), {"views.csv:1: header: column 7 is 'p_2'; expected \"p_1\""});
  check_contains(parse("view,cam_w,cam_x,cam_y,cam_z,p_0,q\n"), {"views.csv:1: header: column 7 is 'q'; expected \"p_1\""});
  check_contains(parse(h), {"views.csv: no data rows"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.3,0.5\n1,1,0,0,0,0.2,-0.25,1.05\n"),
                 {"views.csv:3: column \"p_1\": -0.25 is negative (probabilities must be >= 0)"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.3,0.4\n"),
                 {"views.csv:2: columns \"p_0\"..\"p_2\": probabilities sum to 0.9 (expected 1 within 1e-6)"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.3,0.500002\n"), {"views.csv:2: columns \"p_0\"..\"p_2\": probabilities sum to 1.000002"});
  check_contains(parse(h + "0,1,0,0,0,NaN,0.5,0.5\n"), {"views.csv:2: column \"p_0\": 'NaN' is not finite"});
  check_contains(parse(h + "0,1,0,0,0,0.5,0.5,zero\n"), {"views.csv:2: column \"p_2\": 'zero' is not a number"});
  check_contains(parse(h + "0,0.5,0,0,0,0.2,0.3,0.5\n"),
                 {"views.csv:2: columns \"cam_w\",\"cam_x\",\"cam_y\",\"cam_z\": camera quaternion", "has norm 0.5"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.8\n"), {"views.csv:2: column \"p_2\": missing (expected 8 fields"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.3,0.5,0\n"), {"views.csv:2: column 9: unexpected extra field '0'"});
  check_contains(parse(h + "4,1,0,0,0,0.2,0.3,0.5\n4,1,0,0,0,0.2,0.3,0.5\n"), {"views.csv:3: column \"view\": 4 does not follow 4"});
  check_contains(parse(h + "x,1,0,0,0,0.2,0.3,0.5\n"), {"views.csv:2: column \"view\": 'x' is not a non-negative integer"});
  check_contains(parse(h + "0,1,0,0,0,0.2,0.3,0.5\n\n1,1,0,0,0,0.2,0.3,0.5\n"), {"views.csv:3: blank line inside the data"});
  // With many directions the message abbreviates the header.
  std::string wide = "view,cam_w,cam_x,cam_y,cam_z";
  for (int d = 0; d < 28; ++d) wide += ",p_" + std::to_string(d);
  check_contains(parse(wide + "\n0,1,0,0,0\n"),
                 {"views.csv:2: column \"p_0\": missing (expected 33 fields: view,cam_w,cam_x,cam_y,cam_z,p_0,...,p_27"});
}

TEST_CASE("malformed direction files: file, line and column") {
  const auto parse = [](const std::string& text) { return error_of<Error>([&] { parse_directions_csv(text, "dirs.csv"); }); };
  check_contains(parse(""), {"dirs.csv: empty file", "x,y,z"});
  check_contains(parse("x,y\n"), {"dirs.csv:1: header: missing column \"z\""});
  check_contains(parse("x,z,y\n"), {"dirs.csv:1: header: column 2 is 'z'; expected \"y\""});
  check_contains(parse("x,y,z\n"), {"dirs.csv: no data rows"});
  check_contains(parse("x,y,z\n0,0,1\n1,1,0\n"),
                 {"dirs.csv:3: columns \"x\",\"y\",\"z\": direction has norm 1.414213562", "within 1e-6"});
  check_contains(parse("x,y,z\n0,0,0\n"), {"dirs.csv:2:", "has norm 0"});
  check_contains(parse("x,y,z\n0,0,1.000002\n"), {"dirs.csv:2:", "has norm 1.000002"});
  check_contains(parse("x,y,z\n0,0,-inf\n"), {"dirs.csv:2: column \"z\": '-inf' is not finite"});
  check_contains(parse("x,y,z\n0,0\n"), {"dirs.csv:2: column \"z\": missing"});
}

TEST_CASE("file readers name the path") {
  TempDir dir;
  const fs::path bad = dir.path / "bad.csv";
  std::ofstream(bad) << "view,w,x,y,z\n1,1,0,0,0\n2,2,0,0,0\n";
  check_contains(error_of<Error>([&] { read_rotation_sequence_csv(bad); }), {(bad.string() + ":3: columns").c_str()});
  check_contains(error_of<Error>([&] { read_view_sequence_csv(bad); }), {(bad.string() + ":1: header: column 2 is 'w'").c_str()});
  check_contains(error_of<Error>([&] { read_directions_csv(dir.path / "missing.csv"); }), {"missing.csv: cannot open"});
}

TEST_CASE("writers refuse what the readers would reject, naming the row") {
  std::mt19937_64 rng(53);
  RotationSequence r = random_rotation_sequence(rng, 5);
  r.views[3] = r.views[2];
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(r); }), {"row 3", "does not follow"});
  r = random_rotation_sequence(rng, 5);
  r.orientations[2] = Quaternion{2, 0, 0, 0};
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(r); }), {"row 2", "has norm 2"});
  r.orientations.pop_back();
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(r); }), {"4 orientations for 5 views"});
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(RotationSequence{}); }), {"no rows"});

  ViewSequence v = random_view_sequence(rng, 4, 3);
  v.probabilities[4] += 0.1;
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"row 1", "probabilities sum to 1.1"});
  v = random_view_sequence(rng, 4, 3);
  v.probabilities[1] = -v.probabilities[1];
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"row 0", "p_1 = -"});
  v = random_view_sequence(rng, 4, 3);
  v.cameras[3] = Quaternion{0, 0, 0, 0};
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"row 3", "camera quaternion has norm 0"});
  v.probabilities.pop_back();
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"11 probabilities for 4 views and D = 3"});
  v.direction_count = 0;
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"direction_count is 0"});

  const std::vector<Eigen::Vector3d> dirs = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 1, 0)};
  check_contains(invalid_argument_of([&] { format_directions_csv(dirs); }), {"direction 1", "has norm 1.41"});
}

// --- motion columns u_w,u_x,u_y,u_z (moving objects) ---------------------------------------------

TEST_CASE("motion columns round-trip bit for bit in both sequences and are found by name anywhere") {
  std::mt19937_64 rng(53);
  RotationSequence seq = random_rotation_sequence(rng, 12);
  for (std::size_t i = 0; i < seq.size(); ++i) seq.motions.push_back(random_quaternion(rng));
  const std::string text = format_rotation_sequence_csv(seq);
  CHECK(text.rfind("view,w,x,y,z,u_w,u_x,u_y,u_z\n", 0) == 0);
  const RotationSequence back = parse_rotation_sequence_csv(text, "mem");
  REQUIRE(back.motions.size() == seq.size());
  for (std::size_t i = 0; i < seq.size(); ++i) CHECK(same_bits(back.motions[i], seq.motions[i]));
  CHECK(format_rotation_sequence_csv(back) == text);

  ViewSequence views = random_view_sequence(rng, 9, 3);
  for (std::size_t i = 0; i < views.size(); ++i) views.motions.push_back(random_quaternion(rng));
  const std::string view_text = format_view_sequence_csv(views);
  CHECK(view_text.rfind("view,cam_w,cam_x,cam_y,cam_z,p_0,p_1,p_2,u_w,u_x,u_y,u_z\n", 0) == 0);
  const ViewSequence view_back = parse_view_sequence_csv(view_text, "mem");
  CHECK(view_back.direction_count == 3);
  REQUIRE(view_back.motions.size() == views.size());
  for (std::size_t i = 0; i < views.size(); ++i) CHECK(same_bits(view_back.motions[i], views.motions[i]));
  CHECK(format_view_sequence_csv(view_back) == view_text);

  // Any position and order: u columns first, shuffled, and between the fixed columns.
  const RotationSequence moved = parse_rotation_sequence_csv(
      "u_z,view,u_x,w,x,u_w,y,z,u_y\n0.6,0,0,1,0,0.8,0,0,0\n0,1,0,0,1,1,0,0,0\n", "moved");
  REQUIRE(moved.size() == 2);
  CHECK(moved.views[1] == 1);
  CHECK(moved.orientations[1].x == 1);
  CHECK(moved.motions[0].w == 0.8);
  CHECK(moved.motions[0].z == 0.6);
  CHECK(moved.motions[1].w == 1);
  const ViewSequence view_moved =
      parse_view_sequence_csv("view,u_w,u_x,u_y,u_z,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n3,1,0,0,0,1,0,0,0,0.5,0.5\n", "v");
  CHECK(view_moved.direction_count == 2);
  CHECK(view_moved.probabilities_of(0)[1] == 0.5);
  // Without the columns nothing changes: no motions, and the writer writes none.
  const RotationSequence still = parse_rotation_sequence_csv("view,w,x,y,z\n0,1,0,0,0\n", "still");
  CHECK(still.motions.empty());
  CHECK(format_rotation_sequence_csv(still) == "view,w,x,y,z\n0,1,0,0,0\n");
}

TEST_CASE("the first row's motion may be left empty, every other one must be a unit quaternion") {
  const RotationSequence s = parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0,,,,\n"
                                                         "1,1,0,0,0,0,1,0,0\n", "first");
  REQUIRE(s.motions.size() == 2);
  CHECK(s.motions[0].w == 1);
  CHECK(s.motions[0].x == 0);
  CHECK(s.motions[1].x == 1);
  check_contains(error_of<Error>([] {
                   parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0,,,,\n1,1,0,0,0,,,,\n", "f");
                 }),
                 {"f:3:", "column \"u_w\"", "empty"});
  check_contains(error_of<Error>([] {
                   parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0,1,0,0,0\n1,1,0,0,0,2,0,0,0\n", "f");
                 }),
                 {"f:3:", "\"u_w\",\"u_x\",\"u_y\",\"u_z\"", "motion quaternion", "norm 2", "expected a unit quaternion"});
  check_contains(error_of<Error>([] {
                   parse_view_sequence_csv("view,cam_w,cam_x,cam_y,cam_z,p_0,u_w,u_x,u_y,u_z\n0,1,0,0,0,1,1,0,0,0\n"
                                           "1,1,0,0,0,1,nan,0,0,0\n", "v");
                 }),
                 {"v:3:", "column \"u_w\"", "nan"});
  // A half-empty first row is not "left empty".
  check_contains(error_of<Error>([] {
                   parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0,1,,,\n", "f");
                 }),
                 {"f:2:", "column \"u_x\""});
}

TEST_CASE("motion headers: all four columns or none, each once, the other columns as before") {
  check_contains(error_of<Error>([] { parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x\n0,1,0,0,0,1,0\n", "h"); }),
                 {"h:1:", "motion columns \"u_y\",\"u_z\" missing", "all four columns or none"});
  check_contains(error_of<Error>([] { parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y\n0,1,0,0,0,1,0,0\n", "h"); }),
                 {"h:1:", "motion column \"u_z\" missing"});
  check_contains(error_of<Error>([] {
                   parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z,u_x\n0,1,0,0,0,1,0,0,0,0\n", "h");
                 }),
                 {"h:1:", "\"u_x\" appears twice", "columns 7 and 10"});
  // The fixed columns are still checked, at their own positions in the file.
  check_contains(error_of<Error>([] { parse_rotation_sequence_csv("u_w,u_x,u_y,u_z,view,w,x,q,z\n1,0,0,0,0,1,0,0,0\n", "h"); }),
                 {"h:1:", "column 8 is 'q'", "expected \"y\""});
  check_contains(error_of<Error>([] { parse_view_sequence_csv("view,cam_w,cam_x,cam_y,cam_z,u_w,u_x,u_y,u_z\n", "h"); }),
                 {"h:1:", "missing column \"p_0\""});
  // A data row needs every column of the header, motion columns included.
  check_contains(error_of<Error>([] { parse_rotation_sequence_csv("view,w,x,y,z,u_w,u_x,u_y,u_z\n0,1,0,0,0\n", "h"); }),
                 {"h:2:", "column \"u_w\": missing", "view,w,x,y,z,u_w,u_x,u_y,u_z"});
}

TEST_CASE("the writers refuse motions that the readers would reject") {
  RotationSequence s;
  s.views = {0, 1};
  s.orientations = {Quaternion{}, Quaternion{}};
  s.motions = {Quaternion{}};
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(s); }),
                 {"1 motions for 2 views", "none, or one per view"});
  s.motions = {Quaternion{}, Quaternion{0.5, 0, 0, 0}};
  check_contains(invalid_argument_of([&] { format_rotation_sequence_csv(s); }), {"row 1 (view 1)", "motion quaternion", "norm 0.5"});
  ViewSequence v;
  v.direction_count = 1;
  v.views = {0};
  v.cameras = {Quaternion{}};
  v.probabilities = {1.0};
  v.motions = {Quaternion{}, Quaternion{}};
  check_contains(invalid_argument_of([&] { format_view_sequence_csv(v); }), {"2 motions for 1 views"});
}
