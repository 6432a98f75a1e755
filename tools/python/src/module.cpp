// The extension module bmm._core (the package bmm re-exports it; tools/python/bmm/__init__.py).
#include "bindings.hpp"

PYBIND11_MODULE(_core, m) {
  m.doc() = "bmm: the Bingham mixture engine (C++), from numpy";
  m.attr("__version__") = BMM_PYTHON_VERSION;
  bmm::python::bind_normalizer(m);
  bmm::python::bind_bingham(m);
  bmm::python::bind_mixture(m);
  bmm::python::bind_models(m);
  bmm::python::bind_filters(m);
  bmm::python::bind_stages(m);
  bmm::python::bind_fuse(m);
}
