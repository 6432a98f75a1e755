// Property tests of every bmm subcommand: seeded random flag values drawn over
// and just beyond each documented range (and huge, negative, NaN, empty and non-numeric ones), and
// random mutations of valid input files (truncation, byte flips, deep nesting, huge numbers, a UTF-8
// BOM, CRLF line ends, duplicated or missing columns, very long lines, special paths). Every run must
//   - succeed: exit 0 and an empty stderr (fuse: or exactly its one documented "--alpha sums to" note), or
//   - fail cleanly: exit 2, exactly one printable line "bmm...: error: ..." on stderr, nothing on stdout
//     and no output file left behind (-o, --out-dir, --csv, --markdown);
//   - never end by a signal, never outlive its time box (kTimeoutSeconds), and
//   - peak at most kMemoryLimit + kRssSlack resident (wait4's ru_maxrss), the memory limit every run is
//     given (BMM_MEMORY_LIMIT; BMM_MAX_INPUT_BYTES bounds the inputs). Under a sanitizer the RSS bound
//     is not checked (its shadow memory and quarantine are not the program's).
// BMM_PROPERTY_CASES (default 40, 24 with BMM_TEST_QUICK) sets the cases per subcommand,
// BMM_PROPERTY_SEED (default 17) the seed, BMM_PROPERTY_VERBOSE prints every run.
// A failing case prints its seed, its index and a shell command that replays it, and its files are
// kept in a directory the message names.
#include <doctest/doctest.h>
#include "cli_process.hpp"

#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <utility>
#include <vector>

using bmm::test::kSanitized;

namespace {

namespace fs = std::filesystem;
using bmm::test::Run;
using bmm::test::RunOptions;
using bmm::test::TempDir;

constexpr long kMiB = 1024;                      // KiB per MiB (ru_maxrss is in KiB)
constexpr long kMemoryLimitKiB = 256 * kMiB;     // BMM_MEMORY_LIMIT of every run: 256 MiB
// Beyond its memory estimate a run may hold code, libraries, thread stacks and allocator slack; and
// ru_maxrss of a child counts the spawning test process's peak too (kept below half the slack).
constexpr long kRssSlackKiB = 48 * kMiB;
constexpr std::uint64_t kMaxInputBytes = 16u << 20;  // BMM_MAX_INPUT_BYTES of every run: 16 MiB
constexpr double kTimeoutSeconds = kSanitized ? 180 : 60;
// A run this far above its limit is killed at once (it would only get worse); it fails the RSS check.
constexpr long kKillAboveKiB = kSanitized ? 4096 * kMiB : 1024 * kMiB;

const std::vector<std::string> kRunEnv = {"BMM_MEMORY_LIMIT=" + std::to_string(kMemoryLimitKiB * 1024),
                                          "BMM_MAX_INPUT_BYTES=" + std::to_string(kMaxInputBytes)};

std::size_t env_count(const char* name, std::size_t fallback) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0') return fallback;
  return static_cast<std::size_t>(std::strtoull(v, nullptr, 10));
}

// ---------------------------------------------------------------------------------------------------
// Valid inputs (small: few views, few components) and their mutations.

const std::string kIdentityV = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
const std::string kBingham = R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + "}";
const std::string kBingham2 =
    R"({"kappa": [-20, -20, -2], "V": [[0.9659258262890683, 0.25881904510252074, 0, 0], )"
    R"([-0.25881904510252074, 0.9659258262890683, 0, 0], [0, 0, 0.9659258262890683, 0.25881904510252074], )"
    R"([0, 0, -0.25881904510252074, 0.9659258262890683]]})";
const std::string kMixture = R"({"components": [{"weight": 0.5, "kappa": [-30, -20, -10], "V": )" + kIdentityV +
                             R"(}, {"weight": 0.3, "kappa": [-5, -5, -1], "V": )" + kIdentityV +
                             R"(}, {"weight": 0.2, "kappa": [-50, -40, -30], "V": [[0, 1, 0, 0], [1, 0, 0, 0], )"
                             R"([0, 0, 0, 1], [0, 0, 1, 0]]}]})";
const std::string kSamples =
    "w,x,y,z\n0.5,0.5,0.5,0.5\n0.5,0.5,0.5,-0.5\n0.70710678118654757,0,0,0.70710678118654746\n"
    "1,0,0,0\n0,1,0,0\n0.5,-0.5,0.5,0.5\n0.0016265326021024063,-0.60590174335829694,-0.22116389195669908,"
    "-0.76417731233113451\n";
const std::string kWeightedSamples = "w,x,y,z,weight\n0.5,0.5,0.5,0.5,1\n1,0,0,0,2\n0,1,0,0,0.5\n0,0,1,0,0.25\n";
// Four measurements of the truth (0.5, 0.5, -0.5, 0.5), a few degrees off (docs/cli.md's seq.csv).
const std::string kTruth = "0.5,0.5,-0.5,0.5";
const std::string kSequence =
    "view,w,x,y,z\n0,0.4825914697365663,0.50855353806930159,-0.49002175553638477,0.51803228794712786\n"
    "1,-0.50362677671358114,-0.4979696719906207,0.49756721078741672,-0.50081248617009622\n"
    "2,0.54254603998764583,0.46575396720278328,-0.49090317796219562,0.49772593502369289\n"
    "3,0.52889021506393985,0.49898421857595027,-0.49707613006668994,0.47350312664193767\n";
const std::string kDirections = "x,y,z\n1,0,0\n0,0,1\n0,1,0\n";
const std::string kViews =
    "view,cam_w,cam_x,cam_y,cam_z,p_0,p_1,p_2\n0,1,0,0,0,0.8,0.1,0.1\n1,0.70710678118654757,0.70710678118654746,0,0,"
    "0.1,0.8,0.1\n2,0.5,0.5,0.5,0.5,0.2,0.2,0.6\n";
const std::string kErrors = "view,w,x,y,z,error_deg\n0,1,0,0,0,3.5\n1,1,0,0,0,1.25\n2,1,0,0,0,0.5\n3,1,0,0,0,0.75\n";
const std::string kTruthJson =
    R"({"object": "valve", "orientation": [0.5, 0.5, -0.5, 0.5], "measurements": [{"view": 0, "error_deg": 4.5}, )"
    R"({"view": 1, "error_deg": 2.0}, {"view": 2, "error_deg": 180}, {"view": 3, "error_deg": 0}]})";
const std::string kSweepConfig =
    R"({"particles": [200], "n_max": [1], "gaussian_alpha": [[0.95, 0.05]], "kappa": [-60], )"
    R"("map_samples": 500, "histogram_rotations": 2000, "late_views": 2})";

// One input file: `text`, then `pad` copies of `pad_char`, then `tail` (a long file is written in pieces,
// so that this process's own peak RSS, which a spawned child's ru_maxrss can inherit, stays small).
struct File {
  std::string name;
  std::string text;
  std::uint64_t pad = 0;
  char pad_char = ' ';
  std::string tail = {};
  bool directory = false;
};

void write_file(const TempDir& dir, const File& f) {
  if (f.directory) {
    fs::create_directories(dir.path / f.name);
    return;
  }
  std::ofstream out(dir.path / f.name, std::ios::binary);
  out << f.text;
  const std::string chunk(1u << 16, f.pad_char);
  for (std::uint64_t left = f.pad; left > 0;) {
    const std::uint64_t n = std::min<std::uint64_t>(left, chunk.size());
    out.write(chunk.data(), static_cast<std::streamsize>(n));
    left -= n;
  }
  out << f.tail;
}

// The random choices of one case.
class Gen {
 public:
  explicit Gen(std::uint64_t seed) : rng_(seed) { valid_ = chance(0.35); }
  /// A case of valid values only (in range or at a bound, no mutated file): a third of the cases, so
  /// that the successful runs are many and varied too.
  bool valid() const { return valid_; }
  std::mt19937_64& rng() { return rng_; }
  double uniform() { return std::uniform_real_distribution<double>(0, 1)(rng_); }
  bool chance(double p) { return uniform() < p; }
  std::uint64_t below(std::uint64_t n) { return std::uniform_int_distribution<std::uint64_t>(0, n - 1)(rng_); }
  template <class T>
  const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }

  // A value that is no number of the flag's kind, or one out of every range.
  std::string junk() {
    if (valid_) return "1";
    static const std::vector<std::string> pool = {
        "", "nan", "NaN", "-nan", "inf", "-inf", "Infinity", "abc", "1x", "0x10", "1e400", "-1e400", "1e-400", "1,2",
        " ", "+", "-", "--", "1e", ".", "1..2", "-0", "\x01", "\t7", "7 ", std::string(300, '9'),
        "18446744073709551616", "-9223372036854775809", "1.5", "+-1", "0b1", "1_000", "１", "\xc3\xa9", "\xff"};
    return pick(pool);
  }

  // A count flag: valid values in [lo, cheap] mostly (cheap to run), the bounds lo and max (0: no
  // documented maximum; `run_max` false: a run at max is valid but too long for this test, so only
  // max + 1 is drawn), just beyond them, huge values, junk.
  std::string count(std::uint64_t lo, std::uint64_t cheap, std::uint64_t max = 0, bool run_max = true) {
    const double r = valid_ ? uniform() * 0.6 : uniform();
    if (r < 0.55) return std::to_string(log_uniform_int(std::max<std::uint64_t>(lo, 1), cheap, lo));
    if (r < 0.63) return std::to_string(pick(std::vector<std::uint64_t>{lo, cheap, max == 0 || !run_max ? cheap : max}));
    if (r < 0.73) {
      std::vector<std::string> beyond = {lo == 0 ? "-1" : std::to_string(lo - 1)};
      if (max > 0 && max < std::numeric_limits<std::uint64_t>::max()) beyond.push_back(std::to_string(max + 1));
      return pick(beyond);
    }
    if (r < 0.88)
      return pick(std::vector<std::string>{"2147483648", "4294967296", "1000000000", "1000000000000000",
                                           "9223372036854775808", "18446744073709551615", "18446744073709551616",
                                           "99999999999999999999999", "123456789012"});
    return junk();
  }

  // A real in [lo, hi] (log-uniform magnitude when the range spans decades), the bounds, just beyond
  // them, huge and tiny values, junk.
  std::string real(double lo, double hi) {
    const double r = valid_ ? uniform() * 0.7 : uniform();
    if (r < 0.6) return bmm::test::format17(in_range(lo, hi));
    if (r < 0.7) return bmm::test::format17(chance(0.5) ? lo : hi);
    if (r < 0.8) {  // just below lo or just above hi
      const double below = lo - std::max(std::abs(lo) * 1e-9, 1e-300);
      const double above = hi + std::max(std::abs(hi) * 1e-9, 1e-300);
      return bmm::test::format17(chance(0.5) ? below : above);
    }
    if (r < 0.9)
      return pick(std::vector<std::string>{"1e308", "-1e308", "1.7976931348623157e308", "-1.7976931348623157e308",
                                           "4.9e-324", "-4.9e-324", "1e-300", "-1e300", "0", "-0"});
    return junk();
  }

  // `n` comma-separated items from `item`; sometimes one too few or too many, or an empty item.
  std::string list(std::size_t n, const std::function<std::string()>& item) {
    std::size_t count = n;
    if (!valid_ && chance(0.08)) count = n - 1;
    else if (!valid_ && chance(0.08)) count = n + 1;
    std::string s;
    for (std::size_t i = 0; i < count; ++i) {
      if (i > 0) s += ',';
      s += item();
    }
    if (!valid_ && chance(0.04)) s += ",";
    return s;
  }

  // Non-negative weights summing to 1 (within the 2% the CLI renormalizes, or beyond it), as a list.
  std::string weights(std::size_t n) {
    std::vector<double> w(n);
    double sum = 0;
    for (double& x : w) {
      x = uniform() + 1e-3;
      sum += x;
    }
    const double scale = valid_ ? pick(std::vector<double>{1, 1, 1.01, 0.99}) : pick(std::vector<double>{1, 1, 1, 1.01, 0.99, 1.019, 1.03, 0.5});
    std::string s;
    for (std::size_t i = 0; i < n; ++i) {
      const std::string item = !valid_ && chance(0.05) ? junk() : bmm::test::format17(w[i] / sum * scale);
      if (i > 0) s += ',';
      s += item;
    }
    if (!valid_ && chance(0.08)) s += "," + bmm::test::format17(uniform());
    return s;
  }

  // A unit quaternion (w,x,y,z), sometimes off the unit norm by more or less than its 1e-6 tolerance.
  std::string quaternion() {
    std::normal_distribution<double> normal;
    double q[4], norm = 0;
    for (double& x : q) {
      x = normal(rng_);
      norm += x * x;
    }
    norm = std::sqrt(norm);
    const double scale = valid_ ? pick(std::vector<double>{1, 1 + 5e-7, 1 - 5e-7})
                                : pick(std::vector<double>{1, 1, 1, 1 + 5e-7, 1 + 2e-6, 0, 1e300});
    return list(4, [&, i = 0]() mutable { return bmm::test::format17(q[i++ % 4] / norm * scale); });
  }

  // A 3-vector: finite nonzero components of any size, or zero, or junk.
  std::string vector3() {
    return list(3, [&] {
      // Any finite size (in a valid case: not all three zero, the first one nonzero).
      const double x = std::ldexp(uniform() * 2 - 1, static_cast<int>(below(2000)) - 1000);
      return valid_ || chance(0.8) ? bmm::test::format17(x == 0 ? 1 : x) : real(-1, 1);
    });
  }

  std::string seed() {
    if (valid_ || chance(0.7)) return std::to_string(rng_());
    return pick(std::vector<std::string>{"0", "18446744073709551615", "18446744073709551616", "-1", "1.5", "nan", ""});
  }

 private:
  // Integers in [a, b], log-uniform (0 allowed when lo is 0).
  std::uint64_t log_uniform_int(std::uint64_t a, std::uint64_t b, std::uint64_t lo) {
    if (lo == 0 && chance(0.1)) return 0;
    const double x = std::exp(std::log(static_cast<double>(a)) +
                              uniform() * (std::log(static_cast<double>(b)) - std::log(static_cast<double>(a))));
    return std::clamp(static_cast<std::uint64_t>(std::llround(x)), a, b);
  }
  double in_range(double lo, double hi) {
    if (lo < 0 && hi <= 0 && lo < -10) {  // e.g. concentrations [-1e12, 0]: log-uniform magnitude
      const double mag = std::exp(uniform() * std::log(-lo + 1)) - 1;
      return -std::max(mag, 1e-6);
    }
    return lo + uniform() * (hi - lo);
  }
  std::mt19937_64 rng_;
  bool valid_ = false;
};

// Positions of the numbers in `text` (runs of digits, signs, '.', 'e').
std::vector<std::pair<std::size_t, std::size_t>> numbers(const std::string& text) {
  std::vector<std::pair<std::size_t, std::size_t>> spans;
  const auto numeric = [](char c) { return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.' || c == 'e'; };
  for (std::size_t i = 0; i < text.size();) {
    if ((text[i] >= '0' && text[i] <= '9') || (text[i] == '-' && i + 1 < text.size() && text[i + 1] >= '0' &&
                                               text[i + 1] <= '9')) {
      std::size_t j = i;
      while (j < text.size() && numeric(text[j])) ++j;
      spans.emplace_back(i, j - i);
      i = j;
    } else {
      ++i;
    }
  }
  return spans;
}

std::vector<std::string> lines_of(const std::string& text) { return bmm::test::split(text, '\n'); }
std::string join_lines(const std::vector<std::string>& lines) {
  std::string s;
  for (const auto& l : lines) s += l + "\n";
  return s;
}

// One random mutation of the valid file `f` (its name, JSON or CSV by `json`); returns what it did.
std::string mutate(Gen& g, File& f, bool json) {
  std::string& t = f.text;
  switch (g.below(15)) {
    case 0: {
      const std::size_t at = static_cast<std::size_t>(g.below(t.size() + 1));
      t.resize(at);
      return "truncated at " + std::to_string(at);
    }
    case 1: {
      const std::size_t n = 1 + g.below(5);
      for (std::size_t i = 0; i < n && !t.empty(); ++i) t[g.below(t.size())] = static_cast<char>(g.below(256));
      return std::to_string(n) + " bytes flipped";
    }
    case 2: {  // deep nesting, well-formed (around a number) or not
      const std::uint64_t depth = g.pick(std::vector<std::uint64_t>{63, 64, 65, 100, 1000, 100000, 1000000});
      const auto spans = numbers(t);
      if (g.chance(0.6) && !spans.empty()) {
        const auto [at, len] = g.pick(spans);
        t = t.substr(0, at) + std::string(depth, '[') + t.substr(at, len) + std::string(depth, ']') + t.substr(at + len);
      } else {
        const std::size_t at = static_cast<std::size_t>(g.below(t.size() + 1));
        t.insert(at, std::string(depth, g.chance(0.8) ? '[' : '{'));
      }
      return "nesting " + std::to_string(depth);
    }
    case 3: {  // a huge or odd number in place of one
      const auto spans = numbers(t);
      if (spans.empty()) return "no number";
      const auto [at, len] = g.pick(spans);
      const std::string n = g.pick(std::vector<std::string>{
          "1e400", "-1e400", "1e-400", "18446744073709551616", "-9223372036854775809", "1e308", "-1e308",
          "4.9e-324", "1.7976931348623157e308", "99999999999999999999999999999", "0x10", "1e+", "NaN", "-0",
          "123456789012345678901234567890e-20", std::string(5000, '1')});
      t = t.substr(0, at) + n + t.substr(at + len);
      return "number " + n.substr(0, 40);
    }
    case 4:
      t = "\xEF\xBB\xBF" + t;
      return "BOM";
    case 5: {
      std::string crlf;
      for (char c : t) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
      t = crlf;
      return "CRLF";
    }
    case 6: {  // a duplicated column (CSV) or key (JSON)
      if (json) {
        const std::size_t brace = t.find('{');
        if (brace == std::string::npos) return "no object";
        t.insert(brace + 1, g.pick(std::vector<std::string>{R"("kappa": [-1, -1, -1], )", R"("V": 7, )",
                                                           R"("components": [], )", R"("particles": [2], )"}));
        return "duplicated key";
      }
      std::vector<std::string> lines = lines_of(t);
      const std::size_t col = static_cast<std::size_t>(g.below(4));
      for (auto& line : lines) {
        const auto fields = bmm::test::split(line, ',');
        if (col < fields.size()) line += "," + fields[col];
      }
      t = join_lines(lines);
      return "duplicated column " + std::to_string(col);
    }
    case 7: {  // a missing column (CSV) or a cut-out piece (JSON)
      if (json) {
        const std::size_t at = static_cast<std::size_t>(g.below(t.size() + 1));
        t.erase(at, static_cast<std::size_t>(g.below(20)));
        return "piece cut at " + std::to_string(at);
      }
      std::vector<std::string> lines = lines_of(t);
      const std::size_t col = static_cast<std::size_t>(g.below(4));
      const bool header_only = g.chance(0.3);
      for (std::size_t i = 0; i < lines.size(); ++i) {
        auto fields = bmm::test::split(lines[i], ',');
        if (col < fields.size() && (!header_only || i == 0)) fields.erase(fields.begin() + static_cast<long>(col));
        std::string l;
        for (std::size_t k = 0; k < fields.size(); ++k) l += (k ? "," : "") + fields[k];
        lines[i] = l;
      }
      t = join_lines(lines);
      return std::string("missing column ") + std::to_string(col) + (header_only ? " (header)" : "");
    }
    case 8: {  // a very long line, within the input limit (or just beyond it)
      const std::uint64_t n = g.pick(std::vector<std::uint64_t>{1u << 16, 1u << 20, 4u << 20, 15u << 20, kMaxInputBytes + 1});
      const char c = g.pick(std::vector<char>{',', '7', ' ', 'a', '['});
      if (json && c != '[') {
        // Inside the document: blanks, or digits of a number.
        const std::size_t at = t.find(c == '7' ? "-3" : "[");
        const std::size_t cut = at == std::string::npos ? t.size() / 2 : at + 1;
        f.tail = t.substr(cut);
        t = t.substr(0, cut);
        f.pad_char = c == '7' ? '7' : ' ';
      } else {
        // CSV: a header of columns, a field of digits or blanks, or a line of junk, after the text.
        const bool in_header = g.chance(0.5);
        const std::size_t eol = t.find('\n');
        const std::size_t cut = in_header && eol != std::string::npos ? eol : t.size();
        f.tail = t.substr(cut);
        t = t.substr(0, cut);
        f.pad_char = c;
      }
      f.pad = n;
      return "long line of " + std::to_string(n) + " '" + std::string(1, f.pad_char) + "'";
    }
    case 9:
      t = g.pick(std::vector<std::string>{"", " ", "\n", "\r\n", "\xEF\xBB\xBF", "\n\n\n", std::string(1, '\0')});
      return "empty";
    case 10: {  // lines swapped or repeated
      std::vector<std::string> lines = lines_of(t);
      if (lines.size() < 2) return "one line";
      const std::size_t a = static_cast<std::size_t>(g.below(lines.size())), b = static_cast<std::size_t>(g.below(lines.size()));
      if (g.chance(0.5)) std::swap(lines[a], lines[b]);
      else lines.insert(lines.begin() + static_cast<long>(a), lines[b]);
      t = join_lines(lines);
      return "lines " + std::to_string(a) + ", " + std::to_string(b);
    }
    case 11: {
      const std::size_t at = static_cast<std::size_t>(g.below(t.size() + 1));
      t.insert(at, g.pick(std::vector<std::string>{std::string(1, '\0'), "\xff\xfe", "\x1b[2J", "\"", "\\", "\t",
                                                   "\xc3\xa9", ",,", "\n\n"}));
      return "bytes inserted at " + std::to_string(at);
    }
    case 12: {  // many copies of the data (rows, or JSON array elements) within the limit
      const std::size_t eol = t.find('\n');
      if (json || eol == std::string::npos) {
        const std::size_t at = t.rfind(']');
        if (at == std::string::npos) return "no array";
        std::string more;
        for (int i = 0; i < 20000; ++i) more += ", 0";
        t.insert(at, more);
        return "long array";
      }
      const std::string row = t.substr(eol + 1, t.find('\n', eol + 1) - eol);
      std::string more;
      const std::size_t copies = g.pick(std::vector<std::size_t>{100, 10000, 100000});
      for (std::size_t i = 0; i < copies; ++i) more += row;
      t += more;
      return std::to_string(copies) + " more rows";
    }
    case 13:
      if (!t.empty() && t.back() == '\n') t.pop_back();
      else t += "\n";
      return "final newline toggled";
    default: {  // a special path instead of the file
      const int kind = static_cast<int>(g.below(3));
      if (kind == 0) {
        f.directory = true;
        return "a directory";
      }
      f.name = kind == 1 ? "/dev/zero" : "/dev/null";
      return f.name;
    }
  }
}

// ---------------------------------------------------------------------------------------------------
// A case and the check of its run.

struct Case {
  std::vector<std::string> args = {};     // "@name": the path of file `name` in the case's directory
  std::vector<File> files = {};
  std::vector<std::string> outputs = {};  // files or directories that must not exist after a failure
  std::string stdin_file = {};            // a file name: stdin reads it (its argument is "-")
  std::string what = {};                  // the mutations, for the message
};

std::string shell_quote(const std::string& s) {
  bool plain = !s.empty();
  for (unsigned char c : s)
    if (!(std::isalnum(c) || std::string("-_=.,/:+@%").find(static_cast<char>(c)) != std::string::npos)) plain = false;
  if (plain) return s;
  bool printable = true;
  for (unsigned char c : s) printable = printable && c >= 0x20 && c < 0x7f;
  if (printable) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  }
  std::string q = "$'";
  char buffer[8];
  for (unsigned char c : s) {
    std::snprintf(buffer, sizeof buffer, "\\x%02x", c);
    q += (c >= 0x20 && c < 0x7f && c != '\'' && c != '\\') ? std::string(1, static_cast<char>(c)) : std::string(buffer);
  }
  return q + "'";
}

// A file name of a case: inside its directory, unless it is an absolute special path.
std::string place(const TempDir& dir, const std::string& name) { return name[0] == '/' ? name : dir.file(name); }

struct Totals {
  std::size_t runs = 0, successes = 0, failures = 0;
  long max_rss_kib = 0;
  std::string max_rss_command;
};

// Runs case `index` of `command` and checks the properties; prints a replayable command on failure.
void run_case(const std::string& command, std::uint64_t seed, std::size_t index, Case c, Totals& totals) {
  TempDir dir;
  for (File& f : c.files)
    if (f.name[0] != '/') write_file(dir, f);
  std::vector<std::string> args;
  for (const auto& a : c.args) {
    if (a.size() > 1 && a[0] == '@') {
      std::string name = a.substr(1);
      for (const File& f : c.files)  // a file the mutation replaced by a special path
        if (f.name[0] == '/' && f.tail == name) name = f.name;
      args.push_back(place(dir, name));
    } else {
      args.push_back(a);
    }
  }
  std::string stdin_path = "/dev/null";
  if (!c.stdin_file.empty()) {
    stdin_path = place(dir, c.stdin_file);
    for (const File& f : c.files)
      if (f.name[0] == '/' && f.tail == c.stdin_file) stdin_path = f.name;
  }
  RunOptions options;
  options.timeout_seconds = kTimeoutSeconds;
  options.kill_above_rss_kib = kKillAboveKiB;
  options.env = kRunEnv;
  options.capture_max = 1u << 16;
  const Run r = bmm::test::run_bmm(dir, args, "", stdin_path, options);
  if (std::getenv("BMM_PROPERTY_VERBOSE") != nullptr)
    MESSAGE(command << " " << index << (c.what.empty() ? "" : " [" + c.what + "]") << ": exit " << r.status << ", "
                    << r.peak_rss_kib / kMiB << " MiB: " << bmm::test::command_line(c.args) << "\n  "
                    << r.err.substr(0, 300));

  ++totals.runs;
  if (r.peak_rss_kib > totals.max_rss_kib) {
    totals.max_rss_kib = r.peak_rss_kib;
    totals.max_rss_command = bmm::test::command_line(c.args);
  }
  std::vector<std::string> problems;
  if (r.timed_out) problems.push_back("did not finish within " + std::to_string(kTimeoutSeconds) + " s (killed)");
  if (r.killed_for_rss) problems.push_back("killed: resident set above " + std::to_string(kKillAboveKiB / kMiB) + " MiB");
  if (r.signal != 0 && !r.timed_out && !r.killed_for_rss) problems.push_back("ended by signal " + std::to_string(r.signal));
  if (!kSanitized && r.peak_rss_kib > kMemoryLimitKiB + kRssSlackKiB)
    problems.push_back("peak RSS " + std::to_string(r.peak_rss_kib / kMiB) + " MiB > limit 256 MiB + slack " +
                       std::to_string(kRssSlackKiB / kMiB) + " MiB");
  const bool one_line = !r.err.empty() && r.err.size() == r.err_size && r.err.find('\n') == r.err.size() - 1;
  if (r.status == 0) {
    ++totals.successes;
    const bool alpha_note = command == "fuse" && one_line && r.err.rfind("bmm fuse: note: --alpha sums to", 0) == 0;
    if (!r.err.empty() && !alpha_note) problems.push_back("exit 0 with a non-empty stderr");
  } else if (r.status == 2) {
    ++totals.failures;
    if (r.out_size != 0) problems.push_back("exit 2 with " + std::to_string(r.out_size) + " bytes on stdout");
    if (!one_line) problems.push_back("exit 2 without exactly one line on stderr (" + std::to_string(r.err_size) + " bytes)");
    else if (!bmm::test::printable_line(r.err)) problems.push_back("exit 2: the error line is not printable ASCII");
    else if (r.err.rfind("bmm", 0) != 0 || r.err.find(": error: ") == std::string::npos)
      problems.push_back("exit 2: the line is not 'bmm[ CMD]: error: ...'");
    else if (r.err.size() > 1100) problems.push_back("exit 2: the error line has " + std::to_string(r.err.size()) + " bytes");
    for (const auto& o : c.outputs)
      if (fs::exists(dir.path / o)) problems.push_back("exit 2 but " + o + " was left behind");
  } else if (!r.timed_out && !r.killed_for_rss && r.signal == 0) {
    problems.push_back("exit status " + std::to_string(r.status) + " (expected 0 or 2)");
  }
  if (problems.empty()) return;

  // Keep the files for the replay and say how.
  const fs::path kept = fs::temp_directory_path() /
                        ("bmm-property-" + command + "-" + std::to_string(seed) + "-" + std::to_string(index));
  std::error_code ec;
  fs::remove_all(kept, ec);
  fs::copy(dir.path, kept, fs::copy_options::recursive, ec);
  std::string replay = "cd " + kept.string() + " && ";
  for (const auto& e : kRunEnv) replay += e + " ";
  replay += "bmm";
  for (const auto& a : c.args) {
    std::string arg = a.size() > 1 && a[0] == '@' ? a.substr(1) : a;
    for (const File& f : c.files)
      if (f.name[0] == '/' && f.tail == arg) arg = f.name;
    replay += " " + shell_quote(arg);
  }
  if (!c.stdin_file.empty()) replay += " < " + c.stdin_file;
  std::string list;
  for (const auto& p : problems) list += "\n  - " + p;
  FAIL_CHECK("property violated: " << command << " case " << index << " (BMM_PROPERTY_SEED=" << seed << ")"
             << "\n  mutations: " << (c.what.empty() ? "none" : c.what) << list << "\n  exit status " << r.status
             << ", signal " << r.signal << ", peak RSS " << r.peak_rss_kib / kMiB << " MiB, stdout "
             << r.out_size << " bytes\n  stderr: " << r.err.substr(0, 400) << "\n  replay: " << replay);
}

// ---------------------------------------------------------------------------------------------------
// The cases of each subcommand.

// With probability `p`, one mutation of one of the case's input files (indices `which`, JSON or CSV).
void maybe_mutate(Gen& g, Case& c, double p, const std::vector<std::pair<std::size_t, bool>>& which) {
  if (which.empty() || g.valid() || !g.chance(p)) return;
  const auto [i, json] = g.pick(which);
  const std::string name = c.files[i].name;
  std::string what = mutate(g, c.files[i], json);
  if (g.chance(0.2) && c.files[i].name[0] != '/' && !c.files[i].directory && c.files[i].pad == 0)
    what += " + " + mutate(g, c.files[i], json);
  if (c.files[i].name[0] == '/') c.files[i].tail = name;  // the special path stands for `name`
  c.what += (c.what.empty() ? "" : "; ") + name + ": " + what;
}

// With probability `p`, the file argument `@name` is read from standard input ("-") instead.
void maybe_stdin(Gen& g, Case& c, const std::string& name, double p) {
  if (!g.chance(p)) return;
  for (auto& a : c.args)
    if (a == "@" + name) {
      a = "-";
      c.stdin_file = name;
      return;
    }
}

// A flag with a value, or (with probability `p_skip`) nothing.
void flag(Gen& g, Case& c, double p, const std::string& name, const std::string& value) {
  if (!g.chance(p)) return;
  c.args.push_back(name);
  c.args.push_back(value);
}

Case normconst_case(Gen& g) {
  Case c{{"normconst", "--kappa", g.list(3, [&] { return g.real(-1e12, 0); })}};
  if (g.chance(0.4)) c.args.push_back("--hessian");
  return c;
}

Case sample_case(Gen& g) {
  Case c{{"sample", "@b.json", "-n", g.count(1, 2000)}, {{"b.json", g.chance(0.5) ? kBingham : kBingham2}}};
  flag(g, c, 0.5, "--seed", g.seed());
  if (g.chance(0.4)) {
    c.args.insert(c.args.end(), {"--method", g.chance(0.9) ? "mh" : g.pick(std::vector<std::string>{"gibbs", "", "MH"})});
    flag(g, c, 0.5, "--burn-in", g.count(0, 1000));
    flag(g, c, 0.5, "--thinning", g.count(1, 20));
  } else {
    flag(g, c, 0.2, "--method", "exact");
    flag(g, c, 0.05, "--thinning", g.count(1, 20));  // an error with exact
  }
  maybe_mutate(g, c, 0.4, {{0, true}});
  maybe_stdin(g, c, "b.json", 0.15);
  return c;
}

Case fit_case(Gen& g) {
  Case c;
  if (g.chance(0.75)) {
    c = {{"fit", "@s.csv"}, {{"s.csv", g.chance(0.7) ? kSamples : kWeightedSamples}}};
    maybe_mutate(g, c, 0.6, {{0, false}});
    maybe_stdin(g, c, "s.csv", 0.15);
  } else {
    double m[4], sum = 0;
    for (double& x : m) sum += x = g.uniform();
    std::sort(m, m + 4);
    std::string moments;
    for (int i = 0; i < 4; ++i) {
      if (i > 0) moments += ',';
      moments += bmm::test::format17(m[i] / sum);
    }
    c = {{"fit", "--moments", g.chance(0.8) ? moments : g.list(4, [&] { return g.real(0, 1); })}};
  }
  flag(g, c, 0.3, "--min-kappa", g.real(-1e12, 0));
  return c;
}

Case distribution_case(Gen& g, const std::string& command) {
  Case c{{command, "@a.json"}, {{"a.json", g.pick(std::vector<std::string>{kBingham, kBingham2})}}};
  if (command != "entropy") {
    c.args.push_back("@b.json");
    c.files.push_back({"b.json", g.pick(std::vector<std::string>{kBingham, kBingham2})});
  }
  maybe_mutate(g, c, 0.75, command == "entropy" ? std::vector<std::pair<std::size_t, bool>>{{0, true}}
                                                : std::vector<std::pair<std::size_t, bool>>{{0, true}, {1, true}});
  maybe_stdin(g, c, g.chance(0.5) ? "a.json" : "b.json", 0.15);
  return c;
}

Case fuse_case(Gen& g) {
  const std::string filter = g.pick(std::vector<std::string>{"smc", "mr", "histogram", "raw", "average", "smc", "mr"});
  const bool baseline_without_model = filter == "raw" || filter == "average";
  const std::string model = baseline_without_model ? "" : g.pick(std::vector<std::string>{"gaussian", "symmetric", "views"});
  Case c{{"fuse", "@seq.csv"}, {{"seq.csv", model == "views" ? kViews : kSequence}}};
  if (g.chance(0.9) || filter != "smc") c.args.insert(c.args.end(), {"--filter", filter});
  if (!model.empty()) c.args.insert(c.args.end(), {"--model", model});
  std::vector<std::pair<std::size_t, bool>> inputs = {{0, false}};
  if (model == "views") {
    c.files.push_back({"dirs.csv", kDirections});
    c.args.insert(c.args.end(), {"--directions", "@dirs.csv"});
    inputs.push_back({1, false});
  }
  // The filter's own size flags (cheap defaults unless drawn).
  if (filter == "smc") c.args.insert(c.args.end(), {"--particles", g.chance(0.6) ? g.count(1, 3000) : "300"});
  if (filter == "mr") flag(g, c, 0.6, "--nmax", g.count(1, 20));
  if (filter == "histogram") c.args.insert(c.args.end(), {"--grid", g.chance(0.6) ? g.count(1, 5000, 100000000) : "2000"});
  if (filter == "smc" || filter == "mr") {
    flag(g, c, 0.3, "--seed", g.seed());
    flag(g, c, 0.3, "--threads", g.count(0, 4, 1024));
  }
  // The model's flags.
  if (model == "gaussian" || model == "symmetric") flag(g, c, 0.4, "--kappa", g.real(-1e12, 0));
  if (model == "gaussian") flag(g, c, 0.3, "--alpha", g.weights(2));
  if (model == "symmetric") {
    std::string folds = "4";
    if (g.chance(0.4)) {
      folds = g.chance(0.9) ? g.count(1, 12, 1000) : "1000";
      c.args.insert(c.args.end(), {"--folds", folds});
    }
    const auto n = std::strtoull(folds.c_str(), nullptr, 10);
    if (n >= 1 && n <= 1001) flag(g, c, 0.3, "--alpha", g.weights(static_cast<std::size_t>(n) + 1));
    flag(g, c, 0.3, "--symmetry-axis", g.vector3());
  }
  if (model == "views") flag(g, c, 0.4, "--view-kappa", g.real(-1e12, 0));
  flag(g, c, 0.4, "--truth", g.chance(0.7) ? kTruth : g.quaternion());
  if (g.chance(0.2)) c.args.push_back("--json");
  // Now and then a flag that does not apply, or a size flag of another filter.
  if (g.chance(0.08))
    flag(g, c, 1, g.pick(std::vector<std::string>{"--particles", "--nmax", "--grid", "--folds", "--view-kappa", "--kappa"}),
         g.count(1, 10));
  maybe_mutate(g, c, 0.45, inputs);
  maybe_stdin(g, c, "seq.csv", 0.1);
  return c;
}

Case synth_case(Gen& g) {
  const std::string object = g.pick(std::vector<std::string>{"valve", "control", "filter", "bunny", "mug", "teapot"});
  Case c{{"synth", object, "--out-dir", "@out"}, {}, {"out"}};
  flag(g, c, 0.4, "--seed", g.seed());
  const bool sequences = (object == "bunny" || object == "mug") ? g.chance(0.6) : g.chance(0.05);
  if (sequences) flag(g, c, 1, "--sequences", g.count(1, 3, 1000));
  // Many views only with few sequences: the files' total size stays small.
  const bool few = !sequences || std::strtoull(c.args.back().c_str(), nullptr, 10) <= 3;
  // At its maximum (10^6 views) a rotation object writes ~80 MB; a view-classification object writes
  // ~600 MB per sequence, too much for this test: only its maximum + 1 is drawn.
  const bool classes = object == "bunny" || object == "mug";
  flag(g, c, 0.5, "--views", few ? g.count(1, 40, 1000000, !classes) : g.count(1, 25));
  if (g.chance(0.3)) {
    c.args.insert(c.args.end(), {"--noise", g.chance(0.85) ? "heavy" : g.pick(std::vector<std::string>{"gaussian", "cauchy", ""})});
    flag(g, c, 0.4, "--outlier-fraction", g.real(0, 1));
    flag(g, c, 0.4, "--outlier-scale", g.real(1, 20));
  }
  if (g.chance(0.05)) c.files.push_back({"out", "a file, not a directory"});  // --out-dir names a file
  else if (g.chance(0.05)) c.files.push_back({"out", "", 0, ' ', "", true});  // an existing directory
  if (!c.files.empty()) c.outputs.clear();  // "out" exists before the run
  return c;
}

Case sweep_case(Gen& g) {
  Case c{{"sweep", "@seq.csv", "--truth", kTruth, "--config", "@grid.json"},
         {{"seq.csv", kSequence}, {"grid.json", kSweepConfig}},
         {"table.csv", "table.md"}};
  // Config fields drawn over their ranges (the grid stays a few runs, or is far too large).
  std::string config = "{";
  const auto field = [&](const std::string& name, const std::string& value) {
    config += (config.size() > 1 ? ", " : "") + ("\"" + name + "\": ") + value;
  };
  const auto long_list = [&](std::size_t n, const std::function<std::string()>& item) {
    std::string s = "[";
    for (std::size_t i = 0; i < n; ++i) s += (i ? ", " : "") + item();
    return s + "]";
  };
  const bool huge_grid = g.chance(0.1);
  field("particles", g.chance(0.7) ? "[" + g.count(2, 400) + "]" : g.chance(0.5) ? "[]" : "[200, 300]");
  field("n_max", g.chance(0.7) ? "[" + g.count(1, 10) + "]" : huge_grid ? long_list(1000, [&] { return g.count(1, 10); }) : "[]");
  field("gaussian_alpha", huge_grid ? long_list(1000, [] { return std::string("[0.95, 0.05]"); })
                                    : g.chance(0.8) ? "[[0.95, 0.05]]" : "[[" + g.weights(2) + "]]");
  field("kappa", huge_grid ? long_list(1000, [&] { return g.real(-1000, 0); }) : "[" + g.real(-1e12, 0) + "]");
  if (g.chance(0.2)) field("symmetric_alpha", "[[" + g.weights(5) + "]]");
  if (g.chance(0.2)) field("symmetry_folds", g.count(1, 8, 1000));
  if (g.chance(0.2)) field("symmetry_axis", "[" + g.vector3() + "]");
  if (g.chance(0.2)) field("product_weights", g.pick(std::vector<std::string>{R"(["exact", "dropped"])", R"(["dropped"])", "[]", R"(["x"])"}));
  field("map_samples", g.chance(0.7) ? "500" : g.count(1, 2000));
  field("histogram_rotations", g.chance(0.7) ? "2000" : g.count(1, 5000, 100000000));
  field("late_views", g.chance(0.8) ? "2" : g.count(1, 10));
  if (g.chance(0.2)) field("baselines", g.chance(0.5) ? "false" : "true");
  if (g.chance(0.1)) field("map_refine", "false");
  c.files[1].text = config + "}";
  flag(g, c, 0.3, "--seed", g.seed());
  flag(g, c, 0.3, "--threads", g.count(0, 4, 1024));
  flag(g, c, 0.2, "--top", g.count(1, 10));
  flag(g, c, 0.1, "--table", g.chance(0.5) ? "3" : g.count(1, 3));
  if (g.chance(0.6)) c.args.insert(c.args.end(), {"--csv", "@table.csv"});
  if (g.chance(0.4)) c.args.insert(c.args.end(), {"--markdown", "@table.md"});
  maybe_mutate(g, c, 0.4, {{0, false}, {1, true}});
  return c;
}

Case egi_case(Gen& g) {
  std::string n = g.chance(0.6) ? g.count(1, 3000, 1000000000, false) : "2000";
  if (n == "1000000000") n = "1000000001";  // the documented maximum is valid, but too long a run here
  Case c{{"egi", "@in.json", "-o", "@out.png", "-n", n},
         {{"in.json", g.chance(0.5) ? kMixture : kBingham}},
         {"out.png"}};
  flag(g, c, 0.3, "--seed", g.seed());
  flag(g, c, 0.3, "--point", g.vector3());
  const bool big_image = g.chance(0.15);
  flag(g, c, big_image ? 1 : 0.6, "--width", g.count(216, 400, 8192));  // the heat map needs 216 x 88
  flag(g, c, big_image ? 1 : 0.6, "--height", g.count(88, 200, 8192));
  flag(g, c, 0.4, "--bins", g.count(1, 64, 8192) + (g.chance(0.95) ? "," + g.count(1, 32, 8192) : ""));
  flag(g, c, 0.3, "--reduce", g.count(1, 3));
  flag(g, c, 0.2, "--title", g.chance(0.5) ? "EGI" : g.junk());
  // A small image unless drawn otherwise (the default 900 x 460 costs time, not coverage).
  if (std::find(c.args.begin(), c.args.end(), "--width") == c.args.end()) c.args.insert(c.args.end(), {"--width", "240"});
  if (std::find(c.args.begin(), c.args.end(), "--height") == c.args.end()) c.args.insert(c.args.end(), {"--height", "120"});
  maybe_mutate(g, c, 0.4, {{0, true}});
  maybe_stdin(g, c, "in.json", 0.1);
  return c;
}

Case plot_case(Gen& g) {
  Case c{{"plot-errors", "@e.csv", "-o", "@out.png"}, {{"e.csv", kErrors}}, {"out.png"}};
  std::vector<std::pair<std::size_t, bool>> inputs = {{0, false}};
  if (g.chance(0.4)) {
    c.args.insert(c.args.begin() + 2, g.chance(0.7) ? "@truth.json" : "@truth.json:raw measurements");
    c.files.push_back({"truth.json", kTruthJson});
    inputs.push_back({1, true});
  }
  flag(g, c, 0.5, "--width", g.count(156, 400, 8192));  // the plot needs 156 x 140
  flag(g, c, 0.5, "--height", g.count(140, 300, 8192));
  if (std::find(c.args.begin(), c.args.end(), "--width") == c.args.end()) c.args.insert(c.args.end(), {"--width", "300"});
  if (std::find(c.args.begin(), c.args.end(), "--height") == c.args.end()) c.args.insert(c.args.end(), {"--height", "200"});
  flag(g, c, 0.2, "--title", g.chance(0.5) ? "errors" : g.junk());
  flag(g, c, 0.2, "--y-label", g.chance(0.5) ? "deg" : g.junk());
  if (g.chance(0.3)) c.args.push_back("--log-y");
  if (g.chance(0.2)) c.args.push_back("--no-legend");
  if (g.chance(0.2)) c.args.push_back("--legend-below");
  maybe_mutate(g, c, 0.5, inputs);
  maybe_stdin(g, c, "e.csv", 0.1);
  return c;
}

void run_property(const std::string& command, const std::function<Case(Gen&)>& make) {
  // No run may write more than 1 GiB to a file (stdout or an output): SIGXFSZ, a failed case, rather
  // than a full disk. The soft limit is inherited by the children (and bounds this process too, whose
  // largest file is an input of just over BMM_MAX_INPUT_BYTES).
  struct rlimit fsize {};
  REQUIRE(getrlimit(RLIMIT_FSIZE, &fsize) == 0);
  fsize.rlim_cur = std::min<rlim_t>(fsize.rlim_max, rlim_t{1} << 30);
  REQUIRE(setrlimit(RLIMIT_FSIZE, &fsize) == 0);
  const std::uint64_t seed = env_count("BMM_PROPERTY_SEED", 17);
  // BMM_TEST_QUICK (the sanitizer presets, where every run is slower): 24 cases.
  const std::size_t cases = env_count("BMM_PROPERTY_CASES", std::getenv("BMM_TEST_QUICK") ? 24 : 40);
  Totals totals;
  std::uint64_t command_hash = 1469598103934665603ull;  // FNV-1a of the name: each command its own stream
  for (char ch : command) command_hash = (command_hash ^ static_cast<unsigned char>(ch)) * 1099511628211ull;
  for (std::size_t i = 0; i < cases; ++i) {
    Gen g(seed ^ command_hash ^ (0x9e3779b97f4a7c15ull * (i + 1)));
    run_case(command, seed, i, make(g), totals);
  }
  // A child's ru_maxrss counts this process's own peak resident set too (exec records the peak of the
  // address space it replaces, which a fork or vfork child shares or copies): it must stay small.
  struct rusage self {};
  getrusage(RUSAGE_SELF, &self);
  // (It grows slowly with the number of cases: within the slack, so that limit + slack stays a bound.)
  if (!kSanitized)
    CHECK_MESSAGE(self.ru_maxrss < kRssSlackKiB, "the test's own peak RSS " << self.ru_maxrss << " KiB");
  MESSAGE(command << ": " << totals.runs << " runs, " << totals.successes << " succeeded, " << totals.failures
                  << " refused (exit 2); largest peak RSS " << totals.max_rss_kib / kMiB << " MiB ("
                  << totals.max_rss_command << "); the test's own peak RSS " << self.ru_maxrss / kMiB << " MiB");
}

}  // namespace

TEST_CASE("property: the child's peak RSS is measured (a run of bmm --version is small)") {
  TempDir dir;
  RunOptions options;
  options.timeout_seconds = kTimeoutSeconds;
  options.env = kRunEnv;
  const Run r = bmm::test::run_bmm(dir, {"--version"}, "", "/dev/null", options);
  CHECK(r.status == 0);
  CHECK(r.peak_rss_kib > 0);
  if (!kSanitized) CHECK(r.peak_rss_kib < kRssSlackKiB);
  MESSAGE("bmm --version: peak RSS " << r.peak_rss_kib << " KiB");
}

TEST_CASE("property: normconst") { run_property("normconst", normconst_case); }
TEST_CASE("property: sample") { run_property("sample", sample_case); }
TEST_CASE("property: fit") { run_property("fit", fit_case); }
TEST_CASE("property: product") { run_property("product", [](Gen& g) { return distribution_case(g, "product"); }); }
TEST_CASE("property: kl") { run_property("kl", [](Gen& g) { return distribution_case(g, "kl"); }); }
TEST_CASE("property: entropy") { run_property("entropy", [](Gen& g) { return distribution_case(g, "entropy"); }); }
TEST_CASE("property: fuse (smc, mr, raw, average, histogram, gaussian, symmetric, views)") {
  run_property("fuse", fuse_case);
}
TEST_CASE("property: synth") { run_property("synth", synth_case); }
TEST_CASE("property: sweep") { run_property("sweep", sweep_case); }
TEST_CASE("property: egi") { run_property("egi", egi_case); }
TEST_CASE("property: plot-errors") { run_property("plot-errors", plot_case); }
