// The bad-input matrix of the bmm tool: for every subcommand that reads input, every kind of
// bad value — NaN and Inf anywhere, non-unit and zero quaternions, non-orthonormal bases, positive or
// NaN concentrations, weights that are negative or do not sum to one, empty, truncated, binary and
// huge files, wrong column counts, unknown flags — must give
//   - exit status 2,
//   - exactly one line on stderr, "bmm <cmd>: error: ...", short and printable (no raw bytes of a
//     binary file, no megabytes of a huge one), naming what is wrong and, for files, the file and the
//     line (CSV: "FILE:LINE: column ...") or the line and column (JSON syntax) or the field (JSON
//     values: "V[1]", "k1"),
//   - nothing on stdout (stdout goes to a file here: it must stay empty, no partial result).
// The tool has no -o/--output flag: results go to stdout, so "no partial output file" is the empty
// stdout file checked for every case, and for synth (the one command that writes files, into
// --out-dir) that the directory is not created.
#include <doctest/doctest.h>
#include "cli_process.hpp"

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace {

using bmm::test::check_fails;
using bmm::test::command_line;
using bmm::test::TempDir;

struct Case {
  std::vector<std::string> args;                               // "@name" = the path of file `name`
  std::vector<std::string> words;                              // each must appear on stderr
  std::vector<std::pair<std::string, std::string>> files = {};  // name, content; "name/" = a directory
  std::vector<std::string> must_not_exist = {};                 // outputs that must not be left behind
};

const std::string kIdentityV = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
const std::string kGoodBingham = R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + "}";
const std::string kGoodSequence = "view,w,x,y,z\n0,1,0,0,0\n1,0.70710678118654757,0,0,0.70710678118654746\n";
const std::string kGoodDirections = "x,y,z\n0,0,1\n1,0,0\n";
const std::string kGoodViews = "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n0,1,0,0,0,0.25,0.75\n";
// Bytes of no text format: NUL, control characters, invalid UTF-8, an ELF-like start.
const std::string kBinary = std::string("\x7f" "ELF\x02\x01\x01\0\0\0\x1b[2J\xff\xfe\x80\x01,\x02\n\x03\0\x04", 24);

// Every case: exit 2, empty stdout, one short printable error line with the words (check_fails), and
// no output left behind.
void check_case(const Case& c) {
  TempDir dir;
  for (const auto& [name, content] : c.files) {
    if (name.back() == '/') std::filesystem::create_directories(dir.path / name);
    else dir.write(name, content);
  }
  std::vector<std::string> args;
  for (const auto& a : c.args) args.push_back(a.size() > 1 && a[0] == '@' ? dir.file(a.substr(1)) : a);
  check_fails(dir, args, "bmm", c.words);
  INFO(command_line(c.args));
  for (const auto& f : c.must_not_exist)
    CHECK_MESSAGE(!std::filesystem::exists(dir.path / f), "partial output left behind: " << f);
}

void check_cases(const std::vector<Case>& cases) {
  for (const Case& c : cases) check_case(c);
}

std::string bingham(const std::string& kappa, const std::string& V = kIdentityV) {
  return R"({"kappa": )" + kappa + R"(, "V": )" + V + "}";
}

// The Bingham JSON cases, for a command whose file argument is `place`d by `make_args`.
std::vector<Case> bingham_file_cases(const std::function<std::vector<std::string>(const std::string&)>& make_args) {
  const std::string big(8u << 20, ' ');  // 8 MiB of blanks before a truncated document
  std::string long_array = R"({"kappa": [)";
  for (int i = 0; i < 500000; ++i) long_array += "-1, ";
  long_array += R"(-1], "V": )" + kIdentityV + "}";
  std::vector<std::pair<std::string, std::vector<std::string>>> files = {
      // name, content -> words
      {bingham("[NaN, -2, -1]"), {"b.json", "line 1, column"}},
      {bingham("[-3, Infinity, -1]"), {"b.json", "line 1, column"}},
      {bingham("[-3, -1e400, -1]"), {"b.json", "out of range"}},
      {bingham(R"(["nan", -2, -1])"), {"b.json", "\"kappa\"", "a string"}},
      {bingham("[-3, -2, 1]"), {"b.json", "k3", "positive"}},
      {bingham("[0.5, 0, 0]"), {"b.json", "k1", "positive"}},
      {bingham("[-3, -2, -1]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0.6, 0, 0.8]]"),
       {"b.json", "not orthonormal", "v2", "v4"}},
      {bingham("[-3, -2, -1]", "[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]"), {"b.json", "V[0]", "norm 2"}},
      {bingham("[-3, -2, -1]", "[[0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]"), {"b.json", "V[0]", "norm 0"}},
      {bingham("[-3, -2, -1]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, NaN]]"), {"b.json", "line 1, column"}},
      {bingham("[-3, -2]"), {"b.json", "\"kappa\"", "3 numbers", "got 2"}},
      {bingham("[-3, -2, -1]", "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0]]"), {"b.json", "\"V\"", "got 3"}},
      {bingham("[-3, -2, -1]", "[[1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]"), {"b.json", "V[0]", "got 3"}},
      {R"({"kappa": [-3, -2, -1]})", {"b.json", "missing field \"V\""}},
      {"[1, 2, 3]", {"b.json", "expected a JSON object"}},
      {"", {"b.json", "empty"}},
      {"  \n\t\n", {"b.json", "empty"}},
      {kGoodBingham.substr(0, 30), {"b.json", "line 1, column"}},
      {kBinary, {"b.json", "line 1, column"}},
      {big + kGoodBingham.substr(0, 30), {"b.json", "line 1, column"}},
      {long_array, {"b.json", "\"kappa\"", "got 500001"}},
  };
  std::vector<Case> cases;
  for (auto& [content, words] : files) cases.push_back({make_args("@b.json"), words, {{"b.json", content}}});
  cases.push_back({make_args("@missing.json"), {"missing.json", "cannot open"}});
  cases.push_back({make_args("@sub"), {"sub", "is a directory"}, {{"sub/", ""}}});
  return cases;
}

}  // namespace

TEST_CASE("bad input matrix: top level and unknown flags of every subcommand") {
  check_cases({
      {{"--bogus"}, {"bmm: error: ", "--bogus"}},
      {{"frobnicate"}, {"bmm: error: ", "unknown subcommand 'frobnicate'"}},
      {{}, {"bmm: error: ", "subcommand is required"}},
      {{"normconst", "--kappa", "-1,-1,-1", "--bogus"}, {"bmm normconst: error: ", "--bogus"}},
      {{"normconst", "-o", "out.json", "--kappa", "-1,-1,-1"}, {"bmm normconst: error: ", "-o"}},
      {{"sample", "@b.json", "-n", "3", "--bogus", "1"}, {"bmm sample: error: ", "--bogus"}, {{"b.json", kGoodBingham}}},
      {{"sample", "@b.json", "-n", "3", "--output", "x.csv"}, {"bmm sample: error: ", "--output"}, {{"b.json", kGoodBingham}}},
      {{"fit", "@s.csv", "--bogus"}, {"bmm fit: error: ", "--bogus"}, {{"s.csv", "w,x,y,z\n1,0,0,0\n"}}},
      {{"product", "@b.json", "@b.json", "--bogus"}, {"bmm product: error: ", "--bogus"}, {{"b.json", kGoodBingham}}},
      {{"kl", "@b.json", "@b.json", "-x"}, {"bmm kl: error: ", "-x"}, {{"b.json", kGoodBingham}}},
      {{"entropy", "@b.json", "@b.json"}, {"bmm entropy: error: "}, {{"b.json", kGoodBingham}}},
      {{"fuse", "@s.csv", "--model", "gaussian", "--bogus"}, {"bmm fuse: error: ", "--bogus"}, {{"s.csv", kGoodSequence}}},
  });
}

TEST_CASE("bad input matrix: normconst --kappa") {
  const auto kappa = [](const std::string& k, std::vector<std::string> words) {
    return Case{{"normconst", "--kappa", k}, std::move(words)};
  };
  check_cases({
      kappa("nan,-1,-1", {"--kappa", "item 1", "'nan' is not finite"}),
      kappa("-1,NaN,-1", {"--kappa", "item 2", "not finite"}),
      kappa("-1,-1,inf", {"--kappa", "item 3", "not finite"}),
      kappa("-1,-1,-inf", {"--kappa", "item 3", "not finite"}),
      kappa("-1,-1,-1e400", {"--kappa", "item 3", "out of range"}),
      kappa("1,-1,-1", {"<= 0"}),
      kappa("-1,-1,1e-300", {"<= 0"}),
      kappa("-1,-1,-1e13", {"k3", "-10000000000000", ">= -1e+12"}),
      kappa("-1,-1", {"--kappa", "expected 3", "got 2"}),
      kappa("-1,-1,-1,-1", {"--kappa", "expected 3", "got 4"}),
      kappa("", {"--kappa"}),
      kappa("-1,,-1", {"--kappa", "item 2", "empty"}),
  });
}

TEST_CASE("bad input matrix: Bingham JSON files (sample, product, kl, entropy)") {
  for (const auto& make : std::vector<std::function<std::vector<std::string>(const std::string&)>>{
           [](const std::string& f) { return std::vector<std::string>{"sample", f, "-n", "5"}; },
           [](const std::string& f) { return std::vector<std::string>{"entropy", f}; },
           [](const std::string& f) { return std::vector<std::string>{"kl", "@good.json", f}; },
           [](const std::string& f) { return std::vector<std::string>{"product", f, "@good.json"}; },
       }) {
    std::vector<Case> cases = bingham_file_cases(make);
    for (Case& c : cases) c.files.push_back({"good.json", kGoodBingham});
    check_cases(cases);
  }
}

TEST_CASE("bad input matrix: sample flags") {
  const std::vector<std::pair<std::string, std::string>> files = {{"b.json", kGoodBingham}};
  check_cases({
      {{"sample", "@b.json", "-n", "nan"}, {"-n", "'nan'"}, files},
      {{"sample", "@b.json", "-n", "-1"}, {"-n", "'-1'"}, files},
      {{"sample", "@b.json", "-n", "1e3"}, {"-n", "'1e3'"}, files},
      {{"sample", "@b.json", "-n", "99999999999999999999"}, {"-n", "out of range"}, files},
      {{"sample", "@b.json", "-n", "5", "--seed", "inf"}, {"--seed", "'inf'"}, files},
      {{"sample", "@b.json", "-n", "5", "--method", "mh", "--thinning", "0"}, {"thinning"}, files},
      {{"sample", "@b.json", "-n", "5", "--method", "mh", "--burn-in", "-3"}, {"--burn-in", "'-3'"}, files},
  });
}

TEST_CASE("bad input matrix: fit samples CSV and --moments") {
  std::string huge = "w,x,y,z\n";
  for (int i = 0; i < 1000000; ++i) huge += "1,0,0,0\n";
  huge += "1,0,0,nan\n";  // line 1,000,002
  std::string huge_field = "w,x,y,z\n1,0,0," + std::string(4u << 20, '7') + "\n";
  const auto csv = [](const std::string& content, std::vector<std::string> words) {
    return Case{{"fit", "@s.csv"}, std::move(words), {{"s.csv", content}}};
  };
  check_cases({
      csv("w,x,y,z\n1,0,0,0\nnan,0,0,1\n", {"s.csv:3", "column \"w\"", "'nan' is not finite"}),
      csv("w,x,y,z\n1,0,0,0\n0,NaN,0,1\n", {"s.csv:3", "column \"x\"", "not finite"}),
      csv("w,x,y,z\n1,0,0,inf\n", {"s.csv:2", "column \"z\"", "not finite"}),
      csv("w,x,y,z\n1,0,-Infinity,0\n", {"s.csv:2", "column \"y\"", "not finite"}),
      csv("w,x,y,z\n1,0,0,1e400\n", {"s.csv:2", "column \"z\"", "out of range"}),
      csv("w,x,y,z,weight\n1,0,0,0,nan\n", {"s.csv:2", "column \"weight\"", "not finite"}),
      csv("w,x,y,z\n1,0,0,0\n2,0,0,0\n", {"s.csv:3", "norm 2", "unit quaternion"}),
      csv("w,x,y,z\n0.5,0.5,0.5,0.4\n", {"s.csv:2", "norm", "unit quaternion"}),
      csv("w,x,y,z\n0,0,0,0\n", {"s.csv:2", "norm 0", "unit quaternion"}),
      csv("w,x,y,z,weight\n1,0,0,0,1\n0,1,0,0,-0.5\n", {"s.csv:3", "column \"weight\"", "negative"}),
      csv("w,x,y,z,weight\n1,0,0,0,0\n0,1,0,0,0\n", {"s.csv", "weights sum to zero"}),
      csv("", {"s.csv", "empty file"}),
      csv("\n\n  \n", {"s.csv", "empty file"}),
      csv("w,x,y,z\n", {"s.csv", "no data rows"}),
      csv("w,x,y,z\n1,0,0,0\n1,0,", {"s.csv:3", "expected 4 fields", "got 3"}),
      csv("w,x,y,z\n1,0,0,0\n0.5,0.5,0.5,0.", {"s.csv:3", "norm"}),
      csv("w,x,y,z\n1,0,0,0,0\n", {"s.csv:2", "expected 4 fields", "got 5"}),
      csv("w,x,y,z\n1,0,0\n", {"s.csv:2", "expected 4 fields", "got 3"}),
      csv("w,x,y\n1,0,0\n", {"s.csv:1", "missing column \"z\""}),
      csv("w,x,y,z,q\n1,0,0,0,0\n", {"s.csv:1", "unknown column 'q'"}),
      csv("w,x,y,z\n1,0,0,0\n\n1,0,0,0\n", {"s.csv:3", "blank line"}),
      csv(kBinary, {"s.csv:1", "header"}),
      csv("w,x,y,z\n" + kBinary, {"s.csv:2"}),
      csv(huge, {"s.csv:1000002", "column \"z\"", "'nan' is not finite"}),
      csv(huge_field, {"s.csv:2", "column \"z\"", "out of range"}),
      {{"fit", "--moments", "nan,0,0,1"}, {"--moments", "item 1", "not finite"}},
      {{"fit", "--moments", "0,0,inf,1"}, {"--moments", "item 3", "not finite"}},
      {{"fit", "--moments", "-0.1,0.1,0,1"}, {"--moments", "m1"}},
      {{"fit", "--moments", "0.1,0.1,0.1,0.1"}, {"--moments", "sum to 1"}},
      {{"fit", "--moments", "0.1,0.2,0.3"}, {"--moments", "expected 4", "got 3"}},
      {{"fit", "--moments", "0.4,0.3,0.2,0.1"}, {"--moments", "m4"}},
      {{"fit", "--moments", "0.1,0.2,0.3,0.4", "--min-kappa", "nan"}, {"--min-kappa", "not finite"}},
      {{"fit", "--moments", "0.1,0.2,0.3,0.4", "--min-kappa", "5"}, {"min_kappa"}},
      {{"fit", "@missing.csv"}, {"missing.csv", "cannot open"}},
  });
}

TEST_CASE("bad input matrix: fuse rotation sequences (gaussian, symmetric) and their flags") {
  std::string huge = "view,w,x,y,z\n";
  for (int i = 0; i < 1000000; ++i) huge += std::to_string(i) + ",1,0,0,0\n";
  huge += "1000000,1,0,0\n";  // line 1,000,002: a field short
  const auto seq = [](const std::string& content, std::vector<std::string> words,
                      const std::string& model = "gaussian") {
    return Case{{"fuse", "@q.csv", "--model", model, "--filter", "mr", "--nmax", "1"}, std::move(words),
                {{"q.csv", content}}};
  };
  const auto flags = [](std::vector<std::string> extra, std::vector<std::string> words,
                        const std::string& model = "gaussian") {
    std::vector<std::string> args = {"fuse", "@q.csv", "--model", model};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words), {{"q.csv", kGoodSequence}}};
  };
  check_cases({
      seq("view,w,x,y,z\n0,1,0,0,0\n1,nan,0,0,1\n", {"q.csv:3", "column \"w\"", "not finite"}),
      seq("view,w,x,y,z\n0,1,0,0,inf\n", {"q.csv:2", "column \"z\"", "not finite"}),
      seq("view,w,x,y,z\n0,1,0,0,0\n1,2,0,0,0\n", {"q.csv:3", "norm 2", "unit quaternion"}),
      seq("view,w,x,y,z\n0,0,0,0,0\n", {"q.csv:2", "norm 0", "unit quaternion"}, "symmetric"),
      seq("view,w,x,y,z\n0,0.5,0.5,0.5,0.5001\n", {"q.csv:2", "norm", "unit quaternion"}, "symmetric"),
      seq("view,w,x,y,z\nnan,1,0,0,0\n", {"q.csv:2", "column \"view\"", "'nan'"}),
      seq("view,w,x,y,z\n-1,1,0,0,0\n", {"q.csv:2", "column \"view\"", "'-1'"}),
      seq("view,w,x,y,z\n1.5,1,0,0,0\n", {"q.csv:2", "column \"view\"", "'1.5'"}),
      seq("view,w,x,y,z\n3,1,0,0,0\n2,1,0,0,0\n", {"q.csv:3", "does not follow"}),
      seq("view,w,x,y,z\n3,1,0,0,0\n3,1,0,0,0\n", {"q.csv:3", "does not follow"}),
      seq("view,w,x,y,z\n0,1,0,0\n", {"q.csv:2", "column \"z\"", "missing"}),
      seq("view,w,x,y,z\n0,1,0,0,0,5\n", {"q.csv:2", "extra field"}),
      seq("view,w,x,y\n0,1,0,0\n", {"q.csv:1", "missing column \"z\""}),
      seq("view,x,w,y,z\n0,0,1,0,0\n", {"q.csv:1", "column 2"}),
      seq("", {"q.csv", "empty file"}),
      seq("view,w,x,y,z\n", {"q.csv", "no data rows"}),
      seq("view,w,x,y,z\n0,1,0,0,0\n1,0.7", {"q.csv:3", "missing"}),
      seq(kBinary, {"q.csv:1", "header"}),
      seq("view,w,x,y,z\n" + kBinary, {"q.csv:2"}),
      seq(huge, {"q.csv:1000002", "column \"z\"", "missing"}),
      seq(kGoodViews, {"q.csv:1", "view-classification sequence", "--model views"}),
      flags({"--kappa", "nan"}, {"--kappa", "not finite"}),
      flags({"--kappa", "inf"}, {"--kappa", "not finite"}),
      flags({"--kappa", "5"}, {"--kappa", "must be < 0"}),
      flags({"--kappa", "0"}, {"--kappa", "must be < 0"}),
      flags({"--kappa", "-1e13"}, {"--kappa", "below the supported range"}),
      flags({"--alpha", "-0.5,1.5"}, {"--alpha", "item 1", "negative"}),
      flags({"--alpha", "0.5,0.2"}, {"--alpha", "sum to 0.7"}),
      flags({"--alpha", "nan,0.5"}, {"--alpha", "item 1", "not finite"}),
      flags({"--alpha", "0.95"}, {"--alpha", "expected 2", "got 1"}),
      flags({"--alpha", "0.5,0.2,0.1,0.1,0.2", "--kappa", "-20"}, {"--alpha", "sum to 1.1"}, "symmetric"),
      flags({"--truth", "0,0,0,0"}, {"--truth", "norm 0", "unit quaternion"}),
      flags({"--truth", "2,0,0,0"}, {"--truth", "norm 2"}),
      flags({"--truth", "1,0,nan,0"}, {"--truth", "item 3", "not finite"}),
      flags({"--truth", "1,0,0"}, {"--truth", "expected 4", "got 3"}),
      flags({"--symmetry-axis", "0,0,0"}, {"--symmetry-axis", "zero"}, "symmetric"),
      flags({"--symmetry-axis", "0,inf,0"}, {"--symmetry-axis", "item 2", "not finite"}, "symmetric"),
      flags({"--folds", "0"}, {"--folds", ">= 1"}, "symmetric"),
      flags({"--folds", "-4"}, {"--folds", "'-4'"}, "symmetric"),
      flags({"--folds", "100000"}, {"--folds", "too large"}, "symmetric"),
      flags({"--particles", "0"}, {"--particles", ">= 1"}),
      flags({"--particles", "nan"}, {"--particles", "'nan'"}),
      flags({"--filter", "mr", "--nmax", "0"}, {"--nmax", ">= 1"}),
      flags({"--threads", "-1"}, {"--threads", "'-1'"}),
      flags({"--seed", "nan"}, {"--seed", "'nan'"}),
      flags({"--model", "gaussian"}, {"--model"}),  // given twice
  });
}

TEST_CASE("bad input matrix: fuse view-classification sequences and directions") {
  const auto views = [](const std::string& seq, const std::string& dirs, std::vector<std::string> words,
                        std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"fuse", "@v.csv", "--model", "views", "--directions", "@d.csv",
                                     "--filter", "mr", "--nmax", "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words), {{"v.csv", seq}, {"d.csv", dirs}}};
  };
  const std::string h = "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1\n";
  check_cases({
      views(h + "0,1,0,0,0,nan,0.5\n", kGoodDirections, {"v.csv:2", "column \"p_0\"", "not finite"}),
      views(h + "0,1,0,0,0,0.5,inf\n", kGoodDirections, {"v.csv:2", "column \"p_1\"", "not finite"}),
      views(h + "0,1,0,0,0,-0.25,1.25\n", kGoodDirections, {"v.csv:2", "column \"p_0\"", "negative"}),
      views(h + "0,1,0,0,0,0.5,0.4\n", kGoodDirections, {"v.csv:2", "sum to 0.9"}),
      views(h + "0,1,0,0,0,0.5,0.6\n", kGoodDirections, {"v.csv:2", "sum to 1.1"}),
      views(h + "0,0,0,0,0,0.5,0.5\n", kGoodDirections, {"v.csv:2", "camera quaternion", "norm 0"}),
      views(h + "0,1,1,0,0,0.5,0.5\n", kGoodDirections, {"v.csv:2", "camera quaternion", "norm"}),
      views(h + "0,NaN,0,0,0,0.5,0.5\n", kGoodDirections, {"v.csv:2", "column \"cam_w\"", "not finite"}),
      views(h + "0,1,0,0,0,0.5\n", kGoodDirections, {"v.csv:2", "column \"p_1\"", "missing"}),
      views(h + "0,1,0,0,0,0.5,0.5,0\n", kGoodDirections, {"v.csv:2", "extra field"}),
      views("view,cam_w,cam_x,cam_y,cam_z,p_1\n0,1,0,0,0,1\n", kGoodDirections, {"v.csv:1", "p_0"}),
      views("view,cam_w,cam_x,cam_y,cam_z\n0,1,0,0,0\n", kGoodDirections, {"v.csv:1", "p_0"}),
      views("", kGoodDirections, {"v.csv", "empty file"}),
      views(kBinary, kGoodDirections, {"v.csv:1", "header"}),
      views(kGoodSequence, kGoodDirections, {"v.csv:1", "rotation-measurement sequence"}),
      views(kGoodViews, "x,y,z\n0,0,0\n1,0,0\n", {"d.csv:2", "direction has norm 0"}),
      views(kGoodViews, "x,y,z\n0,0,2\n1,0,0\n", {"d.csv:2", "norm 2"}),
      views(kGoodViews, "x,y,z\n0,0,1\nnan,0,0\n", {"d.csv:3", "column \"x\"", "not finite"}),
      views(kGoodViews, "x,y,z\n0,0,1\n1,0\n", {"d.csv:3", "column \"z\"", "missing"}),
      views(kGoodViews, "x,y\n0,1\n", {"d.csv:1", "missing column \"z\""}),
      views(kGoodViews, "", {"d.csv", "empty file"}),
      views(kGoodViews, kBinary, {"d.csv:1", "header"}),
      views(kGoodViews, "x,y,z\n0,0,1\n", {"2 class probabilities", "1 directions"}),
      views(kGoodViews, kGoodDirections, {"--view-kappa", "must be < 0"}, {"--view-kappa", "2"}),
      views(kGoodViews, kGoodDirections, {"--view-kappa", "not finite"}, {"--view-kappa", "nan"}),
      views(kGoodViews, kGoodDirections, {"--kappa", "--view-kappa"}, {"--kappa", "-5"}),
  });
}

TEST_CASE("bad input matrix: synth flags leave no output directory behind") {
  const auto synth = [](std::vector<std::string> extra, std::vector<std::string> words,
                        const std::string& object = "valve") {
    std::vector<std::string> args = {"synth", object, "--out-dir", "@out"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words), {}, {"out"}};
  };
  check_cases({
      synth({"--seed", "nan"}, {"--seed", "'nan'"}),
      synth({"--seed", "-1"}, {"--seed", "'-1'"}),
      synth({"--views", "inf"}, {"--views", "'inf'"}),
      synth({"--views", "0"}, {"--views", ">= 1"}),
      synth({"--views", "1e3"}, {"--views", "'1e3'"}),
      synth({"--sequences", "nan"}, {"--sequences"}, "bunny"),
      synth({"--sequences", "0"}, {"--sequences", ">= 1"}, "mug"),
      synth({"--bogus"}, {"--bogus"}),
      synth({"-o", "x"}, {"-o"}),
      synth({}, {"'teapot'"}, "teapot"),
  });
}

TEST_CASE("bad input matrix: egi leaves no PNG behind") {
  const auto egi = [](const std::string& input, std::vector<std::string> extra, std::vector<std::string> words) {
    std::vector<std::string> args = {"egi", "@in.json", "-o", "@out.png"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words), {{"in.json", input}}, {"out.png"}};
  };
  const std::string component = R"({"weight": 0.5, "kappa": [-3, -2, -1], "V": )" + kIdentityV + "}";
  check_cases({
      egi(R"({"kappa": [NaN, -2, -1], "V": )" + kIdentityV + "}", {}, {"in.json", "parse error"}),
      egi(R"({"kappa": [1, -2, -1], "V": )" + kIdentityV + "}", {}, {"in.json", "k1 = 1 is positive"}),
      egi(R"({"kappa": [-3, -2, -1], "V": [[1, 0, 0, 0], [1, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]})", {},
          {"in.json", "V"}),
      egi(R"({"components": [)" + component + "]}", {}, {"in.json", "weight"}),
      egi(R"({"components": [)" + component + "," + R"({"weight": -0.5, "kappa": [-3, -2, -1], "V": )" +
              kIdentityV + "}]}",
          {}, {"in.json", "weight"}),
      egi(R"({"components": []})", {}, {"in.json", "components"}),
      egi("", {}, {"in.json", "empty"}),
      egi(kBinary, {}, {"in.json"}),
      egi(kGoodBingham.substr(0, 30), {}, {"in.json", "parse error"}),
      egi(kGoodBingham, {"-n", "0"}, {"-n"}),
      egi(kGoodBingham, {"-n", "nan"}, {"-n"}),
      egi(kGoodBingham, {"--point", "0,0,0"}, {"--point"}),
      egi(kGoodBingham, {"--point", "nan,1,1"}, {"--point"}),
      egi(kGoodBingham, {"--bins", "0"}, {"--bins"}),
      egi(kGoodBingham, {"--width", "0"}, {"--width"}),
      egi(kGoodBingham, {"--reduce", "x"}, {"--reduce"}),
      egi(kGoodBingham, {"--bogus"}, {"--bogus"}),
      Case{{"egi", "@in.json"}, {"-o"}, {{"in.json", kGoodBingham}}},
      Case{{"egi", "@missing.json", "-o", "@out.png"}, {"missing.json"}, {}, {"out.png"}},
  });
}

TEST_CASE("bad input matrix: plot-errors leaves no PNG behind") {
  const auto plot = [](const std::string& input, std::vector<std::string> extra, std::vector<std::string> words) {
    std::vector<std::string> args = {"plot-errors", "@e.csv", "-o", "@out.png"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words), {{"e.csv", input}}, {"out.png"}};
  };
  const std::string h = "view,w,x,y,z,error_deg\n";
  const std::string good = h + "0,1,0,0,0,1.5\n1,1,0,0,0,0.5\n";
  check_cases({
      plot(h + "0,1,0,0,0,nan\n", {}, {"e.csv:2", "error_deg"}),
      plot(h + "0,1,0,0,0,inf\n", {}, {"e.csv:2", "error_deg"}),
      plot(h + "x,1,0,0,0,1\n", {}, {"e.csv:2", "view"}),
      plot(h + "0,1,0,0\n", {}, {"e.csv:2", "fields"}),
      plot("view,w,x,y,z\n0,1,0,0,0\n", {}, {"e.csv", "error_deg"}),
      plot(h, {}, {"e.csv", "no data lines"}),
      plot("", {}, {"e.csv"}),
      plot(kBinary, {}, {"e.csv"}),
      plot(good, {"--width", "0"}, {"--width"}),
      plot(good, {"--height", "nan"}, {"--height"}),
      plot(good, {"--bogus"}, {"--bogus"}),
      Case{{"plot-errors", "@e.csv"}, {"-o"}, {{"e.csv", good}}},
      Case{{"plot-errors", "@missing.csv", "-o", "@out.png"}, {"missing.csv"}, {}, {"out.png"}},
      Case{{"plot-errors", "-o", "@out.png"}, {"FILE", "required"}, {}, {"out.png"}},
  });
}

TEST_CASE("bad input matrix: sweep sequences, truths and configs leave no table behind") {
  const std::string truth = R"({"orientation": [1, 0, 0, 0]})";
  const auto sweep = [&](const std::string& sequence, std::vector<std::string> extra, std::vector<std::string> words,
                         const std::string& config = R"({"particles": [], "n_max": [1], "kappa": [-60]})") {
    std::vector<std::string> args = {"sweep", "@s/sequence.csv", "--config", "@grid.json", "--csv", "@out.csv",
                                     "--markdown", "@out.md"};
    args.insert(args.end(), extra.begin(), extra.end());
    return Case{args, std::move(words),
                {{"s/", ""}, {"s/sequence.csv", sequence}, {"s/truth.json", truth}, {"grid.json", config}},
                {"out.csv", "out.md"}};
  };
  check_cases({
      sweep("view,w,x,y,z\n0,nan,0,0,0\n", {}, {"sequence.csv:2", "not finite"}),
      sweep("view,w,x,y,z\n0,1,1,0,0\n", {}, {"sequence.csv:2", "norm"}),
      sweep("view,w,x,y,z\n0,1,0,0\n", {}, {"sequence.csv:2", "missing"}),
      sweep("", {}, {"sequence.csv", "empty"}),
      sweep(kBinary, {}, {"sequence.csv:1"}),
      sweep(kGoodSequence, {}, {"grid.json", "kappa"}, R"({"kappa": [60]})"),
      sweep(kGoodSequence, {}, {"grid.json", "kapa"}, R"({"kapa": [-60]})"),
      sweep(kGoodSequence, {}, {"grid.json", "gaussian_alpha"}, R"({"gaussian_alpha": [[0.5, 0.4]]})"),
      sweep(kGoodSequence, {}, {"grid.json", "gaussian_alpha"}, R"({"gaussian_alpha": [[1.5, -0.5]]})"),
      sweep(kGoodSequence, {}, {"grid.json", "number out of range"}, R"({"kappa": [-1e400]})"),
      sweep(kGoodSequence, {}, {"grid.json"}, kBinary),
      sweep(kGoodSequence, {}, {"grid.json"}, ""),
      sweep(kGoodSequence, {"--truth", "1,1,0,0"}, {"--truth", "norm"}),
      sweep(kGoodSequence, {"--truth", "nan,0,0,0"}, {"--truth"}),
      sweep(kGoodSequence, {"--table", "2"}, {"--table"}),
      sweep(kGoodSequence, {"--threads", "nan"}, {"--threads"}),
      sweep(kGoodSequence, {"--bogus"}, {"--bogus"}),
      Case{{"sweep", "@missing.csv", "--csv", "@out.csv"}, {"missing.csv"}, {}, {"out.csv"}},
  });
}
