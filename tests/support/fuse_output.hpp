#pragma once
// The output of `bmm fuse` (CSV: "view,w,x,y,z[,error_deg]", or with --json one object, per view, each
// a complete line), parsed and checked against the sequence and the truth, for the fuse tests.
#include "bmm/kernels/quaternion.hpp"

#include "cli_process.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

namespace bmm::test {

/// Angle in degrees between two rotations of unit quaternions, independent of the library's formula:
/// 2 acos(|p . q|), computed as 4 asin(|p - s q| / 2) with s = sign(p . q) (accurate for small angles,
/// where acos loses half of the digits).
inline double angle_deg(const bmm::Quaternion& p, const bmm::Quaternion& q) {
  const double s = p.dot(q) < 0 ? -1.0 : 1.0;
  const double chord = (p.wxyz() - s * q.wxyz()).norm();
  return 4 * std::asin(std::min(1.0, chord / 2)) * 180 / std::numbers::pi;
}

/// One line of the CSV output.
struct Estimate {
  std::uint64_t view = 0;
  bmm::Quaternion q;
  double error_deg = -1;  ///< -1: no error column (run without --truth)
};

/// The CSV output: the header (with the error column iff `with_error`), then one complete line per view.
inline std::vector<Estimate> parse_csv(const std::string& out, bool with_error) {
  REQUIRE(!out.empty());
  REQUIRE(out.back() == '\n');
  const std::vector<std::string> lines = split(out, '\n');
  REQUIRE(!lines.empty());
  CHECK(lines[0] == (with_error ? "view,w,x,y,z,error_deg" : "view,w,x,y,z"));
  std::vector<Estimate> estimates;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const std::vector<std::string> f = split(lines[i], ',');
    REQUIRE(f.size() == (with_error ? 6u : 5u));
    Estimate e;
    e.view = std::stoull(f[0]);
    e.q = {std::stod(f[1]), std::stod(f[2]), std::stod(f[3]), std::stod(f[4])};
    if (with_error) e.error_deg = std::stod(f[5]);
    estimates.push_back(e);
  }
  return estimates;
}

/// The --json output: one complete line (a JSON object) per view, `views` of them.
inline std::vector<std::string> json_lines(const std::string& out, std::size_t views) {
  REQUIRE(!out.empty());
  REQUIRE(out.back() == '\n');
  std::vector<std::string> lines = split(out, '\n');
  REQUIRE(lines.size() == views);
  return lines;
}

/// Views as in the sequence, every estimate a unit quaternion whose printed error is its angle to the
/// truth (recomputed here by angle_deg).
inline void check_estimates(const std::vector<Estimate>& estimates, const std::vector<std::uint64_t>& views,
                            const bmm::Quaternion& truth) {
  REQUIRE(estimates.size() == views.size());
  for (std::size_t i = 0; i < estimates.size(); ++i) {
    CHECK(estimates[i].view == views[i]);
    CHECK(std::abs(estimates[i].q.norm() - 1) < 1e-12);
    CHECK(estimates[i].error_deg >= 0);
    CHECK(estimates[i].error_deg <= 180);
    CHECK(std::abs(estimates[i].error_deg - angle_deg(estimates[i].q, truth)) < 1e-6);
  }
}

}  // namespace bmm::test
