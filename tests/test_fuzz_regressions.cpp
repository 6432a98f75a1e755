// Regression tests for what the fuzzers (tests/fuzz) and the CLI bad-input matrix
// (test_cli_bad_input.cpp) found; docs/RELIABILITY.md lists each finding and its fix. Every input
// here also lives in the fuzz seed corpus, so the fuzz build replays it too.
#include "bmm/experiments/sweep.hpp"
#include "bmm/io/bingham_json.hpp"
#include "bmm/io/mixture_json.hpp"
#include "bmm/io/samples_csv.hpp"
#include "bmm/io/sequence.hpp"
#include "bmm/io/text.hpp"
#include "bmm/models/mixture.hpp"

#include "error_of.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <string>
#include <vector>

namespace {

using bmm::test::error_of;

bool printable(const std::string& s) {
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c < 0x20 || c >= 0x7f) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("fuzz finding 1: format_json rejects an out-of-range literal with io::Error") {
  // nlohmann reports 1e400 as out_of_range (406), not parse_error: it escaped as a foreign exception.
  const std::string e = error_of<bmm::io::Error>([] { (void)bmm::io::format_json("[1, 1e400]"); });
  CHECK(e.find("format_json") != std::string::npos);
  CHECK(e.find("1e400") != std::string::npos);
  CHECK_THROWS_AS((void)bmm::io::format_json("1e400"), std::invalid_argument);
}

TEST_CASE("bad-input finding: bytes of binary files are escaped in messages, huge fields cut") {
  const std::string binary("\x7f" "ELF\x02\x01\x01\0\x1b[2J\xff\xfe", 14);
  const std::string csv_header = error_of<bmm::io::Error>([&] { (void)bmm::io::parse_samples_csv(binary + "\n1\n", "b.csv"); });
  CHECK(csv_header.rfind("b.csv:1: header: unknown column '\\x7FELF\\x02\\x01\\x01\\x00\\x1B[2J\\xFF\\xFE'", 0) == 0);
  CHECK(printable(csv_header));

  const std::string cell = error_of<bmm::io::Error>([&] { (void)bmm::io::parse_samples_csv("w,x,y,z\n1,0,0," + binary + "\n", "b.csv"); });
  CHECK(cell.rfind("b.csv:2: column \"z\": '\\x7FELF", 0) == 0);
  CHECK(printable(cell));

  const std::string extra = error_of<bmm::io::Error>(
      [&] { (void)bmm::io::parse_rotation_sequence_csv("view,w,x,y,z\n0,1,0,0,0," + binary + "\n", "r.csv"); });
  CHECK(extra.find("r.csv:2: column 6: unexpected extra field '\\x7FELF") == 0);
  CHECK(printable(extra));

  // A 4 MiB field: the message quotes 40 bytes of it and says how long it was.
  const std::string huge(4u << 20, '7');
  const std::string big = error_of<bmm::io::Error>([&] { (void)bmm::io::parse_directions_csv("x,y,z\n0,0," + huge + "\n", "d.csv"); });
  CHECK(big.rfind("d.csv:2: column \"z\": '7777777777777777777777777777777777777777... (4194304 bytes)' is out of range",
                  0) == 0);
  CHECK(big.size() < 200);

  const std::string json = error_of<bmm::io::Error>([&] { (void)bmm::io::parse_bingham_json(binary, "b.json"); });
  CHECK(json.rfind("b.json: parse error at line 1, column 1", 0) == 0);
  CHECK(printable(json));
  const std::string long_string =
      error_of<bmm::io::Error>([&] { (void)bmm::io::parse_bingham_json("{\"kappa\": \"" + std::string(1u << 20, 'a'), "b.json"); });
  CHECK(long_string.size() < 400);
}

TEST_CASE("bad-input finding: an empty Bingham JSON file is called empty") {
  for (const char* text : {"", " \n\t\r\n"}) {
    const std::string e = error_of<bmm::io::Error>([&] { (void)bmm::io::parse_bingham_json(text, "b.json"); });
    CHECK(e.rfind("b.json: empty file (expected {\"kappa\"", 0) == 0);
  }
}

TEST_CASE("fuzz finding 2: mixture weights whose sum overflows are rejected, not zeroed") {
  // Each weight finite, the sum +inf: dividing by it left every weight 0 and log_density -inf
  // everywhere, silently. Now std::invalid_argument; the log-weight form handles such weights.
  const std::vector<bmm::Bingham> two(2);
  CHECK_THROWS_WITH_AS((void)bmm::BinghamMixture::from_unnormalized({1e308, 1e308}, two),
                       doctest::Contains("overflows"), std::invalid_argument);
  bmm::BinghamMixture m;
  CHECK_THROWS_AS(m.assign_unnormalized(std::vector<double>{1.7e308, 1.7e308}, two), std::invalid_argument);
  const auto ok = bmm::BinghamMixture::from_log_weights(std::vector<double>{std::log(1e308), std::log(1e308)}, two);
  CHECK(ok.weight(0) == doctest::Approx(0.5).epsilon(1e-15));
  CHECK(ok.weight(1) == doctest::Approx(0.5).epsilon(1e-15));
  // The largest sums that do not overflow still normalize.
  const auto big = bmm::BinghamMixture::from_unnormalized({8e307, 8e307}, two);
  CHECK(big.weight(0) == 0.5);
}

TEST_CASE("fuzz finding 3: the sweep config reader rejects an out-of-range literal with invalid_argument") {
  // read_sweep_config caught parse_error only; nlohmann's out_of_range (406) for a literal beyond the
  // double range escaped and terminated `bmm sweep --config`. The fuzzer's input is kept in the corpus
  // (tests/fuzz/corpus/sweep_config/regression_number_overflow.json); this is its essence.
  const auto sweep_error = [](const std::string& text,
                               bmm::test::CallSite where = {__builtin_FILE(), __builtin_LINE()}) {
    return bmm::test::invalid_argument_of([&] { (void)bmm::read_sweep_config(text, "grid.json", bmm::table1_grid()); },
                                          where);
  };
  const std::string e = sweep_error("{\"particles\": [3006666E666666]}");
  CHECK(e.rfind("grid.json: not valid JSON (number out of range", 0) == 0);
  CHECK(e.find("[json.exception") == std::string::npos);
  CHECK(printable(e));
  // A binary byte in the quoted token stays printable.
  const std::string binary = sweep_error(std::string("{\"kappa\": [1e999\x0e\x00]}", 20));
  CHECK(binary.rfind("grid.json: not valid JSON (", 0) == 0);
  CHECK(printable(binary));
  // The mixture reader shares the message (and escapes quoted bytes, as the Bingham reader does).
  const std::string mixture = error_of<bmm::io::Error>([] { (void)bmm::io::parse_mixture_json("{\"components\": [\x01", "m.json"); });
  CHECK(mixture.rfind("m.json: ", 0) == 0);
  CHECK(printable(mixture));
}
