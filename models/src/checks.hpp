#pragma once
// The models layer's argument checks and the number formatting of their messages (private).
#include "bmm/kernels/normalizer.hpp"
#include "bmm/kernels/quaternion.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>

namespace bmm::models_detail {

// Numbers in messages in their shortest round-trip form: exact, and as the user typed them (0.1, not
// 0.10000000000000001).
inline std::string format_number(double v) {
  char buffer[32];
  return std::string(buffer, std::to_chars(buffer, buffer + sizeof buffer, v).ptr);
}

inline std::string format_quaternion(const Quaternion& q) {
  std::string out = "(";  // appended piecewise: "(" + std::string trips GCC 12's -Wrestrict false positive
  out += format_number(q.w) + ", " + format_number(q.x) + ", " + format_number(q.y) + ", " + format_number(q.z);
  out += ")";
  return out;
}

// "" or what is wrong with a concentration that must be in [kMinConcentration, 0).
inline std::string check_concentration(double kappa, std::string_view name) {
  const std::string n(name);
  if (!std::isfinite(kappa)) return n + " is " + format_number(kappa) + "; expected a finite number < 0";
  if (!(kappa < 0)) return n + " = " + format_number(kappa) + " must be < 0 (0 would be the uniform distribution)";
  if (kappa < kMinConcentration)
    return n + " = " + format_number(kappa) + " is below the supported range (>= " +
           format_number(kMinConcentration) + ")";
  return {};
}

// q normalized to full precision, or std::invalid_argument naming `who` and `what`: the essential
// check of a rotation applied to a basis (a non-unit quaternion would give a non-orthonormal one).
inline Quaternion checked_unit(const Quaternion& q, std::string_view who, std::string_view what) {
  if (!is_unit(q))
    throw std::invalid_argument(std::string(who) + ": " + std::string(what) + " " + format_quaternion(q) +
                                " has norm " + format_number(q.norm()) + "; expected a unit quaternion (within " +
                                format_number(kUnitNormTolerance) + ")");
  return q.normalized();
}

}  // namespace bmm::models_detail
