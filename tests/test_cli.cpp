// The bmm command-line tool, run as a separate process (posix_spawn) in a temporary directory.
//
// Results are checked against closed forms (F(0) = 2 pi^2, F(-a,-a,0) = 2 pi^2 (1 - e^-a) / a), the
// independent reference values in shared/reference/bingham-public.json, and, for sample -> fit,
// the asymptotic standard errors of the maximum-likelihood fit. Every bad input must give exit
// status 2, nothing on stdout and exactly one line "bmm[ <cmd>]: error: ..." on stderr.
#include "bmm/io/bingham_json.hpp"
#include "bmm/io/samples_csv.hpp"
#include "bmm/kernels/normalizer.hpp"
#include "bmm/models/bingham.hpp"

#include "cli_process.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <Eigen/Eigenvalues>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const double kTwoPi2 = 2 * std::numbers::pi * std::numbers::pi;  // F(0) = area of S^3

using bmm::test::bmm_ok;
using bmm::test::check_fails;
using bmm::test::Run;
using bmm::test::run_bmm;
using bmm::test::slurp;
using bmm::test::TempDir;

// A successful run: exit 0, nothing on stderr; returns stdout parsed as JSON.
json bmm_json(const TempDir& dir, const std::vector<std::string>& args) { return json::parse(bmm_ok(dir, args)); }

Eigen::Vector3d vec3(const json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

// B = exp(x^T A x)/F is determined by A = V diag(k, 0) V^T (V's column signs are arbitrary).
Eigen::Matrix4d parameter_matrix(const json& b) {
  Eigen::Matrix4d V;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) V(r, c) = b["V"][c][r].get<double>();
  const Eigen::Vector3d k = vec3(b["kappa"]);
  return V * Eigen::Vector4d(k[0], k[1], k[2], 0).asDiagonal() * V.transpose();
}

// Left-multiplication matrix of a unit quaternion: orthonormal, so a valid Bingham basis.
Eigen::Matrix4d left_matrix(const bmm::Quaternion& q) {
  Eigen::Matrix4d L;
  L << q.w, -q.x, -q.y, -q.z,  //
      q.x, q.w, -q.z, q.y,     //
      q.y, q.z, q.w, -q.x,     //
      q.z, -q.y, q.x, q.w;
  return L;
}

const std::string kIdentityV = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";

fs::path reference_path() { return fs::path(BMM_TEST_DATA_DIR) / "bingham-public.json"; }

}  // namespace

TEST_CASE("help and version exit 0 on stdout") {
  TempDir dir;
  const Run help = run_bmm(dir, {"--help"});
  CHECK(help.status == 0);
  CHECK(help.err.empty());
  for (const char* cmd : {"normconst", "sample", "fit", "product", "kl", "entropy"})
    CHECK_MESSAGE(help.out.find(cmd) != std::string::npos, cmd);
  const Run sub = run_bmm(dir, {"normconst", "--help"});
  CHECK(sub.status == 0);
  CHECK(sub.out.find("--kappa") != std::string::npos);
  const Run sample_help = run_bmm(dir, {"sample", "-h"});
  CHECK(sample_help.status == 0);
  CHECK(sample_help.out.find("--burn-in") != std::string::npos);
  const Run version = run_bmm(dir, {"--version"});
  CHECK(version.status == 0);
  CHECK(version.out.rfind("bmm ", 0) == 0);
}

TEST_CASE("normconst: closed forms and every digit of the library's value") {
  TempDir dir;
  SUBCASE("F(0,0,0) = 2 pi^2, moments 1/4") {
    const json j = bmm_json(dir, {"normconst", "--kappa", "0,0,0"});
    CHECK(vec3(j["kappa"]) == Eigen::Vector3d::Zero());
    CHECK(std::abs(j["F"].get<double>() / kTwoPi2 - 1) < 1e-12);
    CHECK(std::abs(j["logF"].get<double>() - std::log(kTwoPi2)) < 1e-12);
    for (int i = 0; i < 3; ++i) CHECK(std::abs(j["dlogF"][i].get<double>() - 0.25) < 1e-10);
    CHECK(std::abs(j["dlogF4"].get<double>() - 0.25) < 1e-10);
  }
  // F(-a,-a,0) = 2 pi^2 (1 - e^-a)/a; along k1 = k2 = -a, d1 + d2 = -d logF/da = 1/a - 1/(e^a - 1),
  // d1 = d2 by symmetry, and d3 = d4 (k3 = k4 = 0) = (1 - d1 - d2)/2.
  for (const double a : {3.0, 1e4}) {
    CAPTURE(a);
    std::ostringstream kappa;
    kappa.precision(17);
    kappa << -a << "," << -a << ",0";
    const json j = bmm_json(dir, {"normconst", "--kappa", kappa.str()});
    const double log_F = std::log(kTwoPi2) + std::log1p(-std::exp(-a)) - std::log(a);
    CHECK(std::abs(j["logF"].get<double>() - log_F) < 1e-12);
    CHECK(std::abs(j["F"].get<double>() / std::exp(log_F) - 1) < 1e-12);
    const double d12 = 1 / a - 1 / std::expm1(a);
    CHECK(std::abs(j["dlogF"][0].get<double>() - d12 / 2) < 1e-10);
    CHECK(std::abs(j["dlogF"][1].get<double>() - d12 / 2) < 1e-10);
    CHECK(std::abs(j["dlogF"][2].get<double>() - (1 - d12) / 2) < 1e-10);
    CHECK(std::abs(j["dlogF4"].get<double>() - (1 - d12) / 2) < 1e-10);
  }
  SUBCASE("dlogF sums to 1, Hessian rows sum to 0, output = library value to the bit") {
    const json j = bmm_json(dir, {"normconst", "--kappa", "-1,-20.5,-300", "--hessian"});
    // The tool prints the library's values bit for bit (their accuracy is test_normalizer's subject).
    const auto d = bmm::log_normalizer_derivatives({-1, -20.5, -300}, true);
    CHECK(j["logF"].get<double>() == d.log_F);
    for (int i = 0; i < 3; ++i) CHECK(j["dlogF"][i].get<double>() == d.dlog_F[i]);
    CHECK(j["dlogF4"].get<double>() == d.dlog_F[3]);
    CHECK(j["hess_logF"][1][2].get<double>() == d.hess_log_F(1, 2));
  }
  SUBCASE("reference values (independent high-precision computation)") {
    const fs::path ref = reference_path();
    REQUIRE_MESSAGE(fs::exists(ref), "missing " << ref);
    const json special = json::parse(slurp(ref))["special_values"];
    int checked = 0;
    for (const auto& item : special.items()) {
      const std::string key = item.key();
      const json& value = item.value();
      if (key.front() != '(') continue;  // "closed_forms": the same points as text
      ++checked;
      // key "(k1, k2, k3, 0.0)"
      std::string list = key.substr(1, key.rfind(',') - 1);
      CAPTURE(key);
      const json j = bmm_json(dir, {"normconst", "--kappa", list});
      CHECK(std::abs(j["F"].get<double>() / value["F"].get<double>() - 1) < 1e-12);
    }
    CHECK(checked >= 5);
  }
}

TEST_CASE("sample -> fit recovers the distribution within its standard errors") {
  TempDir dir;
  // K = (-20, -8, -2) with a basis that is no permutation of the identity.
  const Eigen::Vector3d kappa(-20, -8, -2);
  const Eigen::Matrix4d V = left_matrix(bmm::Quaternion(0.9, 0.3, -0.2, 0.25).normalized());
  const bmm::Bingham truth(kappa, V);
  bmm::io::write_bingham_json(dir.path / "B.json", truth);

  // Asymptotic errors of the ML fit with n i.i.d. samples. The concentrations solve dlogF(K) = m_hat,
  // so K_hat - K ~ H^-1 (m_hat - m) with Cov(m_hat) = H / n (H = Hessian of log F = Cov[(v_i.x)^2]):
  // sd(k_i) = sqrt((H^-1)_ii / n). The fitted basis rotates v_j toward v_i by S_ij / (m_j - m_i),
  // S_ij the sample scatter in the true frame, with Var S_ij = E[x_i^2 x_j^2] / n = (H_ij + m_i m_j) / n.
  const auto d = bmm::log_normalizer_derivatives(kappa, true);
  const Eigen::Matrix3d H = d.hess_log_F.topLeftCorner<3, 3>();
  const Eigen::Matrix3d H_inv = H.inverse();
  const Eigen::Vector4d m = d.dlog_F;
  constexpr double kCritical = 5;  // 5 sigma: two-sided p = 5.7e-7 per quantity

  const auto check_fit = [&](const json& fit, std::size_t n, double inflation) {
    const Eigen::Vector3d k_hat = vec3(fit["kappa"]);
    for (int i = 0; i < 3; ++i) {
      const double sd = std::sqrt(H_inv(i, i) / static_cast<double>(n)) * inflation;
      CAPTURE(i);
      CAPTURE(k_hat[i]);
      CAPTURE(sd);
      CHECK(std::abs(k_hat[i] - kappa[i]) < kCritical * sd);
    }
    Eigen::Matrix4d V_hat;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) V_hat(r, c) = fit["V"][c][r].get<double>();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) {
        if (i == j) continue;
        const double cov = d.hess_log_F(i, j) + m[i] * m[j];
        const double sd = std::sqrt(cov / static_cast<double>(n)) / std::abs(m[j] - m[i]) * inflation;
        CAPTURE(i);
        CAPTURE(j);
        CHECK(std::abs(V.col(i).dot(V_hat.col(j))) < kCritical * sd);
      }
  };

  SUBCASE("exact sampler: i.i.d.") {
    const std::size_t n = 20000;
    const Run s = run_bmm(dir, {"sample", dir.file("B.json"), "-n", std::to_string(n), "--seed", "11"});
    REQUIRE(s.status == 0);
    const auto set = bmm::io::parse_samples_csv(s.out, "stdout");
    REQUIRE(set.samples.size() == n);
    CHECK(set.weights.empty());
    for (std::size_t i = 0; i < n; ++i) CHECK(std::abs(set.samples[i].norm() - 1) < 1e-12);
    check_fit(bmm_json(dir, {"fit", s.out_path}), n, 1.0);
    // The output depends on the seed only.
    CHECK(run_bmm(dir, {"sample", dir.file("B.json"), "-n", std::to_string(n), "--seed", "11"}).out == s.out);
    CHECK(run_bmm(dir, {"sample", dir.file("B.json"), "-n", std::to_string(n), "--seed", "12"}).out != s.out);
    // Default: --method exact --seed 0.
    CHECK(run_bmm(dir, {"sample", dir.file("B.json"), "-n", "100"}).out ==
          run_bmm(dir, {"sample", dir.file("B.json"), "-n", "100", "--seed", "0", "--method", "exact"}).out);
  }
  SUBCASE("Metropolis-Hastings: correlated draws, i.i.d. error bars doubled") {
    // Chain correlation widens the errors by sqrt(integrated autocorrelation time). Measured over
    // 40 seeds (n = 20000, this K): sd(k_hat) / sd_iid = 0.86..0.98 with thinning 2, 1.09..1.2
    // with thinning 1, and 0.91..1.09 for the exact sampler; a factor 2 leaves a wide margin.
    const std::size_t n = 20000;
    const Run s = run_bmm(dir, {"sample", dir.file("B.json"), "-n", std::to_string(n), "--seed", "5", "--method", "mh",
                            "--burn-in", "200", "--thinning", "2"});
    REQUIRE(s.status == 0);
    const auto set = bmm::io::parse_samples_csv(s.out, "stdout");
    REQUIRE(set.samples.size() == n);
    check_fit(bmm_json(dir, {"fit", s.out_path}), n, 2.0);
    CHECK(run_bmm(dir, {"sample", dir.file("B.json"), "-n", "1000", "--seed", "5", "--method", "mh", "--thinning", "3"})
              .out != run_bmm(dir, {"sample", dir.file("B.json"), "-n", "1000", "--seed", "5", "--method", "mh"}).out);
  }
  SUBCASE("weights: a weight-w row counts as w copies") {
    const Run s = run_bmm(dir, {"sample", dir.file("B.json"), "-n", "3000", "--seed", "3"});
    REQUIRE(s.status == 0);
    const auto set = bmm::io::parse_samples_csv(s.out, "stdout");
    std::vector<double> weights;
    bmm::QuaternionArray<double> repeated;
    for (std::size_t i = 0; i < set.samples.size(); ++i) {
      const int w = static_cast<int>(i % 4);  // 0, 1, 2, 3
      weights.push_back(w);
      for (int r = 0; r < w; ++r) repeated.push_back(set.samples[i]);
    }
    bmm::io::write_samples_csv(dir.path / "weighted.csv", set.samples, weights);
    bmm::io::write_samples_csv(dir.path / "repeated.csv", repeated);
    const json a = bmm_json(dir, {"fit", dir.file("weighted.csv")});
    const json b = bmm_json(dir, {"fit", dir.file("repeated.csv")});
    for (int i = 0; i < 3; ++i)
      CHECK(std::abs(a["kappa"][i].get<double>() - b["kappa"][i].get<double>()) <=
            1e-9 * std::abs(b["kappa"][i].get<double>()));
    CHECK((parameter_matrix(a) - parameter_matrix(b)).cwiseAbs().maxCoeff() < 1e-8);
  }
  SUBCASE("samples from standard input") {
    const Run s = run_bmm(dir, {"sample", dir.file("B.json"), "-n", "500", "--seed", "1"});
    const Run f = run_bmm(dir, {"fit", "-"}, "", s.out_path);
    CHECK(f.status == 0);
    CHECK(f.out == run_bmm(dir, {"fit", s.out_path}).out);
  }
}

TEST_CASE("fit --moments: V = identity, K solves dlogF(K) = m") {
  TempDir dir;
  // Moments of a known K, from normconst itself: fitting them must give K back.
  const json nc = bmm_json(dir, {"normconst", "--kappa", "-30,-6,-0.5"});
  std::ostringstream moments;
  moments.precision(17);
  moments << nc["dlogF"][0].get<double>() << "," << nc["dlogF"][1].get<double>() << ","
          << nc["dlogF"][2].get<double>() << "," << nc["dlogF4"].get<double>();
  const json fit = bmm_json(dir, {"fit", "--moments", moments.str()});
  const Eigen::Vector3d k = vec3(fit["kappa"]);
  CHECK(std::abs(k[0] + 30) < 1e-7);
  CHECK(std::abs(k[1] + 6) < 1e-8);
  CHECK(std::abs(k[2] + 0.5) < 1e-9);
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) CHECK(fit["V"][c][r].get<double>() == (r == c ? 1.0 : 0.0));
  // Isotropic scatter: the uniform distribution.
  const json uniform = bmm_json(dir, {"fit", "--moments", "0.25,0.25,0.25,0.25"});
  for (int i = 0; i < 3; ++i) CHECK(std::abs(uniform["kappa"][i].get<double>()) < 1e-9);
}

TEST_CASE("product, kl, entropy: identities and reference values") {
  TempDir dir;
  const bmm::Bingham b(Eigen::Vector3d(-40, -12, -3), left_matrix(bmm::Quaternion(0.5, -0.5, 0.5, 0.5)) *
                                                          left_matrix(bmm::Quaternion(0.8, 0, 0.6, 0)));
  bmm::io::write_bingham_json(dir.path / "B.json", b);
  const std::string U = dir.write("U.json", R"({"kappa": [0, 0, 0], "V": )" + kIdentityV + "}");
  const std::string B = dir.file("B.json");

  SUBCASE("B x uniform = B, Int B U = 1 / (2 pi^2)") {
    for (const auto& args : {std::vector<std::string>{"product", B, U}, std::vector<std::string>{"product", U, B}}) {
      const json p = bmm_json(dir, args);
      CHECK(std::abs(p["log_integral"].get<double>() + std::log(kTwoPi2)) < 1e-12);
      for (int i = 0; i < 3; ++i) CHECK(std::abs(p["kappa"][i].get<double>() - b.kappa()[i]) < 1e-9);
      CHECK((parameter_matrix(p) - b.parameter_matrix()).cwiseAbs().maxCoeff() < 1e-9);
      CHECK(std::abs(p["logF"].get<double>() - b.log_normalizer()) < 1e-12);
    }
  }
  SUBCASE("kl(B, B) = 0, kl(B, U) = log(2 pi^2) - H(B), H(U) = log(2 pi^2)") {
    CHECK(std::abs(bmm_json(dir, {"kl", B, B})["kl"].get<double>()) < 1e-12);
    const double h_u = bmm_json(dir, {"entropy", U})["entropy"].get<double>();
    CHECK(std::abs(h_u - std::log(kTwoPi2)) < 1e-12);
    const double h_b = bmm_json(dir, {"entropy", B})["entropy"].get<double>();
    const double kl_bu = bmm_json(dir, {"kl", B, U})["kl"].get<double>();
    CHECK(std::abs(kl_bu - (std::log(kTwoPi2) - h_b)) < 1e-10);
    CHECK(kl_bu > 0);
  }
  SUBCASE("reference products and KL (V given as columns)") {
    const fs::path ref_path = reference_path();
    REQUIRE_MESSAGE(fs::exists(ref_path), "missing " << ref_path);
    const json ref = json::parse(slurp(ref_path));
    // Reference matrices are lists of rows with column i = v_i; the JSON format lists columns.
    const auto write = [&](const std::string& name, const json& z, const std::string& orientation) {
      const json rows = ref["orientations"][orientation];
      json columns = json::array();
      for (int c = 0; c < 4; ++c) columns.push_back({rows[0][c], rows[1][c], rows[2][c], rows[3][c]});
      return dir.write(name, json{{"kappa", {z[0], z[1], z[2]}}, {"V", columns}}.dump());
    };
    for (const auto& p : ref["products"]) {
      const std::string a = write("a.json", p["z1"], p["V1"]), c = write("b.json", p["z2"], p["V2"]);
      const json out = bmm_json(dir, {"product", a, c});
      CAPTURE(p["V2"].get<std::string>());
      CHECK(std::abs(out["log_integral"].get<double>() - p["log_integral"].get<double>()) < 1e-10);
      for (int i = 0; i < 3; ++i)
        CHECK(std::abs(out["kappa"][i].get<double>() - p["z"][i].get<double>()) <
              1e-9 * (1 + std::abs(p["z"][i].get<double>())));
    }
    for (const auto& k : ref["kl"]) {
      const std::string a = write("a.json", k["z1"], k["V1"]), c = write("b.json", k["z2"], k["V2"]);
      CAPTURE(k["V2"].get<std::string>());
      CHECK(std::abs(bmm_json(dir, {"kl", a, c})["kl"].get<double>() - k["KL12"].get<double>()) < 1e-9);
      CHECK(std::abs(bmm_json(dir, {"kl", c, a})["kl"].get<double>() - k["KL21"].get<double>()) < 1e-9);
    }
  }
}

TEST_CASE("bad input: exit 2, nothing on stdout, one line on stderr naming the problem") {
  TempDir dir;
  const std::string B = dir.write("B.json", R"({"kappa": [-3, -2, -1], "V": )" + kIdentityV + "}");
  const std::string malformed = dir.write("malformed.json", "{\"kappa\": [-3, -2, -1],\n \"V\": [[1, 0, 0, 0],,]}");
  const std::string positive = dir.write("positive.json", R"({"kappa": [-3, -2, 1], "V": )" + kIdentityV + "}");
  const std::string skew = dir.write(
      "skew.json", R"({"kappa": [-3, -2, -1], "V": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0.6, 0, 0.8]]})");
  const std::string bad_cell = dir.write("cells.csv", "w,x,y,z\n1,0,0,0\n1,0,abc,0\n");
  const std::string missing = dir.file("missing.json");

  check_fails(dir, {"normconst", "--kappa", "0,0,0", "--bogus"}, "bmm normconst: error: ", {"--bogus"});
  check_fails(dir, {"--bogus"}, "bmm: error: ", {"--bogus"});
  check_fails(dir, {"frobnicate"}, "bmm: error: ", {"unknown subcommand 'frobnicate'"});
  check_fails(dir, {}, "bmm: error: ", {"subcommand is required"});
  check_fails(dir, {"normconst", "--kappa", "1,x,3"}, "bmm", {"--kappa", "'x' is not a number"});
  check_fails(dir, {"normconst", "--kappa", "-1,-2"}, "bmm", {"--kappa", "expected 3", "got 2"});
  check_fails(dir, {"normconst", "--kappa", "-1,-2,-3,-4"}, "bmm", {"--kappa", "expected 3", "got 4"});
  check_fails(dir, {"normconst", "--kappa", "-1,-2,nan"}, "bmm", {"--kappa", "not finite"});
  check_fails(dir, {"normconst", "--kappa", "-1,-2,1"}, "bmm normconst: error: ", {"<= 0"});
  check_fails(dir, {"normconst"}, "bmm", {"--kappa is required"});
  check_fails(dir, {"sample", B, "-n", "1x"}, "bmm sample: error: ", {"-n", "'1x'"});
  check_fails(dir, {"sample", B, "-n", "-5"}, "bmm", {"-n", "'-5'"});
  check_fails(dir, {"sample", B, "-n", "10", "--seed", "1.5"}, "bmm", {"--seed", "'1.5'"});
  check_fails(dir, {"sample", B, "-n", "10", "--method", "gibbs"}, "bmm", {"--method", "'gibbs'"});
  check_fails(dir, {"sample", B, "-n", "10", "--burn-in", "5"}, "bmm", {"--burn-in", "mh"});
  check_fails(dir, {"sample", B}, "bmm", {"-n is required"});
  check_fails(dir, {"sample", missing, "-n", "10"}, "bmm", {"missing.json", "cannot open"});
  check_fails(dir, {"entropy", malformed}, "bmm entropy: error: ", {"malformed.json", "parse error at line 2"});
  check_fails(dir, {"entropy", positive}, "bmm", {"positive.json", "<= 0"});
  check_fails(dir, {"kl", B, skew}, "bmm kl: error: ", {"skew.json", "orthonormal"});
  check_fails(dir, {"product", B}, "bmm", {"B.json is required"});
  check_fails(dir, {"product", B, dir.path.string()}, "bmm", {"is a directory"});
  check_fails(dir, {"kl", "-", "-"}, "bmm", {"standard input"});
  check_fails(dir, {"fit", bad_cell}, "bmm fit: error: ", {"cells.csv:3: column \"y\": 'abc' is not a number"});
  check_fails(dir, {"fit"}, "bmm", {"exactly one"});
  check_fails(dir, {"fit", bad_cell, "--moments", "0.1,0.2,0.3,0.4"}, "bmm", {"exactly one"});
  check_fails(dir, {"fit", "--moments", "0.1,0.2,0.3,0.5"}, "bmm", {"--moments", "sum to 1"});
  check_fails(dir, {"fit", "--moments", "0.1,0.2,x,0.4"}, "bmm", {"--moments", "'x'"});
  // A write error on stdout (a full disk) is an error too.
  check_fails(dir, {"normconst", "--kappa", "0,0,0"}, "bmm", {"cannot write"}, "/dev/full");
  check_fails(dir, {"sample", B, "-n", "50000"}, "bmm", {"cannot write"}, "/dev/full");
}
