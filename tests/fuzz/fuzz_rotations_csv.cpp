// libFuzzer target: io::parse_rotations_csv on arbitrary bytes, then check_symmetry_group and, for a
// group, the symmetric model built on it. Accepted: unit quaternions as written; a group gives a
// model whose measurement mixture has |G| + 1 components and a finite log-density at the measurement.
#include "fuzz_support.hpp"

#include "bmm/io/sequence.hpp"
#include "bmm/models/measurement_models.hpp"
#include "bmm/models/symmetry_group.hpp"

#include <cmath>
#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  std::vector<Quaternion> rotations;
  try {
    rotations = io::parse_rotations_csv(fuzz::as_text(data, size), "fuzz.csv");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(!rotations.empty(), ">= 1 rotation");
  for (const Quaternion& q : rotations) fuzz_check(std::abs(q.norm() - 1) <= 1e-6, "rotation unit within 1e-6");
  if (!check_symmetry_group(rotations).empty()) return 0;
  SymmetricModelOptions o;
  o.symmetry_group = rotations;
  o.alpha.assign(rotations.size() + 1, 1.0 / static_cast<double>(rotations.size() + 1));
  fuzz_check(o.IsValid(), "a checked group makes valid options");
  const SymmetricMeasurementModel model(o);
  const Quaternion z = rotations.back().normalized();
  const BinghamMixture m = model.measurement_mixture(z);
  fuzz_check(m.size() == rotations.size() + 1, "one component per element and the uniform");
  fuzz_check(std::isfinite(m.log_density(z)), "finite log-density at the measurement");
  return 0;
}
