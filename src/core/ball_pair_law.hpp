#pragma once
// The per-pair pieces of the ball-ball pass (ball_contacts.cpp), shared by its pair-at-a-time kernel and its
// blocked kernel (ball_contacts_block.cpp), so that both compute every pair with the same operations in the same
// order and give the same bits: the pair's geometry (A.3.1-A.3.4, A.3.11) and its contact (A.3.5-A.3.19, A.6.9,
// A.7.11, A.7.3).
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/ball_stress.hpp"
#include "core/contact_state.hpp"
#include "core/energy.hpp"
#include "core/materials.hpp"
#include "core/rolling_resistance.hpp"
#include "core/shear_rotation.hpp"
#include "core/spec.hpp"

namespace dem {

// Mass of the critical damping constant (A.6.10): see ViscousMass in spec.hpp.
[[gnu::always_inline]] inline double dashpot_mass(ViscousMass rule, double ma, double mb) {
  return rule == ViscousMass::Reduced ? ma * mb / (ma + mb) : 0.5 * (ma + mb);
}

// The dashpot constants -2 beta sqrt(m k) of a pair (A.6.9-A.6.10), from the two masses and the stiffnesses.
// Computed where they are used, in the pass, rather than stored per pair: two fewer streams of 8 bytes a pair
// through the pass, and nothing to refresh when masses, damping or the lists change.
struct DashpotConstants {
  double cn, cs;
};
[[gnu::always_inline]] inline DashpotConstants dashpot_constants(const DampingSpec& d, double ma, double mb, double kn,
                                                                 double ks) {
  const double mc = dashpot_mass(d.mass_rule, ma, mb);
  return {-d.viscous_normal * 2.0 * std::sqrt(mc * kn), -d.viscous_shear * 2.0 * std::sqrt(mc * ks)};
}

struct PairGeometry {
  Vec3 n;          // unit normal from A to B (A.3.1)
  double U;        // overlap (A.3.3)
  Vec3 ra, rb;     // contact point minus each centre (A.3.4)
  Vec3 V;          // velocity of B's contact point relative to A's (A.3.11)
  Vec3 mean_spin;  // (wA + wB) / 2, for the rotation of stored vectors (A.3.9)
};

[[gnu::always_inline]] inline PairGeometry pair_geometry(const Vec3& xa, const Vec3& xb, const Vec3& va, const Vec3& vb,
                                                         const Vec3& wa, const Vec3& wb, double Ra, double Rb) {
  const Vec3 d = xb - xa;
  const double dist = std::sqrt(norm2(d));
  PairGeometry g;
  g.n = (1.0 / dist) * d;                       // (A.3.1)
  g.U = (Ra + Rb) - dist;                       // (A.3.3)
  const Vec3 xc = xa + (Ra - 0.5 * g.U) * g.n;  // (A.3.4)
  g.ra = xc - xa;
  g.rb = xc - xb;
  g.V = (vb + cross(wb, g.rb)) - (va + cross(wa, g.ra));  // (A.3.11)
  g.mean_spin = 0.5 * (wa + wb);
  return g;
}

// Whether a candidate pair touches this step (or a contact bond holds it together). A contact that has ended has
// its state reset (A.3 text: the shear force goes with it).
[[gnu::always_inline]] inline bool touching_now(ContactState& st, const Vec3& xa, const Vec3& xb, double rsum) {
  // Bitwise operators, not && and ||: whether a pair touches is close to random along the list, and a branch on it
  // would be mispredicted often; ending a contact is rare.
  const bool touching = ((st.flags & kContactBonded) != 0) | (norm2(xb - xa) < rsum * rsum);
  if ((!touching) & ((st.flags != 0) | st.was_touching())) st = ContactState{};
  return touching;
}

// Everything the contact of a pair reads and writes besides its own state.
struct PairPassContext {
  const Vec3 *x, *v, *w;
  const double *R, *m;
  const int* mat;
  Vec3 *F, *M, *fd, *md;
  const MaterialTable& mats;
  const DampingSpec& damp;
  double cb_fn, cb_fs;  // contact-bond strengths, 0 without contact bonds
  double dt;
  std::size_t n_owned;  // dissipation of a pair is counted by the rank that owns its entity A, so every pair counts once
  BallStress* S;
  FixedSum& friction;
  FixedAccumulators& acc;
  std::int64_t& broken_contact;
};

// The contact of a touching pair without a contact bond or rolling resistance under the linear law, written as
// straight-line code (the slip and the dashpots' shear part chosen by selects, both sides computed), so that the
// blocked kernel can run it in a vector loop. contact_step() runs the same function for such a pair, so the two
// kernels give the same bits. fs_rot: the stored shear force carried into the new plane; cn, cs: the pair's
// dashpot constants (A.6.9-A.6.10).
struct PlainContact {
  Vec3 fs;            // the new shear force
  Vec3 force;         // on B: normal, shear and dashpot force (A.3.5)
  Vec3 dash;          // the dashpots' share of it
  double slip_loss;   // energy slip dissipated, where sliding
  bool sliding;       // the Coulomb limit was reached (A.7.11)
};

template <bool Viscous>
[[gnu::always_inline]] inline PlainContact plain_linear_contact(const Vec3& n, double U, const Vec3& V, const Vec3& fs_rot,
                                                                double kn, double ks, double mu, double cn, double cs,
                                                                bool no_tension, double dt) {
  PlainContact r;
  const Vec3 Vs = V - dot(V, n) * n;  // (A.3.12)
  const double fn = kn * U;           // (A.3.6)
  const Vec3 dUs = dt * Vs;           // (A.3.13)
  const Vec3 fs = fs_rot - ks * dUs;  // (A.3.14-A.3.15)
  const double fmax = mu * fn;        // (A.7.11)
  const double f2 = norm2(fs);
  r.sliding = f2 > fmax * fmax;
  const double fmag = std::sqrt(f2);
  const Vec3 fs_new = (fmax / fmag) * fs;
  // Work done on the spring minus the change of its stored energy is what slip dissipated.
  const double work_in = -0.5 * dot(fs_rot + fs_new, dUs);
  const double dstrain_any = 0.5 * (norm2(fs_new) - norm2(fs_rot)) / ks;  // divided before the test: no branch
  const double dstrain = ks > 0.0 ? dstrain_any : 0.0;
  r.slip_loss = work_in - dstrain;
  r.fs = select(r.sliding, fs_new, fs);
  r.force = fn * n + r.fs;  // (A.3.5), on B
  r.dash = Vec3{};
  if constexpr (Viscous) {  // see contact_step
    const double vtn = dot(V, n);
    const Vec3 vts = V - vtn * n;
    const double dn0 = cn * vtn;
    const double dn = (no_tension && fn + dn0 < 0.0) ? (fn > 0.0 ? -fn : 0.0) : dn0;
    const Vec3 ds = select(r.sliding, Vec3{}, cs * vts);
    r.dash = dn * n + ds;
    r.force = r.force + dn * n + ds;
  }
  return r;
}

// What a plain contact (above) leaves: its slip loss, its new state, and its forces on the balls.
template <bool Viscous, bool Stress>
[[gnu::always_inline]] inline void plain_contact_transmit(const PairPassContext& c, std::uint32_t ia, std::uint32_t ib,
                                                          ContactState& st, const PairGeometry& g, const PlainContact& pc) {
  if (pc.sliding && ia < c.n_owned) c.friction.add(pc.slip_loss);
  st.shear_force = pc.fs;
  st.normal_old = g.n;
  st.flags = pc.sliding ? kSliding : 0;  // the rolling moment stays as it was: zero
  if constexpr (Viscous) {
    c.fd[ia] -= pc.dash; c.fd[ib] += pc.dash;
    c.md[ia] -= cross(g.ra, pc.dash); c.md[ib] += cross(g.rb, pc.dash);
  }
  Vec3* F = c.F;
  Vec3* M = c.M;
  F[ia] -= pc.force;  // (A.3.16)
  F[ib] += pc.force;  // (A.3.17)
  M[ia] -= cross(g.ra, pc.force);  // (A.3.18)
  M[ib] += cross(g.rb, pc.force);  // (A.3.19)
  if constexpr (Stress) {
    add_stress(c.S[ia], g.ra, -pc.force);
    add_stress(c.S[ib], g.rb, pc.force);
  }
}

// The contact of the touching pair (A, B) at geometry g. fs: the stored shear force already carried into the
// new plane (st.shear_force itself for a new contact); rot: that rotation when the contact was touching before,
// for the rolling moment.
template <ContactLaw Law, bool Viscous, bool Stress>
[[gnu::always_inline]] inline void contact_step(const PairPassContext& c, std::uint32_t ia, std::uint32_t ib,
                                                ContactState& st, const PairGeometry& g, Vec3 fs, bool was_touching,
                                                const PlaneRotation& rot) {
  const Vec3& n = g.n;
  const double U = g.U;
  const Vec3& ra = g.ra;
  const Vec3& rb = g.rb;
  const Vec3& V = g.V;
  const double* R = c.R;
  const Vec3* w = c.w;
  const double dt = c.dt;
  const bool owned = ia < c.n_owned;
  const double rsum = R[ia] + R[ib];
  const Vec3 Vs = V - dot(V, n) * n;                                      // (A.3.12)
  const PairParams& pp = c.mats.ball_ball(c.mat[ia], c.mat[ib]);
  if constexpr (Law == ContactLaw::Linear) {
    if (!(st.flags & kContactBonded) && !(pp.rolling_friction > 0.0)) {
      const DashpotConstants dc = Viscous ? dashpot_constants(c.damp, c.m[ia], c.m[ib], pp.kn, pp.ks) : DashpotConstants{};
      const PlainContact pc = plain_linear_contact<Viscous>(n, U, V, fs, pp.kn, pp.ks, pp.friction, dc.cn, dc.cs,
                                                            c.damp.no_tension, dt);
      plain_contact_transmit<Viscous, Stress>(c, ia, ib, st, g, pc);
      return;
    }
  }

  double kn_tangent, ks, fn;
  if constexpr (Law == ContactLaw::Linear) {
    fn = pp.kn * U;  // (A.3.6); negative only while a contact bond holds
    kn_tangent = pp.kn;
    ks = pp.ks;
  } else {
    const double r_eq = 2.0 * R[ia] * R[ib] / rsum;  // (A.7.5)
    const HertzCoefficients hc = hertz_coefficients(pp.shear_modulus, pp.poisson, r_eq);
    const double Up = U > 0.0 ? U : 0.0;
    const double Kn = hc.normal * std::sqrt(Up);  // (A.7.3), secant
    fn = Kn * Up;
    kn_tangent = 1.5 * Kn;
    ks = hc.shear * std::cbrt(fn);  // (A.7.4)
  }

  const Vec3 fs_rot = fs;
  // Rolling resistance only where the pair has mu_r > 0, so that mu_r = 0 leaves every bit as it was.
  const bool rolling = pp.rolling_friction > 0.0;
  const double rbar = rolling ? R[ia] * R[ib] / rsum : 0.0;
  Vec3 mr = st.rolling_moment;  // carried into the new plane exactly as the shear force
  if (rolling && was_touching) mr = rotate_stored(rot, mr);
  const Vec3 dUs = dt * Vs;   // (A.3.13)
  fs = fs - ks * dUs;         // (A.3.14-A.3.15)

  std::uint8_t flags = st.flags & kContactBonded;
  if (flags & kContactBonded) {
    // A contact bond holds tension up to its normal strength and shear up to its shear strength; slip is off.
    if (-fn > c.cb_fn || norm(fs) > c.cb_fs) {
      flags = 0;
      if (owned) ++c.broken_contact;  // counted once, by the rank owning A
      if (owned) c.acc.bond_released.add(fn < 0.0 ? 0.5 * fn * fn / kn_tangent : 0.0);
      if (U <= 0.0) {  // separated: the normal force is set to zero and the contact ends
        if (owned) c.acc.bond_released.add(ks > 0.0 ? 0.5 * norm2(fs_rot) / ks : 0.0);
        if (rolling && owned) c.acc.bond_released.add(rolling_energy(mr, ks * rbar * rbar));
        st = ContactState{};
        return;
      }
    }
  }
  if (!(flags & kContactBonded)) {
    const double fmax = pp.friction * fn;  // (A.7.11)
    const double f2 = norm2(fs);
    if (f2 > fmax * fmax) {
      const double fmag = std::sqrt(f2);
      const Vec3 fs_new = (fmax / fmag) * fs;
      // Work done on the spring minus the change of its stored energy is what slip dissipated.
      const double work_in = -0.5 * dot(fs_rot + fs_new, dUs);
      const double dstrain = ks > 0.0 ? 0.5 * (norm2(fs_new) - norm2(fs_rot)) / ks : 0.0;
      if (owned) c.friction.add(work_in - dstrain);
      fs = fs_new;
      flags |= kSliding;
    }
  }
  if (rolling) {
    const double m_max = fn > 0.0 ? pp.rolling_friction * rbar * fn : 0.0;
    const RollingStep r = rolling_step(mr, dt * (w[ib] - w[ia]), n, ks * rbar * rbar, m_max);
    if (owned) c.friction.add(r.dissipated);
    mr = r.moment;
  }

  Vec3 force = fn * n + fs;  // (A.3.5), on B
  if constexpr (Viscous) {
    // Dashpots, critical constant 2 sqrt(m k) (A.6.9-A.6.10), act on the contact velocity of (A.3.11), i.e. the
    // mid-step velocities. The reduced step of (A.6.11-A.6.12) is the stability limit of exactly this lagged
    // dashpot; the extrapolated velocity of eq. 3.3.5 (an Adams-Bashforth step) halves the stable range of a
    // damper and made dense beds with beta = 0.5 blow up, so 3.3.5 is used only for local damping.
    const Vec3& Vt = V;
    const double vtn = dot(Vt, n);
    const Vec3 vts = Vt - vtn * n;
    // -2 beta sqrt(m k) (A.6.9-A.6.10) at the tangent stiffnesses: the law's constants under the linear law.
    const auto [cn, cs] = dashpot_constants(c.damp, c.m[ia], c.m[ib], kn_tangent, ks);
    double dn = cn * vtn;
    if (c.damp.no_tension && fn + dn < 0.0) dn = fn > 0.0 ? -fn : 0.0;
    Vec3 ds{};
    if (!(flags & kSliding)) ds = cs * vts;
    // Book-keeping: each ball's dashpot force and moment are kept apart, and the integrator charges their work
    // at the ball's mean velocity over the step, the same velocity the leap-frog kinetic energy change uses.
    const Vec3 dash = dn * n + ds;
    c.fd[ia] -= dash; c.fd[ib] += dash;
    c.md[ia] -= cross(ra, dash); c.md[ib] += cross(rb, dash);
    force = force + dn * n + ds;
  }

  st.shear_force = fs;
  st.normal_old = n;
  st.rolling_moment = mr;  // zero whenever mu_r = 0
  st.flags = flags;
  Vec3* F = c.F;
  Vec3* M = c.M;
  F[ia] -= force;  // (A.3.16)
  F[ib] += force;  // (A.3.17)
  M[ia] -= cross(ra, force);  // (A.3.18)
  M[ib] += cross(rb, force);  // (A.3.19)
  if (rolling) {  // a pure couple: no force, and no term in the (symmetric) ball stress
    M[ia] -= mr;
    M[ib] += mr;
  }
  if constexpr (Stress) {
    add_stress(c.S[ia], ra, -force);
    add_stress(c.S[ib], rb, force);
  }
}

}  // namespace dem
