#pragma once
// N 3-vectors side by side, one array per component: the layout of the blocked passes' vector loops
// (ball_contacts_block.cpp, wall_contact_lanes.cpp), which GCC vectorises where an array of Vec3 stays scalar.
#include "core/vec3.hpp"

namespace dem {

template <int N>
struct Vec3Lanes {
  double x[N], y[N], z[N];
  [[gnu::always_inline]] Vec3 get(int j) const { return {x[j], y[j], z[j]}; }
  [[gnu::always_inline]] void set(int j, const Vec3& v) {
    x[j] = v.x;
    y[j] = v.y;
    z[j] = v.z;
  }
};

}  // namespace dem
