#pragma once
// The deck's [[measurement_sphere]] tables as time-series columns sphere.<name>.<quantity> (thesis 6.2.2, E.3;
// the measures are those of core/measure_sphere.hpp).
#include <vector>

#include "core/series_quantity.hpp"
#include "core/spec.hpp"

namespace dem {

// One DerivedQuantity per sphere of the spec, in deck order.
std::vector<DerivedQuantity> measurement_sphere_series(const SimulationSpec& spec);

}  // namespace dem
