// The blocked law of motion (core/leapfrog.hpp) against the ball-at-a-time loop it replaced, kept here as the
// reference: every position, velocity, spin and work total must have the same bits, with and without local damping
// and dashpots, with fixed balls, and with velocity components whose estimate at t is exactly zero (A.6.3's "none").
#include <catch2/catch.hpp>
#include <cstring>
#include <random>
#include <vector>

#include "core/fixed_sum.hpp"
#include "core/leapfrog.hpp"
#include "core/particles.hpp"

using dem::FixedSum;
using dem::Vec3;

namespace {

struct Balls {
  std::vector<double> mass, inertia;
  std::vector<std::uint8_t> flags;
  std::vector<Vec3> force, moment, dash_force, dash_moment, x, v, w, v_prev, w_prev;
};

Balls random_balls(std::size_t n, bool with_fixes, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto vec = [&](double scale) { return Vec3{scale * u(rng), scale * u(rng), scale * u(rng)}; };
  Balls b;
  for (std::size_t i = 0; i < n; ++i) {
    const double r = 0.010 + 0.005 * (0.5 + 0.5 * u(rng));
    b.mass.push_back(2960.0 * 4.18879 * r * r * r);
    b.inertia.push_back(0.4 * b.mass.back() * r * r);
    std::uint8_t fl = 0;
    if (with_fixes && i % 97 == 5) fl = dem::kFixTranslation;
    if (with_fixes && i % 89 == 7) fl |= dem::kFixSpin;
    b.flags.push_back(fl);
    b.force.push_back(vec(5.0));
    b.moment.push_back(vec(0.05));
    b.dash_force.push_back(vec(0.5));
    b.dash_moment.push_back(vec(0.005));
    b.x.push_back(vec(1.0));
    Vec3 v = vec(0.2), vp = vec(0.2), w = vec(3.0), wp = vec(3.0);
    if (i % 7 == 0) v.y = vp.y = 0.0;            // at rest in y: the estimate at t is 0
    if (i % 11 == 0) { v.x = 1.0; vp.x = 3.0; }  // 1.5 - 1.5: exactly 0 as well
    if (i % 13 == 0) w.z = wp.z = 0.0;
    if (i % 17 == 0) b.force.back().z = 0.0;     // no force: the damping is +-0
    b.v.push_back(v);
    b.v_prev.push_back(vp);
    b.w.push_back(w);
    b.w_prev.push_back(wp);
  }
  return b;
}

struct Work {
  FixedSum gravity, local, viscous;
};

// The loop of System::integrate before the blocked law of motion (cc6de9d), with its estimate of the velocity at t
// (System::estimate_velocities_at_t) made first, as compute_forces made it.
Work reference_step(Balls& b, const Vec3& gravity, double alpha, double dt, bool dashpots) {
  const std::size_t n = b.mass.size();
  std::vector<Vec3> v_t(n), w_t(n);
  for (std::size_t i = 0; i < n; ++i) {
    v_t[i] = 1.5 * b.v[i] - 0.5 * b.v_prev[i];
    w_t[i] = 1.5 * b.w[i] - 0.5 * b.w_prev[i];
  }
  FixedSum grav, local, viscous;
  for (std::size_t i = 0; i < n; ++i) {
    const double m = b.mass[i];
    const std::uint8_t fl = b.flags[i];
    const Vec3 v_old = b.v[i];
    const Vec3 w_old = b.w[i];
    if (!(fl & dem::kFixTranslation)) {
      Vec3 f = b.force[i] + m * gravity;
      Vec3 fd{};
      if (alpha > 0.0) {
        const Vec3& vt = v_t[i];
        for (int c = 0; c < 3; ++c) fd[c] = vt[c] > 0.0 ? -alpha * std::abs(f[c]) : (vt[c] < 0.0 ? alpha * std::abs(f[c]) : 0.0);
        f += fd;
      }
      const Vec3 v_new = v_old + (dt / m) * f;
      const Vec3 v_mid = 0.5 * (v_old + v_new);
      grav.add_lazy(m * dot(gravity, v_mid) * dt);
      if (alpha > 0.0) local.add_lazy(-dot(fd, v_mid) * dt);
      if (dashpots) viscous.add_lazy(-dot(b.dash_force[i], v_mid) * dt);
      b.v_prev[i] = v_old;
      b.v[i] = v_new;
      b.x[i] += dt * v_new;
    } else {
      b.v_prev[i] = v_old;
      b.x[i] += dt * v_old;
    }
    if (!(fl & dem::kFixSpin)) {
      Vec3 mo = b.moment[i];
      Vec3 md{};
      if (alpha > 0.0) {
        const Vec3& wt = w_t[i];
        for (int c = 0; c < 3; ++c) md[c] = wt[c] > 0.0 ? -alpha * std::abs(mo[c]) : (wt[c] < 0.0 ? alpha * std::abs(mo[c]) : 0.0);
        mo += md;
      }
      const Vec3 w_new = w_old + (dt / b.inertia[i]) * mo;
      if (alpha > 0.0) local.add_lazy(-dot(md, 0.5 * (w_old + w_new)) * dt);
      if (dashpots) viscous.add_lazy(-dot(b.dash_moment[i], 0.5 * (w_old + w_new)) * dt);
      b.w_prev[i] = w_old;
      b.w[i] = w_new;
    } else {
      b.w_prev[i] = w_old;
    }
  }
  grav.normalize();
  local.normalize();
  viscous.normalize();
  return {grav, local, viscous};
}

Work blocked_step(Balls& b, const Vec3& gravity, double alpha, double dt, bool dashpots) {
  dem::LeapfrogBalls l;
  l.n = b.mass.size();
  l.mass = b.mass.data();
  l.inertia = b.inertia.data();
  l.flags = b.flags.data();
  l.force = b.force.data();
  l.moment = b.moment.data();
  if (dashpots) {
    l.dash_force = b.dash_force.data();
    l.dash_moment = b.dash_moment.data();
  }
  l.x = b.x.data();
  l.v = b.v.data();
  l.w = b.w.data();
  l.v_prev = b.v_prev.data();
  l.w_prev = b.w_prev.data();
  dem::LeapfrogWork work = dem::leapfrog_step(l, gravity, alpha, dt);
  work.gravity.normalize();
  work.local_damping.normalize();
  work.viscous.normalize();
  return {work.gravity, work.local_damping, work.viscous};
}

bool same_bits(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(Vec3)) == 0;
}
bool same_sum(const FixedSum& a, const FixedSum& b) { return a.hi == b.hi && a.lo == b.lo; }

}  // namespace

TEST_CASE("leapfrog: the blocked law of motion gives the bits of the ball-at-a-time loop") {
  const Vec3 gravity{0.0, 0.0, -9.81};
  const double dt = 1.7e-5;
  // 1000 balls: three full blocks of 256 and a short one.
  for (const bool with_fixes : {false, true}) {
    for (const double alpha : {0.0, 0.7}) {
      for (const bool dashpots : {false, true}) {
        INFO("fixes " << with_fixes << ", alpha " << alpha << ", dashpots " << dashpots);
        Balls ref = random_balls(1000, with_fixes, 42), blk = ref;
        for (int step = 0; step < 3; ++step) {  // later steps start from v_prev written by the step before
          const Work a = reference_step(ref, gravity, alpha, dt, dashpots);
          const Work b = blocked_step(blk, gravity, alpha, dt, dashpots);
          CHECK(same_bits(ref.x, blk.x));
          CHECK(same_bits(ref.v, blk.v));
          CHECK(same_bits(ref.w, blk.w));
          CHECK(same_bits(ref.v_prev, blk.v_prev));
          CHECK(same_bits(ref.w_prev, blk.w_prev));
          CHECK(same_sum(a.gravity, b.gravity));
          CHECK(same_sum(a.local, b.local));
          CHECK(same_sum(a.viscous, b.viscous));
          CHECK(a.gravity.value() != 0.0);
          if (alpha > 0.0) CHECK(b.local.value() > 0.0);  // local damping only takes energy out
          if (dashpots) CHECK(b.viscous.value() != 0.0);
        }
        if (with_fixes) {  // a fixed ball keeps its velocity and spin, and moves with it
          const Balls start = random_balls(1000, true, 42);
          CHECK(blk.v[5].x == start.v[5].x);
          CHECK(blk.x[5].x == start.x[5].x + dt * start.v[5].x + dt * start.v[5].x + dt * start.v[5].x);
          CHECK(blk.w[7].z == start.w[7].z);
          CHECK(blk.v[6].x != start.v[6].x);
        }
      }
    }
  }
}

TEST_CASE("leapfrog: no balls, no work") {
  Balls none;
  const Work w = blocked_step(none, {0.0, 0.0, -9.81}, 0.7, 1e-5, true);
  CHECK(w.gravity.hi == 0);
  CHECK(w.gravity.lo == 0);
  CHECK(w.local.value() == 0.0);
  CHECK(w.viscous.value() == 0.0);
}
