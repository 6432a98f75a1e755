// libFuzzer target: read_sweep_config (the `bmm sweep --config` reader) on arbitrary bytes. An accepted
// config must give a grid that validates and expands (parametrizations) without throwing, with every
// expanded kappa < 0, N_max >= 1 for M+R runs, and run options that validate.
#include "fuzz_support.hpp"

#include "bmm/experiments/sweep.hpp"

#include <stdexcept>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace bmm;
  using fuzz::fuzz_check;
  SweepGrid grid;
  SweepOptions options;
  int table = 0;
  try {
    grid = read_sweep_config(fuzz::as_text(data, size), "fuzz.json", table1_grid(), &options, &table);
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz_check(grid.validate().empty(), "an accepted grid validates");
  fuzz_check(options.validate().empty(), "accepted run options validate");
  fuzz_check(table == 0 || table == 1 || table == 3, "table is 1 or 3 when given");
  // Expanding a huge grid is the sweep's job, not the reader's: only small grids are expanded here.
  const std::size_t runs = grid.particles.size() + grid.n_max.size() * grid.product_weights.size();
  if (runs * (grid.gaussian_alpha.size() + grid.symmetric_alpha.size()) * grid.kappa.size() > 100000) return 0;
  const std::vector<Parametrization> ps = parametrizations(grid);  // must not throw
  for (const Parametrization& p : ps) {
    fuzz_check(p.kappa <= 0 && std::isfinite(p.kappa), "kappa finite and <= 0");
    if (p.n_max != 0) fuzz_check(p.n_max >= 1, "N_max >= 1");
  }
  return 0;
}
