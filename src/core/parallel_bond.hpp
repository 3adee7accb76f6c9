#pragma once
// Parallel-bond law (A.7.12-A.7.23) as a pure function of kinematics, parameters and stored state.
#include <cstdint>
#include <numbers>
#include <vector>

#include "core/ball_stress.hpp"
#include "core/fixed_sum.hpp"

#include "core/contact_state.hpp"
#include "core/shear_rotation.hpp"
#include "core/spec.hpp"

namespace dem {

struct BondSection {
  double radius, area, inertia, polar;
  double inv_area, r_over_inertia, r_over_polar;  // 1/A, R/I = 4/(pi R^3), R/J = 2/(pi R^3): for the break test
};

// Disc of radius R-bar = lambda min(RA, RB): A = pi R^2, I = pi R^4 / 4, J = pi R^4 / 2.
// The thesis prints J = pi R^2 / 2 under (A.7.17); the polar moment of a disc is pi R^4 / 2, used here.
[[gnu::always_inline]] inline BondSection bond_section(double ra, double rb, double lambda) {
  const double r = lambda * (ra < rb ? ra : rb);
  const double r2 = r * r;
  const double inv_pi_r3 = 1.0 / (std::numbers::pi * r2 * r);  // the section's one division
  return {r,         std::numbers::pi * r2,  0.25 * std::numbers::pi * r2 * r2, 0.5 * std::numbers::pi * r2 * r2,
          r * inv_pi_r3, 4.0 * inv_pi_r3, 2.0 * inv_pi_r3};
}

struct BondStress {
  double sigma_max, tau_max;  // (A.7.22), (A.7.23)
};

inline BondStress bond_stress(const ParallelBondState& s, const BondSection& c) {
  return {-s.normal_force / c.area + norm(s.bend_moment) * c.radius / c.inertia,
          norm(s.shear_force) / c.area + std::abs(s.twist_moment) * c.radius / c.polar};
}

// Whether (A.7.22) exceeds sigma_c or (A.7.23) exceeds tau_c, decided on squares: the same test without the two
// square roots of bond_stress() on the hot path, and with the section's reciprocals instead of three divisions.
// All four comparisons are made (no short cut), so that the test is straight-line code in a vector loop too.
[[gnu::always_inline]] inline bool bond_breaks(const ParallelBondState& s, const BondSection& c, const ParallelBondSpec& p) {
  const double t = p.normal_strength + s.normal_force * c.inv_area;  // sigma_max > sigma_c  <=>  |Ms| R / I > t
  const double kb = c.r_over_inertia;
  const double u = p.shear_strength - std::abs(s.twist_moment) * c.r_over_polar;  // tau_max > tau_c <=> |Fs| / A > u
  return (t < 0.0) | (norm2(s.bend_moment) * kb * kb > t * t) | (u < 0.0) | (norm2(s.shear_force) > u * u * c.area * c.area);
}

inline double bond_strain_energy(const ParallelBondState& s, const BondSection& c, const ParallelBondSpec& p) {
  return 0.5 * s.normal_force * s.normal_force / (p.kn * c.area) + 0.5 * norm2(s.shear_force) / (p.ks * c.area) +
         0.5 * s.twist_moment * s.twist_moment / (p.ks * c.polar) + 0.5 * norm2(s.bend_moment) / (p.kn * c.inertia);
}

// The increment of a bond that was there the step before (A.7.14-A.7.21): relative velocity V of B's contact
// point with respect to A's, relative spin dw = wB - wA, normal n (A to B), and the rotation q from the bond's
// old normal into n. Turned: q.tilt != 0 is known (the vector loop of ball_contacts_block.cpp), so the stored
// vectors turn by rotate_turned() without the test.
template <bool Turned = false>
[[gnu::always_inline]] inline void bond_increment(ParallelBondState& s, const ParallelBondSpec& p, const BondSection& c,
                                                  const Vec3& n, const Vec3& V, const Vec3& dw, const PlaneRotation& q,
                                                  double dt) {
  const double vn = dot(V, n);
  const Vec3 vs = V - vn * n;
  if constexpr (Turned) {
    s.shear_force = rotate_turned(q, s.shear_force);
    s.bend_moment = rotate_turned(q, s.bend_moment);
  } else {
    s.shear_force = rotate_stored(q, s.shear_force);
    s.bend_moment = rotate_stored(q, s.bend_moment);
  }
  s.normal_force += -p.kn * c.area * vn * dt;              // (A.7.14), (A.7.18)
  s.shear_force = s.shear_force - (p.ks * c.area * dt) * vs;  // (A.7.15), (A.7.19)
  const Vec3 dtheta = dt * dw;                             // (A.7.17 text)
  const double dtheta_n = dot(dtheta, n);
  const Vec3 dtheta_s = dtheta - dtheta_n * n;
  s.twist_moment += -p.ks * c.polar * dtheta_n;                // (A.7.16), (A.7.20)
  s.bend_moment = s.bend_moment - (p.kn * c.inertia) * dtheta_s;  // (A.7.17), (A.7.21)
  s.normal_old = n;
}

[[gnu::always_inline]] inline bool bond_is_fresh(const ParallelBondState& s) {
  return is_zero(s.normal_old);
}

// One increment. A fresh bond is installed at the present positions, stress-free (A.7.3 text: set to zero when
// formed): V dt is the motion over the step before, when the bond did not exist yet, and counting it gave a new
// bond between moving balls the force of one step's relative displacement. The rotation into the new plane is
// left in `rot` (and `rotated` set) for the pair's contact to reuse when its old normal is the bond's.
[[gnu::always_inline]] inline void update_parallel_bond(ParallelBondState& s, const ParallelBondSpec& p, const BondSection& c,
                                 const Vec3& n, const Vec3& V, const Vec3& dw, const Vec3& mean_spin, double dt,
                                 PlaneRotation& rot, bool& rotated) {
  if (bond_is_fresh(s)) {
    s.normal_old = n;
    return;
  }
  rot = plane_rotation(s.normal_old, n, mean_spin, dt);
  rotated = true;
  bond_increment(s, p, c, n, V, dw, rot, dt);
}

// The bond's force on B (A.7.12) and the moments it adds to A (to subtract) and to B (A.7.26-A.7.27), from the
// state after the step's update. A function of its own so that the blocked kernel computes it in a vector loop
// with the very operations of bond_transmit() below.
struct BondLoad {
  Vec3 f, moment_a, moment_b;
};
[[gnu::always_inline]] inline BondLoad bond_load(const ParallelBondState& s, const Vec3& n, const Vec3& ra, const Vec3& rb) {
  BondLoad l;
  l.f = s.normal_force * n + s.shear_force;           // (A.7.12)
  const Vec3 m = s.twist_moment * n + s.bend_moment;  // (A.7.13)
  l.moment_a = cross(ra, l.f) + m;
  l.moment_b = cross(rb, l.f) + m;
  return l;
}

template <bool Stress>
[[gnu::always_inline]] inline void bond_apply(std::uint32_t ia, std::uint32_t ib, const BondLoad& l, const Vec3& ra,
                                              const Vec3& rb, Vec3* F, Vec3* M, BallStress* S) {
  F[ia] -= l.f;         // (A.7.24)
  F[ib] += l.f;         // (A.7.25)
  M[ia] -= l.moment_a;  // (A.7.26)
  M[ib] += l.moment_b;  // (A.7.27) as printed has -M-bar; the moment acts on B with + sign
  if constexpr (Stress) {
    add_stress(S[ia], ra, -l.f);
    add_stress(S[ib], rb, l.f);
  }
}

// A bond that broke this step: its strain energy to `released` (once, by the rank owning A), its index to `broken`.
inline void bond_release(std::uint32_t k, std::uint32_t ia, std::uint32_t ib, const ParallelBondState& s,
                         const ParallelBondSpec& pb, const double* R, std::size_t n_owned, FixedSum& released,
                         std::vector<std::uint32_t>& broken) {
  if (ia < n_owned) released.add(bond_strain_energy(s, bond_section(R[ia], R[ib], pb.radius_multiplier), pb));
  broken.push_back(k);
}

// What an intact bond passes to its balls after the step's update and break test: its force and moment on B go to
// F and M (A.7.24-A.7.27), and to the per-ball stress S when asked (the force part (A.7.12) only); a bond that
// broke transmits nothing from this step on, adds its strain energy to `released` (once, by the rank owning A)
// and is listed in `broken` for removal after the pass.
template <bool Stress>
[[gnu::always_inline]] inline void bond_transmit(std::uint32_t k, std::uint32_t ia, std::uint32_t ib, const ParallelBondState& s,
                                                 bool breaks, const ParallelBondSpec& pb, const double* R, const Vec3& n,
                                                 const Vec3& ra, const Vec3& rb, std::size_t n_owned, Vec3* F, Vec3* M,
                                                 BallStress* S, FixedSum& released, std::vector<std::uint32_t>& broken) {
  if (breaks) {
    bond_release(k, ia, ib, s, pb, R, n_owned, released, broken);
    return;
  }
  bond_apply<Stress>(ia, ib, bond_load(s, n, ra, rb), ra, rb, F, M, S);
}

// One step of the bond k between A and B at the pair's geometry (normal n from A to B, contact point arms ra and
// rb, relative contact velocity V of B with respect to A): the state update, the break test, the transmission.
template <bool Stress>
[[gnu::always_inline]] inline void apply_parallel_bond(std::uint32_t k, std::uint32_t ia, std::uint32_t ib, ParallelBondState& s,
                                const ParallelBondSpec& pb, const double* R, const Vec3* w, const Vec3& n,
                                const Vec3& V, const Vec3& ra, const Vec3& rb, const Vec3& mean_spin, double dt,
                                std::size_t n_owned, Vec3* F, Vec3* M, BallStress* S, FixedSum& released,
                                std::vector<std::uint32_t>& broken, PlaneRotation& rot, bool& rotated) {
  const BondSection c = bond_section(R[ia], R[ib], pb.radius_multiplier);
  update_parallel_bond(s, pb, c, n, V, w[ib] - w[ia], mean_spin, dt, rot, rotated);
  bond_transmit<Stress>(k, ia, ib, s, bond_breaks(s, c, pb), pb, R, n, ra, rb, n_owned, F, M, S, released, broken);
}

}  // namespace dem
