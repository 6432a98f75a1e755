#pragma once
// Private: Python objects as the filters' stages (stages.cpp).
#include "bmm/engine/multiply_reduce_filter.hpp"
#include "bmm/engine/smc_filter.hpp"

#include <pybind11/pybind11.h>

#include <cstddef>

namespace bmm::python {
/// The components a Python fitter may return when it has no max_components attribute (the SMC
/// filter reserves its posterior's storage with it).
inline constexpr std::size_t kDefaultPythonFitterComponents = 64;

/// The SMC stages for the Python objects given (None: the built-in stage); pybind11::type_error for
/// an object without the stage's method.
SmcStages smc_stages(const pybind11::object& resampler, const pybind11::object& fitter, const pybind11::object& sampler);
MultiplyReduceStages multiply_reduce_stages(const pybind11::object& reducer);
}  // namespace bmm::python
