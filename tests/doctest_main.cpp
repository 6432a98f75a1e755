// The test programs' main: doctest's, except that a run whose filters select no test case fails.
// CTest runs each TEST_CASE as `test_x --test-case=NAME`; a name that CTest's list handling splits
// (a ';', an unbalanced '[') would otherwise select nothing and pass without running anything.
#define DOCTEST_CONFIG_IMPLEMENT
#include <doctest/doctest.h>

#include <cstdio>

namespace {

// How many test cases the last run selected; written by the listener, read by main (one run per process).
unsigned selected_test_cases = 0;

struct SelectedCount : doctest::IReporter {
  explicit SelectedCount(const doctest::ContextOptions&) {}
  void report_query(const doctest::QueryData&) override {}
  void test_run_start() override {}
  void test_run_end(const doctest::TestRunStats& stats) override {
    selected_test_cases = stats.numTestCasesPassingFilters;
  }
  void test_case_start(const doctest::TestCaseData&) override {}
  void test_case_reenter(const doctest::TestCaseData&) override {}
  void test_case_end(const doctest::CurrentTestCaseStats&) override {}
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
  return result;
}
