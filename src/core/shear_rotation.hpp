#pragma once
#include "core/vec3.hpp"

namespace dem {

// Carries a stored shear vector (force or moment) from the old contact plane into the new one:
// rotation about the line common to both planes (A.3.7), then about the new normal by the mean spin (A.3.8-A.3.9).
// The text's first rotation, f + (n_old x n) x f, is first order: it lengthens only the part of f across the
// rotation axis, by O(angle^2), and a uniform rescaling cannot undo that, so the direction drifted by
// O(angle^2) a step (7e-4 rad per turn of a rigidly rotating pair at omega dt = 5e-4, tests/test_contact_laws).
// Here the exact rotation that takes n_old into n about n_old x n is used instead; for f in the old plane it is
// f - (f.n) / (1 + n_old.n) (n_old + n), equal to (A.3.7) to first order. The second rotation is about n itself:
// its first-order form stretches the in-plane vector uniformly, so projecting onto the new plane and rescaling
// to the old length leaves an O(angle^3) error. For a rigidly rotating pair the result is a rotation, exact to
// O(angle^3) a step.
[[gnu::always_inline]] inline Vec3 rotate_into_plane(const Vec3& f, const Vec3& n_old, const Vec3& n, const Vec3& mean_spin, double dt) {
  const double f2 = norm2(f);
  if (f2 == 0.0) return f;
  const double c1 = 1.0 + dot(n_old, n);
  Vec3 r = c1 > 1e-6 ? f - (dot(f, n) / c1) * (n_old + n) : f;  // (A.3.7), exact; a reversed normal is left to the projection
  const Vec3 spin_n = dot(mean_spin, n) * n;                     // (A.3.9)
  r = r + dt * cross(spin_n, r);                                 // (A.3.8): F_j (d_ij - e_ijk <w_k> dt)
  r = r - dot(r, n) * n;
  const double r2 = norm2(r);
  return r2 > 0.0 ? std::sqrt(f2 / r2) * r : r;
}

}  // namespace dem
