// libFuzzer target: io::parse_view_sequence_csv on arbitrary bytes. Accepted: D >= 1 probability
// columns, strictly increasing views, unit camera quaternions, probabilities >= 0 summing to 1, and
// a bit-for-bit round trip through the writer.
#include "fuzz_support.hpp"

#include "bmm/io/sequence.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  io::ViewSequence seq;
  try {
    seq = io::parse_view_sequence_csv(fuzz::as_text(data, size), "fuzz.csv");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  const std::size_t D = seq.direction_count;
  fuzz_check(D >= 1 && seq.size() > 0 && seq.cameras.size() == seq.size() && seq.probabilities.size() == seq.size() * D,
             "sizes consistent, D >= 1, >= 1 row");
  for (std::size_t i = 0; i < seq.size(); ++i) {
    fuzz_check(i == 0 || seq.views[i] > seq.views[i - 1], "views strictly increasing");
    fuzz_check(std::abs(seq.cameras[i].norm() - 1) <= kUnitNormTolerance, "unit camera quaternion");
    double sum = 0;
    for (const double p : seq.probabilities_of(i)) {
      fuzz_check(std::isfinite(p) && p >= 0, "probability finite and >= 0");
      sum += p;
    }
    fuzz_check(std::abs(sum - 1) <= io::kSequenceProbabilitySumTolerance, "probabilities sum to 1");
  }
  const io::ViewSequence again = io::parse_view_sequence_csv(io::format_view_sequence_csv(seq), "w.csv");
  fuzz_check(again.views == seq.views && again.probabilities == seq.probabilities && again.direction_count == D,
             "round trip: views, probabilities");
  for (std::size_t i = 0; i < seq.size(); ++i)
    fuzz_check(again.cameras[i].wxyz() == seq.cameras[i].wxyz(), "round trip: cameras bit for bit");
  fuzz_check(seq.motions.empty() || seq.motions.size() == seq.size(), "motions: none or one per view");
  fuzz_check(again.motions.size() == seq.motions.size(), "round trip: motion count");
  for (std::size_t i = 0; i < seq.motions.size(); ++i) {
    fuzz_check(std::abs(seq.motions[i].norm() - 1) <= kUnitNormTolerance, "unit motion");
    fuzz_check(again.motions[i].wxyz() == seq.motions[i].wxyz(), "round trip: motions bit for bit");
  }
  return 0;
}
