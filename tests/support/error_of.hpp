#pragma once
// The message of the exception a piece of code throws, for checks of error texts. Code that throws
// nothing fails the test at the caller's line and gets a sentinel that no expected message contains;
// code that throws an exception of another type fails it too.
#include <doctest/doctest.h>

#include <cxxabi.h>

#include <cstdlib>
#include <exception>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <typeinfo>
#include <utility>

namespace bmm::test {

/// The readable name of type T ("bmm::io::Error"), for messages.
template <class T>
std::string type_name() {
  int status = 0;
  char* name = abi::__cxa_demangle(typeid(T).name(), nullptr, nullptr, &status);
  std::string text = status == 0 && name != nullptr ? name : typeid(T).name();
  std::free(name);
  return text;
}

/// Where a check helper was called from, for its failure messages: a default argument
/// `CallSite where = {__builtin_FILE(), __builtin_LINE()}` is the caller's file and line (GCC and
/// clang; std::source_location needs clang 15 with libstdc++ 12).
struct CallSite {
  const char* file;
  int line;
};

/// What error_of returns when `f` throws nothing.
inline constexpr const char* kNothingThrown = "<error_of: nothing was thrown>";

/// The what() of the `Expected` exception `f()` throws (e.g. error_of<bmm::io::Error>(...)). If it
/// throws nothing, a failed check (at the caller's file and line) and kNothingThrown; if it throws
/// another std::exception, a failed check naming its type and message, and that message. `Expected`
/// must be narrower than std::exception (the second handler would be unreachable).
template <class Expected, class F>
std::string error_of(F&& f, CallSite where = {__builtin_FILE(), __builtin_LINE()}) {
  try {
    f();
  } catch (const Expected& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAIL_CHECK_AT(where.file, where.line,
                      "expected a " << type_name<Expected>() << ", got another std::exception: " << std::string(e.what()));
    return e.what();
  }
  ADD_FAIL_CHECK_AT(where.file, where.line,
                    "expected a " << type_name<Expected>() << ", nothing was thrown");
  return kNothingThrown;
}

/// error_of<std::invalid_argument>: the library's validation errors (bmm::io::Error derives from it).
template <class F>
std::string invalid_argument_of(F&& f, CallSite where = {__builtin_FILE(), __builtin_LINE()}) {
  return error_of<std::invalid_argument>(std::forward<F>(f), where);
}

/// Checks that `message` contains every one of `words`, naming the missing ones.
inline void check_contains(const std::string& message, std::initializer_list<const char*> words) {
  for (const char* word : words)
    CHECK_MESSAGE(message.find(word) != std::string::npos, "'" << std::string(word) << "' not in: " << message);
}

}  // namespace bmm::test
