// libFuzzer target: io::parse_directions_csv on arbitrary bytes. Accepted: unit directions (returned
// normalized), and a bit-for-bit round trip through the writer.
#include "fuzz_support.hpp"

#include "bmm/io/sequence.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  std::vector<Eigen::Vector3d> directions;
  try {
    directions = io::parse_directions_csv(fuzz::as_text(data, size), "fuzz.csv");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(!directions.empty(), ">= 1 direction");
  for (const auto& d : directions) fuzz_check(std::abs(d.norm() - 1) <= 1e-15, "direction normalized");
  const auto again = io::parse_directions_csv(io::format_directions_csv(directions), "w.csv");
  fuzz_check(again == directions, "round trip bit for bit");
  return 0;
}
