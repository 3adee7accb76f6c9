#pragma once
#include "core/vec3.hpp"

namespace dem {

// Carries a stored shear vector (force or moment) from the old contact plane into the new one:
// rotation about the line common to both planes (A.3.7), then about the new normal by the mean spin (A.3.8-A.3.9).
// The two first-order rotations of the text lengthen the vector by O(angle^2) each step and leave a small
// normal component; over a long rigid rotation that drifts. So the result is projected onto the new plane and
// rescaled to the old length: an exact rotation for a rigidly rotating pair, equal to the text to first order.
inline Vec3 rotate_into_plane(const Vec3& f, const Vec3& n_old, const Vec3& n, const Vec3& mean_spin, double dt) {
  const double f2 = norm2(f);
  if (f2 == 0.0) return f;
  Vec3 r = f + cross(cross(n_old, n), f);          // (A.3.7): F_j (d_ij - e_ijk e_kmn n_old_m n_n)
  const Vec3 spin_n = dot(mean_spin, n) * n;        // (A.3.9)
  r = r + dt * cross(spin_n, r);                    // (A.3.8): F_j (d_ij - e_ijk <w_k> dt)
  r = r - dot(r, n) * n;
  const double r2 = norm2(r);
  return r2 > 0.0 ? std::sqrt(f2 / r2) * r : r;
}

}  // namespace dem
