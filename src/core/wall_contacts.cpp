// Ball-wall contacts (A.3 with {Phi1, Phi2} = {ball, wall}, figure A.3.2). The normal points from the ball
// centre to its nearest point on the polygon; the wall's contact velocity includes omega x (x_c - centre).
// Rolling resistance (rolling_resistance.hpp) with A = ball, B = wall: the relative rotation is that of the
// wall's spin omega (kinematic; zero for a wall that does not rotate) against the ball's.
#include <cmath>

#include "core/polygon.hpp"
#include "core/rolling_resistance.hpp"
#include "core/shear_rotation.hpp"
#include "core/system.hpp"
#include "core/wall_contact_lanes.hpp"

namespace dem {

void System::wall_pass() {
  for (FixedLoad& l : wall_loads_) l = FixedLoad{};
  const Vec3* x = particles.x.data();
  const Vec3* v = particles.v.data();
  const Vec3* w = particles.w.data();
  const double* R = particles.radius.data();
  const double* m = particles.mass.data();
  const int* mat = particles.material.data();
  Vec3* F = particles.force.data();
  Vec3* M = particles.moment.data();
  const bool viscous = damping_.viscous_normal > 0.0 || damping_.viscous_shear > 0.0;
  FixedSum friction, viscous_loss;
  BallStress* S = stress_valid_ ? ball_stress_.data() : nullptr;  // per-ball stress, when requested

  // The accumulation into each ball runs in list order, (wall, gid): walls by index for a given ball.
  // The exact sums are lazy (FixedSum::add_lazy: the same integers, without a carry chain per term); each wall's
  // are normalised when its run of pairs ends, the pass's own by += into the run's totals. A block's terms are
  // summed by add_exact (vector loops): an exact sum is the same integer in whatever order its terms come.
  // Under the linear law the touching pairs of a wall go through blocks (wall_contact_lanes.hpp) whose arithmetic
  // runs as vector loops; the pair-at-a-time code below takes the Hertz-Mindlin law, rolling resistance and a
  // normal reversed within a step, and gives the blocks' results the same bits.
  const WallDashpots dashpots{viscous, damping_.viscous_normal, damping_.viscous_shear, damping_.no_tension};
  WallContactBlock b;
  std::size_t k = 0;
  const std::size_t np = wall_pairs_.size();
  while (k < np) {
    const std::uint32_t iw = wall_pairs_.wall[k];
    const Wall& wall = walls[iw];
    FixedLoad& load = wall_loads_[iw];
    FixedSum work;
    int cached_material = -1;  // the wall's pair parameters for the last material met: most beds have one
    PairParams cached;
    auto pair_params = [&](std::uint32_t ib) -> const PairParams& {
      if (mat[ib] != cached_material) {
        cached = materials_.ball_wall(mat[ib], wall.spec());
        cached_material = mat[ib];
      }
      return cached;
    };
    // One touching pair, pair at a time: k its index, q its nearest point, U its overlap.
    auto general = [&](std::size_t kp, const PolygonPoint& q, double U) {
      const std::uint32_t ib = wall_pairs_.ball[kp];
      ContactState& st = wall_pairs_.state[kp];
      const PairParams& pp = pair_params(ib);
      const Vec3 n = (1.0 / q.distance) * (q.point - x[ib]);
      const Vec3 xc = x[ib] + (R[ib] - 0.5 * U) * n;  // (A.3.4)
      const Vec3 rb = xc - x[ib];
      const Vec3 vw = wall.velocity_at(xc);
      const Vec3 V = vw - (v[ib] + cross(w[ib], rb));  // (A.3.11)
      const Vec3 Vs = V - dot(V, n) * n;
      double fn, kn_t, ks;
      if (law_ == ContactLaw::Linear) {
        fn = pp.kn * U;
        kn_t = pp.kn;
        ks = pp.ks;
      } else {
        const HertzCoefficients hc = hertz_coefficients(pp.shear_modulus, pp.poisson, R[ib]);  // (A.7.8)
        const double Kn = hc.normal * std::sqrt(U);
        fn = Kn * U;
        kn_t = 1.5 * Kn;
        ks = hc.shear * std::cbrt(fn);
      }
      Vec3 fs = st.shear_force;
      const bool was_touching = st.was_touching();
      if (was_touching) fs = rotate_into_plane(fs, st.normal_old, n, 0.5 * (w[ib] + wall.omega()), dt_);
      const Vec3 fs_rot = fs;
      const Vec3 dUs = dt_ * Vs;
      fs = fs - ks * dUs;
      std::uint8_t flags = 0;
      const double fmax = pp.friction * fn;
      const double f2 = norm2(fs);
      if (f2 > fmax * fmax) {
        // A frictionless wall (the shear box's sides, fmax = +0) gives fmax / sqrt(f2) = +0: the same bits without
        // the square root and the division, whose latency was a fifth of the shear box's wall pass.
        const Vec3 fs_new = (fmax == 0.0 ? fmax : fmax / std::sqrt(f2)) * fs;
        friction.add_lazy(-0.5 * dot(fs_rot + fs_new, dUs) - (ks > 0.0 ? 0.5 * (norm2(fs_new) - norm2(fs_rot)) / ks : 0.0));
        fs = fs_new;
        flags |= kSliding;
      }
      Vec3 mr = st.rolling_moment;  // on the wall; zero whenever mu_r = 0
      if (pp.rolling_friction > 0.0) {
        const double rbar = R[ib];
        if (was_touching) mr = rotate_into_plane(mr, st.normal_old, n, 0.5 * (w[ib] + wall.omega()), dt_);
        const RollingStep r = rolling_step(mr, dt_ * (wall.omega() - w[ib]), n, ks * rbar * rbar,
                                           fn > 0.0 ? pp.rolling_friction * rbar * fn : 0.0);
        friction.add_lazy(r.dissipated);
        mr = r.moment;
        M[ib] -= mr;              // the ball gets -M_r
        load.moment.add_lazy(mr);      // a couple on the wall, the same about any point
        work.add_lazy(-dot(mr, wall.omega()) * dt_);  // a rotating wall works on the ball through the couple
      }
      Vec3 force = fn * n + fs;  // on the wall (Phi2)
      if (viscous) {
        const Vec3& Vt = V;  // mid-step contact velocity, as for ball-ball dashpots
        const double vtn = dot(Vt, n);
        const Vec3 vts = Vt - vtn * n;
        double dn = -damping_.viscous_normal * 2.0 * std::sqrt(m[ib] * kn_t) * vtn;  // ball's mass at a wall (A.6.10)
        if (damping_.no_tension && fn + dn < 0.0) dn = -fn;
        Vec3 ds{};
        if (!(flags & kSliding)) ds = (-damping_.viscous_shear * 2.0 * std::sqrt(m[ib] * ks)) * vts;
        // Dissipated = -D.(v_wall - v_ball): the wall's share here, the ball's share in integrate() (see ball_contacts.cpp).
        const Vec3 dash = dn * n + ds;
        viscous_loss.add_lazy(-dot(dash, vw) * dt_);
        dash_force_[ib] -= dash;
        dash_moment_[ib] -= cross(rb, dash);
        force = force + dn * n + ds;
      }
      st.shear_force = fs;
      st.normal_old = n;
      st.rolling_moment = mr;
      st.flags = flags;
      F[ib] -= force;               // (A.3.16)
      M[ib] -= cross(rb, force);    // (A.3.18)
      if (S) add_stress(S[ib], rb, -force);
      load.force.add_lazy(force);
      load.moment.add_lazy(cross(xc, force));
      // The servo's gain (System::update_servos) divides by this: a wall step du changes the contact force by
      // kn du plus, through the normal dashpot, cn du / dt. Leaving the dashpot out made a servo lid under viscous
      // damping 0.5 overshoot into a period-2 chatter at +-max_speed (it then read 35 % under its target).
      load.stiffness.add_lazy((viscous ? kn_t + damping_.viscous_normal * 2.0 * std::sqrt(m[ib] * kn_t) / dt_ : kn_t) / kStiffnessUnit);
      work.add_lazy(-dot(force, vw) * dt_);  // the wall pushes the ball with -force at the wall's velocity
    };
    // The pair's nearest point and overlap; false (and its contact ended) where it does not touch.
    auto touching = [&](std::size_t kp, PolygonPoint& q, double& U) {
      const std::uint32_t ib = wall_pairs_.ball[kp];
      q = wall.nearest_point(x[ib]);
      U = R[ib] - q.distance;  // (A.3.3)
      if (U <= 0.0 || q.distance <= 0.0) {
        ContactState& st = wall_pairs_.state[kp];
        if (st.active()) st = ContactState{};
        return false;
      }
      return true;
    };
    if (law_ != ContactLaw::Linear || reference_pair_kernel_) {
      for (; k < np && wall_pairs_.wall[k] == iw; ++k) {
        PolygonPoint q;
        double U;
        if (touching(k, q, U)) general(k, q, U);
      }
    } else {
      const WallMotionNow motion{wall.velocity(), wall.omega(), wall.center()};
      std::size_t pair[kWallLanes];
      PolygonPoint nearest[kWallLanes];
      bool plain[kWallLanes];
      while (k < np && wall_pairs_.wall[k] == iw) {
        b.size = 0;
        for (; k < np && wall_pairs_.wall[k] == iw && b.size < kWallLanes; ++k) {
          PolygonPoint q;
          double U;
          if (!touching(k, q, U)) continue;
          const std::uint32_t ib = wall_pairs_.ball[k];
          const ContactState& st = wall_pairs_.state[k];
          const PairParams& p = pair_params(ib);
          const int j = b.size++;
          pair[j] = k;
          nearest[j] = q;
          plain[j] = !(p.rolling_friction > 0.0);
          b.x.set(j, x[ib]);
          b.v.set(j, v[ib]);
          b.w.set(j, w[ib]);
          b.point.set(j, q.point);
          b.shear_old.set(j, st.shear_force);
          b.normal_old.set(j, st.normal_old);
          b.radius[j] = R[ib];
          b.distance[j] = q.distance;
          b.mass[j] = m[ib];
          b.kn[j] = p.kn;
          b.ks[j] = p.ks;
          b.mu[j] = p.friction;
        }
        wall_contact_lanes(b, motion, dashpots, dt_);
        // Scatter onto the balls, in the list's order, as the general code adds. The block's terms of the exact sums
        // follow by add_exact; a lane the general code redid has added its own, so its terms here are zeroed.
        for (int j = 0; j < b.size; ++j) {
          const std::size_t kp = pair[j];
          if (!plain[j] || b.reversed[j]) {
            general(kp, nearest[j], R[wall_pairs_.ball[kp]] - nearest[j].distance);
            b.force.set(j, Vec3{});
            b.wall_moment.set(j, Vec3{});
            b.friction_loss[j] = b.viscous_loss[j] = b.stiffness[j] = b.work[j] = 0.0;
            continue;
          }
          const std::uint32_t ib = wall_pairs_.ball[kp];
          ContactState& st = wall_pairs_.state[kp];
          const Vec3 force = b.force.get(j);
          if (viscous) {
            dash_force_[ib] -= b.dash.get(j);
            dash_moment_[ib] -= b.dash_moment.get(j);
          }
          st.shear_force = b.shear.get(j);
          st.normal_old = b.n.get(j);
          st.flags = b.sliding[j] ? kSliding : 0;  // the rolling moment stays as it was: zero
          F[ib] -= force;                          // (A.3.16)
          M[ib] -= b.moment.get(j);                // (A.3.18)
          if (S) add_stress(S[ib], b.rb.get(j), -force);
        }
        const auto m = static_cast<std::size_t>(b.size);
        add_exact(friction, b.friction_loss, m);  // 0 where not sliding: the same sum
        if (viscous) add_exact(viscous_loss, b.viscous_loss, m);
        add_exact(load.force.x, b.force.x, m);
        add_exact(load.force.y, b.force.y, m);
        add_exact(load.force.z, b.force.z, m);
        add_exact(load.moment.x, b.wall_moment.x, m);
        add_exact(load.moment.y, b.wall_moment.y, m);
        add_exact(load.moment.z, b.wall_moment.z, m);
        for (std::size_t j = 0; j < m; ++j) b.stiffness[j] /= kStiffnessUnit;  // a power of two: exact
        add_exact(load.stiffness, b.stiffness, m);
        add_exact(work, b.work, m);
      }
    }
    load.force.normalize();
    load.moment.normalize();
    load.stiffness.normalize();
    acc_.wall_work[iw] += work;
  }
  acc_.friction += friction;
  acc_.viscous += viscous_loss;
}

}  // namespace dem
