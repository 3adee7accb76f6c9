// Ball-ball contacts: force-displacement law (A.3), linear or Hertz-Mindlin stiffness (A.7.1-A.7.10),
// Coulomb slip (A.7.11), contact bonds (A.7.3), viscous dashpots (A.6.8-A.6.10), rolling resistance
// (rolling_resistance.hpp); and the parallel bonds of the candidate pairs (parallel_bond.hpp), which share the
// pair's geometry (normal, contact point, relative velocity) with its contact. The pair laws are in
// ball_pair_law.hpp; this file runs them a pair at a time, ball_contacts_block.cpp a block of pairs at a time.
#include <cmath>

#include "core/ball_contacts_block.hpp"
#include "core/ball_pair_law.hpp"
#include "core/parallel_bond.hpp"
#include "core/system.hpp"

namespace dem {

namespace {

// How many pairs ahead the kernel prefetches B's data (see the loop). A pair takes about 100 ns, so a few
// pairs cover a last-level-cache miss.
constexpr std::size_t kPrefetchAhead = 8;

// The blocked kernel's software prefetches pay where the pass's data are far larger than the caches and cost
// instructions where they fit. Measured on 2026-12-21 (an AMD EPYC, 512 kB of L2 a core, 32 MB of L3), without them:
// the 568-ball CI shear box's kernel took 12-22 % fewer profile samples, a 4908-ball lab sample's settling (about
// 3 MB of balls, pairs and bonds) 0.956 of the time, and the 98,712-ball plough on 1 rank (about 60 MB) 35 % more
// kernel samples. Sizes in between were not measured; the limit lies between them, under a core's share of L3.
constexpr std::size_t kPrefetchAboveBytes = std::size_t{8} << 20;
// Per ball: x, v, w, R, m and the material read; F, M and the two dashpot tallies written.
constexpr std::size_t kBallBytes = 3 * sizeof(Vec3) + 2 * sizeof(double) + sizeof(int) + 4 * sizeof(Vec3);

// Stress: also accumulate each ball's sigma^(p) V_p into S (System::request_ball_stress); a template flag so
// that the usual pass carries no trace of it.
// Bonded: the pairs carry parallel bonds (BallPairs::bond), computed here from the contact's geometry.
template <ContactLaw Law, bool Viscous, bool Stress, bool Bonded>
void ball_ball_kernel(const PairPassContext& c, BallPairs& pairs, const BondSpec& bonds, Bonds& pbonds,
                      std::vector<std::uint32_t>& broken) {
  const Vec3* x = c.x;
  const Vec3* v = c.v;
  const Vec3* w = c.w;
  const double* R = c.R;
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
      __builtin_prefetch(&c.F[jb], 1);
      __builtin_prefetch(&c.M[jb], 1);
      if constexpr (Viscous) {
        __builtin_prefetch(&c.fd[jb], 1);
        __builtin_prefetch(&c.md[jb], 1);
      }
    }
    const std::uint32_t ia = pairs.a[k], ib = pairs.b[k];
    ContactState& st = pairs.state[k];
    const bool touching = touching_now(st, x[ia], x[ib], R[ia] + R[ib]);
    const std::int32_t kb = Bonded ? bond_of[k] : -1;
    if (!touching && kb < 0) continue;  // a parallel bond acts across a gap too
    const PairGeometry g = pair_geometry(x[ia], x[ib], v[ia], v[ib], w[ia], w[ib], R[ia], R[ib]);
    PlaneRotation rot;  // set up once for every stored vector of the pair that turns from the same old normal
    bool rotated = false;
    if constexpr (Bonded) {
      if (kb >= 0)
        apply_parallel_bond<Stress>(static_cast<std::uint32_t>(kb), ia, ib, pbonds.state[static_cast<std::size_t>(kb)],
                                    *pb, R, w, g.n, g.V, g.ra, g.rb, g.mean_spin, c.dt, c.n_owned, c.F, c.M, c.S,
                                    c.acc.bond_released, broken, rot, rotated);
    }
    if (!touching) continue;
    Vec3 fs = st.shear_force;
    const bool was_touching = st.was_touching();
    if (was_touching) {
      if (!rotated || !same_normal(rot.n_old, st.normal_old)) rot = plane_rotation(st.normal_old, g.n, g.mean_spin, c.dt);
      fs = rotate_stored(rot, fs);  // (A.3.7-A.3.9)
    }
    contact_step<Law, Viscous, Stress>(c, ia, ib, st, g, fs, was_touching, rot);
  }
}

}  // namespace

void System::ball_ball_pass() {
  const bool viscous = damping_.viscous_normal > 0.0 || damping_.viscous_shear > 0.0;
  BallStress* S = stress_valid_ ? ball_stress_.data() : nullptr;
  broken_.clear();
  if (linked_bonds_ != bonds_.size() || pairs_.bond.size() != pairs_.size()) link_bonds();
  const bool bonded = bond_spec_.parallel && bonds_.size() > 0;
  FixedSum friction;
  const std::size_t pass_bytes = particles.size() * kBallBytes + pairs_.size() * sizeof(ContactState) +
                                 bonds_.size() * sizeof(ParallelBondState);
  const bool prefetch = pair_prefetch_.value_or(pass_bytes > kPrefetchAboveBytes);
  const PairPassContext c{particles.x.data(), particles.v.data(), particles.w.data(), particles.radius.data(),
                          particles.mass.data(), particles.material.data(), particles.force.data(),
                          particles.moment.data(), dash_force_.data(), dash_moment_.data(), materials_, damping_,
                          bond_spec_.contact ? bond_spec_.contact->normal_strength : 0.0,
                          bond_spec_.contact ? bond_spec_.contact->shear_strength : 0.0, dt_, particles.n_owned, S,
                          friction, acc_, counters_.broken_contact};
  auto run = [&]<ContactLaw Law, bool Viscous>() {
    auto go = [&]<bool Stress, bool Bonded>() {
      if (reference_pair_kernel_) ball_ball_kernel<Law, Viscous, Stress, Bonded>(c, pairs_, bond_spec_, bonds_, broken_);
      else ball_ball_block_kernel<Law, Viscous, Stress, Bonded>(c, pairs_, bond_spec_, bonds_, broken_, prefetch);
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
  acc_.friction += friction;
}

}  // namespace dem
