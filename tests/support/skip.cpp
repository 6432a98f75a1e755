// The skip state of the running test case (one test program runs its test cases one at a time).
#include "skip.hpp"

#include <cstdio>
#include <string>

namespace bmm::test {

namespace {
bool skipped = false;
std::string test_case;
}  // namespace

void record_skip(const std::string& reason) {
  skipped = true;
  std::fprintf(stderr, "SKIPPED: %s: %s\n", test_case.c_str(), reason.c_str());
}

namespace detail {
void begin_test_case(const char* name) {
  skipped = false;
  test_case = name;
}
bool current_test_case_skipped() { return skipped; }
}  // namespace detail

}  // namespace bmm::test
