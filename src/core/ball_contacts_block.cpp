// The ball-ball pass a block of pairs at a time. The arithmetic-heavy, branch-free part of a pair -- its geometry
// (A.3.1-A.3.4, A.3.11), the rotation of its contact's shear force into the new plane (A.3.7-A.3.9), the
// update, break test and load on the balls of its parallel bond (A.7.14-A.7.27), and a plain linear contact with
// its slip and dashpots (ball_pair_law.hpp) -- runs as vector loops over the block's pairs kept side by side (one
// array per component); the rest -- contacts with a contact bond, rolling resistance or the Hertz-Mindlin law, the
// energies, and the scatter of every force and moment onto the balls -- runs pair by pair in the list's order,
// through the same functions (ball_pair_law.hpp, parallel_bond.hpp) as the pair-at-a-time kernel. Vector division
// and square root round as the scalar ones do and nothing is fused (-ffp-contract=off), so each lane computes
// exactly the scalar bits; the forces are added to the balls in the same order. The result is the pair-at-a-time
// kernel's, bit for bit (tests/test_pair_kernels.cpp). Lanes the vector loop does not cover exactly -- a fresh
// bond, a normal reversed within a step -- are redone by the scalar functions.
#include "core/ball_contacts_block.hpp"

#include <cstddef>
#include <cstdint>

#include "core/parallel_bond.hpp"
#include "core/vec3_lanes.hpp"

namespace dem {

namespace {

constexpr int kLanes = 32;                // pairs per block: the block's arrays (about 20 kB) stay in the L1 cache
constexpr std::size_t kStreamAhead = 16;  // pairs ahead that the gather prefetches
constexpr std::size_t kLineAhead = 64;    // pairs ahead for the 4-byte per-pair arrays (4 lines each)

using Lanes3 = Vec3Lanes<kLanes>;

struct PairBlock {
  int size = 0;
  std::size_t pair[kLanes];
  std::int32_t bond[kLanes];
  bool touching[kLanes];
  // inputs
  Lanes3 xa, xb, va, vb, wa, wb;
  double Ra[kLanes], Rb[kLanes];
  Lanes3 contact_normal_old, contact_shear;
  double bond_normal_force[kLanes], bond_twist[kLanes];
  Lanes3 bond_shear, bond_bend, bond_normal_old;
  // outputs
  Lanes3 n, ra, rb, V, mean_spin, shear_rotated;
  double U[kLanes];
  // flags as 64-bit integers, the width of the doubles beside them, so that the loops vectorise
  std::int64_t contact_reversed[kLanes], bond_redo[kLanes], bond_breaks[kLanes];
  Lanes3 bond_f, bond_moment_a, bond_moment_b;  // the updated bond's load on the balls (parallel_bond.hpp, bond_load)
  // plain contacts (ball_pair_law.hpp: linear law, no contact bond, no rolling resistance)
  std::int64_t plain[kLanes];
  double kn[kLanes], ks[kLanes], mu[kLanes], ma[kLanes], mb[kLanes];  // the masses give the dashpots' constants
  Lanes3 plain_fs, plain_force, plain_dash;
  double plain_loss[kLanes];
  std::int64_t plain_sliding[kLanes];
};

// Geometry and the contact's rotated shear force of every lane. A contact that was not touching before keeps its
// stored force (the caller does not use the rotated one); a reversed normal is marked for the scalar path.
#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
void geometry_lanes(PairBlock& b, double dt) {
  const int m = b.size;
#pragma GCC ivdep
  for (int j = 0; j < m; ++j) {
    const PairGeometry g = pair_geometry(b.xa.get(j), b.xb.get(j), b.va.get(j), b.vb.get(j), b.wa.get(j),
                                         b.wb.get(j), b.Ra[j], b.Rb[j]);
    b.n.set(j, g.n);
    b.U[j] = g.U;
    b.ra.set(j, g.ra);
    b.rb.set(j, g.rb);
    b.V.set(j, g.V);
    b.mean_spin.set(j, g.mean_spin);
    const PlaneRotation q = plane_rotation(b.contact_normal_old.get(j), g.n, g.mean_spin, dt);
    b.shear_rotated.set(j, rotate_turned(q, b.contact_shear.get(j)));
    b.contact_reversed[j] = q.tilt == 0.0 ? 1 : 0;
  }
}

// The parallel bond's update and break test of every lane; the new state replaces the inputs. A fresh bond or a
// reversed normal is marked for the scalar path, which starts again from the stored state.
#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
void bond_lanes(PairBlock& b, const ParallelBondSpec& pb, double dt) {
  const int m = b.size;
#pragma GCC ivdep
  for (int j = 0; j < m; ++j) {
    ParallelBondState s;
    s.normal_force = b.bond_normal_force[j];
    s.shear_force = b.bond_shear.get(j);
    s.twist_moment = b.bond_twist[j];
    s.bend_moment = b.bond_bend.get(j);
    s.normal_old = b.bond_normal_old.get(j);
    const bool fresh = bond_is_fresh(s);
    const Vec3 n = b.n.get(j);
    const BondSection c = bond_section(b.Ra[j], b.Rb[j], pb.radius_multiplier);
    const PlaneRotation q = plane_rotation(s.normal_old, n, b.mean_spin.get(j), dt);
    bond_increment<true>(s, pb, c, n, b.V.get(j), b.wb.get(j) - b.wa.get(j), q, dt);
    b.bond_redo[j] = (fresh | (q.tilt == 0.0)) ? 1 : 0;
    b.bond_breaks[j] = bond_breaks(s, c, pb) ? 1 : 0;
    const BondLoad l = bond_load(s, n, b.ra.get(j), b.rb.get(j));
    b.bond_f.set(j, l.f);
    b.bond_moment_a.set(j, l.moment_a);
    b.bond_moment_b.set(j, l.moment_b);
    b.bond_normal_force[j] = s.normal_force;
    b.bond_shear.set(j, s.shear_force);
    b.bond_twist[j] = s.twist_moment;
    b.bond_bend.set(j, s.bend_moment);
  }
}

// The plain contact of every lane (the caller uses the lanes marked plain): from the rotated shear force where the
// contact was touching before, else from the stored one.
template <bool Viscous>
[[gnu::always_inline]] inline void plain_lanes(PairBlock& b, const DampingSpec& damp, double dt) {
  const int m = b.size;
#pragma GCC ivdep
  for (int j = 0; j < m; ++j) {
    const bool was_touching = !is_zero(b.contact_normal_old.get(j));
    const Vec3 fs = select(was_touching, b.shear_rotated.get(j), b.contact_shear.get(j));
    const DashpotConstants dc = Viscous ? dashpot_constants(damp, b.ma[j], b.mb[j], b.kn[j], b.ks[j]) : DashpotConstants{};
    const PlainContact pc = plain_linear_contact<Viscous>(b.n.get(j), b.U[j], b.V.get(j), fs, b.kn[j], b.ks[j], b.mu[j],
                                                          dc.cn, dc.cs, damp.no_tension, dt);
    b.plain_fs.set(j, pc.fs);
    b.plain_force.set(j, pc.force);
    b.plain_dash.set(j, pc.dash);
    b.plain_loss[j] = pc.slip_loss;
    b.plain_sliding[j] = pc.sliding ? 1 : 0;
  }
}

#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
void contact_lanes(PairBlock& b, bool viscous, const DampingSpec& damp, double dt) {
  if (viscous) plain_lanes<true>(b, damp, dt);
  else plain_lanes<false>(b, damp, dt);
}

}  // namespace

template <ContactLaw Law, bool Viscous, bool Stress, bool Bonded>
void ball_ball_block_kernel(const PairPassContext& c, BallPairs& pairs, const BondSpec& bonds, Bonds& pbonds,
                            std::vector<std::uint32_t>& broken, bool prefetch) {
  const Vec3* x = c.x;
  const Vec3* v = c.v;
  const Vec3* w = c.w;
  const double* R = c.R;
  const std::size_t np = pairs.size();
  const std::int32_t* bond_of = Bonded ? pairs.bond.data() : nullptr;
  const ParallelBondSpec* pb = Bonded ? &*bonds.parallel : nullptr;
  PairBlock b;
  std::size_t k = 0;
  while (k < np) {
    // Select the pairs that touch or carry a bond, until the block is full, without a branch on the outcome: a
    // pair's index is written either way and kept only if it counts (the outcome is close to random, and
    // mispredicted branches stall the loads of the pairs after it).
    b.size = 0;
    for (; k < np && b.size < kLanes; ++k) {
      if (prefetch && (k & 15) == 0 && k + kLineAhead < np) {
        // The per-pair arrays of 4 bytes, 16 pairs a line: a line ahead per 16 pairs (the hardware does not keep
        // up with this many streams).
        const std::size_t kl = k + kLineAhead;
        __builtin_prefetch(&pairs.a[kl]);
        __builtin_prefetch(&pairs.b[kl]);
        if constexpr (Bonded) __builtin_prefetch(&bond_of[kl]);
      }
      if (prefetch && k + kStreamAhead < np) {
        // The pair states are read once a step, in order, 80 bytes a pair: ask for them ahead of the hardware.
        __builtin_prefetch(reinterpret_cast<const char*>(&pairs.state[k + kStreamAhead]), 1);
        __builtin_prefetch(reinterpret_cast<const char*>(&pairs.state[k + kStreamAhead]) + 64, 1);
        if constexpr (Bonded) {
          const std::int32_t kbf = bond_of[k + kStreamAhead];
          if (kbf >= 0) __builtin_prefetch(&pbonds.state[static_cast<std::size_t>(kbf)], 1);
        }
        const std::uint32_t jb = pairs.b[k + kStreamAhead];
        __builtin_prefetch(&x[jb]);
        __builtin_prefetch(&v[jb]);
        __builtin_prefetch(&w[jb]);
        __builtin_prefetch(&R[jb]);
        if constexpr (Law == ContactLaw::Linear) {
          __builtin_prefetch(&c.mat[jb]);
          if constexpr (Viscous) __builtin_prefetch(&c.m[jb]);
        }
      }
      const std::uint32_t ia = pairs.a[k], ib = pairs.b[k];
      ContactState& st = pairs.state[k];
      const bool touching = touching_now(st, x[ia], x[ib], R[ia] + R[ib]);
      const bool bonded = Bonded && bond_of[k] >= 0;  // a parallel bond acts across a gap too
      b.pair[b.size] = k;
      b.touching[b.size] = touching;
      b.size += static_cast<int>(touching | bonded);
    }
    // Gather the selected pairs' inputs into the block's lanes.
    for (int j = 0; j < b.size; ++j) {
      const std::size_t kp = b.pair[j];
      const std::uint32_t ia = pairs.a[kp], ib = pairs.b[kp];
      const ContactState& st = pairs.state[kp];
      const bool touching = b.touching[j];
      const std::int32_t kb = Bonded ? bond_of[kp] : -1;
      b.bond[j] = kb;
      b.xa.set(j, x[ia]);
      b.xb.set(j, x[ib]);
      b.va.set(j, v[ia]);
      b.vb.set(j, v[ib]);
      b.wa.set(j, w[ia]);
      b.wb.set(j, w[ib]);
      b.Ra[j] = R[ia];
      b.Rb[j] = R[ib];
      b.contact_normal_old.set(j, st.normal_old);
      b.contact_shear.set(j, st.shear_force);
      if constexpr (Law == ContactLaw::Linear) {
        const PairParams& pp = c.mats.ball_ball(c.mat[ia], c.mat[ib]);
        b.plain[j] = touching && !(st.flags & kContactBonded) && !(pp.rolling_friction > 0.0);
        b.kn[j] = pp.kn;
        b.ks[j] = pp.ks;
        b.mu[j] = pp.friction;
        if constexpr (Viscous) {
          b.ma[j] = c.m[ia];
          b.mb[j] = c.m[ib];
        }
      }
      if constexpr (Bonded) {
        const ParallelBondState s = kb >= 0 ? pbonds.state[static_cast<std::size_t>(kb)] : ParallelBondState{};
        b.bond_normal_force[j] = s.normal_force;
        b.bond_shear.set(j, s.shear_force);
        b.bond_twist[j] = s.twist_moment;
        b.bond_bend.set(j, s.bend_moment);
        b.bond_normal_old.set(j, s.normal_old);
      }
      // The scatter below writes A's and B's forces: fetch B's lines now (A's rows are sequential).
      if (prefetch) {
        __builtin_prefetch(&c.F[ib], 1);
        __builtin_prefetch(&c.M[ib], 1);
        if constexpr (Viscous) {
          __builtin_prefetch(&c.fd[ib], 1);
          __builtin_prefetch(&c.md[ib], 1);
        }
      }
    }
    geometry_lanes(b, c.dt);
    if constexpr (Bonded) bond_lanes(b, *pb, c.dt);
    if constexpr (Law == ContactLaw::Linear) contact_lanes(b, Viscous, c.damp, c.dt);
    // Scatter, in the list's order: bond before contact, pair after pair, as the pair-at-a-time kernel.
    for (int j = 0; j < b.size; ++j) {
      const std::size_t kp = b.pair[j];
      const std::uint32_t ia = pairs.a[kp], ib = pairs.b[kp];
      ContactState& st = pairs.state[kp];
      PairGeometry g;
      g.n = b.n.get(j);
      g.U = b.U[j];
      g.ra = b.ra.get(j);
      g.rb = b.rb.get(j);
      g.V = b.V.get(j);
      g.mean_spin = b.mean_spin.get(j);
      if constexpr (Bonded) {
        const std::int32_t kb = b.bond[j];
        if (kb >= 0) {
          ParallelBondState& s = pbonds.state[static_cast<std::size_t>(kb)];
          const std::uint32_t kbu = static_cast<std::uint32_t>(kb);
          if (b.bond_redo[j]) {
            PlaneRotation rot;
            bool rotated = false;
            apply_parallel_bond<Stress>(kbu, ia, ib, s, *pb, R, w, g.n, g.V, g.ra, g.rb, g.mean_spin, c.dt, c.n_owned,
                                        c.F, c.M, c.S, c.acc.bond_released, broken, rot, rotated);
          } else {
            s.normal_force = b.bond_normal_force[j];
            s.shear_force = b.bond_shear.get(j);
            s.twist_moment = b.bond_twist[j];
            s.bend_moment = b.bond_bend.get(j);
            s.normal_old = g.n;
            if (b.bond_breaks[j])
              bond_release(kbu, ia, ib, s, *pb, R, c.n_owned, c.acc.bond_released, broken);
            else
              bond_apply<Stress>(ia, ib, BondLoad{b.bond_f.get(j), b.bond_moment_a.get(j), b.bond_moment_b.get(j)}, g.ra,
                                 g.rb, c.F, c.M, c.S);
          }
        }
      }
      if (!b.touching[j]) continue;
      if constexpr (Law == ContactLaw::Linear) {
        if (b.plain[j] && !b.contact_reversed[j]) {
          const PlainContact pc{b.plain_fs.get(j), b.plain_force.get(j), b.plain_dash.get(j), b.plain_loss[j],
                                b.plain_sliding[j] != 0};
          plain_contact_transmit<Viscous, Stress>(c, ia, ib, st, g, pc);
          continue;
        }
      }
      Vec3 fs = st.shear_force;
      const bool was_touching = st.was_touching();
      PlaneRotation rot;  // needed only for a rolling moment, or for a reversed normal
      if (was_touching) {
        const bool rolling = c.mats.ball_ball(c.mat[ia], c.mat[ib]).rolling_friction > 0.0;
        if (rolling || b.contact_reversed[j]) rot = plane_rotation(st.normal_old, g.n, g.mean_spin, c.dt);
        fs = b.contact_reversed[j] ? rotate_stored(rot, fs) : b.shear_rotated.get(j);  // (A.3.7-A.3.9)
      }
      contact_step<Law, Viscous, Stress>(c, ia, ib, st, g, fs, was_touching, rot);
    }
  }
}

#define DEM_BLOCK_KERNEL(LAW, VISC, STRESS, BONDED)                                                              \
  template void ball_ball_block_kernel<LAW, VISC, STRESS, BONDED>(const PairPassContext&, BallPairs&,              \
                                                                  const BondSpec&, Bonds&, std::vector<std::uint32_t>&, \
                                                                  bool);
#define DEM_BLOCK_KERNELS(LAW)                                                                                   \
  DEM_BLOCK_KERNEL(LAW, false, false, false) DEM_BLOCK_KERNEL(LAW, false, false, true)                          \
  DEM_BLOCK_KERNEL(LAW, false, true, false) DEM_BLOCK_KERNEL(LAW, false, true, true)                            \
  DEM_BLOCK_KERNEL(LAW, true, false, false) DEM_BLOCK_KERNEL(LAW, true, false, true)                            \
  DEM_BLOCK_KERNEL(LAW, true, true, false) DEM_BLOCK_KERNEL(LAW, true, true, true)
DEM_BLOCK_KERNELS(ContactLaw::Linear)
DEM_BLOCK_KERNELS(ContactLaw::HertzMindlin)

}  // namespace dem
