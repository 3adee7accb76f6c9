#pragma once
// The per-ball stress of the measurement spheres (thesis E.3.1, core/measure_sphere.hpp), accumulated by the
// force passes when asked.
#include <array>

#include "core/vec3.hpp"

namespace dem {

// sigma^(p) V_p of one ball, the symmetric part of sum_c (x_c - x_p) (x) F_c over its contacts, F_c the force
// acting ON the ball (so tension is positive, compression negative: PFC's sign). Order xx, yy, zz, xy, xz, yz. N m.
using BallStress = std::array<double, 6>;
// Adds the symmetric part of r (x) f: r the arm from the ball's centre to the contact point, f the force on the ball.
inline void add_stress(BallStress& s, const Vec3& r, const Vec3& f) {
  s[0] += r.x * f.x;
  s[1] += r.y * f.y;
  s[2] += r.z * f.z;
  s[3] += 0.5 * (r.x * f.y + r.y * f.x);
  s[4] += 0.5 * (r.x * f.z + r.z * f.x);
  s[5] += 0.5 * (r.y * f.z + r.z * f.y);
}

}  // namespace dem
