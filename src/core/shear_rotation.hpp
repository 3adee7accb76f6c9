#pragma once
#include "core/vec3.hpp"

namespace dem {

// Carries stored shear vectors (force or moment) from the old contact plane into the new one: rotation about the
// line common to both planes (A.3.7), then about the new normal by the mean spin (A.3.8-A.3.9).
// The text's first rotation, f + (n_old x n) x f, is first order: it lengthens only the part of f across the
// rotation axis, by O(angle^2), and a uniform rescaling cannot undo that, so the direction drifted by
// O(angle^2) a step (7e-4 rad per turn of a rigidly rotating pair at omega dt = 5e-4, tests/test_contact_laws).
// Here the exact rotation that takes n_old into n about n_old x n is used instead; for f in the old plane it is
// f - (f.n) / (1 + n_old.n) (n_old + n), equal to (A.3.7) to first order. The second rotation, by the angle
// theta = <w>.n dt about n, is also a true rotation: the Cayley form cos = (1 - t^2) / (1 + t^2),
// sin = 2 t / (1 + t^2) with t = theta / 2, which turns by 2 atan(theta / 2) = theta - theta^3 / 12 + ... and keeps
// the length exactly, so no rescaling (a division and a square root per vector) is needed. For a rigidly
// rotating pair the result is a rotation, exact to O(angle^3) a step.
// The set-up depends only on the two normals and the mean spin, so one PlaneRotation serves every stored vector
// of a pair: the contact's shear force and rolling moment and the parallel bond's shear force and bending moment.
struct PlaneRotation {
  Vec3 n_old, n, axis_sum;    // axis_sum = n_old + n
  double tilt = 0.0;          // 1 / (1 + n_old.n); 0 marks a reversed normal
  double cos_spin = 1.0, sin_spin = 0.0;
};

[[gnu::always_inline]] inline PlaneRotation plane_rotation(const Vec3& n_old, const Vec3& n, const Vec3& mean_spin, double dt) {
  PlaneRotation r;
  // Component by component: a whole-struct copy keeps GCC from vectorising the loops that call this.
  r.n_old.x = n_old.x; r.n_old.y = n_old.y; r.n_old.z = n_old.z;
  r.n.x = n.x; r.n.y = n.y; r.n.z = n.z;
  r.axis_sum = n_old + n;
  const double c1 = 1.0 + dot(n_old, n);
  const double inv_c1 = 1.0 / c1;       // divided before the test, so that a vector loop needs no branch
  r.tilt = c1 > 1e-6 ? inv_c1 : 0.0;    // a reversed normal is left to the projection (rotate_stored)
  const double t = 0.5 * dt * dot(mean_spin, n);  // half of theta (A.3.9)
  const double inv = 1.0 / (1.0 + t * t);
  r.cos_spin = (1.0 - t * t) * inv;
  r.sin_spin = (2.0 * t) * inv;
  return r;
}

[[gnu::always_inline]] inline bool same_normal(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// The general case, a normal that turned by less than a half turn.
[[gnu::always_inline]] inline Vec3 rotate_turned(const PlaneRotation& q, const Vec3& f) {
  const Vec3& n = q.n;
  Vec3 r = f - (dot(f, n) * q.tilt) * q.axis_sum;        // (A.3.7), exact
  r = q.cos_spin * r + q.sin_spin * cross(n, r);         // (A.3.8): F_j (d_ij - e_ijk <w_k> dt), as a rotation
  return r - dot(r, n) * n;                              // rounding only: r is in the new plane
}

// A normal reversed within a step (not physical at any usable step): f projected onto the new plane, its
// length kept.
inline Vec3 rotate_reversed(const PlaneRotation& q, const Vec3& f) {
  const double f2 = norm2(f);
  const Vec3 r = f - dot(f, q.n) * q.n;
  const double r2 = norm2(r);
  return r2 > 0.0 ? std::sqrt(f2 / r2) * r : r;
}

[[gnu::always_inline]] inline Vec3 rotate_stored(const PlaneRotation& q, const Vec3& f) {
  return q.tilt == 0.0 ? rotate_reversed(q, f) : rotate_turned(q, f);
}

// One vector, for callers with a single stored vector.
[[gnu::always_inline]] inline Vec3 rotate_into_plane(const Vec3& f, const Vec3& n_old, const Vec3& n, const Vec3& mean_spin, double dt) {
  return rotate_stored(plane_rotation(n_old, n, mean_spin, dt), f);
}

}  // namespace dem
