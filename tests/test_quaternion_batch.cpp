// Batch quaternion kernels (kernels/src/quaternion_batch_simd.cpp) against references computed here,
// independently, in long double through Eigen (Eigen's own Hamilton product and rotation matrix)
// or through other formulas (chord lengths for the angle), for both float and double and for
// sizes around the register widths (4/8/16 lanes), so every tail length is exercised.
#include "bmm/kernels/quaternion_batch.hpp"

#include <doctest/doctest.h>
#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace {

using bmm::QuaternionArray;
using bmm::QuaternionT;
using LD = long double;
using QL = Eigen::Quaternion<LD>;

constexpr std::size_t kSizes[] = {0, 1, 7, 8, 15, 16, 17, 1000, 1003};
constexpr LD kDegPerRad = 180.0L / std::numbers::pi_v<LD>;

template <class T>
constexpr LD eps() {
  return std::numeric_limits<T>::epsilon();
}

/// Uniform random unit quaternion (normalized Gaussian 4-vector), normalized in long double and
/// then rounded to T, so |q| = 1 to within one rounding of T.
template <class T>
QuaternionT<T> random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  LD v[4];
  LD n2 = 0;
  for (LD& c : v) {
    c = g(rng);
    n2 += c * c;
  }
  const LD n = std::sqrt(n2);
  return {T(v[0] / n), T(v[1] / n), T(v[2] / n), T(v[3] / n)};
}

/// n random quaternions stored from element `offset` on, so views into it start at any alignment.
template <class T>
struct Buffer {
  QuaternionArray<T> storage;
  std::size_t offset;
  Buffer(std::size_t n, std::size_t offset_) : storage(n + offset_), offset(offset_) {}
  bmm::QuaternionSpan<T> view() const {
    return storage.view().subspan(offset, storage.size() - offset);
  }
  bmm::MutableQuaternionSpan<T> mutable_view() {
    return storage.mutable_view().subspan(offset, storage.size() - offset);
  }
};

template <class T>
Buffer<T> random_units(std::size_t n, std::mt19937_64& rng, std::size_t offset = 0) {
  Buffer<T> b(n, offset);
  for (std::size_t i = 0; i < n; ++i) b.mutable_view().set(i, random_unit<T>(rng));
  return b;
}

template <class T>
QL to_ld(const QuaternionT<T>& q) {
  return QL(LD(q.w), LD(q.x), LD(q.y), LD(q.z));
}

template <class T>
LD max_component_error(const QuaternionT<T>& got, const QL& ref) {
  return std::max({std::abs(LD(got.w) - ref.w()), std::abs(LD(got.x) - ref.x()),
                   std::abs(LD(got.y) - ref.y()), std::abs(LD(got.z) - ref.z())});
}

/// Reference rotation angle (degrees) between the rotations of p and q, by a formula that uses
/// no quaternion product: the angle phi between the (normalized, sign-aligned) 4-vectors is
/// 2 atan2(|p - q|, |p + q|), and the rotation angle is 2 phi.
template <class T>
LD reference_angle_deg(const QuaternionT<T>& p_, const QuaternionT<T>& q_) {
  Eigen::Matrix<LD, 4, 1> p(p_.w, p_.x, p_.y, p_.z), q(q_.w, q_.x, q_.y, q_.z);
  p.normalize();
  q.normalize();
  if (p.dot(q) < 0) q = -q;
  return 4 * std::atan2((p - q).norm(), (p + q).norm()) * kDegPerRad;
}

/// Views with different offsets (so different alignments) for the inputs and the output.
constexpr std::size_t kOffsets[][3] = {{0, 0, 0}, {1, 3, 5}};

}  // namespace

TEST_CASE_TEMPLATE("multiply: batch Hamilton product matches Eigen's product in long double", T,
                   float, double) {
  std::mt19937_64 rng(20240611);
  LD worst = 0;
  for (const auto& off : kOffsets) {
    for (std::size_t n : kSizes) {
      CAPTURE(n);
      CAPTURE(off[0]);
      auto a = random_units<T>(n, rng, off[0]);
      auto b = random_units<T>(n, rng, off[1]);
      Buffer<T> out(n, off[2]);
      const QuaternionT<T> fixed = random_unit<T>(rng);

      bmm::multiply(a.view(), b.view(), out.mutable_view());
      for (std::size_t i = 0; i < n; ++i) {
        const LD e = max_component_error(out.view()[i], to_ld(a.view()[i]) * to_ld(b.view()[i]));
        worst = std::max(worst, e / eps<T>());
        REQUIRE(e <= 4 * eps<T>());
      }
      bmm::multiply(fixed, b.view(), out.mutable_view());
      for (std::size_t i = 0; i < n; ++i)
        REQUIRE(max_component_error(out.view()[i], to_ld(fixed) * to_ld(b.view()[i])) <=
                4 * eps<T>());
      bmm::multiply(a.view(), fixed, out.mutable_view());
      for (std::size_t i = 0; i < n; ++i)
        REQUIRE(max_component_error(out.view()[i], to_ld(a.view()[i]) * to_ld(fixed)) <=
                4 * eps<T>());

      // In place: out is a, then out is b; results must equal the out-of-place ones bit for bit.
      QuaternionArray<T> expected(n);
      bmm::multiply(a.view(), b.view(), expected.mutable_view());
      auto a2 = a;
      bmm::multiply(a2.view(), b.view(), a2.mutable_view());
      auto b2 = b;
      bmm::multiply(a.view(), b2.view(), b2.mutable_view());
      for (std::size_t i = 0; i < n; ++i) {
        REQUIRE(a2.view()[i] == expected[i]);
        REQUIRE(b2.view()[i] == expected[i]);
      }
    }
  }
  MESSAGE("multiply: max component error = " << double(worst) << " eps");
}

TEST_CASE_TEMPLATE("conjugate is exact and normalize matches the long double norm", T, float,
                   double) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> log_scale(-3, 3);
  LD worst = 0;
  for (const auto& off : kOffsets) {
    for (std::size_t n : kSizes) {
      CAPTURE(n);
      auto q = random_units<T>(n, rng, off[0]);
      // Non-unit inputs for normalize: scales 1e-3 .. 1e3.
      for (std::size_t i = 0; i < n; ++i) {
        const T s = T(std::pow(10.0, log_scale(rng)));
        const auto v = q.view()[i];
        q.mutable_view().set(i, {v.w * s, v.x * s, v.y * s, v.z * s});
      }
      Buffer<T> out(n, off[1]);
      bmm::conjugate(q.view(), out.mutable_view());
      for (std::size_t i = 0; i < n; ++i) {
        const auto v = q.view()[i];
        REQUIRE(out.view()[i] == QuaternionT<T>(v.w, -v.x, -v.y, -v.z));
      }
      bmm::normalize(q.view(), out.mutable_view());
      for (std::size_t i = 0; i < n; ++i) {
        const LD e = max_component_error(out.view()[i], to_ld(q.view()[i]).normalized());
        worst = std::max(worst, e / eps<T>());
        REQUIRE(e <= 2 * eps<T>());
      }
      bmm::normalize(q.view(), q.mutable_view());  // in place
      for (std::size_t i = 0; i < n; ++i) REQUIRE(q.view()[i] == out.view()[i]);
    }
  }
  MESSAGE("normalize: max component error = " << double(worst) << " eps");
}

TEST_CASE_TEMPLATE("compose_normalized: (a o t) o b normalized matches long double, tails and in place", T, float,
                   double) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> scale(0.999, 1.001);  // slightly off unit, as after many steps
  LD worst = 0, worst_norm = 0;
  for (const auto& off : kOffsets) {
    for (std::size_t n : kSizes) {
      CAPTURE(n);
      auto a = random_units<T>(n, rng, off[0]);
      auto b = random_units<T>(n, rng, off[1]);
      for (std::size_t i = 0; i < n; ++i) {
        const T s = T(scale(rng));
        const auto v = b.view()[i];
        b.mutable_view().set(i, {v.w * s, v.x * s, v.y * s, v.z * s});
      }
      const QuaternionT<T> t = random_unit<T>(rng);
      Buffer<T> out(n, off[2]);
      bmm::compose_normalized(a.view(), t, b.view(), out.mutable_view());
      for (std::size_t i = 0; i < n; ++i) {
        const QL ref = (to_ld(a.view()[i]) * to_ld(t) * to_ld(b.view()[i])).normalized();
        const LD e = max_component_error(out.view()[i], ref);
        const LD norm = to_ld(out.view()[i]).norm();
        worst = std::max(worst, e / eps<T>());
        worst_norm = std::max(worst_norm, std::abs(norm - 1) / eps<T>());
        REQUIRE(e <= 3 * eps<T>());
        REQUIRE(std::abs(norm - 1) <= 4 * eps<T>());
      }
      auto a2 = a;  // in place on a
      bmm::compose_normalized(a2.view(), t, b.view(), a2.mutable_view());
      for (std::size_t i = 0; i < n; ++i) REQUIRE(a2.view()[i] == out.view()[i]);
    }
  }
  MESSAGE("compose_normalized: max component error = " << double(worst) << " eps, max |norm - 1| = "
                                                       << double(worst_norm) << " eps");
}

TEST_CASE_TEMPLATE("rotate: matches Eigen's rotation matrix in long double", T, float, double) {
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(-10, 10);
  LD worst = 0;
  for (const auto& off : kOffsets) {
    for (std::size_t n : kSizes) {
      CAPTURE(n);
      auto q = random_units<T>(n, rng, off[0]);
      std::vector<T> storage(3 * (n + off[1]));
      std::vector<T> out_storage(3 * (n + off[2]));
      auto component = [](std::vector<T>& s, std::size_t k, std::size_t n_, std::size_t o) {
        return std::span<T>(s).subspan(k * (n_ + o) + o, n_);
      };
      auto vx = component(storage, 0, n, off[1]), vy = component(storage, 1, n, off[1]),
           vz = component(storage, 2, n, off[1]);
      auto ox = component(out_storage, 0, n, off[2]), oy = component(out_storage, 1, n, off[2]),
           oz = component(out_storage, 2, n, off[2]);
      for (std::size_t i = 0; i < n; ++i) {
        vx[i] = T(u(rng));
        vy[i] = T(u(rng));
        vz[i] = T(u(rng));
      }
      bmm::rotate(q.view(), vx, vy, vz, ox, oy, oz);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Matrix<LD, 3, 1> v(vx[i], vy[i], vz[i]);
        const Eigen::Matrix<LD, 3, 1> ref = to_ld(q.view()[i]).toRotationMatrix() * v;
        const LD e = (Eigen::Matrix<LD, 3, 1>(ox[i], oy[i], oz[i]) - ref)
                         .template lpNorm<Eigen::Infinity>() /
                     v.norm();
        worst = std::max(worst, e / eps<T>());
        REQUIRE(e <= 8 * eps<T>());
      }
      // One fixed vector under all rotations.
      const Eigen::Matrix<T, 3, 1> fixed(T(0.3), T(-2), T(0.7));
      bmm::rotate(q.view(), fixed, ox, oy, oz);
      for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Matrix<LD, 3, 1> v = fixed.template cast<LD>();
        const Eigen::Matrix<LD, 3, 1> ref = to_ld(q.view()[i]).toRotationMatrix() * v;
        REQUIRE((Eigen::Matrix<LD, 3, 1>(ox[i], oy[i], oz[i]) - ref)
                    .template lpNorm<Eigen::Infinity>() <= 8 * eps<T>() * v.norm());
      }
      // In place: the outputs are the inputs; same bits as out of place.
      bmm::rotate(q.view(), vx, vy, vz, ox, oy, oz);
      const std::vector<T> ex(ox.begin(), ox.end()), ey(oy.begin(), oy.end()),
          ez(oz.begin(), oz.end());
      bmm::rotate(q.view(), vx, vy, vz, vx, vy, vz);
      for (std::size_t i = 0; i < n; ++i) {
        REQUIRE(vx[i] == ex[i]);
        REQUIRE(vy[i] == ey[i]);
        REQUIRE(vz[i] == ez[i]);
      }
    }
  }
  MESSAGE("rotate: max error = " << double(worst) << " eps * |v|");
}

/// Error allowed for an angle of `deg` degrees: an absolute part (the product a* o b, ~eps rad) and
/// a relative part (atan2 and the conversion to degrees, ~eps of the result).
template <class T>
LD angle_tolerance_deg(LD deg) {
  return 4 * eps<T>() * (kDegPerRad + deg);
}

TEST_CASE_TEMPLATE("angular_distance_deg: matches a chord-length formula in long double", T, float,
                   double) {
  std::mt19937_64 rng(31337);
  LD worst = 0;
  for (const auto& off : kOffsets) {
    for (std::size_t n : kSizes) {
      CAPTURE(n);
      auto a = random_units<T>(n, rng, off[0]);
      auto b = random_units<T>(n, rng, off[1]);
      const QuaternionT<T> ref = random_unit<T>(rng);
      std::vector<T> out_storage(n + off[2]);
      const std::span<T> out = std::span<T>(out_storage).subspan(off[2], n);
      bmm::angular_distance_deg(a.view(), b.view(), out);
      for (std::size_t i = 0; i < n; ++i) {
        const LD expected = reference_angle_deg(a.view()[i], b.view()[i]);
        const LD e = std::abs(LD(out[i]) - expected);
        worst = std::max(worst, e / (eps<T>() * (kDegPerRad + expected)));
        REQUIRE(e <= angle_tolerance_deg<T>(expected));
      }
      bmm::angular_distance_deg(ref, b.view(), out);
      for (std::size_t i = 0; i < n; ++i) {
        const LD expected = reference_angle_deg(ref, b.view()[i]);
        REQUIRE(std::abs(LD(out[i]) - expected) <= angle_tolerance_deg<T>(expected));
      }
    }
  }
  MESSAGE("angular_distance_deg: max error = " << double(worst) << " eps_T * (1 rad + angle)");
}

TEST_CASE_TEMPLATE("identities on seeded random quaternions", T, float, double) {
  std::mt19937_64 rng(4242);
  const std::size_t n = 1003;
  auto a = random_units<T>(n, rng), b = random_units<T>(n, rng), c = random_units<T>(n, rng);
  QuaternionArray<T> t1(n), t2(n), t3(n);
  const LD deg_tol = angle_tolerance_deg<T>(180);

  SUBCASE("q o q* = identity") {
    bmm::conjugate(a.view(), t1.mutable_view());
    bmm::multiply(a.view(), t1.view(), t2.mutable_view());
    for (std::size_t i = 0; i < n; ++i)
      REQUIRE(max_component_error(t2[i], QL::Identity()) <= 4 * eps<T>());
  }
  SUBCASE("|q o p| = |q| |p| for non-unit quaternions") {
    std::uniform_real_distribution<double> s(0.1, 10);
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = a.view()[i];
      const T k = T(s(rng));
      a.mutable_view().set(i, {v.w * k, v.x * k, v.y * k, v.z * k});
    }
    bmm::multiply(a.view(), b.view(), t1.mutable_view());
    for (std::size_t i = 0; i < n; ++i) {
      const LD expected = to_ld(a.view()[i]).norm() * to_ld(b.view()[i]).norm();
      REQUIRE(std::abs(to_ld(t1[i]).norm() - expected) <= 4 * eps<T>() * expected);
    }
  }
  SUBCASE("rotating by q then by q* gives the vector back") {
    std::vector<T> x(n), y(n), z(n);
    std::uniform_real_distribution<double> u(-1, 1);
    for (std::size_t i = 0; i < n; ++i) {
      x[i] = T(u(rng));
      y[i] = T(u(rng));
      z[i] = T(u(rng));
    }
    std::vector<T> rx(n), ry(n), rz(n), bx(n), by(n), bz(n);
    bmm::rotate(a.view(), std::span<const T>(x), y, z, std::span<T>(rx), ry, rz);
    bmm::conjugate(a.view(), t1.mutable_view());
    bmm::rotate(t1.view(), std::span<const T>(rx), ry, rz, std::span<T>(bx), by, bz);
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE(std::abs(LD(bx[i]) - LD(x[i])) <= 16 * eps<T>());
      REQUIRE(std::abs(LD(by[i]) - LD(y[i])) <= 16 * eps<T>());
      REQUIRE(std::abs(LD(bz[i]) - LD(z[i])) <= 16 * eps<T>());
    }
  }
  SUBCASE("associativity: (a o b) o c = a o (b o c)") {
    bmm::multiply(a.view(), b.view(), t1.mutable_view());
    bmm::multiply(t1.view(), c.view(), t1.mutable_view());
    bmm::multiply(b.view(), c.view(), t2.mutable_view());
    bmm::multiply(a.view(), t2.view(), t2.mutable_view());
    for (std::size_t i = 0; i < n; ++i)
      REQUIRE(max_component_error(t1[i], to_ld(t2[i])) <= 8 * eps<T>());
  }
  SUBCASE("distance(q, -q) = 0, symmetry, triangle inequality") {
    std::vector<T> d_ab(n), d_ba(n), d_bc(n), d_ac(n), d_neg(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto v = a.view()[i];
      t1.set(i, -v);
    }
    bmm::angular_distance_deg(a.view(), t1.view(), std::span<T>(d_neg));
    bmm::angular_distance_deg(a.view(), b.view(), std::span<T>(d_ab));
    bmm::angular_distance_deg(b.view(), a.view(), std::span<T>(d_ba));
    bmm::angular_distance_deg(b.view(), c.view(), std::span<T>(d_bc));
    bmm::angular_distance_deg(a.view(), c.view(), std::span<T>(d_ac));
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE(LD(d_neg[i]) <= deg_tol);
      REQUIRE(std::abs(LD(d_ab[i]) - LD(d_ba[i])) <= 2 * deg_tol);
      REQUIRE(LD(d_ac[i]) <= LD(d_ab[i]) + LD(d_bc[i]) + 3 * deg_tol);
      REQUIRE(LD(d_ab[i]) >= 0);
      REQUIRE(LD(d_ab[i]) <= 180 + deg_tol);
    }
  }
}

TEST_CASE_TEMPLATE("angular_distance_deg near 0 and near 180 degrees", T, float, double) {
  std::mt19937_64 rng(2718);
  const std::size_t n = 17;
  // Angles (radians) between a and b = a o r, r a rotation by theta about a random axis.
  const LD pi = std::numbers::pi_v<LD>;
  for (LD theta : {1e-7L, 3e-7L, 1e-5L, pi - 1e-3L, pi - 1e-7L, pi}) {
    CAPTURE(double(theta));
    QuaternionArray<T> a(n), b(n);
    for (std::size_t i = 0; i < n; ++i) {
      const auto qa = random_unit<T>(rng);
      const auto axis = random_unit<double>(rng);  // random direction from its vector part
      Eigen::Matrix<LD, 3, 1> u(axis.x, axis.y, axis.z);
      u.normalize();
      const QL r(Eigen::AngleAxis<LD>(theta, u));
      const QL qb = to_ld(qa) * r;
      a.set(i, qa);
      b.set(i, {T(qb.w()), T(qb.x()), T(qb.y()), T(qb.z())});
    }
    std::vector<T> d(n);
    bmm::angular_distance_deg(a.view(), b.view(), std::span<T>(d));
    for (std::size_t i = 0; i < n; ++i) {
      const LD ref = reference_angle_deg(a[i], b[i]);  // of the rounded inputs
      REQUIRE(std::abs(LD(d[i]) - ref) <= angle_tolerance_deg<T>(ref));
      // The intended angle, up to the rounding of b to T (about 2 eps_T rad more).
      REQUIRE(std::abs(LD(d[i]) - theta * kDegPerRad) <=
              angle_tolerance_deg<T>(ref) + 4 * eps<T>() * kDegPerRad);
      if (std::is_same_v<T, double> && theta < 1e-4L) {
        // 2 acos(|a.b|) would be off by ~sqrt(eps) ~ 1e-8 rad here, 10% of 1e-7; atan2 is not.
        REQUIRE(std::abs(LD(d[i]) - theta * kDegPerRad) <= 1e-6L * theta * kDegPerRad);
      }
    }
  }
}

TEST_CASE_TEMPLATE("conversions to and from Eigen keep the (w, x, y, z) meaning", T, float,
                   double) {
  std::mt19937_64 rng(5);
  for (std::size_t n : kSizes) {
    auto q = random_units<T>(n, rng, 1);
    std::vector<Eigen::Quaternion<T>> v;
    bmm::to_eigen(q.view(), v);
    Eigen::Matrix<T, 4, Eigen::Dynamic> m;
    bmm::to_eigen(q.view(), m);
    REQUIRE(v.size() == n);
    REQUIRE(m.cols() == Eigen::Index(n));
    for (std::size_t i = 0; i < n; ++i) {
      const auto s = q.view()[i];
      REQUIRE(v[i].coeffs()[3] == s.w);  // Eigen stores (x, y, z, w)
      REQUIRE(v[i].coeffs()[0] == s.x);
      REQUIRE(v[i].w() == s.w);
      REQUIRE(v[i].z() == s.z);
      REQUIRE(m(0, Eigen::Index(i)) == s.w);
      REQUIRE(m(3, Eigen::Index(i)) == s.z);
    }
    const auto back_v = bmm::from_eigen(v);
    const auto back_m = bmm::from_eigen(m);
    REQUIRE(back_v.size() == n);
    REQUIRE(back_m.size() == n);
    for (std::size_t i = 0; i < n; ++i) {
      REQUIRE(back_v[i] == q.view()[i]);
      REQUIRE(back_m[i] == q.view()[i]);
    }
    // A product through the conversion agrees with Eigen's product (same convention).
    if (n > 0) {
      QuaternionArray<T> p(n);
      bmm::multiply(q.view(), q.view(), p.mutable_view());
      const Eigen::Quaternion<T> e = v[0] * v[0];
      REQUIRE(std::abs(LD(p[0].w - e.w())) <= 4 * eps<T>());
      REQUIRE(std::abs(LD(p[0].x - e.x())) <= 4 * eps<T>());
    }
  }
  const Eigen::Matrix<T, 3, 5> wrong = Eigen::Matrix<T, 3, 5>::Zero();
  CHECK_THROWS_AS(bmm::from_eigen(wrong), std::invalid_argument);
}

TEST_CASE_TEMPLATE("from_rows and to_rows: exact copies, the unit band's verdict in every lane and tail", T, float,
                   double) {
  std::mt19937_64 rng(8);
  for (std::size_t n : kSizes) {
    const auto q = random_units<T>(n, rng, 0);
    std::vector<T> rows(4 * n);
    bmm::to_rows(q.view(), rows.data());
    for (std::size_t i = 0; i < n; ++i) {
      const auto e = q.view()[i];
      REQUIRE(rows[4 * i] == e.w);
      REQUIRE(rows[4 * i + 1] == e.x);
      REQUIRE(rows[4 * i + 2] == e.y);
      REQUIRE(rows[4 * i + 3] == e.z);
    }
    QuaternionArray<T> back(n);
    REQUIRE(bmm::from_rows(rows.data(), back.mutable_view()));  // unit within one rounding of T
    for (std::size_t i = 0; i < n; ++i) REQUIRE(back[i] == q.view()[i]);
    // One bad row at every position (every lane of a register and the tail): NaN, infinity, a norm
    // just outside the tolerance, zero; the copy is still complete.
    for (std::size_t bad = 0; bad < n; bad += (n > 40 ? 97 : 1)) {
      for (const T v : {std::numeric_limits<T>::quiet_NaN(), std::numeric_limits<T>::infinity(), T(0)}) {
        std::vector<T> r = rows;
        r[4 * bad + (bad % 4)] = v;
        if (v == T(0)) std::fill_n(r.begin() + 4 * bad, 4, T(0));
        REQUIRE_FALSE(bmm::from_rows(r.data(), back.mutable_view()));
        const auto last = back[n - 1];  // the copy went on past the bad row (NaN compared by its bits)
        const T got[4] = {last.w, last.x, last.y, last.z};
        REQUIRE(std::memcmp(got, r.data() + 4 * n - 4, sizeof got) == 0);
      }
      std::vector<T> r = rows;
      const T scale = T(1 + 3 * bmm::kUnitNormTolerance);  // |q| = 1 + 3e-6: outside
      for (std::size_t k = 0; k < 4; ++k) r[4 * bad + k] *= scale;
      REQUIRE_FALSE(bmm::from_rows(r.data(), back.mutable_view()));
    }
  }
  // The band lies inside the exact check |(|q| - 1)| <= tol: its edges pass that check.
  CHECK(std::abs(std::sqrt(bmm::kUnitBandLow) - 1) <= bmm::kUnitNormTolerance);
  CHECK(std::abs(std::sqrt(bmm::kUnitBandHigh) - 1) <= bmm::kUnitNormTolerance);
  // A row of norm 1 + tol / 2 is accepted (double).
  const double h = 1 + bmm::kUnitNormTolerance / 2;
  const double row[4] = {h, 0, 0, 0};
  QuaternionArray<double> one(1);
  CHECK(bmm::from_rows(row, one.mutable_view()));
}

TEST_CASE("bad arguments: mismatched sizes and partial overlap are rejected with the sizes named") {
  std::mt19937_64 rng(1);
  auto a = random_units<double>(8, rng);
  auto b = random_units<double>(7, rng);
  QuaternionArray<double> out(8);
  try {
    bmm::multiply(a.view(), b.view(), out.mutable_view());
    FAIL("no exception");
  } catch (const std::invalid_argument& e) {
    const std::string what = e.what();
    CHECK(what.find("multiply") != std::string::npos);
    CHECK(what.find('7') != std::string::npos);
    CHECK(what.find('8') != std::string::npos);
  }
  CHECK_THROWS_AS(bmm::conjugate(b.view(), out.mutable_view()), std::invalid_argument);
  std::vector<double> d(7);
  CHECK_THROWS_AS(bmm::angular_distance_deg(a.view(), a.view(), std::span<double>(d)),
                  std::invalid_argument);
  CHECK_THROWS_AS(bmm::angular_distance_deg(a.view()[0], a.view(), std::span<double>(d)),
                  std::invalid_argument);
  // A view whose components disagree in size.
  bmm::QuaternionSpan<double> ragged = a.view();
  ragged.y = ragged.y.first(5);
  CHECK_THROWS_AS(bmm::normalize(ragged, out.mutable_view()), std::invalid_argument);
  // Output shifted by one element against the input: partial overlap.
  QuaternionArray<double> big(9);
  auto shifted_in = big.view().subspan(0, 8);
  auto shifted_out = big.mutable_view().subspan(1, 8);
  CHECK_THROWS_AS(bmm::multiply(shifted_in, a.view(), shifted_out), std::invalid_argument);
  std::vector<double> vx(8), vy(8), vz(8), ox(7);
  CHECK_THROWS_AS(
      bmm::rotate(a.view(), std::span<const double>(vx), vy, vz, std::span<double>(ox), vy, vz),
      std::invalid_argument);
  CHECK_NOTHROW(bmm::multiply(a.view(), a.view(), out.mutable_view()));
}
