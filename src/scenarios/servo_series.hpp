#pragma once
// Time-series columns of the servo walls: wall.<name>.servo_offset (m), how far the servo has moved the wall
// along its direction (the lid's settlement in the compression test of section 5.3, its dilation in the
// shear test of 5.4), and wall.<name>.servo_target (N), the load it is driving to (servo_target.hpp).
// Walls are global, so every rank holds the same state: the columns need no sums over ranks.
#include <vector>

#include "core/series_quantity.hpp"

namespace dem {

// One DerivedQuantity per servo wall of `sys` (which must outlive the quantities), in wall order.
std::vector<DerivedQuantity> servo_wall_series(const System& sys);

}  // namespace dem
