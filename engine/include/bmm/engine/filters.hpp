#pragma once
// Both sequential fusion filters of the paper (II.C): the interface (orientation_filter.hpp), SMC
// (smc_filter.hpp) and multiply & reduce (multiply_reduce_filter.hpp).
#include "bmm/engine/multiply_reduce_filter.hpp"
#include "bmm/engine/orientation_filter.hpp"
#include "bmm/engine/smc_filter.hpp"
