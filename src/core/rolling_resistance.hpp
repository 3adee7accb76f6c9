#pragma once
// Rolling resistance, PFC3D's "rolling resistance linear" (rrlinear) model: an incremental spring on the
// relative rotation of the two entities, with a Coulomb-like limit on the moment.
//   R_bar = RA RB / (RA + RB) (ball-ball), the ball's radius (ball-wall)
//   k_r   = k_s R_bar^2 (k_s the contact's shear stiffness; the tangent one under Hertz-Mindlin)
//   dtheta_b = dtheta - (dtheta.n) n,  dtheta = (omega_B - omega_A) dt: only bending, no twisting resistance
//   M_r <- M_r - k_r dtheta_b         (M_r acting on B, first carried into the new plane as F^s is, A.3.7-A.3.9)
//   |M_r| <= mu_r R_bar F_n            (F_n >= 0; none when the contact carries no compression)
// B gets +M_r, A gets -M_r, so M_r opposes the relative rolling of B on A.
#include "core/vec3.hpp"

namespace dem {

struct RollingStep {
  Vec3 moment{};            // the new M_r acting on B
  double dissipated = 0.0;  // energy lost to rolling slip this step (>= 0 up to rounding)
};

// m_rot: the stored moment already rotated into the new contact plane; dtheta: (omega_B - omega_A) dt;
// n: unit contact normal; kr: rolling stiffness; m_max: mu_r R_bar max(F_n, 0).
inline RollingStep rolling_step(const Vec3& m_rot, const Vec3& dtheta, const Vec3& n, double kr, double m_max) {
  const Vec3 dtheta_b = dtheta - dot(dtheta, n) * n;
  RollingStep r;
  r.moment = m_rot - kr * dtheta_b;
  const double m2 = norm2(r.moment);
  if (m2 > m_max * m_max) {
    const Vec3 m_new = (m_max / std::sqrt(m2)) * r.moment;
    // As for sliding (ball_contacts.cpp): the work done on the spring, -<M_r>.dtheta_b with the mean moment over
    // the step, minus the change of its stored energy |M_r|^2 / (2 k_r), is what the rolling slip dissipated.
    const double work_in = -0.5 * dot(m_rot + m_new, dtheta_b);
    const double dstrain = kr > 0.0 ? 0.5 * (norm2(m_new) - norm2(m_rot)) / kr : 0.0;
    r.dissipated = work_in - dstrain;
    r.moment = m_new;
  }
  return r;
}

// Stored energy of the rolling spring, 0.5 |M_r|^2 / k_r.
inline double rolling_energy(const Vec3& m, double kr) { return kr > 0.0 ? 0.5 * norm2(m) / kr : 0.0; }

}  // namespace dem
