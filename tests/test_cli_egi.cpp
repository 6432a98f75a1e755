// bmm egi and bmm plot-errors, run as a process: a PNG appears with the PNG signature and the
// requested size (IHDR), the JSON summary is right, and bad input exits 2 with one line on stderr
// and nothing written (an existing output file unchanged).
#include "cli_process.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numbers>
#include <string>

namespace {

using bmm::test::Run;
using bmm::test::TempDir;
using bmm::test::run_bmm;
using bmm::test::slurp;
namespace fs = std::filesystem;

const std::string kBingham = R"({"kappa": [-900, -900, -480], "V": [[0,1,0,0],[0,0,1,0],[0,0,0,1],[1,0,0,0]]})";
const std::string kMixture =
    R"({"components": [{"weight": 0.5, "kappa": [-300, -300, -300], "V": [[0,1,0,0],[0,0,1,0],[0,0,0,1],[1,0,0,0]]},)"
    R"({"weight": 0.5, "kappa": [-300, -300, -300], "V": [[1,0,0,0],[0,0,1,0],[0,0,0,1],[0,1,0,0]]}]})";

std::uint32_t big_endian(const std::string& s, std::size_t at) {
  std::uint32_t v = 0;
  for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<unsigned char>(s[at + i]);
  return v;
}

// A PNG with the 8-byte signature, then the IHDR chunk (length 13) holding width and height.
void check_png(const std::string& path, std::uint32_t width, std::uint32_t height) {
  REQUIRE(fs::exists(path));
  const std::string bytes = slurp(path);
  REQUIRE(bytes.size() > 33);
  CHECK(bytes.substr(0, 8) == std::string("\x89PNG\r\n\x1a\n", 8));
  CHECK(big_endian(bytes, 8) == 13);
  CHECK(bytes.substr(12, 4) == "IHDR");
  CHECK(big_endian(bytes, 16) == width);
  CHECK(big_endian(bytes, 20) == height);
  CHECK(static_cast<int>(bytes[24]) == 8);  // bit depth
  CHECK(static_cast<int>(bytes[25]) == 2);  // colour type RGB
  CHECK(bytes.substr(bytes.size() - 8, 4) == "IEND");
}

// Exit 2, one line on stderr naming the command, no PNG and no temporary in `dir`.
void check_failure(const Run& r, const fs::path& dir, const std::string& needle) {
  CHECK(r.status == 2);
  CHECK(r.out.empty());
  CHECK(r.err.find(needle) != std::string::npos);
  CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  CHECK(fs::is_empty(dir));
}

}  // namespace

TEST_CASE("bmm egi: a Bingham and a mixture become PNGs of the requested size") {
  TempDir dir;
  const std::string b = dir.write("B.json", kBingham);
  const std::string m = dir.write("M.json", kMixture);
  const fs::path pics = dir.path / "pics";
  fs::create_directory(pics);

  Run r = run_bmm(dir, {"egi", b, "-n", "20000", "--seed", "3", "--width", "420", "--height", "260", "-o",
                        (pics / "b.png").string()});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  check_png((pics / "b.png").string(), 420, 260);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["samples"] == 20000);
  CHECK(j["components"] == 1);
  // Mode at the identity: the peak is at p = (1, 1, 1) / sqrt 3 (within a few 1-degree bins).
  const double dot = (j["peak_direction"][0].get<double>() + j["peak_direction"][1].get<double>() +
                      j["peak_direction"][2].get<double>()) / std::sqrt(3.0);
  CHECK(dot > std::cos(5 * std::numbers::pi / 180));

  r = run_bmm(dir, {"egi", m, "-n", "5000", "--reduce", "1", "--bins", "90,45", "-o", (pics / "m.png").string()});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  check_png((pics / "m.png").string(), 900, 460);
  const auto k = nlohmann::json::parse(r.out);
  CHECK(k["input_components"] == 2);
  CHECK(k["components"] == 1);
  CHECK(k["reduction"]["merges"] == 1);
  // Only the two PNGs: no temporaries left behind.
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(pics)) files += e.is_regular_file();
  CHECK(files == 2);
}

TEST_CASE("bmm egi: bad input exits 2 with nothing written") {
  TempDir dir;
  const std::string b = dir.write("B.json", kBingham);
  const std::string bad = dir.write("bad.json", R"({"kappa": [-1, -2], "V": []})");
  const std::string broken = dir.write("broken.json", "{\"kappa\": [");
  const fs::path pics = dir.path / "pics";
  fs::create_directory(pics);
  const std::string out = (pics / "out.png").string();
  check_failure(run_bmm(dir, {"egi", bad, "-o", out}), pics, "kappa");
  check_failure(run_bmm(dir, {"egi", broken, "-o", out}), pics, "broken.json");
  check_failure(run_bmm(dir, {"egi", dir.file("missing.json"), "-o", out}), pics, "missing.json");
  check_failure(run_bmm(dir, {"egi", b, "-n", "0", "-o", out}), pics, "-n");
  check_failure(run_bmm(dir, {"egi", b, "--width", "0", "-o", out}), pics, "--width");
  check_failure(run_bmm(dir, {"egi", b, "--width", "60", "-o", out}), pics, "too small");
  check_failure(run_bmm(dir, {"egi", b, "--bins", "360", "-o", out}), pics, "--bins");
  check_failure(run_bmm(dir, {"egi", b, "--point", "0,0,0", "-o", out}), pics, "--point");
  check_failure(run_bmm(dir, {"egi", b, "--reduce", "0", "-o", out}), pics, "--reduce");
  check_failure(run_bmm(dir, {"egi", b}), pics, "-o");
  check_failure(run_bmm(dir, {"egi", b, "-o", pics.string()}), pics, "directory");
  // A failing run leaves an existing output file as it was.
  std::ofstream(out) << "old";
  const Run r = run_bmm(dir, {"egi", b, "-n", "x", "-o", out});
  CHECK(r.status == 2);
  CHECK(slurp(out) == "old");
}

TEST_CASE("bmm plot-errors: fuse CSVs and a synth truth.json become one line plot") {
  TempDir dir;
  const std::string a = dir.write("smc.csv", "view,w,x,y,z,error_deg\n0,1,0,0,0,3.5\n1,1,0,0,0,1.25\n2,1,0,0,0,0.5\n");
  const std::string t = dir.write(
      "truth.json", R"({"measurements": [{"view": 0, "error_deg": 2}, {"view": 1, "error_deg": 90}, {"view": 2, "error_deg": 4}]})");
  const fs::path pics = dir.path / "pics";
  fs::create_directory(pics);
  const std::string out = (pics / "e.png").string();
  Run r = run_bmm(dir, {"plot-errors", a + ":SMC", t + ":raw", "--log-y", "--width", "640", "--height", "400", "-o", out});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  check_png(out, 640, 400);
  const auto j = nlohmann::json::parse(r.out);
  REQUIRE(j["curves"].size() == 2);
  CHECK(j["curves"][0]["label"] == "SMC");
  CHECK(j["curves"][0]["mean_error_deg"].get<double>() == doctest::Approx((3.5 + 1.25 + 0.5) / 3));
  CHECK(j["curves"][1]["label"] == "raw");
  CHECK(j["curves"][1]["max_error_deg"].get<double>() == 90);
  // Default label: the file's stem.
  r = run_bmm(dir, {"plot-errors", a, "-o", out});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  CHECK(nlohmann::json::parse(r.out)["curves"][0]["label"] == "smc");
  fs::remove(out);

  const std::string no_error = dir.write("noerr.csv", "view,w,x,y,z\n0,1,0,0,0\n");
  const std::string ragged = dir.write("ragged.csv", "view,w,x,y,z,error_deg\n0,1,0,0\n");
  const std::string text = dir.write("text.csv", "view,w,x,y,z,error_deg\n0,1,0,0,0,abc\n");
  check_failure(run_bmm(dir, {"plot-errors", no_error, "-o", out}), pics, "error_deg");
  check_failure(run_bmm(dir, {"plot-errors", ragged, "-o", out}), pics, ".csv:2: ");
  check_failure(run_bmm(dir, {"plot-errors", text, "-o", out}), pics, "abc");
  check_failure(run_bmm(dir, {"plot-errors", "-o", out}), pics, "FILE");
  check_failure(run_bmm(dir, {"plot-errors", a, "--height", "20", "-o", out}), pics, "too small");
}
