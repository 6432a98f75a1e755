#pragma once
// Numbers in error messages: enough digits to show the offending value as the user wrote it.
#include <cstdio>
#include <string>

namespace bmm::detail {

inline std::string format_number(double v, int significant_digits = 17) {
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%.*g", significant_digits, v);
  return buffer;
}

}  // namespace bmm::detail
