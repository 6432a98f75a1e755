// libFuzzer target: io::parse_mixture_json on arbitrary bytes. An accepted document must give a
// non-empty mixture of valid components with weights >= 0 summing to 1, and the writer's documented
// exact round trip must hold: the text written for it reads back with the same weights, kappas and
// bases bit for bit, and writing that again gives the same bytes.
#include "fuzz_support.hpp"

#include "bmm/io/mixture_json.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  BinghamMixture m;
  try {
    m = io::parse_mixture_json(fuzz::as_text(data, size), "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(m.size() > 0, "at least one component");
  double sum = 0;
  for (const double w : m.weights()) {
    fuzz_check(std::isfinite(w) && w >= 0, "weight finite and >= 0");
    sum += w;
  }
  fuzz_check(std::abs(sum - 1) <= 1e-9, "weights sum to 1");
  for (const Bingham& b : m.components()) {
    const auto& k = b.kappa();
    fuzz_check(k.allFinite() && k[0] <= k[1] && k[1] <= k[2] && k[2] <= 0, "kappa sorted, finite, <= 0");
    fuzz_check(std::isfinite(b.log_normalizer()), "log F finite");
  }
  const std::string written = io::format_mixture_json(m);
  const BinghamMixture again = io::parse_mixture_json(written, "written.json");  // must not throw
  fuzz_check(again.size() == m.size(), "round trip: size");
  for (std::size_t i = 0; i < m.size(); ++i)
    fuzz_check(again.component(i).kappa() == m.component(i).kappa() &&
                   again.component(i).basis() == m.component(i).basis(),
               "round trip: components bit for bit");
  fuzz_check(io::format_mixture_json(again) == written, "format(parse(written)) == written");
  return 0;
}
