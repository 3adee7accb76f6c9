#pragma once
// Slabs normal to x (the tine's direction of travel) and their owners.
#include <algorithm>
#include <cmath>
#include <vector>

namespace dem {

struct SlabLayout {
  double x0 = 0.0;      // left edge of slab 0
  double width = 1.0;   // slab thickness, at least one interaction range
  int nslabs = 1;
  std::vector<int> owner;  // owner[s] = rank

  int slab_of(double x) const {
    const int s = static_cast<int>(std::floor((x - x0) / width));
    return std::clamp(s, 0, nslabs - 1);  // balls beyond the ends belong to the end slabs
  }
  int rank_of(double x) const { return owner[static_cast<std::size_t>(slab_of(x))]; }
};

}  // namespace dem
