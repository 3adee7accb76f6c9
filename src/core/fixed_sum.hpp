#pragma once
// Order-independent summation. Each term is rounded to a multiple of 2^-32 and added as a 64-bit integer,
// so the total has the same bits whatever the order of the terms and however they are split over ranks —
// the parallel layer promises bitwise-identical reduced totals on any number of ranks. Resolution 2.3e-10
// (J, N or N m), range +-2.1e9: far inside what a soil bin produces.
#include <cmath>
#include <cstdint>

#include "core/vec3.hpp"

namespace dem {

struct FixedSum {
  std::int64_t q = 0;
  static std::int64_t quantize(double x) {
    const double y = x * 0x1p32;
    // Round to nearest by the 1.5 * 2^52 shift (one add and one subtract, no libm call on baseline x86-64);
    // exact for |y| < 2^51, which every per-contact term is. Larger values take nearbyint.
    if (std::abs(y) < 0x1p51) {
      const double shifted = y + 0x1.8p52;  // IEEE semantics (no -ffast-math): (y + c) - c is not folded to y
      return static_cast<std::int64_t>(shifted - 0x1.8p52);
    }
    return static_cast<std::int64_t>(std::nearbyint(y));
  }
  void add(double x) { q += quantize(x); }
  double value() const { return static_cast<double>(q) * 0x1p-32; }
  FixedSum& operator+=(const FixedSum& o) { q += o.q; return *this; }
};

struct FixedVec3 {
  FixedSum x, y, z;
  void add(const Vec3& v) { x.add(v.x); y.add(v.y); z.add(v.z); }
  Vec3 value() const { return {x.value(), y.value(), z.value()}; }
};

}  // namespace dem
