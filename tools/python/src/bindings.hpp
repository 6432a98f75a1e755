#pragma once
// Private: one bind_* per concept, called by module.cpp.
#include <pybind11/pybind11.h>

namespace bmm::python {
void bind_normalizer(pybind11::module_& m);
void bind_bingham(pybind11::module_& m);
}  // namespace bmm::python
