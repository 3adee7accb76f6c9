// The vector loops of the blocked wall pass (wall_contact_lanes.hpp). Each line is the general code's line of
// wall_contacts.cpp, with its branches as selects: the slip's division and square root and the strain term's
// division are made in every lane and kept where the contact slides, as the ball-ball blocks do
// (ball_pair_law.hpp, plain_linear_contact).
#include "core/wall_contact_lanes.hpp"

#include <cmath>

#include "core/shear_rotation.hpp"

namespace dem {
namespace {

template <bool Viscous>
[[gnu::always_inline]] inline void lanes(WallContactBlock& b, const WallMotionNow& wall, const WallDashpots& d,
                                         double dt) {
  const int m = b.size;
#pragma GCC ivdep
  for (int j = 0; j < m; ++j) {
    const Vec3 x = b.x.get(j);
    const Vec3 w = b.w.get(j);
    const double R = b.radius[j], dist = b.distance[j];
    const double U = R - dist;                              // (A.3.3)
    const Vec3 n = (1.0 / dist) * (b.point.get(j) - x);
    const Vec3 xc = x + (R - 0.5 * U) * n;                  // (A.3.4)
    const Vec3 rb = xc - x;
    const Vec3 vw = wall.velocity + cross(wall.omega, xc - wall.center);
    const Vec3 V = vw - (b.v.get(j) + cross(w, rb));        // (A.3.11)
    const Vec3 Vs = V - dot(V, n) * n;
    const double kn = b.kn[j], ks = b.ks[j];
    const double fn = kn * U;
    const Vec3 n_old = b.normal_old.get(j);
    const bool was_touching = !is_zero(n_old);
    const PlaneRotation q = plane_rotation(n_old, n, 0.5 * (w + wall.omega), dt);
    const Vec3 stored = b.shear_old.get(j);
    const Vec3 fs_rot = select(was_touching, rotate_turned(q, stored), stored);
    b.reversed[j] = (was_touching & (q.tilt == 0.0)) ? 1 : 0;
    const Vec3 dUs = dt * Vs;
    Vec3 fs = fs_rot - ks * dUs;
    const double fmax = b.mu[j] * fn;
    const double f2 = norm2(fs);
    const bool sliding = f2 > fmax * fmax;
    const double scale = fmax / std::sqrt(f2);
    const Vec3 fs_new = (fmax == 0.0 ? fmax : scale) * fs;
    const double dstrain = 0.5 * (norm2(fs_new) - norm2(fs_rot)) / ks;
    const double loss = -0.5 * dot(fs_rot + fs_new, dUs) - (ks > 0.0 ? dstrain : 0.0);
    b.friction_loss[j] = sliding ? loss : 0.0;
    fs = select(sliding, fs_new, fs);
    Vec3 force = fn * n + fs;
    double stiffness = kn;
    if constexpr (Viscous) {
      const double vtn = dot(V, n);
      const Vec3 vts = V - vtn * n;
      const double root_n = std::sqrt(b.mass[j] * kn);
      const double dn0 = -d.normal * 2.0 * root_n * vtn;
      const double dn = (d.no_tension && fn + dn0 < 0.0) ? -fn : dn0;
      const Vec3 ds = select(sliding, Vec3{}, (-d.shear * 2.0 * std::sqrt(b.mass[j] * ks)) * vts);
      const Vec3 dash = dn * n + ds;
      b.viscous_loss[j] = -dot(dash, vw) * dt;
      b.dash.set(j, dash);
      b.dash_moment.set(j, cross(rb, dash));
      force = force + dn * n + ds;
      stiffness = kn + d.normal * 2.0 * root_n / dt;
    }
    b.n.set(j, n);
    b.rb.set(j, rb);
    b.shear.set(j, fs);
    b.force.set(j, force);
    b.moment.set(j, cross(rb, force));
    b.wall_moment.set(j, cross(xc, force));
    b.stiffness[j] = stiffness;
    b.work[j] = -dot(force, vw) * dt;
    b.sliding[j] = sliding ? 1 : 0;
  }
}

}  // namespace

#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
void wall_contact_lanes(WallContactBlock& b, const WallMotionNow& wall, const WallDashpots& d, double dt) {
  if (d.on) lanes<true>(b, wall, d, dt);
  else lanes<false>(b, wall, d, dt);
}

}  // namespace dem
