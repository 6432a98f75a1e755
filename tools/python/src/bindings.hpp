#pragma once
// Private: one bind_* per concept, called by module.cpp.
#include "bmm/models/map_estimate.hpp"
#include "bmm/models/mixture.hpp"

#include <pybind11/pybind11.h>

#include <cstdint>

namespace bmm::python {
void bind_normalizer(pybind11::module_& m);
void bind_bingham(pybind11::module_& m);
void bind_mixture(pybind11::module_& m);
void bind_models(pybind11::module_& m);
void bind_filters(pybind11::module_& m);
void bind_stages(pybind11::module_& m);
void bind_fuse(pybind11::module_& m);  // fuse.cpp: needs the bmm_fuse library (tools/)

/// Shared by the mixture and the filters' map_estimate: the GIL released while it runs.
MapEstimate map_estimate(const BinghamMixture& m, std::size_t samples, std::uint64_t seed);
}  // namespace bmm::python
