#pragma once
// A quantity a scenario adds to the run's time series (the subsoiler's measurement spheres, a shear box's
// stress, ...). Each rank returns its share over what it owns — the balls it owns, the pairs whose entity A it
// owns — as an exact sum, and the parallel layer adds the shares exactly over ranks, so the column has the
// same bits on any number of ranks.
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

#include "core/fixed_sum.hpp"

namespace dem {

class System;

struct SeriesQuantity {
  std::string name;   // dataset /timeseries/NAME
  std::string units;  // its "units" attribute
  std::function<FixedSum(const System&)> share;
};

// Columns that are nonlinear functions of exact sums (a measurement sphere's principal stresses, its strain-rate
// fit): each rank returns its shares of `sums` linear quantities in one pass, the parallel layer adds them
// exactly over ranks, and `derive` turns the totals into the columns, once, on rank 0. The sums themselves are
// internal: only the derived columns are written.
struct DerivedQuantity {
  std::vector<std::string> names;  // datasets /timeseries/NAME, in the order `derive` returns them
  std::vector<std::string> units;  // their "units" attributes
  std::size_t sums = 0;            // how many exact sums `shares` returns
  std::function<std::vector<FixedSum>(const System&)> shares;
  std::function<std::vector<double>(const std::vector<double>&)> derive;  // totals (size sums) -> columns
  // Ask the engine for per-ball stresses (System::set_ball_stress_every) on the steps that end on a row.
  bool needs_ball_stress = false;
};

}  // namespace dem
