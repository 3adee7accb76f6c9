// The law of motion a block of balls at a time (leapfrog.hpp). The ball-at-a-time loop it replaced took 30 % of a
// step while a lab sample settled under local damping: its six sign tests per ball were branches that the random
// signs of the velocities mispredicted, and its exact sums a chain of dependent adds. Here the tests are selects,
// the fixed balls are selects too, each ball's work terms go into the block's arrays, and add_exact sums those.
#include "core/leapfrog.hpp"

#include <algorithm>

#include "core/particles.hpp"

namespace dem {
namespace {

constexpr std::size_t kBlock = 256;  // balls per block: the work terms (5 x 2 kB) stay in the L1 cache

struct WorkTerms {
  double gravity[kBlock], local_v[kBlock], local_w[kBlock], viscous_v[kBlock], viscous_w[kBlock];
};

// The loops below read and write each Vec3 member by member: a whole-struct copy is "more than one data ref" to
// GCC's vectoriser, and the loop stays scalar.
[[gnu::always_inline]] inline Vec3 load(const Vec3* p, std::size_t i) { return {p[i].x, p[i].y, p[i].z}; }
[[gnu::always_inline]] inline void store(Vec3* p, std::size_t i, const Vec3& v) {
  p[i].x = v.x;
  p[i].y = v.y;
  p[i].z = v.z;
}

// (A.6.3): the damping force opposes the velocity at t, with the size alpha |f| of each component; none at rest.
[[gnu::always_inline]] inline double damping_component(double f, double vt, double alpha) {
  const double a = std::abs(f);
  const double fd = vt > 0.0 ? -alpha * a : 0.0;  // two plain selects: GCC leaves a nested one as a branch
  return vt < 0.0 ? alpha * a : fd;
}
[[gnu::always_inline]] inline Vec3 local_damping(const Vec3& f, const Vec3& vt, double alpha) {
  return {damping_component(f.x, vt.x, alpha), damping_component(f.y, vt.y, alpha),
          damping_component(f.z, vt.z, alpha)};
}

// Fixes: some ball of the block has a ParticleFlag, which the loop honours by choosing the old velocity or spin
// (such blocks are rare, and their loop is not vectorised); without, every ball moves and spins.
template <bool Local, bool Dashpots, bool Fixes>
[[gnu::always_inline]] inline void block_lanes(const LeapfrogBalls& b, std::size_t i0, std::size_t m, const Vec3& g,
                                               double alpha, double dt, WorkTerms& t) {
#pragma GCC ivdep
  for (std::size_t j = 0; j < m; ++j) {
    const std::size_t i = i0 + j;
    const std::uint8_t fl = Fixes ? b.flags[i] : 0;
    const bool move = !(fl & kFixTranslation), spin = !(fl & kFixSpin);
    const double mass = b.mass[i];
    const Vec3 v_old = load(b.v, i);
    const Vec3 w_old = load(b.w, i);
    Vec3 f = load(b.force, i) + mass * g;  // generalised force includes gravity (A.6.1)
    Vec3 fd{};
    if constexpr (Local) {
      fd = local_damping(f, 1.5 * v_old - 0.5 * load(b.v_prev, i), alpha);  // velocity at t (3.3.5)
      f = f + fd;
    }
    const Vec3 v_new = select(move, v_old + (dt / mass) * f, v_old);  // (A.4.9)
    const Vec3 v_mid = 0.5 * (v_old + v_new);
    const double gravity_work = mass * dot(g, v_mid) * dt;
    t.gravity[j] = move ? gravity_work : 0.0;
    if constexpr (Local) {
      const double loss = -dot(fd, v_mid) * dt;
      t.local_v[j] = move ? loss : 0.0;
    }
    if constexpr (Dashpots) {
      const double loss = -dot(load(b.dash_force, i), v_mid) * dt;
      t.viscous_v[j] = move ? loss : 0.0;
    }
    store(b.v_prev, i, v_old);
    store(b.v, i, v_new);
    store(b.x, i, load(b.x, i) + dt * v_new);  // (A.4.11)

    Vec3 mo = load(b.moment, i);
    Vec3 md{};
    if constexpr (Local) {
      md = local_damping(mo, 1.5 * w_old - 0.5 * load(b.w_prev, i), alpha);
      mo = mo + md;
    }
    const Vec3 w_new = select(spin, w_old + (dt / b.inertia[i]) * mo, w_old);  // (A.4.10), (A.4.6)
    const Vec3 w_mid = 0.5 * (w_old + w_new);
    if constexpr (Local) {
      const double loss = -dot(md, w_mid) * dt;
      t.local_w[j] = spin ? loss : 0.0;
    }
    if constexpr (Dashpots) {
      const double loss = -dot(load(b.dash_moment, i), w_mid) * dt;
      t.viscous_w[j] = spin ? loss : 0.0;
    }
    store(b.w_prev, i, w_old);
    store(b.w, i, w_new);
  }
}

template <bool Fixes>
[[gnu::always_inline]] inline void block(const LeapfrogBalls& b, std::size_t i0, std::size_t m, const Vec3& g,
                                         double alpha, double dt, WorkTerms& t) {
  const bool local = alpha > 0.0, dashpots = b.dash_force != nullptr;
  if (local && dashpots) block_lanes<true, true, Fixes>(b, i0, m, g, alpha, dt, t);
  else if (local) block_lanes<true, false, Fixes>(b, i0, m, g, alpha, dt, t);
  else if (dashpots) block_lanes<false, true, Fixes>(b, i0, m, g, alpha, dt, t);
  else block_lanes<false, false, Fixes>(b, i0, m, g, alpha, dt, t);
}

#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
void lanes(const LeapfrogBalls& b, std::size_t i0, std::size_t m, const Vec3& g, double alpha, double dt,
           WorkTerms& t) {
  std::uint8_t any = 0;
  for (std::size_t i = i0; i < i0 + m; ++i) any |= b.flags[i];
  if (any) block<true>(b, i0, m, g, alpha, dt, t);
  else block<false>(b, i0, m, g, alpha, dt, t);
}

}  // namespace

LeapfrogWork leapfrog_step(const LeapfrogBalls& b, const Vec3& gravity, double alpha, double dt) {
  LeapfrogWork work;
  WorkTerms t;
  for (std::size_t i0 = 0; i0 < b.n; i0 += kBlock) {
    const std::size_t m = std::min(kBlock, b.n - i0);
    lanes(b, i0, m, gravity, alpha, dt, t);
    add_exact(work.gravity, t.gravity, m);
    if (alpha > 0.0) {
      add_exact(work.local_damping, t.local_v, m);
      add_exact(work.local_damping, t.local_w, m);
    }
    if (b.dash_force) {
      add_exact(work.viscous, t.viscous_v, m);
      add_exact(work.viscous, t.viscous_w, m);
    }
  }
  return work;
}

}  // namespace dem
