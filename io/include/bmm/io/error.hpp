#pragma once
// The one exception type of the io layer. It is a std::invalid_argument, so callers that catch the
// library's validation errors catch these too; its message always starts with the source (file name,
// "file:line", or the caller's label) so that a user sees which input is wrong.
#include <stdexcept>
#include <string>

namespace bmm::io {

class Error : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

}  // namespace bmm::io
