// libFuzzer target: io::parse_rotation_sequence_csv on arbitrary bytes. Accepted: strictly increasing
// views, unit quaternions (motions too: none, or one per view), and the writer reproduces a file
// that reads back bit for bit.
#include "fuzz_support.hpp"

#include "bmm/io/sequence.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  io::RotationSequence seq;
  try {
    seq = io::parse_rotation_sequence_csv(fuzz::as_text(data, size), "fuzz.csv");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(seq.size() > 0 && seq.orientations.size() == seq.size(), "one orientation per view, >= 1 row");
  for (std::size_t i = 0; i < seq.size(); ++i) {
    fuzz_check(i == 0 || seq.views[i] > seq.views[i - 1], "views strictly increasing");
    fuzz_check(std::abs(seq.orientations[i].norm() - 1) <= kUnitNormTolerance, "unit quaternion");
  }
  fuzz_check(seq.motions.empty() || seq.motions.size() == seq.size(), "motions: none or one per view");
  for (const Quaternion& u : seq.motions) fuzz_check(std::abs(u.norm() - 1) <= kUnitNormTolerance, "unit motion");
  const io::RotationSequence again = io::parse_rotation_sequence_csv(io::format_rotation_sequence_csv(seq), "w.csv");
  fuzz_check(again.views == seq.views, "round trip: views");
  for (std::size_t i = 0; i < seq.size(); ++i)
    fuzz_check(again.orientations[i].wxyz() == seq.orientations[i].wxyz(), "round trip: quaternions bit for bit");
  fuzz_check(again.motions.size() == seq.motions.size(), "round trip: motion count");
  for (std::size_t i = 0; i < seq.motions.size(); ++i)
    fuzz_check(again.motions[i].wxyz() == seq.motions[i].wxyz(), "round trip: motions bit for bit");
  return 0;
}
