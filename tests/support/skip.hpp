#pragma once
// Reporting a test case that cannot run on this machine (no MPI launcher, no /proc, one core) as
// skipped instead of passed. BMM_SKIP(reason) records the skip and returns from the enclosing
// function, so call it in the TEST_CASE body, before any check. The test programs' main
// (tests/doctest_main.cpp) then exits with kSkipExitCode when every selected test case skipped and
// none failed, and CTest (SKIP_RETURN_CODE on every discovered test) reports "Skipped".
#include <string>

namespace bmm::test {

/// The exit status of a test program whose selected test cases all skipped (CTest's SKIP_RETURN_CODE;
/// 77 is the Automake convention for "skipped").
inline constexpr int kSkipExitCode = 77;

/// Marks the running test case as skipped and prints `reason` on stderr ("SKIPPED: test case: reason").
void record_skip(const std::string& reason);

namespace detail {
void begin_test_case(const char* name);  ///< called by main's listener when a test case starts
bool current_test_case_skipped();        ///< whether record_skip ran since then
}  // namespace detail

}  // namespace bmm::test

#define BMM_SKIP(reason)               \
  do {                                 \
    ::bmm::test::record_skip(reason);  \
    return;                            \
  } while (false)
