// bmm egi and bmm plot-errors, run as a process: a PNG appears with the PNG signature and the
// requested size (IHDR), its pixels show the figure's parts where they belong (the density's peak
// and the empty far side, the colour bar, frame, ticks and labels; the curves through their points,
// grid lines, axes, legend and title), the JSON summary is right, and bad input exits 2 with one
// line on stderr and nothing written (an existing output file unchanged).
#include "cli_process.hpp"
#include "png_pixels.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

namespace {

using bmm::test::Colour;
using bmm::test::dark;
using bmm::test::PngPixels;
using bmm::test::read_png_pixels;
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

// The figures' layout (tools/cli/figures.cpp). The heat map: the map inside margins of 60 pixels
// left, 36 top, 140 right and 36 bottom, framed by a black rule just outside; the colour bar 32
// pixels right of the map, 16 wide, as tall as the map.
constexpr int kMapLeft = 60, kMapTop = 36, kMapRight = 140, kMapBottom = 36, kBarGap = 32, kBarWidth = 16;
// The line plot: the plot area inside margins of 100 left, 52 top, 24 right and 56 bottom, the x
// axis along its bottom row and the y axis along its left column.
constexpr int kPlotLeft = 100, kPlotTop = 52, kPlotRight = 24, kPlotBottom = 56;
// viridis(0) and viridis(1): the heat map's colours of no density and of the peak.
constexpr Colour kViridisLow{0x44, 0x01, 0x54}, kViridisHigh{0xFD, 0xE7, 0x25};
constexpr Colour kBlack{0, 0, 0}, kWhite{255, 255, 255}, kGridGrey{200, 200, 200};
// The first two curve colours (Tableau's blue and orange).
constexpr Colour kFirstCurve{31, 119, 180}, kSecondCurve{255, 127, 14};

bool black(Colour c) { return c == kBlack; }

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

TEST_CASE("bmm egi: the peak, the far side, the colour bar, the frame, ticks and labels where they belong") {
  TempDir dir;
  const std::string b = dir.write("B.json", kBingham);
  const std::string out = dir.file("b.png");
  // Coarse bins (5 deg of longitude) and many samples: a smooth blob of a few bins around the mode.
  const Run r = run_bmm(dir, {"egi", b, "-n", "200000", "--seed", "3", "--bins", "72,36", "--width", "420", "--height",
                              "260", "--title", "Bingham at the identity", "-o", out});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const PngPixels png = read_png_pixels(out);
  REQUIRE(png.width == 420);
  REQUIRE(png.height == 260);
  const int left = kMapLeft, top = kMapTop, width = 420 - kMapLeft - kMapRight, height = 260 - kMapTop - kMapBottom;
  const int right = left + width - 1, bottom = top + height - 1;  // the map's last column and row
  // The mode rotates p = (1, 1, 1) / sqrt 3 onto itself: longitude 45 deg, z = 1 / sqrt 3.
  const double peak_x = left + (45.0 + 180) / 360 * width, peak_y = top + (1 - 1 / std::sqrt(3.0)) / 2 * height;
  // The peak bin is drawn in viridis(1), within about a bin (3 x 5 pixels) of the mode, and nowhere else.
  int peak_pixels = 0;
  for (int y = top; y <= bottom; ++y)
    for (int x = left; x <= right; ++x)
      if (png.at(x, y) == kViridisHigh) {
        ++peak_pixels;
        CHECK_MESSAGE(std::abs(x + 0.5 - peak_x) <= 10, "peak colour at x = " << x << ", expected near " << peak_x);
        CHECK_MESSAGE(std::abs(y + 0.5 - peak_y) <= 12, "peak colour at y = " << y << ", expected near " << peak_y);
      }
  CHECK(peak_pixels >= 6);  // at least one whole bin
  // The density is local: bright cells (over half the peak: green > 150 in viridis) cover a few bins.
  const int bright = png.count(left, top, right, bottom, [](Colour c) { return c.g > 150; });
  CHECK(bright >= peak_pixels);
  CHECK(bright < width * height / 40);
  // The far side (around longitude -135, z = -1 / sqrt 3) is empty: viridis(0), pixel for pixel.
  const int far_x = left + width / 8, far_y = top + static_cast<int>((1 + 1 / std::sqrt(3.0)) / 2 * height);
  CHECK(png.count(far_x - 12, far_y - 12, far_x + 12, far_y + 12, [](Colour c) { return c == kViridisLow; }) == 25 * 25);
  // The frame: black rules just outside the map.
  CHECK(png.count(left - 1, top - 1, left - 1, bottom + 1, black) == height + 2);
  CHECK(png.count(right + 1, top - 1, right + 1, bottom + 1, black) == height + 2);
  CHECK(png.count(left - 1, top - 1, right + 1, top - 1, black) == width + 2);
  CHECK(png.count(left - 1, bottom + 1, right + 1, bottom + 1, black) == width + 2);
  // Longitude ticks every 90 deg under the map, each with its label below; latitude ticks left of it.
  for (int k = 0; k <= 4; ++k) {
    const int x = left + static_cast<int>(std::lround(k * width / 4.0));
    CAPTURE(x);
    CHECK(png.count(x, bottom + 1, x, bottom + 5, black) == 5);
    CHECK(png.count(std::max(0, x - 16), bottom + 7, std::min(419, x + 16), bottom + 22, dark) > 8);
  }
  const int equator = top + height / 2;
  CHECK(png.count(left - 5, equator, left - 1, equator, black) == 5);
  CHECK(png.count(left - 30, equator - 8, left - 7, equator + 8, dark) > 8);  // "0"
  // The colour bar: viridis from the peak at its top to 0 at its bottom, darker all the way down.
  const int bar_left = right + 1 + kBarGap, bar_middle = bar_left + kBarWidth / 2;
  CHECK(bmm::test::close(png.at(bar_middle, top), kViridisHigh, 12));
  CHECK(bmm::test::close(png.at(bar_middle, bottom), kViridisLow, 12));
  for (int y = top; y < bottom; ++y) CHECK(png.at(bar_middle, y).g >= png.at(bar_middle, y + 1).g);
  CHECK(png.count(bar_left - 1, top - 1, bar_left - 1, bottom + 1, black) == height + 2);
  CHECK(png.count(bar_left + kBarWidth, top - 1, bar_left + kBarWidth, bottom + 1, black) == height + 2);
  // Its tick labels right of it, "1/sr" above it, the title above the map; white between map and bar.
  CHECK(png.count(bar_left + kBarWidth + 7, top - 8, 419, bottom + 8, dark) > 30);
  CHECK(png.count(bar_left - 4, top - 18, bar_left + 40, top - 2, dark) > 10);
  CHECK(png.count(left, 4, 419, top - 20, dark) > 60);
  CHECK(png.count(right + 2, top, bar_left - 2, bottom, [](Colour c) { return c == kWhite; }) ==
        (bar_left - right - 3) * height);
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

TEST_CASE("bmm plot-errors: the curves through their points, grid, axes, legend and labels where they belong") {
  TempDir dir;
  const std::string a = dir.write("smc.csv", "view,error_deg\n0,3.5\n1,1.25\n2,0.5\n");
  const std::string t = dir.write("raw.csv", "view,error_deg\n0,2\n1,90\n2,4\n");
  const std::string out = dir.file("e.png");
  const Run r = run_bmm(dir, {"plot-errors", a + ":SMC", t + ":raw", "--log-y", "--title", "SMC and raw", "--width", "640",
                              "--height", "400", "-o", out});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const PngPixels png = read_png_pixels(out);
  REQUIRE(png.width == 640);
  REQUIRE(png.height == 400);
  const int left = kPlotLeft, top = kPlotTop, width = 640 - kPlotLeft - kPlotRight, height = 400 - kPlotTop - kPlotBottom;
  const int bottom = top + height;  // the x axis's row
  // x 0..2 over the width; y over the decades 0.1..100 (below 0.5, above 90); a point (x, y) is drawn
  // at the centre of its pixel.
  const auto column = [&](double x) { return left + 0.5 + x / 2 * width; };
  const auto row = [&](double y) { return bottom + 0.5 - (std::log10(y) + 1) / 3 * height; };
  const auto pixel = [](double v) { return static_cast<int>(std::floor(v)); };
  const std::vector<std::pair<std::vector<double>, Colour>> curves = {{{3.5, 1.25, 0.5}, kFirstCurve},
                                                                      {{2, 90, 4}, kSecondCurve}};
  for (const auto& [errors, colour] : curves)
    for (std::size_t i = 0; i < errors.size(); ++i) {
      const double x = column(static_cast<double>(i)), y = row(errors[i]);
      CAPTURE(x);
      CAPTURE(y);
      // The point's marker, and the line halfway to the next point (2 pixels wide: one pixel covered).
      CHECK(bmm::test::close(png.at(pixel(x), pixel(y)), colour, 8));
      if (i + 1 < errors.size()) {
        const double mx = (x + column(i + 1.0)) / 2, my = (y + row(errors[i + 1])) / 2;
        CHECK(png.near(pixel(mx), pixel(my), 1, colour, 8));
      }
    }
  // No curve outside the plot area.
  const auto curve = [](Colour c) { return bmm::test::close(c, kFirstCurve, 40) || bmm::test::close(c, kSecondCurve, 40); };
  CHECK(png.count(0, 0, left - 4, 399, curve) == 0);
  CHECK(png.count(0, bottom + 4, 639, 399, curve) == 0);
  CHECK(png.count(0, 0, 639, top - 4, curve) == 0);
  // The axes: black along the plot area's left column and bottom row; a grey grid line at each decade,
  // here at 1 (a third of the way up), between the curves.
  CHECK(png.count(left, top + 8, left, top + 120, black) == 113);
  CHECK(png.count(left + 10, bottom, left + width - 4, bottom, black) == width - 13);
  const int decade = bottom - static_cast<int>(std::lround(height / 3.0));
  CHECK(png.count(left + 150, decade, left + 230, decade, [](Colour c) { return c == kGridGrey; }) == 81);
  // x ticks every 0.2 under the axis, labels under them; the y labels right-aligned left of the axis.
  for (int k = 0; k <= 10; ++k) {
    const int x = left + static_cast<int>(std::lround(k * width / 10.0));
    CAPTURE(x);
    CHECK(png.count(x, bottom + 1, x, bottom + 4, black) == 4);
  }
  CHECK(png.count(left - 20, bottom + 6, left + 20, bottom + 24, dark) > 8);       // "0"
  CHECK(png.count(left - 40, decade - 8, left - 8, decade + 8, dark) > 5);        // "1"
  CHECK(png.count(left - 6, decade - 8, left - 1, decade + 8, dark) == 5);        // only the tick
  CHECK(png.count(left + width / 2 - 30, bottom + 26, left + width / 2 + 30, bottom + 44, dark) > 20);  // "view"
  CHECK(png.count(4, top - 28, 200, top - 10, dark) > 40);                         // the y label
  // The title, centred over the plot area.
  int title_pixels = 0;
  double title_x = 0;
  for (int y = 2; y <= 22; ++y)
    for (int x = 0; x < 640; ++x)
      if (dark(png.at(x, y))) ++title_pixels, title_x += x;
  REQUIRE(title_pixels > 40);
  CHECK(title_x / title_pixels == doctest::Approx(left + width / 2.0).epsilon(0.03));
  // The legend, top right in the plot area: a box with a swatch and a label per curve.
  const int legend_right = left + width - 8, legend_top = top + 8;
  CHECK(png.count(legend_right, legend_top, legend_right, legend_top + 48, black) == 49);
  CHECK(png.count(legend_right - 100, legend_top + 13, legend_right, legend_top + 13,
                  [](Colour c) { return c == kFirstCurve; }) >= 18);
  CHECK(png.count(legend_right - 100, legend_top + 33, legend_right, legend_top + 33,
                  [](Colour c) { return c == kSecondCurve; }) >= 18);
  CHECK(png.count(legend_right - 40, legend_top + 4, legend_right - 2, legend_top + 44, dark) > 30);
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
