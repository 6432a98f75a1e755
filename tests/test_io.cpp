// io layer: Bingham JSON and sample CSV readers/writers, strict number parsing, JSON formatting.
//
// Writers must round-trip bit for bit; every malformed input must raise io::Error (a
// std::invalid_argument) whose message names the source, the place (line/column/field) and the
// problem — each case checks the message for those words.
#include "bmm/io/bingham_json.hpp"
#include "bmm/io/samples_csv.hpp"
#include "bmm/io/text.hpp"

#include "error_of.hpp"
#include "temp_dir.hpp"
#include "test_support.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <Eigen/QR>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using bmm::Bingham;
using bmm::Quaternion;

namespace {

using bmm::test::check_contains;
using bmm::test::error_of;
using bmm::test::random_basis;
using bmm::test::TempDir;

const char* kIdentityV = R"([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])";

std::string bingham_text(const std::string& kappa, const std::string& V) {
  return R"({"kappa": )" + kappa + R"(, "V": )" + V + "}";
}

}  // namespace

TEST_CASE("strict numbers: the whole token, finite, std::from_chars grammar") {
  using bmm::io::parse_double;
  using bmm::io::ParseStatus;
  CHECK(parse_double("0.25").value == 0.25);
  CHECK(parse_double("-1e-3").value == -1e-3);
  CHECK(parse_double("+2").value == 2.0);  // a leading '+' is accepted (other tools write it)
  CHECK(parse_double("4.9e-324").value == 4.9e-324);
  CHECK(parse_double("").status == ParseStatus::empty);
  for (const char* bad : {"abc", "1.5x", "1e", " 1", "1 ", "0x10", "+-1", "+", "1,5", "--1"})
    CHECK_MESSAGE(parse_double(bad).status == ParseStatus::invalid, bad);
  for (const char* bad : {"nan", "inf", "-inf", "infinity", "NaN"})
    CHECK_MESSAGE(parse_double(bad).status == ParseStatus::not_finite, bad);
  CHECK(parse_double("1e400").status == ParseStatus::out_of_range);
  CHECK(parse_double("1e-400").status == ParseStatus::out_of_range);

  using bmm::io::parse_uint64;
  CHECK(parse_uint64("18446744073709551615").value == UINT64_MAX);
  CHECK(parse_uint64("18446744073709551616").status == ParseStatus::out_of_range);
  for (const char* bad : {"-1", "+1", "1.0", "1e3", "12a", " 1"})
    CHECK_MESSAGE(parse_uint64(bad).status == ParseStatus::invalid, bad);

  const auto list = bmm::io::parse_double_list(" -1, -2.5 ,0", 3, "--kappa");
  CHECK(list == std::vector<double>{-1, -2.5, 0});
  check_contains(error_of<bmm::io::Error>([] { bmm::io::parse_double_list("1,x,3", 3, "--kappa"); }),
                 {"--kappa", "item 2", "'x' is not a number"});
  check_contains(error_of<bmm::io::Error>([] { bmm::io::parse_double_list("1,2", 3, "--kappa"); }),
                 {"--kappa", "expected 3", "got 2"});
  check_contains(error_of<bmm::io::Error>([] { bmm::io::parse_double_list("1,,3", 3, "--kappa"); }), {"item 2", "empty"});
  check_contains(error_of<bmm::io::Error>([] { bmm::io::parse_double_list("1,inf,3", 3, "--kappa"); }), {"item 2", "not finite"});
}

TEST_CASE("format_json keeps member order and every double's bits") {
  const std::vector<double> values = {0.1, 1.0 / 3.0, -2.0 / 7.0, 1e-300, 4.9e-324, 1.7976931348623157e308,
                                      -0.0, 123456789.123456789, std::nextafter(1.0, 2.0)};
  nlohmann::ordered_json j;
  j["z"] = values;
  j["a"] = {{"nested", {1, 2}}, {"m", {{1.5, 2.5}, {3.5, 4.5}}}};
  const std::string text = bmm::io::format_json(j.dump());
  const auto back = nlohmann::ordered_json::parse(text);
  CHECK(back.begin().key() == "z");
  for (std::size_t i = 0; i < values.size(); ++i) {
    const double v = back["z"][i].get<double>();
    CHECK_MESSAGE(std::signbit(v) == std::signbit(values[i]), i);
    CHECK_MESSAGE(v == values[i], i);
  }
  CHECK(back["a"]["m"][1][0].get<double>() == 3.5);
  // Arrays of scalars stay on one line.
  CHECK(text.find("[1, 2]") != std::string::npos);
  CHECK(text.back() == '\n');
  CHECK_THROWS_AS(bmm::io::format_json("{"), bmm::io::Error);
}

TEST_CASE("Bingham JSON: write then read is exact") {
  std::mt19937_64 rng(20240611);
  for (int trial = 0; trial < 20; ++trial) {
    std::uniform_real_distribution<double> conc(-2000.0, 0.0);
    const Eigen::Vector3d kappa(conc(rng), conc(rng), conc(rng));
    const Bingham b(kappa, random_basis(rng));
    const std::string text = bmm::io::format_bingham_json(b);
    const Bingham back = bmm::io::parse_bingham_json(text, "trial");
    // The text holds every bit: the writer's numbers are K and V exactly, plus the mode (v4) and log F.
    const auto j = nlohmann::json::parse(text);
    Eigen::Vector3d text_kappa;
    Eigen::Matrix4d text_V;
    for (int i = 0; i < 3; ++i) text_kappa[i] = j["kappa"][i].get<double>();
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) text_V(r, c) = j["V"][c][r].get<double>();
    CHECK(text_kappa == b.kappa());
    CHECK(text_V == b.basis());
    CHECK(j["logF"].get<double>() == b.log_normalizer());
    for (int c = 0; c < 4; ++c) CHECK(j["mode"][c].get<double>() == b.mode()[c]);
    // The reader hands exactly those numbers to the Bingham constructor. (The constructor
    // re-orthonormalizes V, which may move its last bits, so the re-read basis is compared with the
    // constructor applied to the text's numbers, and with the original to 1e-15.)
    const Bingham direct(text_kappa, text_V);
    CHECK(back.kappa() == b.kappa());
    CHECK(back.basis() == direct.basis());
    CHECK((back.basis() - b.basis()).cwiseAbs().maxCoeff() <= 1e-15);
    CHECK(back.log_normalizer() == b.log_normalizer());
  }
  // Extra numbers requested by the caller come after the Bingham fields.
  const std::string with_extra = bmm::io::format_bingham_json(Bingham(), {{"log_integral", -1.25}});
  CHECK(nlohmann::json::parse(with_extra)["log_integral"].get<double>() == -1.25);
  CHECK(with_extra.find("\"logF\"") < with_extra.find("\"log_integral\""));
}

TEST_CASE("Bingham JSON: the documented layout, V as columns, unknown fields ignored") {
  // v4 (the mode) = (0, 0, 0, 1) for this V: V[3] is the 4th COLUMN, not the 4th row.
  const std::string V = R"([[0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 1]])";
  const Bingham b = bmm::io::parse_bingham_json(
      R"({"comment": "ignored", "kappa": [-3, -2, -1], "V": )" + V + R"(, "logF": 123, "extra": {"x": [1]}})");
  CHECK(b.kappa() == Eigen::Vector3d(-3, -2, -1));
  CHECK(b.basis().col(0) == Eigen::Vector4d(0, 1, 0, 0));
  CHECK(b.basis().col(2) == Eigen::Vector4d(1, 0, 0, 0));
  CHECK(b.mode() == Eigen::Vector4d(0, 0, 0, 1));
  // A stale "logF" in the input is ignored: the value comes from K.
  CHECK(b.log_normalizer() != 123);
  // Integers and reals are both numbers; whitespace and newlines anywhere.
  CHECK_NOTHROW(bmm::io::parse_bingham_json("\n{ \"kappa\" : [ 0 , -0.5 , -1e1 ] ,\n \"V\" :" +
                                            std::string(kIdentityV) + " }\n"));
}

TEST_CASE("Bingham JSON: each malformed input names the source and the problem") {
  using bmm::io::parse_bingham_json;
  const auto error = [](const std::string& text) { return error_of<bmm::io::Error>([&] { parse_bingham_json(text, "B.json"); }); };

  check_contains(error(""), {"B.json: ", "empty file"});
  check_contains(error("   \n"), {"B.json: ", "empty file"});
  check_contains(error("{\"kappa\": [-1, -2, -3],\n \"V\": [[1,0,0,0],\n [0,1,0,0] [0,0,1,0]]}"),
                 {"B.json: ", "parse error at line 3, column"});
  check_contains(error(R"({"kappa": [NaN, 0, 0], "V": [])"), {"B.json: ", "parse error"});
  check_contains(error(R"([1, 2])"), {"B.json: ", "expected a JSON object", "got an array"});
  check_contains(error(bingham_text("[-1, -2]", kIdentityV)),
                 {"B.json: field \"kappa\" must be an array of 3 numbers, got 2"});
  check_contains(error(bingham_text("-1", kIdentityV)), {"field \"kappa\"", "got a number"});
  check_contains(error(bingham_text(R"([-1, "a", 0])", kIdentityV)), {"field \"kappa\"", "got a string at index 1"});
  check_contains(error(bingham_text("[-1, -2, -1e400]", kIdentityV)),
                 {"B.json: ", "number out of range", "1e400"});
  check_contains(error(R"({"V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})"),
                 {"B.json: ", "missing field \"kappa\""});
  check_contains(error(R"({"kappa": [-1, -2, -3]})"), {"B.json: ", "missing field \"V\""});
  check_contains(error(bingham_text("[-1, -2, -3]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]")),
                 {"B.json: ", "field \"V\" must be an array of 4", "got 3"});
  check_contains(error(bingham_text("[-1, -2, -3]", "[[1, 0, 0, 0], [0, 1, 0], [0, 0, 1, 0], [0, 0, 0, 1]]")),
                 {"B.json: ", "V[1] must be an array of 4 numbers, got 3"});
  check_contains(error(bingham_text("[-1, -2, -3]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1.3, 0], [0, 0, 0, 1]]")),
                 {"B.json: ", "V[2] has norm 1.3"});
  check_contains(error(bingham_text("[-1, -2, -3]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1e999]]")),
                 {"B.json: ", "number out of range", "1e999"});
  // What the Bingham constructor rejects, with the file name in front of its message.
  const std::string positive = error(bingham_text("[-1, -2, 3]", kIdentityV));
  CHECK(positive.rfind("B.json: ", 0) == 0);
  check_contains(positive, {"<= 0"});
  // Unit columns that are not orthogonal: v4 = (0, 0.6, 0, 0.8) overlaps v2.
  const std::string skew =
      error(bingham_text("[-1, -2, -3]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0.6, 0, 0.8]]"));
  CHECK(skew.rfind("B.json: ", 0) == 0);
  check_contains(skew, {"orthonormal"});
}

TEST_CASE("Bingham JSON files: write, read, and name the file in errors") {
  TempDir dir;
  std::mt19937_64 rng(7);
  const Bingham b(Eigen::Vector3d(-50, -4.5, -0.125), random_basis(rng));
  const fs::path path = dir.path / "B.json";
  bmm::io::write_bingham_json(path, b);
  const Bingham back = bmm::io::read_bingham_json(path);
  CHECK(back.kappa() == b.kappa());
  CHECK((back.basis() - b.basis()).cwiseAbs().maxCoeff() <= 1e-15);

  check_contains(error_of<bmm::io::Error>([&] { bmm::io::read_bingham_json(dir.path / "missing.json"); }),
                 {"missing.json", "cannot open", "No such file"});
  check_contains(error_of<bmm::io::Error>([&] { bmm::io::read_bingham_json(dir.path); }), {"is a directory"});
  {
    std::ofstream(dir.path / "bad.json") << "{\"kappa\": [-1, -2, -3], \"V\": [}";
  }
  check_contains(error_of<bmm::io::Error>([&] { bmm::io::read_bingham_json(dir.path / "bad.json"); }),
                 {"bad.json: parse error at line 1, column"});
  check_contains(error_of<bmm::io::Error>([&] { bmm::io::write_bingham_json(dir.path / "no-such-dir" / "B.json", b); }),
                 {"no-such-dir", "cannot write"});
}

TEST_CASE("sample CSV: write then read is exact, with and without weights") {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> uniform(0.0, 10.0);
  bmm::QuaternionArray<double> q;
  std::vector<double> weights;
  for (int i = 0; i < 1000; ++i) {
    q.push_back(Quaternion(normal(rng), normal(rng), normal(rng), normal(rng)).normalized());
    weights.push_back(i % 10 == 0 ? 0.0 : uniform(rng));
  }
  for (const bool weighted : {false, true}) {
    const std::span<const double> w = weighted ? std::span<const double>(weights) : std::span<const double>();
    const std::string text = bmm::io::format_samples_csv(q, w);
    CHECK(text.rfind(weighted ? "w,x,y,z,weight\n" : "w,x,y,z\n", 0) == 0);
    const bmm::io::SampleSet back = bmm::io::parse_samples_csv(text, "s.csv");
    REQUIRE(back.samples.size() == q.size());
    for (std::size_t i = 0; i < q.size(); ++i) CHECK(back.samples[i] == q[i]);
    CHECK(back.weights == (weighted ? weights : std::vector<double>{}));
    // The stream writer writes the same bytes.
    std::ostringstream stream;
    bmm::io::write_samples_csv(stream, q, w);
    CHECK(stream.str() == text);
  }
  // 17 significant digits, as %.17g.
  bmm::QuaternionArray<double> one;
  one.push_back({0.1, 0.0, 0.0, std::sqrt(1 - 0.01)});
  const std::string line = bmm::io::format_samples_csv(one).substr(8);
  char expected[128];
  std::snprintf(expected, sizeof expected, "%.17g,0,0,%.17g\n", 0.1, std::sqrt(1 - 0.01));
  CHECK(line == expected);
  CHECK_THROWS_AS(bmm::io::format_samples_csv(one, std::vector<double>{1, 2}), std::invalid_argument);

  TempDir dir;
  bmm::io::write_samples_csv(dir.path / "s.csv", q, weights);
  const auto from_file = bmm::io::read_samples_csv(dir.path / "s.csv");
  CHECK(from_file.samples.size() == q.size());
  CHECK(from_file.weights == weights);
  check_contains(error_of<bmm::io::Error>([&] { bmm::io::read_samples_csv(dir.path / "none.csv"); }), {"none.csv", "cannot open"});
}

TEST_CASE("sample CSV: columns by name, whitespace, CRLF, BOM, trailing blank lines") {
  const std::string text =
      "\xEF\xBB\xBF weight ,\tz, y ,x,w\r\n"
      "2, 0.8 ,0,\t0.6 ,0\r\n"
      " 0.5,0,0,0,1\r\n"
      "\r\n"
      "   \n"
      "\n";
  const auto set = bmm::io::parse_samples_csv(text);
  REQUIRE(set.samples.size() == 2);
  CHECK(set.samples[0] == Quaternion(0, 0.6, 0, 0.8));
  CHECK(set.samples[1] == Quaternion(1, 0, 0, 0));
  CHECK(set.weights == std::vector<double>{2, 0.5});
  // No weight column: no weights; |q| within 1e-6 of 1 is accepted as is.
  const auto plain = bmm::io::parse_samples_csv("w,x,y,z\n1.0000005,0,0,0");
  CHECK(plain.weights.empty());
  CHECK(plain.samples[0].w == 1.0000005);
}

TEST_CASE("sample CSV: each malformed input names file, line, column and problem") {
  const auto error = [](const std::string& text) {
    return error_of<bmm::io::Error>([&] { bmm::io::parse_samples_csv(text, "samples.csv"); });
  };
  const std::string header = "w,x,y,z\n";
  const std::string good = "1,0,0,0\n";

  check_contains(error(""), {"samples.csv: empty file"});
  check_contains(error(" \n\n"), {"samples.csv: empty file"});
  check_contains(error(header), {"samples.csv: no data rows"});
  check_contains(error(header + "\n\n"), {"samples.csv: no data rows"});
  check_contains(error(header + good + "1,0,abc,0\n"), {"samples.csv:3: column \"y\": 'abc' is not a number"});
  check_contains(error(header + "1.5x,0,0,0\n"), {"samples.csv:2: column \"w\": '1.5x' is not a number"});
  check_contains(error(header + "1,,0,0\n"), {"samples.csv:2: column \"x\": empty value"});
  check_contains(error(header + good + good + "1,0,0\n"), {"samples.csv:4: expected 4 fields", "got 3"});
  check_contains(error(header + "1,0,0,0,0\n"), {"samples.csv:2: expected 4 fields", "got 5"});
  check_contains(error(header + "nan,0,0,0\n"), {"samples.csv:2: column \"w\": 'nan' is not finite"});
  check_contains(error(header + "1,0,0,-inf\n"), {"samples.csv:2: column \"z\": '-inf' is not finite"});
  check_contains(error(header + "1,0,0,1e400\n"), {"samples.csv:2: column \"z\"", "out of range"});
  check_contains(error(header + "1,0,0,0.5\n"), {"samples.csv:2: ", "norm 1.118", "unit quaternion"});
  check_contains(error(header + "1.000002,0,0,0\n"), {"samples.csv:2: ", "norm 1.000002"});
  check_contains(error("w,x,y,z,weight\n1,0,0,0,1\n1,0,0,0,-0.5\n"),
                 {"samples.csv:3: column \"weight\": -0.5 is negative"});
  check_contains(error("w,x,y,z,weight\n1,0,0,0,nan\n"), {"samples.csv:2: column \"weight\"", "not finite"});
  check_contains(error("w,x,y\n1,0,0\n"), {"samples.csv:1: header: missing column \"z\""});
  check_contains(error("w,x,y,q\n1,0,0,0\n"), {"samples.csv:1: header: unknown column 'q'"});
  check_contains(error("1,0,0,0\n"), {"samples.csv:1: header: unknown column '1'"});
  check_contains(error("w,x,y,z,w\n1,0,0,0,1\n"), {"samples.csv:1: header", "\"w\" appears twice"});
  check_contains(error("\nw,x,y,z\n1,0,0,0\n"), {"samples.csv:1: blank line where the header was expected"});
  check_contains(error(header + good + "\n" + good), {"samples.csv:3: blank line inside the data"});
}
