// Bonds: parallel-bond stiffnesses (A.7.14-A.7.17) and strengths (A.7.22-A.7.23) between two balls across a
// gap, so that only the bond acts; contact bonds (A.7.3): tension up to the normal strength, no slip up to
// the shear strength, Coulomb slip once broken. Positions are driven kinematically (kFixTranslation and
// kFixSpin hold each ball's velocity and spin at the values set).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "core/parallel_bond.hpp"
#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

namespace {

constexpr double kR = 0.01, kGap = 0.001, kDt = 1e-5;
constexpr double kKn = 1e9, kKs = 5e8, kLambda = 0.5;  // Pa/m
constexpr double kRb = kLambda * kR;                     // bond radius R-bar
const double kA = kPi * kRb * kRb, kI = 0.25 * kPi * kRb * kRb * kRb * kRb, kJ = 0.5 * kPi * kRb * kRb * kRb * kRb;

struct BondPair {
  dem::System sys;
  std::size_t a, b;
};

// Two balls along x with a gap, parallel-bonded, both held kinematically: A with (va, wa), B with (vb, wb).
BondPair bonded(double sigma_c, double tau_c, const Vec3& va, const Vec3& wa, const Vec3& vb, const Vec3& wb) {
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  s.skin = 0.003;
  dem::ParallelBondSpec pb;
  pb.kn = kKn;
  pb.ks = kKs;
  pb.normal_strength = sigma_c;
  pb.shear_strength = tau_c;
  pb.radius_multiplier = kLambda;
  s.bonds.parallel = pb;
  s.bonds.install_gap = 2 * kGap;
  BondPair p{dem::System(s), 0, 0};
  p.a = p.sys.particles.add(0, {0, 0, 0}, kR, 2000, 0);
  p.b = p.sys.particles.add(1, {2 * kR + kGap, 0, 0}, kR, 2000, 0);
  for (std::size_t i : {p.a, p.b}) p.sys.particles.flags[i] |= dem::kFixTranslation | dem::kFixSpin;
  set_velocity(p.sys, p.a, va);
  set_spin(p.sys, p.a, wa);
  set_velocity(p.sys, p.b, vb);
  set_spin(p.sys, p.b, wb);
  p.sys.invalidate_neighbors();
  p.sys.set_dt(kDt);
  REQUIRE(p.sys.install_bonds() == 1);
  return p;
}

// Runs n steps, then evaluates the forces at the final positions (the bond then holds the whole motion).
void drive(BondPair& p, int n) {
  p.sys.run_steps(n);
  p.sys.compute_forces();
}

}  // namespace

TEST_CASE("Parallel bond section: A = pi R^2, I = pi R^4 / 4, J = pi R^4 / 2", "[bonds][parallel]") {
  const dem::BondSection c = dem::bond_section(kR, 1.5 * kR, kLambda);
  CHECK(c.radius == Approx(kRb).epsilon(1e-15));
  CHECK(c.area == Approx(kA).epsilon(1e-15));
  CHECK(c.inertia == Approx(kI).epsilon(1e-15));
  CHECK(c.polar == Approx(kJ).epsilon(1e-15));
}

TEST_CASE("Parallel bond stiffness: axial kn A, shear ks A, bending kn I, twisting ks J", "[bonds][parallel]") {
  const double u = 1e-3, w = 0.05;  // 1e-8 m or 5e-7 rad a step
  const int n = 1000;
  SECTION("axial: F = -kn A delta along n") {
    BondPair p = bonded(1e30, 1e30, {}, {}, {u, 0, 0}, {});
    drive(p, n);
    const double delta = p.sys.particles.x[p.b].x - (2 * kR + kGap);
    REQUIRE(delta == Approx(n * u * kDt).epsilon(1e-9));
    const Vec3 f = p.sys.particles.force[p.b];
    std::printf("axial: F %.6e, -kn A delta %.6e\n", f.x, -kKn * kA * delta);
    CHECK(f.x == Approx(-kKn * kA * delta).epsilon(1e-9));
    CHECK(std::abs(f.y) + std::abs(f.z) < 1e-12 * std::abs(f.x));
    CHECK(dem::norm(p.sys.particles.force[p.a] + f) < 1e-15 * std::abs(f.x));
    CHECK(dem::norm(p.sys.particles.moment[p.b]) < 1e-15 * std::abs(f.x));
  }
  SECTION("shear: F = -ks A delta across n, moment rb x F") {
    BondPair p = bonded(1e30, 1e30, {}, {}, {0, u, 0}, {});
    drive(p, n);
    const double delta = p.sys.particles.x[p.b].y;
    const Vec3 f = p.sys.particles.force[p.b];
    std::printf("shear: F %.6e, -ks A delta %.6e (normal part %.3e)\n", f.y, -kKs * kA * delta, f.x);
    CHECK(f.y == Approx(-kKs * kA * delta).epsilon(1e-6));  // the normal has tilted by delta / d = 5e-4
    // The bond force acts at the contact point, mid-gap: moment rb x F on B, no bending (no relative rotation).
    const Vec3 rb = -(kR + 0.5 * kGap) * dem::normalized(p.sys.particles.x[p.b] - p.sys.particles.x[p.a]);
    CHECK(dem::norm(p.sys.particles.moment[p.b] - dem::cross(rb, f)) < 1e-6 * dem::norm(dem::cross(rb, f)));
    REQUIRE(p.sys.bonds().size() == 1);
    CHECK(dem::norm(p.sys.bonds().state[0].bend_moment) == 0.0);
  }
  SECTION("bending: M = -kn I theta, theta the relative rotation across n") {
    BondPair p = bonded(1e30, 1e30, {}, {0, -w, 0}, {}, {0, w, 0});  // counter-rotation: no relative shear motion
    drive(p, n);
    const double theta = 2 * w * n * kDt;
    const Vec3 m = p.sys.particles.moment[p.b];
    std::printf("bending: M %.6e, -kn I theta %.6e\n", m.y, -kKn * kI * theta);
    CHECK(m.y == Approx(-kKn * kI * theta).epsilon(1e-9));
    CHECK(dem::norm(p.sys.particles.force[p.b]) < 1e-9 * kKn * kA * theta * kR);
    CHECK(dem::norm(p.sys.particles.moment[p.a] + m) < 1e-12 * std::abs(m.y));
  }
  SECTION("twisting: M = -ks J theta, theta the relative rotation about n") {
    BondPair p = bonded(1e30, 1e30, {}, {-w, 0, 0}, {}, {w, 0, 0});
    drive(p, n);
    const double theta = 2 * w * n * kDt;
    const Vec3 m = p.sys.particles.moment[p.b];
    std::printf("twisting: M %.6e, -ks J theta %.6e\n", m.x, -kKs * kJ * theta);
    CHECK(m.x == Approx(-kKs * kJ * theta).epsilon(1e-9));
    CHECK(std::abs(m.y) + std::abs(m.z) < 1e-12 * std::abs(m.x));
  }
}

TEST_CASE("A parallel bond stretched far past the neighbour skin keeps its pair in the list and still acts",
          "[bonds][parallel]") {
  // B moves away at 1 m/s for 700 steps: 7 mm, more than twice the 3 mm skin, so the grid no longer finds the pair and the
  // lists are rebuilt on the way; the bond's pair is kept (the pass over the pairs computes the bond).
  BondPair p = bonded(1e30, 1e30, {}, {}, {1.0, 0, 0}, {});
  drive(p, 700);
  const double delta = p.sys.particles.x[p.b].x - (2 * kR + kGap);
  REQUIRE(delta > 2 * 0.003);
  CHECK(p.sys.counters().rebuilds > 1);
  REQUIRE(p.sys.bonds().size() == 1);
  REQUIRE(p.sys.ball_pairs().size() == 1);  // the bond's pair, though beyond the skin
  CHECK(p.sys.particles.force[p.b].x == Approx(-kKn * kA * delta).epsilon(1e-9));
  CHECK(dem::norm(p.sys.particles.force[p.a] + p.sys.particles.force[p.b]) < 1e-15 * kKn * kA * delta);
}

TEST_CASE("Bonds stretched past the skin on either side of a bond the grid finds keep the list in key order",
          "[bonds][parallel]") {
  // A (gid 0) is bonded to B (gid 1, +x), C (gid 2, +y) and D (gid 3, -x). B and D move away at 1 m/s for 700 steps,
  // 7 mm, past the 3 mm skin; C stays. A's row then holds a stretched bond before and after the one the grid finds,
  // and each must sit at its key's place, linked to its bond, which still acts.
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  s.skin = 0.003;
  dem::ParallelBondSpec pb;
  pb.kn = kKn;
  pb.ks = kKs;
  pb.normal_strength = 1e30;
  pb.shear_strength = 1e30;
  pb.radius_multiplier = kLambda;
  s.bonds.parallel = pb;
  s.bonds.install_gap = 2 * kGap;
  dem::System sys(s);
  const double d0 = 2 * kR + kGap;
  const std::size_t a = sys.particles.add(0, {0, 0, 0}, kR, 2000, 0);
  const std::size_t b = sys.particles.add(1, {d0, 0, 0}, kR, 2000, 0);
  const std::size_t c = sys.particles.add(2, {0, d0, 0}, kR, 2000, 0);
  const std::size_t d = sys.particles.add(3, {-d0, 0, 0}, kR, 2000, 0);
  for (std::size_t i : {a, b, c, d}) sys.particles.flags[i] |= dem::kFixTranslation | dem::kFixSpin;
  set_velocity(sys, b, {1.0, 0, 0});
  set_velocity(sys, d, {-1.0, 0, 0});
  sys.invalidate_neighbors();
  sys.set_dt(kDt);
  REQUIRE(sys.install_bonds() == 3);
  sys.run_steps(700);
  sys.compute_forces();
  CHECK(sys.counters().rebuilds > 1);
  const dem::BallPairs& pairs = sys.ball_pairs();
  REQUIRE(pairs.size() == 3);
  for (std::size_t k = 0; k < 3; ++k) {
    CHECK(pairs.key[k].lo == 0);
    CHECK(pairs.key[k].hi == k + 1);
    CHECK(pairs.bond[k] == static_cast<std::int32_t>(k));  // bonds are sorted by key as well
  }
  const double delta_b = sys.particles.x[b].x - d0, delta_d = -sys.particles.x[d].x - d0;
  REQUIRE(delta_b > 2 * 0.003);
  REQUIRE(delta_d > 2 * 0.003);
  CHECK(sys.particles.force[b].x == Approx(-kKn * kA * delta_b).epsilon(1e-9));
  CHECK(sys.particles.force[d].x == Approx(kKn * kA * delta_d).epsilon(1e-9));
  CHECK(dem::norm(sys.particles.force[c]) == 0.0);  // C did not move: its bond carries nothing
}

TEST_CASE("A new parallel bond is stress-free at the positions where it was installed", "[bonds][parallel]") {
  // The balls move apart when the bond forms: the first force pass must not count the step before.
  BondPair p = bonded(1e30, 1e30, {-0.1, 0.02, 0}, {0, 0, 3.0}, {0.1, 0, -0.05}, {1.0, 0, 0});
  p.sys.compute_forces();
  CHECK(dem::norm(p.sys.particles.force[p.b]) == 0.0);
  CHECK(dem::norm(p.sys.particles.moment[p.b]) == 0.0);
}

namespace {

// Drives the pair until the bond breaks; returns the step (1-based) at which it broke, or -1.
int steps_to_break(BondPair& p, int max_steps) {
  for (int k = 1; k <= max_steps; ++k) {
    p.sys.step();
    if (p.sys.intact_parallel_bonds() == 0) return k;
  }
  return -1;
}

}  // namespace

TEST_CASE("Parallel bond breaks on the first step its stress exceeds the strength, not before", "[bonds][parallel][strength]") {
  // The force pass of step k sees the relative motion of k - 1 steps (the pass of step 1 installs the bond's
  // reference), so a stress growing by s a step is (k - 1) s there. Strengths of (K + 1/2) s break at step K + 2.
  const double u = 1e-3, w = 0.05;
  const int K = 200;
  struct Case {
    const char* name;
    Vec3 vb, wa, wb;
    double sigma_per_step, tau_per_step;  // closed forms of (A.7.22), (A.7.23) per step of motion
    bool by_normal;
  };
  const Case cases[] = {
      {"tension", {u, 0, 0}, {}, {}, kKn * u * kDt, 0.0, true},
      {"tension and bending", {u, 0, 0}, {0, 0, -w}, {0, 0, w}, kKn * (u + 2 * w * kRb) * kDt, 0.0, true},
      {"shear", {0, 0, u}, {}, {}, 0.0, kKs * u * kDt, false},
      {"shear and twisting", {0, 0, u}, {-w, 0, 0}, {w, 0, 0}, 0.0, kKs * (u + 2 * w * kRb) * kDt, false},
  };
  for (const Case& c : cases) {
    const double strength = (K + 0.5) * (c.by_normal ? c.sigma_per_step : c.tau_per_step);
    BondPair p = c.by_normal ? bonded(strength, 1e30, {}, c.wa, c.vb, c.wb) : bonded(1e30, strength, {}, c.wa, c.vb, c.wb);
    // Up to step K + 1 the stress is at most K s < strength: intact, and the force on B is the full bond force.
    p.sys.run_steps(K + 1);
    REQUIRE(p.sys.intact_parallel_bonds() == 1);
    const dem::ParallelBondState st = p.sys.bonds().state[0];
    const dem::BondStress stress = dem::bond_stress(st, dem::bond_section(kR, kR, kLambda));
    const double got = c.by_normal ? stress.sigma_max : stress.tau_max;
    const double want = K * (c.by_normal ? c.sigma_per_step : c.tau_per_step);
    INFO(c.name);
    CHECK(got == Approx(want).epsilon(1e-5));
    CHECK(dem::norm(p.sys.particles.force[p.b]) > 0.0);
    const int k = steps_to_break(p, 10);
    std::printf("%s: broke at step %d (closed form %d); stress at step %d: %.6e (closed form %.6e)\n", c.name,
                k < 0 ? -1 : K + 1 + k, K + 2, K + 1, got, want);
    CHECK(K + 1 + k == K + 2);
    CHECK(p.sys.counters().broken_parallel == 1);
    // From the step it broke on, the bond transmits nothing.
    CHECK(dem::norm(p.sys.particles.force[p.b]) == 0.0);
    CHECK(dem::norm(p.sys.particles.moment[p.b]) == 0.0);
    CHECK(p.sys.energy().acc.bond_released > 0.0);
  }
}

TEST_CASE("install_bonds bonds every pair up to install_gap, also beyond the neighbour skin", "[bonds][install]") {
  dem::SimulationSpec s = basic_spec();
  s.skin = 0.001;
  dem::ParallelBondSpec pb;
  pb.kn = kKn;
  pb.ks = kKs;
  pb.normal_strength = pb.shear_strength = 1e30;
  s.bonds.parallel = pb;
  s.bonds.install_gap = 0.004;
  dem::System sys(s);
  // Gaps 0.0005 (inside the skin), 0.003 (beyond the skin, inside the install gap) and 0.005 (beyond both).
  sys.particles.add(0, {0, 0, 0}, kR, 2000, 0);
  sys.particles.add(1, {2 * kR + 0.0005, 0, 0}, kR, 2000, 0);
  sys.particles.add(2, {0, 2 * kR + 0.003, 0}, kR, 2000, 0);
  sys.particles.add(3, {0, 0, 2 * kR + 0.005}, kR, 2000, 0);
  sys.invalidate_neighbors();
  CHECK(sys.install_bonds() == 2);
  REQUIRE(sys.intact_parallel_bonds() == 2);
  CHECK(sys.bonds().key[0] == dem::PairKey{0, 1});
  CHECK(sys.bonds().key[1] == dem::PairKey{0, 2});
}

namespace {

struct ContactPair {
  dem::System sys;
  std::size_t a, b;
};

// Two touching balls (overlap U0) along x with a contact bond, B driven at vb, A held still.
ContactPair contact_bonded(double U0, double fn_c, double fs_c, const Vec3& vb) {
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 0.5);
  dem::ContactBondSpec cb;
  cb.normal_strength = fn_c;
  cb.shear_strength = fs_c;
  s.bonds.contact = cb;
  s.bonds.install_gap = 0.0;
  ContactPair p{dem::System(s), 0, 0};
  p.a = p.sys.particles.add(0, {0, 0, 0}, kR, 2000, 0);
  p.b = p.sys.particles.add(1, {2 * kR - U0, 0, 0}, kR, 2000, 0);
  for (std::size_t i : {p.a, p.b}) p.sys.particles.flags[i] |= dem::kFixTranslation | dem::kFixSpin;
  set_velocity(p.sys, p.b, vb);
  p.sys.invalidate_neighbors();
  p.sys.set_dt(kDt);
  REQUIRE(p.sys.install_bonds() == 1);
  REQUIRE(p.sys.intact_contact_bonds() == 1);
  return p;
}

}  // namespace

TEST_CASE("Contact bond holds tension up to its normal strength, then breaks and lets go", "[bonds][contact]") {
  // B is pulled away at u: the force pass of step k sees the overlap U0 - (k - 1) u dt, F^n = K U (A.3.6).
  const double K = dem::in_series(1e5, 1e5), U0 = 1e-6, u = 1e-3;
  const int Kb = 300;
  const double fn_c = K * ((Kb + 0.5) * u * kDt - U0);  // broken when (k - 1) u dt - U0 > fn_c / K: step Kb + 2
  ContactPair p = contact_bonded(U0, fn_c, 1e30, {u, 0, 0});
  p.sys.run_steps(Kb + 1);
  REQUIRE(p.sys.intact_contact_bonds() == 1);
  const double tension = -p.sys.particles.force[p.b].x;  // pulls B back towards A
  std::printf("contact bond: tension at step %d: %.6e N (closed form %.6e), strength %.6e\n", Kb + 1, tension,
              K * (Kb * u * kDt - U0), fn_c);
  CHECK(tension == Approx(K * (Kb * u * kDt - U0)).epsilon(1e-6));
  CHECK(tension > 0.99 * fn_c);
  p.sys.step();
  CHECK(p.sys.intact_contact_bonds() == 0);
  CHECK(p.sys.counters().broken_contact == 1);
  CHECK(dem::norm(p.sys.particles.force[p.b]) == 0.0);
  p.sys.run_steps(10);
  CHECK(dem::norm(p.sys.particles.force[p.b]) == 0.0);  // no tension once broken
  CHECK(p.sys.active_contacts() == 0);
}

TEST_CASE("Contact bond holds shear beyond Coulomb up to its shear strength; once broken, slip returns", "[bonds][contact]") {
  const double K = dem::in_series(1e5, 1e5), U0 = 1e-6, u = 1e-3, mu = 0.5;
  // The contact exists from the first pass, so the shear force after step k is k ks u dt (A.3.13-A.3.15).
  const int Kb = 600;
  const double fs_c = (Kb + 0.5) * K * u * kDt;  // first exceeded at step Kb + 1
  REQUIRE(fs_c > 2.0 * mu * K * U0);            // well above the Coulomb limit
  ContactPair p = contact_bonded(U0, 1e30, fs_c, {0, u, 0});
  p.sys.run_steps(Kb);
  REQUIRE(p.sys.intact_contact_bonds() == 1);
  REQUIRE(p.sys.ball_pairs().size() == 1);
  const double fs = dem::norm(p.sys.ball_pairs().state[0].shear_force);
  const double fn = p.sys.particles.force[p.b].x;
  std::printf("contact bond: shear at step %d: %.6e N (closed form %.6e), Coulomb limit %.6e, strength %.6e\n", Kb, fs,
              Kb * K * u * kDt, mu * fn, fs_c);
  CHECK(fs == Approx(Kb * K * u * kDt).epsilon(1e-6));
  CHECK(fs > 1.9 * mu * fn);  // no slip while bonded
  p.sys.step();
  CHECK(p.sys.intact_contact_bonds() == 0);
  CHECK(p.sys.counters().broken_contact == 1);
  for (int k = 0; k < 50; ++k) {
    p.sys.step();
    const dem::ContactState& st = p.sys.ball_pairs().state[0];
    const Vec3 xb_t = p.sys.particles.x[p.b] - kDt * p.sys.particles.v[p.b];  // where the force pass saw B
    const double U = 2 * kR - dem::norm(xb_t - p.sys.particles.x[p.a]);
    INFO("step " << k);
    REQUIRE((st.flags & dem::kSliding) != 0);
    CHECK(dem::norm(st.shear_force) == Approx(mu * K * U).epsilon(1e-9));  // Coulomb: |F^s| = mu F^n (A.7.11)
  }
}
