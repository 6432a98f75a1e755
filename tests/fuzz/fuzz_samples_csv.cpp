// libFuzzer target: io::parse_samples_csv on arbitrary bytes. Accepted samples must be unit
// quaternions (within kUnitNormTolerance) with weights >= 0, written back bit for bit by the writer;
// fit_bingham on them either fits a valid Bingham or rejects the weights (all zero) by
// std::invalid_argument.
#include "fuzz_support.hpp"

#include "bmm/io/samples_csv.hpp"
#include "bmm/models/fit.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  io::SampleSet set;
  try {
    set = io::parse_samples_csv(fuzz::as_text(data, size), "fuzz.csv");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(set.samples.size() > 0, "at least one sample");
  fuzz_check(set.weights.empty() || set.weights.size() == set.samples.size(), "one weight per sample");
  for (std::size_t i = 0; i < set.samples.size(); ++i)
    fuzz_check(std::abs(set.samples.view()[i].norm() - 1) <= kUnitNormTolerance, "unit quaternion");
  for (const double w : set.weights) fuzz_check(std::isfinite(w) && w >= 0, "weight finite and >= 0");

  const io::SampleSet again = io::parse_samples_csv(io::format_samples_csv(set.samples.view(), set.weights), "w.csv");
  fuzz_check(again.samples.size() == set.samples.size() && again.weights == set.weights, "round trip: sizes, weights");
  for (std::size_t i = 0; i < set.samples.size(); ++i)
    fuzz_check(again.samples.view()[i].wxyz() == set.samples.view()[i].wxyz(), "round trip: samples bit for bit");

  try {
    const Bingham b = fit_bingham(set.samples.view(), set.weights);
    fuzz_check(b.kappa().allFinite() && b.kappa().maxCoeff() <= 0 && std::isfinite(b.log_normalizer()),
               "fitted Bingham valid");
  } catch (const std::invalid_argument&) {
    // all weights zero: documented rejection
  }
  return 0;
}
