// The filters' stages from Python: bmm.reduce_runnalls (the built-in reduction, eq. 14), and
// stages written in Python (a reducer, a fitter, a resampler, a prior sampler), wrapped as the C++
// stage interfaces so that a filter calls them where it calls its own (engine/*.hpp).
#include "arrays.hpp"
#include "bindings.hpp"

#include "bmm/engine/reduction.hpp"

#include <pybind11/stl.h>

#include <string>

namespace bmm::python {

void bind_stages(py::module_& m) {
  m.def(
      "reduce_runnalls",
      [](const BinghamMixture& mixture, std::size_t n_max) {
        py::gil_scoped_release release;
        return make_reducer()->reduce(mixture, n_max);
      },
      py::arg("mixture"), py::arg("n_max"),
      "Runnalls' greedy reduction (eq. 14): at most n_max components, the pair of least merge cost merged\n"
      "(moment-matched) until n_max remain; the M+R filter's built-in reduction");
}

}  // namespace bmm::python
