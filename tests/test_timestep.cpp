// Critical time step (A.5.1-A.5.4, A.6.11-A.6.12): the estimate against the closed form for single contacts
// and bonds, and the stability it promises: a run at 0.5x the estimate is stable, at 2.5x it blows up.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "core/fixed_sum.hpp"
#include "core/parallel_bond.hpp"
#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

namespace {

// (A.5.2)-(A.5.4) for one ball with one spring pair (kn, ks) along unit n at arm r, plus optionally a bond.
double ball_step(double m, double I, const Vec3& n, double kn, double ks, double r, double bond_kn = 0.0,
                 double bond_ks = 0.0, const dem::BondSection* b = nullptr) {
  double dt = 1e300;
  for (int c = 0; c < 3; ++c) {
    const double n2 = n[c] * n[c];
    double kt = kn * n2 + ks * (1.0 - n2);      // k^s + (k^n - k^s) n^2
    double kr = r * r * ks * (1.0 - n2);
    if (b) {
      kt += b->area * (bond_kn * n2 + bond_ks * (1.0 - n2));
      kr += b->area * r * r * bond_ks * (1.0 - n2) + (b->polar * bond_ks - b->inertia * bond_kn) * n2 + b->inertia * bond_kn;
    }
    if (kt > 0) dt = std::min(dt, std::sqrt(m / kt));
    if (kr > 0) dt = std::min(dt, std::sqrt(I / kr));
  }
  return dt;
}

}  // namespace

TEST_CASE("Critical step of one ball on a wall: sqrt(m/k) per degree of freedom (A.5.2-A.5.4)", "[timestep]") {
  const double R = 0.01;
  SECTION("kn = ks: the rotation about the wall's tangents limits, sqrt(2/5 m / k)") {
    dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
    s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e5, 1e5, 0.5));
    dem::System sys(s);
    sys.particles.add(0, {0, 0, R - 1e-5}, R, 2000, 0);
    sys.invalidate_neighbors();
    const double m = sphere_mass(2000, R), k = dem::in_series(1e5, 1e5);
    std::printf("ball on wall, kn = ks: estimate %.6e, sqrt(m/k) %.6e, sqrt(2/5 m/k) %.6e\n", sys.critical_time_step(),
                std::sqrt(m / k), std::sqrt(0.4 * m / k));
    CHECK(sys.critical_time_step() == Approx(std::sqrt(0.4 * m / k)).epsilon(1e-12));
  }
  SECTION("ks << kn: the normal spring limits, sqrt(m / kn)") {
    dem::SimulationSpec s = basic_spec(1e5, 100, 0.5);
    s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e5, 100, 0.5));
    dem::System sys(s);
    sys.particles.add(0, {0, 0, R - 1e-5}, R, 2000, 0);
    sys.invalidate_neighbors();
    const double m = sphere_mass(2000, R), kn = dem::in_series(1e5, 1e5);
    CHECK(sys.critical_time_step() == Approx(std::sqrt(m / kn)).epsilon(1e-12));
  }
  SECTION("a free ball: one contact with its own material is assumed, sqrt(m / max(kn, ks))") {
    dem::SimulationSpec s = basic_spec(3e4, 7e4, 0.5);
    dem::System sys(s);
    sys.particles.add(0, {0, 0, 0}, R, 2000, 0);
    sys.invalidate_neighbors();
    CHECK(sys.critical_time_step() == Approx(std::sqrt(sphere_mass(2000, R) / 7e4)).epsilon(1e-12));
  }
}

TEST_CASE("The wall term of the step depends on where the balls are, not on when the lists were built", "[timestep]") {
  // A ball 0.9 skin beyond touching a stiff wall counts the wall's springs (it may reach the wall before the next
  // estimate). Moved 0.45 skin further out it no longer does, though the lists built before the move still hold it
  // (its motion is below half the skin, so they are not rebuilt): the same state must give the step of a system
  // whose lists were built after the move. Re-partitioning rebuilds lists on some rank counts and not on others,
  // so a step that depended on the lists' age differed between 1 and 2 ranks (a direct shear deck, step 15200).
  const double R = 0.01;
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 0.5));
  const Vec3 near{0, 0, R + 0.9 * s.skin}, far{0, 0, R + 1.35 * s.skin};
  dem::System moved(s);
  moved.particles.add(0, near, R, 2000, 0);
  moved.invalidate_neighbors();
  const double dt_near = moved.critical_time_step();  // builds the lists with the ball near the wall
  moved.particles.x[0] = far;
  const double dt_moved = moved.critical_time_step();
  dem::System fresh(s);
  fresh.particles.add(0, far, R, 2000, 0);
  fresh.invalidate_neighbors();
  const double dt_fresh = fresh.critical_time_step();
  const double m = sphere_mass(2000, R);
  std::printf("ball near a wall: step %.6e; moved out %.6e; lists built after the move %.6e; free ball %.6e\n", dt_near,
              dt_moved, dt_fresh, std::sqrt(m / 1e5));
  CHECK(dt_near == Approx(std::sqrt(0.4 * m / dem::in_series(1e5, 1e8))).epsilon(1e-12));  // the wall counted
  CHECK(dt_fresh == Approx(std::sqrt(m / 1e5)).epsilon(1e-12));
  CHECK(dt_moved == dt_fresh);
}

TEST_CASE("Critical step of a skew ball-ball contact and a parallel bond, reduced for viscous damping", "[timestep]") {
  const double RA = 0.01, RB = 0.014;
  const Vec3 n = dem::normalized({1, 2, 2});
  dem::SimulationSpec s = basic_spec(2e5, 6e4, 0.5);
  dem::ParallelBondSpec pb;
  pb.kn = 2e9;
  pb.ks = 7e8;
  pb.normal_strength = pb.shear_strength = 1e30;
  pb.radius_multiplier = 0.6;
  for (bool bond : {false, true}) {
    for (double beta : {0.0, 0.3}) {
      dem::SimulationSpec sp = s;
      if (bond) sp.bonds.parallel = pb;
      sp.bonds.install_gap = 0.0;
      sp.damping.viscous_normal = beta;
      dem::System sys(sp);
      const auto a = sys.particles.add(0, {0, 0, 0}, RA, 2000, 0);
      const auto b = sys.particles.add(1, (RA + RB - 2e-5) * n, RB, 2000, 0);
      sys.invalidate_neighbors();
      if (bond) REQUIRE(sys.install_bonds() == 1);
      const double kn = dem::in_series(2e5, 2e5), ks = dem::in_series(6e4, 6e4);
      const dem::BondSection c = dem::bond_section(RA, RB, 0.6);
      const dem::BondSection* cp = bond ? &c : nullptr;
      const double ma = sys.particles.mass[a], mb = sys.particles.mass[b];
      const double want0 = std::min(ball_step(ma, 0.4 * ma * RA * RA, n, kn, ks, RA, pb.kn, pb.ks, cp),
                                    ball_step(mb, 0.4 * mb * RB * RB, n, kn, ks, RB, pb.kn, pb.ks, cp));
      const double want = want0 * (std::sqrt(1 + beta * beta) - beta);  // (A.6.11-A.6.12) with lambda = beta
      std::printf("skew contact%s, beta %.1f: estimate %.6e, closed form %.6e\n", bond ? " + bond" : "", beta,
                  sys.critical_time_step(), want);
      CHECK(sys.critical_time_step() == Approx(want).epsilon(1e-12));
    }
  }
}

namespace {

// Mechanical energy of a randomly excited pair after `steps` steps at dt = factor * estimate, relative to
// its initial value; also the largest ratio seen.
struct Growth {
  double final_ratio, max_ratio;
};
Growth excited_pair(bool parallel, double factor, int steps) {
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  s.skin = 0.002;
  if (parallel) {
    dem::ParallelBondSpec pb;
    pb.kn = 1e9;
    pb.ks = 5e8;
    pb.normal_strength = pb.shear_strength = 1e30;
    s.bonds.parallel = pb;
    s.bonds.install_gap = 0.002;
  } else {
    dem::ContactBondSpec cb;  // a contact bond keeps the linear springs on in tension and stops slip
    cb.normal_strength = cb.shear_strength = 1e30;
    s.bonds.contact = cb;
    s.bonds.install_gap = 0.0;
  }
  dem::System sys(s);
  const double R = 0.01;
  const auto a = sys.particles.add(0, {0, 0, 0}, R, 2000, 0);
  const auto b = sys.particles.add(1, {parallel ? 2 * R + 0.001 : 2 * R - 1e-5, 0, 0}, R, 2000, 0);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (auto i : {a, b}) {
    set_velocity(sys, i, {0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng)});
    set_spin(sys, i, {0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng)});
  }
  sys.invalidate_neighbors();
  REQUIRE(sys.install_bonds() == 1);
  sys.set_dt(factor * sys.critical_time_step());
  const double e0 = total_mechanical(sys);
  Growth g{1.0, 1.0};
  for (int k = 0; k < steps; ++k) {
    try {
      sys.step();
      g.final_ratio = total_mechanical(sys) / e0;
    } catch (const dem::FixedSumOverflow&) {  // an energy past the exact sums' range (+-2.1e9 J): blown up
      g.final_ratio = g.max_ratio = std::numeric_limits<double>::infinity();
      break;
    }
    g.max_ratio = std::max(g.max_ratio, g.final_ratio);
    if (!std::isfinite(g.final_ratio) || g.final_ratio > 1e12) break;
  }
  return g;
}

}  // namespace

TEST_CASE("A run at 0.5x the estimated step is stable, at 2.5x it blows up", "[timestep][stability]") {
  // Spins are kept small (0.1 rad/s): a spin about the contact normal combined with shear pumps energy into an
  // incremental contact spring at a rate of order the spin itself (the stored force is turned with the mean
  // spin, A.3.8, while the force acts at the contact point), whatever the step.
  for (bool parallel : {true, false}) {
    const Growth stable = excited_pair(parallel, 0.5, 20000);
    const Growth limit = excited_pair(parallel, 1.0, 20000);
    const Growth unstable = excited_pair(parallel, 2.5, 2000);
    std::printf("%s pair: E/E0 at 0.5x the estimate: final %.4f max %.4f; at 1.0x: max %.4f; at 2.5x: %.3e within 2000 steps\n",
                parallel ? "parallel-bonded" : "contact-bonded", stable.final_ratio, stable.max_ratio, limit.max_ratio,
                unstable.max_ratio);
    CHECK(stable.max_ratio < 1.2);
    CHECK(stable.final_ratio > 0.8);
    CHECK(limit.max_ratio < 3.0);  // the estimate itself is still stable here (the limit is near 1.2x)
    CHECK(unstable.max_ratio > 1e3);
  }
}
