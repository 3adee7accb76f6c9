#pragma once
// A quantity a scenario adds to the run's time series (the subsoiler's measurement spheres, a shear box's
// stress, ...). Each rank returns its share over what it owns — the balls it owns, the pairs whose entity A it
// owns — as an exact sum, and the parallel layer adds the shares exactly over ranks, so the column has the
// same bits on any number of ranks.
#include <functional>
#include <string>

#include "core/fixed_sum.hpp"

namespace dem {

class System;

struct SeriesQuantity {
  std::string name;   // dataset /timeseries/NAME
  std::string units;  // its "units" attribute
  std::function<FixedSum(const System&)> share;
};

}  // namespace dem
