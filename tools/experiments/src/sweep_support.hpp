#pragma once
// What the sweep's grid validation, config reader and output (sweep_*.cpp) share.
#include <cstdio>
#include <string>

namespace bmm::sweep_detail {

/// The largest symmetry_folds of a grid (the group's rotations become one alpha weight each).
constexpr int kMaxFolds = 1000;

/// A number in messages and in the Markdown table: %.10g.
inline std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}

}  // namespace bmm::sweep_detail
