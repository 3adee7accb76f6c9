// Damping: viscous contact dashpots against the restitution law of eq. 5.6.1 (A.6.8-A.6.10), and local
// non-viscous damping against A.6.3, both on two-ball systems whose motion has a closed form.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

namespace {

// eq. 5.6.1 and its inverse: e = exp(-pi beta / sqrt(1 - beta^2)).
double beta_of_e(double e) { return -std::log(e) / std::sqrt(std::log(e) * std::log(e) + kPi * kPi); }
double e_of_beta(double beta) { return std::exp(-kPi * beta / std::sqrt(1.0 - beta * beta)); }

struct Impact {
  double e;          // measured coefficient of restitution
  double m_reduced;  // m1 m2 / (m1 + m2)
  double m_mean;     // (m1 + m2) / 2
};

// Two balls of radii r1, r2 approach head-on along x at +-v0 with no gravity and no friction; the pair is
// run until the contact has formed and ended, and e = (relative separation speed) / (relative approach speed).
Impact head_on(double beta, dem::ViscousMass rule) {
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.0);
  s.damping.viscous_normal = beta;
  s.damping.mass_rule = rule;
  dem::System sys(s);
  const double r1 = 0.01, r2 = 0.013, v0 = 0.1;
  const auto a = sys.particles.add(0, {0, 0, 0}, r1, 2000, 0);
  const auto b = sys.particles.add(1, {r1 + r2 + 2e-4, 0, 0}, r2, 2000, 0);
  set_velocity(sys, a, {v0, 0, 0});
  set_velocity(sys, b, {-v0, 0, 0});
  const double m1 = sys.particles.mass[a], m2 = sys.particles.mass[b];
  const double K = dem::in_series(1e5, 1e5);
  const double omega = std::sqrt(K / (m1 * m2 / (m1 + m2)));
  sys.invalidate_neighbors();
  sys.set_dt(1e-3 / omega);  // ~3000 steps per contact: the discrete start and end of contact cost < 0.1 %
  bool touched = false;
  for (int k = 0; k < 200000; ++k) {
    sys.step();
    const double gap = sys.particles.x[b].x - sys.particles.x[a].x - r1 - r2;
    if (gap < 0) touched = true;
    if (touched && gap > 1e-5) break;
  }
  REQUIRE(touched);
  REQUIRE(sys.active_contacts() == 0);
  const double sep = sys.particles.v[b].x - sys.particles.v[a].x;
  return {sep / (2.0 * v0), m1 * m2 / (m1 + m2), 0.5 * (m1 + m2)};
}

}  // namespace

TEST_CASE("Restitution of a viscous head-on impact follows eq. 5.6.1 (reduced mass)", "[damping][viscous]") {
  for (double beta : {0.05, 0.2, 0.5}) {
    const Impact r = head_on(beta, dem::ViscousMass::Reduced);
    const double e_want = e_of_beta(beta);
    std::printf("reduced mass: beta %.3f  e measured %.6f  eq.5.6.1 %.6f  beta(e) %.6f\n", beta, r.e, e_want,
                beta_of_e(r.e));
    CHECK(rel_err(r.e, e_want) < 0.01);
    CHECK(rel_err(beta_of_e(r.e), beta) < 0.01);
  }
}

TEST_CASE("Restitution with the mean-mass rule: effective ratio beta sqrt(m_mean / m_reduced)", "[damping][viscous]") {
  for (double beta : {0.05, 0.2, 0.5}) {
    const Impact r = head_on(beta, dem::ViscousMass::Mean);
    const double beta_eff = beta * std::sqrt(r.m_mean / r.m_reduced);
    REQUIRE(beta_eff < 1.0);
    const double e_want = e_of_beta(beta_eff);
    std::printf("mean mass: beta %.3f  beta_eff %.4f  e measured %.6f  closed form %.6f\n", beta, beta_eff, r.e,
                e_want);
    CHECK(rel_err(r.e, e_want) < 0.01);
    CHECK(rel_err(beta_of_e(r.e), beta_eff) < 0.01);
    // The two rules must really differ here, otherwise the check above could not tell them apart.
    CHECK(std::abs(e_want - e_of_beta(beta)) > 0.05 * e_of_beta(beta));
  }
}

TEST_CASE("A ball dropped on a wall rebounds with e of eq. 5.6.1 (ball mass at a wall)", "[damping][viscous]") {
  const double beta = 0.3, R = 0.01, v0 = 0.5;
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.0);
  s.damping.viscous_normal = beta;
  s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e5, 1e5, 0.0));
  dem::System sys(s);
  const auto a = sys.particles.add(0, {0, 0, R + 1e-4}, R, 2000, 0);
  set_velocity(sys, a, {0, 0, -v0});
  const double omega = std::sqrt(dem::in_series(1e5, 1e5) / sys.particles.mass[a]);
  sys.invalidate_neighbors();
  sys.set_dt(1e-3 / omega);
  bool touched = false;
  for (int k = 0; k < 200000; ++k) {
    sys.step();
    if (sys.particles.x[a].z < R) touched = true;
    if (touched && sys.particles.x[a].z > R + 1e-5) break;
  }
  REQUIRE(touched);
  const double e = sys.particles.v[a].z / v0;
  std::printf("ball on wall: beta %.3f  e measured %.6f  eq.5.6.1 %.6f\n", beta, e, e_of_beta(beta));
  CHECK(rel_err(e, e_of_beta(beta)) < 0.01);
}

TEST_CASE("Local damping: the damping force is alpha |F| against the velocity (A.6.3)", "[damping][local]") {
  const double alpha = 0.3, dt = 1e-4, gx = 2.0, gz = -9.81;
  for (double vz0 : {-1.0, 1.0}) {
    dem::SimulationSpec s = basic_spec();
    s.gravity = {gx, 0, gz};
    s.damping.local = alpha;
    dem::System sys(s);
    const auto a = sys.particles.add(0, {0, 0, 0}, 0.01, 2000, 0);
    set_velocity(sys, a, {0, 0, vz0});
    sys.invalidate_neighbors();
    sys.set_dt(dt);
    const double m = sys.particles.mass[a];
    double dissipated = 0.0;
    int turned = -1;
    for (int k = 0; k < 2000; ++k) {
      const Vec3 v = sys.particles.v[a], vp = sys.particles.v_prev[a];
      const double vtz = 1.5 * v.z - 0.5 * vp.z;  // the velocity at t that the sign is taken of
      sys.step();
      const Vec3 dv = sys.particles.v[a] - v;
      // x: the ball starts with no x velocity, so the first step is undamped (sign(0) = 0), then it moves
      // along the x force and loses alpha of it.
      const double want_x = k == 0 ? gx * dt : (1.0 - alpha) * gx * dt;
      REQUIRE(dv.x == Approx(want_x).epsilon(1e-10));
      // z: (1 - alpha) g while falling (along the force), (1 + alpha) g while rising (against it).
      const double want_z = vtz < 0 ? (1.0 - alpha) * gz * dt : (1.0 + alpha) * gz * dt;
      REQUIRE(dv.z == Approx(want_z).epsilon(1e-10));
      if (turned < 0 && v.z > 0 && sys.particles.v[a].z <= 0) turned = k;
      // Work of the damping force over the step, with the force's sign taken from the velocity at t.
      const Vec3 vm = 0.5 * (v + sys.particles.v[a]);
      const double fdx = k == 0 ? 0.0 : -alpha * m * std::abs(gx);
      const double fdz = vtz < 0 ? alpha * m * std::abs(gz) : -alpha * m * std::abs(gz);
      dissipated -= (fdx * vm.x + fdz * vm.z) * dt;
    }
    if (vz0 > 0) {
      // Rising at (1 + alpha) g: the top is reached after v0 / ((1 + alpha) g) rather than v0 / g.
      const double t_top = vz0 / ((1.0 + alpha) * -gz);
      CHECK(std::abs(turned * dt - t_top) <= 1.5 * dt);
    }
    // The engine keeps its accumulators as fixed-point sums (core/fixed_sum.hpp): each step's term is rounded to
    // a multiple of 2^-32 J.
    const double acc = sys.energy().acc.local_damping;
    CHECK(acc == Approx(dissipated).margin(2000 * 0x1p-33));
  }
}

TEST_CASE("Local damping on all six degrees of freedom with contact forces and moments", "[damping][local]") {
  // B spins about the contact normal's perpendicular and slides against a fixed ball A, so contact forces
  // and moments change every step; each step is checked against A.4.9-A.4.10 with A.6.3 per component.
  const double alpha = 0.7;
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  s.gravity = {0.3, -0.2, -9.81};  // presses B onto A
  s.damping.local = alpha;
  dem::System sys(s);
  const double R = 0.01;
  const auto a = sys.particles.add(0, {0, 0, 0}, R, 2000, 0);
  const auto b = sys.particles.add(1, {2e-4, -1e-4, 2 * R - 2e-6}, R, 2000, 0);
  sys.particles.flags[a] |= dem::kFixSpin | dem::kFixTranslation;
  set_velocity(sys, b, {-0.01, 0.02, 0.0});
  set_spin(sys, b, {1.0, -2.0, 3.0});
  sys.invalidate_neighbors();
  sys.set_dt(0.1 * sys.critical_time_step());
  const double dt = sys.dt(), m = sys.particles.mass[b], I = sys.particles.inertia[b];
  int damped_against = 0, damped_along = 0;
  for (int k = 0; k < 300; ++k) {
    const Vec3 v = sys.particles.v[b], vp = sys.particles.v_prev[b];
    const Vec3 w = sys.particles.w[b], wp = sys.particles.w_prev[b];
    sys.step();
    const Vec3 F = sys.particles.force[b] + m * sys.gravity();
    const Vec3 M = sys.particles.moment[b];
    const Vec3 vt = 1.5 * v - 0.5 * vp, wt = 1.5 * w - 0.5 * wp;
    for (int c = 0; c < 3; ++c) {
      auto sgn = [](double y) { return y > 0 ? 1.0 : (y < 0 ? -1.0 : 0.0); };
      const double fd = -alpha * std::abs(F[c]) * sgn(vt[c]);
      const double md = -alpha * std::abs(M[c]) * sgn(wt[c]);
      const double want_v = v[c] + dt / m * (F[c] + fd);
      const double want_w = w[c] + dt / I * (M[c] + md);
      REQUIRE(sys.particles.v[b][c] == Approx(want_v).margin(1e-13 * (std::abs(v[c]) + dt / m * std::abs(F[c]))));
      REQUIRE(sys.particles.w[b][c] == Approx(want_w).margin(1e-13 * (std::abs(w[c]) + dt / I * std::abs(M[c]))));
      (F[c] * vt[c] > 0 ? damped_along : damped_against) += 1;
    }
  }
  REQUIRE(sys.active_contacts() == 1);  // the contact really acted all along
  CHECK(damped_along > 0);
  CHECK(damped_against > 0);
}
