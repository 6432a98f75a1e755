// libFuzzer target: io::parse_bingham_json on arbitrary bytes. An accepted document must give a valid
// Bingham (sorted k_i <= 0, orthonormal V, finite log F) that the writer turns back into JSON the
// reader accepts with the same parameters (the writer's documented round trip).
#include "fuzz_support.hpp"

#include "bmm/io/bingham_json.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  Bingham b;
  try {
    b = io::parse_bingham_json(fuzz::as_text(data, size), "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;  // rejected with a message: the contract
  }
  const auto& k = b.kappa();
  fuzz_check(k.allFinite() && k[0] <= k[1] && k[1] <= k[2] && k[2] <= 0, "kappa sorted, finite, <= 0");
  fuzz_check((b.basis().transpose() * b.basis() - Eigen::Matrix4d::Identity()).cwiseAbs().maxCoeff() <= 1e-12,
             "V orthonormal after construction");
  fuzz_check(std::isfinite(b.log_normalizer()) && b.moments().allFinite(), "log F and moments finite");
  const Bingham again = io::parse_bingham_json(io::format_bingham_json(b), "written.json");  // must not throw
  fuzz_check(again.kappa() == b.kappa() && again.basis() == b.basis(), "written JSON reads back bit for bit");
  return 0;
}
