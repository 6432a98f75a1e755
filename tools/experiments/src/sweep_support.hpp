#pragma once
// What the sweep's grid validation, config reader and output (sweep_*.cpp) share.
#include <cstdio>
#include <string>

namespace bmm::sweep_detail {

constexpr int kMaxFolds = 1000;

inline std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
}  // namespace bmm::sweep_detail
