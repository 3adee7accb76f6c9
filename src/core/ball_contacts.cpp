// Ball-ball contacts: force-displacement law (A.3), linear or Hertz-Mindlin stiffness (A.7.1-A.7.10),
// Coulomb slip (A.7.11), contact bonds (A.7.3), viscous dashpots (A.6.8-A.6.10), rolling resistance
// (rolling_resistance.hpp); and the parallel bonds of the candidate pairs (parallel_bond.hpp), which share the
// pair's geometry (normal, contact point, relative velocity) with its contact.
#include <cmath>

#include "core/parallel_bond.hpp"
#include "core/rolling_resistance.hpp"
#include "core/shear_rotation.hpp"
#include "core/system.hpp"

namespace dem {

// Mass of the critical damping constant (A.6.10): see ViscousMass in spec.hpp.
double dashpot_mass(ViscousMass rule, double ma, double mb) {
  return rule == ViscousMass::Reduced ? ma * mb / (ma + mb) : 0.5 * (ma + mb);
}

namespace {

// How many pairs ahead the kernel prefetches B's data (see the loop). A pair takes about 100 ns, so a few
// pairs cover a last-level-cache miss.
constexpr std::size_t kPrefetchAhead = 8;

// Stress: also accumulate each ball's sigma^(p) V_p into S (System::request_ball_stress); a template flag so
// that the usual pass carries no trace of it.
// Bonded: the pairs carry parallel bonds (BallPairs::bond), computed here from the contact's geometry.
template <ContactLaw Law, bool Viscous, bool Stress, bool Bonded>
void ball_ball_kernel(Particles& p, BallPairs& pairs, const MaterialTable& mats, const DampingSpec& damp,
                      const BondSpec& bonds, Vec3* fd, Vec3* md, double dt, FixedAccumulators& acc,
                      std::int64_t& broken_contact, BallStress* S, Bonds& pbonds, std::vector<std::uint32_t>& broken) {
  const Vec3* x = p.x.data();
  const Vec3* v = p.v.data();
  const Vec3* w = p.w.data();
  const double* R = p.radius.data();
  const double* m = p.mass.data();
  const int* mat = p.material.data();
  Vec3* F = p.force.data();
  Vec3* M = p.moment.data();
  const double cb_fn = bonds.contact ? bonds.contact->normal_strength : 0.0;
  const double cb_fs = bonds.contact ? bonds.contact->shear_strength : 0.0;
  // Dissipation of a pair is counted by the rank that owns its entity A, so every pair counts once.
  const std::size_t n_owned = p.n_owned;
  FixedSum friction;

  const std::size_t np = pairs.size();
  const std::int32_t* bond_of = Bonded ? pairs.bond.data() : nullptr;
  const ParallelBondSpec* pb = Bonded ? &*bonds.parallel : nullptr;
  for (std::size_t k = 0; k < np; ++k) {
    if (k + kPrefetchAhead < np) {
      // B's index jumps about (rows are by A): fetch the balls of a pair some pairs ahead so that their loads
      // and the read-modify-writes of F and M below do not wait on the cache. Hints only: no result changes.
      const std::uint32_t jb = pairs.b[k + kPrefetchAhead];
      __builtin_prefetch(&x[jb]);
      __builtin_prefetch(&v[jb]);
      __builtin_prefetch(&w[jb]);
      __builtin_prefetch(&F[jb], 1);
      __builtin_prefetch(&M[jb], 1);
      if constexpr (Viscous) {
        __builtin_prefetch(&fd[jb], 1);
        __builtin_prefetch(&md[jb], 1);
      }
    }
    const std::uint32_t ia = pairs.a[k], ib = pairs.b[k];
    ContactState& st = pairs.state[k];
    const Vec3 d = x[ib] - x[ia];
    const double dist2 = norm2(d);
    const double rsum = R[ia] + R[ib];
    const bool bonded = (st.flags & kContactBonded) != 0;
    const bool touching = bonded || dist2 < rsum * rsum;
    const std::int32_t kb = Bonded ? bond_of[k] : -1;
    if (!touching) {
      if (st.active()) st = ContactState{};  // contact ended: shear force reset (A.3 text)
      if (kb < 0) continue;                  // a parallel bond acts across a gap too
    }
    const double dist = std::sqrt(dist2);
    const Vec3 n = (1.0 / dist) * d;                        // (A.3.1)
    const double U = rsum - dist;                           // (A.3.3)
    const Vec3 xc = x[ia] + (R[ia] - 0.5 * U) * n;          // (A.3.4)
    const Vec3 ra = xc - x[ia], rb = xc - x[ib];
    const Vec3 V = (v[ib] + cross(w[ib], rb)) - (v[ia] + cross(w[ia], ra));  // (A.3.11)
    const Vec3 mean_spin = 0.5 * (w[ia] + w[ib]);
    PlaneRotation rot;  // set up once for every stored vector of the pair that turns from the same old normal
    bool rotated = false;
    if constexpr (Bonded) {
      if (kb >= 0)
        apply_parallel_bond<Stress>(static_cast<std::uint32_t>(kb), ia, ib, pbonds.state[static_cast<std::size_t>(kb)],
                                    *pb, R, w, n, V, ra, rb, mean_spin, dt, n_owned, F, M, S, acc.bond_released, broken,
                                    rot, rotated);
    }
    if (!touching) continue;
    do {  // the contact; a contact bond that breaks with the balls apart ends it early (break)
      const Vec3 Vs = V - dot(V, n) * n;                                      // (A.3.12)
      const PairParams& pp = mats.ball_ball(mat[ia], mat[ib]);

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

      Vec3 fs = st.shear_force;
      const bool was_touching = st.normal_old.x != 0.0 || st.normal_old.y != 0.0 || st.normal_old.z != 0.0;
      if (was_touching) {
        if (!rotated || !same_normal(rot.n_old, st.normal_old)) rot = plane_rotation(st.normal_old, n, mean_spin, dt);
        fs = rotate_stored(rot, fs);  // (A.3.7-A.3.9)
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
        if (-fn > cb_fn || norm(fs) > cb_fs) {
          flags = 0;
          if (ia < n_owned) ++broken_contact;  // counted once, by the rank owning A
          if (ia < n_owned) acc.bond_released.add(fn < 0.0 ? 0.5 * fn * fn / kn_tangent : 0.0);
          if (U <= 0.0) {  // separated: the normal force is set to zero and the contact ends
            if (ia < n_owned) acc.bond_released.add(ks > 0.0 ? 0.5 * norm2(fs_rot) / ks : 0.0);
            if (rolling && ia < n_owned) acc.bond_released.add(rolling_energy(mr, ks * rbar * rbar));
            st = ContactState{};
            break;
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
          if (ia < n_owned) friction.add(work_in - dstrain);
          fs = fs_new;
          flags |= kSliding;
        }
      }
      if (rolling) {
        const double m_max = fn > 0.0 ? pp.rolling_friction * rbar * fn : 0.0;
        const RollingStep r = rolling_step(mr, dt * (w[ib] - w[ia]), n, ks * rbar * rbar, m_max);
        if (ia < n_owned) friction.add(r.dissipated);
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
        double cn, cs;  // -2 beta sqrt(m k) (A.6.9-A.6.10): per pair constants under the linear law
        if constexpr (Law == ContactLaw::Linear) {
          cn = pairs.dash_n[k];
          cs = pairs.dash_s[k];
        } else {
          const double mc = dashpot_mass(damp.mass_rule, m[ia], m[ib]);
          cn = -damp.viscous_normal * 2.0 * std::sqrt(mc * kn_tangent);
          cs = -damp.viscous_shear * 2.0 * std::sqrt(mc * ks);
        }
        double dn = cn * vtn;
        if (damp.no_tension && fn + dn < 0.0) dn = fn > 0.0 ? -fn : 0.0;
        Vec3 ds{};
        if (!(flags & kSliding)) ds = cs * vts;
        // Book-keeping: each ball's dashpot force and moment are kept apart, and the integrator charges their work
        // at the ball's mean velocity over the step, the same velocity the leap-frog kinetic energy change uses.
        const Vec3 dash = dn * n + ds;
        fd[ia] -= dash; fd[ib] += dash;
        md[ia] -= cross(ra, dash); md[ib] += cross(rb, dash);
        force = force + dn * n + ds;
      }

      st.shear_force = fs;
      st.normal_old = n;
      st.rolling_moment = mr;  // zero whenever mu_r = 0
      st.flags = flags;
      F[ia] -= force;  // (A.3.16)
      F[ib] += force;  // (A.3.17)
      M[ia] -= cross(ra, force);  // (A.3.18)
      M[ib] += cross(rb, force);  // (A.3.19)
      if (rolling) {  // a pure couple: no force, and no term in the (symmetric) ball stress
        M[ia] -= mr;
        M[ib] += mr;
      }
      if constexpr (Stress) {
        add_stress(S[ia], ra, -force);
        add_stress(S[ib], rb, force);
      }
    } while (false);
  }
  acc.friction += friction;
}

}  // namespace

void System::refresh_dashpots() {
  pairs_.dash_n.assign(pairs_.size(), 0.0);
  pairs_.dash_s.assign(pairs_.size(), 0.0);
  if (law_ != ContactLaw::Linear) return;
  const auto& m = particles.mass;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    const std::uint32_t a = pairs_.a[k], b = pairs_.b[k];
    if (a >= particles.size() || b >= particles.size()) continue;
    const PairParams& pp = materials_.ball_ball(particles.material[a], particles.material[b]);
    const double mc = dashpot_mass(damping_.mass_rule, m[a], m[b]);
    pairs_.dash_n[k] = -damping_.viscous_normal * 2.0 * std::sqrt(mc * pp.kn);
    pairs_.dash_s[k] = -damping_.viscous_shear * 2.0 * std::sqrt(mc * pp.ks);
  }
}

void System::ball_ball_pass() {
  const bool viscous = damping_.viscous_normal > 0.0 || damping_.viscous_shear > 0.0;
  auto& bc = counters_.broken_contact;
  Vec3* fd = dash_force_.data();
  Vec3* md = dash_moment_.data();
  BallStress* S = stress_valid_ ? ball_stress_.data() : nullptr;
  broken_.clear();
  if (linked_bonds_ != bonds_.size() || pairs_.bond.size() != pairs_.size()) link_bonds();
  const bool bonded = bond_spec_.parallel && bonds_.size() > 0;
  auto run = [&]<ContactLaw Law, bool Viscous>() {
    auto go = [&]<bool Stress, bool Bonded>() {
      ball_ball_kernel<Law, Viscous, Stress, Bonded>(particles, pairs_, materials_, damping_, bond_spec_, fd, md, dt_, acc_,
                                                     bc, S, bonds_, broken_);
    };
    if (S) {
      if (bonded) go.template operator()<true, true>();
      else go.template operator()<true, false>();
    } else {
      if (bonded) go.template operator()<false, true>();
      else go.template operator()<false, false>();
    }
  };
  if (law_ == ContactLaw::Linear) {
    if (viscous) run.template operator()<ContactLaw::Linear, true>();
    else run.template operator()<ContactLaw::Linear, false>();
  } else {
    if (viscous) run.template operator()<ContactLaw::HertzMindlin, true>();
    else run.template operator()<ContactLaw::HertzMindlin, false>();
  }
}

}  // namespace dem
