// Rolling resistance (core/rolling_resistance.hpp, PFC3D's rrlinear): a ball on an incline against the closed
// form a = 5/7 g (sin(theta) - mu_r cos(theta)), rest when mu_r > tan(theta); the sign and the history of the
// rolling moment of a ball pair and of a ball on a (rotating) wall; the pair rules for mu_r.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

// m a = m g sin(th) - F_f,  I alpha = F_f R - mu_r R N,  a = alpha R,  I = 2/5 m R^2,  N = m g cos(th)
//   =>  a = 5/7 g (sin(th) - mu_r cos(th)), and the ball stays at rest when mu_r >= tan(th).
// Rolling without slip needs F_f = 2/7 m g (sin - mu_r cos) + mu_r m g cos <= mu N: sliding friction mu = 1.
TEST_CASE("Ball on an incline with rolling resistance: a = 5/7 g (sin - mu_r cos) while mu_r < tan(theta), else at rest",
          "[rolling][incline]") {
  const double g = 9.81, mu = 1.0;
  struct Case { double deg, mu_r; };
  for (const Case c : {Case{30, 0.0}, Case{30, 0.2}, Case{30, 0.4}, Case{15, 0.1}, Case{45, 0.5}}) {
    const double th = c.deg * kPi / 180.0;
    const double want = 5.0 / 7.0 * g * (std::sin(th) - c.mu_r * std::cos(th));
    const InclineResult r = incline(c.deg, false, mu, c.mu_r);
    std::printf("incline %.0f deg, mu_r %.2f: a = %.5f, closed form %.5f (rel. error %.2e), slip/speed %.2e\n", c.deg,
                c.mu_r, r.accel, want, rel_err(r.accel, want), r.slip_ratio);
    CHECK(rel_err(r.accel, want) < 0.01);
    CHECK(r.slip_ratio < 1e-2);  // it rolls; the resistance is the rolling moment, not sliding
  }
  for (const Case c : {Case{15, 0.4}, Case{30, 0.7}}) {
    const double th = c.deg * kPi / 180.0;
    REQUIRE(c.mu_r > std::tan(th));
    const InclineResult r = incline(c.deg, false, mu, c.mu_r);
    // Rolling freely it would move 5/7 g sin(th) (0.25^2 - 0.05^2) / 2 in the window (0.05 m at 15 deg) and reach
    // 5/7 g sin(th) 0.25 s (0.45 m/s). What is left is the start-up rocking on the rolling spring, which the
    // contact's shear dashpot damps out (about 1e-6 m/s by t = 0.05 s).
    const double free_speed = 5.0 / 7.0 * g * std::sin(th) * 0.25;
    std::printf("incline %.0f deg, mu_r %.2f > tan = %.3f: a = %.2e, moved %.2e m, top speed %.2e m/s (rolling freely %.3f)\n",
                c.deg, c.mu_r, std::tan(th), r.accel, r.travelled, r.max_speed, free_speed);
    CHECK(std::abs(r.accel) < 1e-3 * g * std::sin(th));
    CHECK(r.travelled < 1e-7);
    CHECK(r.max_speed < 1e-4 * free_speed);
  }
}

namespace {

// Two equal balls pressed together along x, positions held, spinning like two gears: omega_A = -Omega z,
// omega_B = +Omega z. Their contact points move together (no shear), and B rolls on A at 2 Omega.
struct GearPair {
  dem::System sys;
  std::size_t a, b;
  double fn, rbar, kr;
};

GearPair gear_pair(double mu_r) {
  const double R = 0.01, U = 1e-4, k = 1e5;
  dem::SimulationSpec s = basic_spec(k, k, 0.0);  // no sliding friction: any shear would slip away
  s.materials[0].rolling_friction = mu_r;
  GearPair g{dem::System(s), 0, 0, 0, 0, 0};
  g.a = g.sys.particles.add(0, {0, 0, 0}, R, 2000, 0);
  g.b = g.sys.particles.add(1, {2 * R - U, 0, 0}, R, 2000, 0);
  g.sys.invalidate_neighbors();
  g.sys.set_dt(1e-5);
  const double Ux = 2 * R - dem::norm(g.sys.particles.x[g.b] - g.sys.particles.x[g.a]);
  g.fn = dem::in_series(k, k) * Ux;
  g.rbar = R * R / (R + R);
  g.kr = dem::in_series(k, k) * g.rbar * g.rbar;  // k_r = k_s R_bar^2
  return g;
}

}  // namespace

TEST_CASE("Rolling moment of a ball pair opposes the relative rolling, grows as k_r dtheta, stays at mu_r R_bar F_n",
          "[rolling][history]") {
  const double Omega = 10.0, mu_r = 0.2;
  GearPair g = gear_pair(mu_r);
  dem::System& sys = g.sys;
  const double dt = sys.dt(), dtheta = 2.0 * Omega * dt;  // (omega_B - omega_A) dt
  const double m_max = mu_r * g.rbar * g.fn;
  const double n_elastic = m_max / (g.kr * dtheta);  // calls until the limit: 20 here
  REQUIRE(n_elastic == Approx(20.0).epsilon(1e-3));
  set_spin(sys, g.a, {0, 0, -Omega});
  set_spin(sys, g.b, {0, 0, Omega});
  // Each force evaluation is one increment (the positions and spins are not advanced).
  for (int k = 1; k <= 40; ++k) {
    sys.compute_forces();
    const Vec3 mr = sys.ball_pairs().state[0].rolling_moment;
    const double want = std::min(double(k) * g.kr * dtheta, m_max);
    INFO("call " << k);
    CHECK(dem::norm(mr) == Approx(want).epsilon(1e-9));
    CHECK(mr.z < 0.0);  // on B, against B's rolling (+z) relative to A
    CHECK(std::abs(mr.x) + std::abs(mr.y) == 0.0);
    CHECK(dem::norm(sys.ball_pairs().state[0].shear_force) == 0.0);  // pure rolling: no shear
    // B gets +M_r, A gets -M_r, and nothing else (the normal force has no moment arm).
    CHECK(dem::norm(sys.particles.moment[g.b] - mr) < 1e-15);
    CHECK(dem::norm(sys.particles.moment[g.a] + mr) < 1e-15);
  }
  std::printf("gear pair: M_r after 40 increments %.6e N m (limit mu_r R_bar F_n = %.6e), k_r = %.4e N m/rad\n",
              dem::norm(sys.ball_pairs().state[0].rolling_moment), m_max, g.kr);
  // Energy: the spring holds m_max^2 / (2 k_r); the 20 increments at the limit each dissipated m_max dtheta.
  const dem::EnergyReport e = sys.energy();
  const double U = 2 * 0.01 - dem::norm(sys.particles.x[g.b] - sys.particles.x[g.a]);
  CHECK(e.strain_contacts == Approx(0.5 * g.fn * U + 0.5 * m_max * m_max / g.kr).epsilon(1e-9));
  CHECK(e.acc.friction == Approx((40.0 - n_elastic) * m_max * dtheta).epsilon(1e-6));
  // History: spinning back unloads the spring elastically, by k_r dtheta per increment, from the limit.
  set_spin(sys, g.a, {0, 0, Omega});
  set_spin(sys, g.b, {0, 0, -Omega});
  for (int k = 1; k <= 30; ++k) {
    sys.compute_forces();
    const double mz = sys.ball_pairs().state[0].rolling_moment.z;
    INFO("reverse call " << k);
    CHECK(mz == Approx(std::min(-m_max + double(k) * g.kr * dtheta, m_max)).margin(1e-12));
  }
  // A spin about the contact normal (twist) meets no resistance.
  GearPair t = gear_pair(mu_r);
  set_spin(t.sys, t.b, {Omega, 0, 0});
  for (int k = 0; k < 5; ++k) t.sys.compute_forces();
  CHECK(dem::norm(t.sys.ball_pairs().state[0].rolling_moment) == 0.0);
}

TEST_CASE("Rolling moment at a wall opposes the ball's spin relative to the wall's, and is a couple on the wall",
          "[rolling][history][walls]") {
  const double R = 0.01, U = 1e-4, k = 1e5, mu_r = 0.2, Omega = 10.0, dt = 1e-5;
  auto make = [&](double wall_spin) {
    dem::SimulationSpec s = basic_spec(k, k, 0.0);
    s.materials[0].rolling_friction = mu_r;
    s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, k, k, 0.0));
    s.walls[0].motion.angular_rate = wall_spin;  // about y through the origin, under the ball
    s.walls[0].motion.axis = {0, 1, 0};
    dem::System sys(s);
    sys.particles.add(0, {0, 0, R - U}, R, 2000, 0);
    sys.set_time(1e-9);  // the wall spins from t > 0; at 1e-9 s it has turned by a negligible 1e-8 rad
    sys.invalidate_neighbors();
    sys.set_dt(dt);
    return sys;
  };
  const double fn = dem::in_series(k, k) * U, kr = dem::in_series(k, k) * R * R, m_max = mu_r * R * fn;
  {  // A still wall, the ball spinning about y: the couple on the ball is along -y, k_r Omega dt per increment.
    dem::System sys = make(0.0);
    set_spin(sys, 0, {0, Omega, 0});
    for (int n = 1; n <= 30; ++n) {
      sys.compute_forces();
      const double want = std::min(double(n) * kr * Omega * dt, m_max);
      INFO("call " << n);
      CHECK(-sys.particles.moment[0].y == Approx(want).epsilon(1e-6));
      CHECK(sys.wall_load(0).moment_about({0, 0, -0.5 * U}, {0, 1, 0}) == Approx(want).epsilon(1e-6));  // +M_r on the wall
    }
    std::printf("ball on a still wall: couple %.6e N m (limit %.6e)\n", -sys.particles.moment[0].y, m_max);
  }
  {  // The wall spinning with the ball: no relative rotation, no moment.
    dem::System sys = make(Omega);
    set_spin(sys, 0, {0, Omega, 0});
    for (int n = 0; n < 10; ++n) sys.compute_forces();
    CHECK(dem::norm(sys.wall_pairs().state[0].rolling_moment) == 0.0);
  }
  {  // The wall spinning under a ball at rest drags the ball's spin along (+y), and works on it through the
     // couple: -M_r . omega_wall dt per increment, sum_n n k_r (Omega dt)^2 before the limit.
    dem::System sys = make(Omega);
    for (int n = 1; n <= 10; ++n) sys.compute_forces();
    CHECK(sys.particles.moment[0].y == Approx(10.0 * kr * Omega * dt).epsilon(1e-6));
    CHECK(sys.accumulators().wall_work[0] == Approx(55.0 * kr * Omega * Omega * dt * dt).epsilon(1e-6));
  }
}

TEST_CASE("Rolling friction of a pair: the smaller of the balls'; at a wall the smaller of ball and wall, or the ball's",
          "[rolling][materials]") {
  dem::MaterialSpec a = material("a", 2000, 1e5, 1e5, 0.5), b = material("b", 2000, 1e5, 1e5, 0.5);
  a.rolling_friction = 0.3;
  b.rolling_friction = 0.1;
  const dem::MaterialTable t({a, b});
  CHECK(t.ball_ball(0, 1).rolling_friction == 0.1);
  CHECK(t.ball_ball(1, 0).rolling_friction == 0.1);
  CHECK(t.ball_ball(0, 0).rolling_friction == 0.3);
  auto wall = [](std::optional<double> mu_r) {
    dem::WallSpec w;
    w.kn = w.ks = 1e6;
    w.friction = 0.5;
    w.rolling_friction = mu_r;
    return w;
  };
  CHECK(t.ball_wall(0, wall(std::nullopt)).rolling_friction == 0.3);
  CHECK(t.ball_wall(0, wall(0.2)).rolling_friction == 0.2);
  CHECK(t.ball_wall(1, wall(0.2)).rolling_friction == 0.1);
  CHECK(t.ball_wall(0, wall(0.0)).rolling_friction == 0.0);
}

TEST_CASE("Sliding friction at a wall: the smaller of ball and wall, or the wall's own under friction_rule = wall",
          "[materials]") {
  const dem::MaterialTable t({material("soil", 2000, 1e5, 1e5, 1.3)});
  dem::WallSpec steel;
  steel.kn = steel.ks = 1e8;
  steel.friction = 1.5;
  CHECK(t.ball_wall(0, steel).friction == 1.3);  // PFC's rule (A.7.11): the ball's 1.3 caps the steel's 1.5
  steel.friction_rule = dem::WallFrictionRule::Wall;
  CHECK(t.ball_wall(0, steel).friction == 1.5);  // the soil-steel pair's own coefficient
  steel.friction = 0.4;
  CHECK(t.ball_wall(0, steel).friction == 0.4);
  CHECK(t.ball_wall(0, steel).kn == Approx(1e5 * 1e8 / (1e5 + 1e8)));  // stiffnesses in series either way (A.7.1)
}

TEST_CASE("Rolling resistance stiffens the rotational degrees of freedom of the critical step by k_r (1 - n_c^2)",
          "[rolling][timestep]") {
  // Two balls touching along x: each ball's rotational stiffness about y and z is R^2 k_s (the shear spring, A.5.4)
  // plus k_r = k_s R_bar^2 = k_s R^2 / 4; I = 2/5 m R^2, so dt_rot = sqrt(I / (1.25 R^2 k_s)). The translational
  // k_n = 5e4 gives sqrt(m / k_n), larger.
  for (double mu_r : {0.0, 0.2}) {
    GearPair g = gear_pair(mu_r);
    const double m = g.sys.particles.mass[0], I = g.sys.particles.inertia[0], R = 0.01, ks = 5e4;
    const double want = std::sqrt(I / (R * R * ks + (mu_r > 0.0 ? g.kr : 0.0)));
    REQUIRE(want < std::sqrt(m / ks));
    CHECK(g.sys.critical_time_step() == Approx(want).epsilon(1e-12));
  }
}
