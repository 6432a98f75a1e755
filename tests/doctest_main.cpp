// The test programs' main: doctest's, except that a run whose filters select no test case fails, and
// a run whose selected test cases all skipped (BMM_SKIP, support/skip.hpp) and none failed exits with
// bmm::test::kSkipExitCode, which CTest reports as skipped.
// CTest runs each TEST_CASE as `test_x --test-case=NAME`; a name that CTest's list handling splits
// (a ';', an unbalanced '[') would otherwise select nothing and pass without running anything.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include "skip.hpp"

#include <cstdio>

namespace {

// How many test cases the last run selected, and how many of them skipped; written by the listener,
// read by main (one run per process).
unsigned selected_test_cases = 0;
unsigned skipped_test_cases = 0;

struct SelectedCount : doctest::IReporter {
  explicit SelectedCount(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats& stats) override {
    selected_test_cases = stats.numTestCasesPassingFilters;
  }
  void test_case_start(const doctest::TestCaseData& data) override { bmm::test::detail::begin_test_case(data.m_name); }
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {
    if (bmm::test::detail::current_test_case_skipped()) ++skipped_test_cases;
  }
  void test_case_exception(const doctest::TestCaseException&) override {}
  void subcase_start(const doctest::SubcaseSignature&) override {}
  void subcase_end() override {}
  void log_assert(const doctest::AssertData&) override {}
  void log_message(const doctest::MessageData&) override {}
  void test_case_skipped(const doctest::TestCaseData&) override {}
};

REGISTER_LISTENER("selected_count", 1, SelectedCount);

}  // namespace

int main(int argc, char** argv) {
  doctest::Context context(argc, argv);
  const int result = context.run();
  if (context.shouldExit()) return result;  // --help, --version, --list-test-cases: no test run
  if (result == 0 && selected_test_cases == 0) {
    std::fprintf(stderr, "%s: the filters selected no test case (a test name CTest split?): nothing ran\n",
                 argc > 0 ? argv[0] : "test");
    return 1;
  }
  if (result == 0 && skipped_test_cases > 0) {
    if (skipped_test_cases == selected_test_cases) return bmm::test::kSkipExitCode;
    std::fprintf(stderr, "%s: %u of %u test cases skipped (SKIPPED lines above)\n", argc > 0 ? argv[0] : "test",
                 skipped_test_cases, selected_test_cases);
  }
  return result;
}
