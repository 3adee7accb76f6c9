// Contact laws: Hertz-Mindlin normal force and shear stiffness (A.7.3-A.7.10) against the closed forms, and
// the rotation of the stored shear force with a rigidly rotating contact (A.3.7-A.3.9).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>

#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

namespace {

// Closed forms of A.7.3-A.7.4, written out here rather than taken from the engine.
double hertz_normal_force(double G, double nu, double r_eq, double U) {
  return 2.0 * G * std::sqrt(2.0 * r_eq) / (3.0 * (1.0 - nu)) * std::sqrt(U) * U;
}
double hertz_shear_stiffness(double G, double nu, double r_eq, double fn) {
  return 2.0 * std::pow(G * G * 3.0 * (1.0 - nu) * r_eq, 1.0 / 3.0) / (2.0 - nu) * std::pow(std::abs(fn), 1.0 / 3.0);
}

dem::SimulationSpec hertz_spec() {
  dem::SimulationSpec s = basic_spec();
  s.law = dem::ContactLaw::HertzMindlin;
  dem::MaterialSpec a = material("a", 2000, 0, 0, 10.0), b = material("b", 2600, 0, 0, 10.0);
  a.shear_modulus = 5e7;
  a.poisson = 0.25;
  b.shear_modulus = 1e8;
  b.poisson = 0.35;
  s.materials = {a, b};
  return s;
}

}  // namespace

TEST_CASE("Hertz-Mindlin ball-ball: normal force and shear stiffness of A.7.3-A.7.7", "[contact][hertz]") {
  const double RA = 0.01, RB = 0.015, dt = 1e-6;
  const double G = 0.5 * (5e7 + 1e8), nu = 0.5 * (0.25 + 0.35);  // (A.7.6), (A.7.7)
  const double r_eq = 2 * RA * RB / (RA + RB);                    // (A.7.5)
  for (double U : {1e-6, 1e-5, 1e-4}) {
    dem::System sys(hertz_spec());
    const Vec3 n = dem::normalized({1, 2, -2});
    const auto a = sys.particles.add(0, {0, 0, 0}, RA, 2000, 0);
    const auto b = sys.particles.add(1, (RA + RB - U) * n, RB, 2600, 1);
    // B slides across A: relative velocity with a normal part (which the shear law must ignore).
    const Vec3 vrel{0.01, 0.03, 0.02};
    set_velocity(sys, b, vrel);
    sys.invalidate_neighbors();
    sys.set_dt(dt);
    sys.compute_forces();
    const double Ux = RA + RB - dem::norm(sys.particles.x[b] - sys.particles.x[a]);  // U as rounded in the positions
    REQUIRE(Ux == Approx(U).epsilon(1e-9));
    const double fn = hertz_normal_force(G, nu, r_eq, Ux);
    const double ks = hertz_shear_stiffness(G, nu, r_eq, fn);
    const Vec3 vs = vrel - dem::dot(vrel, n) * n;
    const Vec3 want = fn * n - ks * dt * vs;  // on B: (A.3.5), (A.3.14)
    const Vec3 got = sys.particles.force[b];
    std::printf("Hertz U = %.0e: Fn %.6e (closed form %.6e), k_s %.6e (closed form %.6e)\n", U,
                dem::dot(got, n), fn, dem::norm(got - dem::dot(got, n) * n) / (dt * dem::norm(vs)), ks);
    CHECK(dem::dot(got, n) == Approx(fn).epsilon(1e-12));
    CHECK(dem::norm(got - want) < 1e-12 * dem::norm(want));
    CHECK(dem::norm(sys.particles.force[a] + got) < 1e-15 * dem::norm(want));
  }
}

TEST_CASE("Hertz-Mindlin ball-wall: the ball's radius, G and nu (A.7.8-A.7.10); strain energy 2/5 F U", "[contact][hertz]") {
  const double R = 0.012, U = 2e-5, dt = 1e-6;
  dem::SimulationSpec s = hertz_spec();
  s.walls.push_back(rectangle_wall("floor", {0, 0, 0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e9, 1e9, 10.0));
  dem::System sys(s);
  const auto b = sys.particles.add(0, {0.01, 0.02, R - U}, R, 2600, 1);
  const Vec3 v{0.02, -0.01, 0.0};
  set_velocity(sys, b, v);
  sys.invalidate_neighbors();
  sys.set_dt(dt);
  sys.step();
  const double fn = hertz_normal_force(1e8, 0.35, R, U);
  const double ks = hertz_shear_stiffness(1e8, 0.35, R, fn);
  // Force on the ball: normal push +z, shear against its sliding.
  const Vec3 want{-ks * dt * v.x, -ks * dt * v.y, fn};
  const Vec3 got = sys.particles.force[b];
  std::printf("Hertz wall: F %.6e %.6e %.6e, expected %.6e %.6e %.6e\n", got.x, got.y, got.z, want.x, want.y, want.z);
  CHECK(dem::norm(got - want) < 1e-12 * dem::norm(want));
  // The stored energy of the contact at t: normal 2/5 Fn U (the integral of c U^1.5), shear |F^s|^2 / (2 k_s).
  const dem::EnergyReport e = sys.energy();
  const double strain = 0.4 * fn * U + 0.5 * ks * dt * dt * dem::norm2(v);
  CHECK(e.strain_contacts == Approx(strain).margin(0x1p-32));  // energies are reported as fixed-point sums
}

TEST_CASE("Shear force of a rigidly rotating contact keeps its length and stays in the contact plane", "[contact][rotation]") {
  const double R = 0.01, U = 1e-4, dt = 1e-5;
  dem::SimulationSpec s = basic_spec(1e5, 1e5, 10.0);  // no slip
  dem::System sys(s);
  const Vec3 c{0.1, 0.2, 0.3}, e{1, 0, 0};
  const double d = 2 * R - U;
  const Vec3 xa0 = c - 0.5 * d * e, xb0 = c + 0.5 * d * e;
  const auto a = sys.particles.add(0, xa0, R, 2000, 0);
  const auto b = sys.particles.add(1, xb0, R, 2000, 0);
  sys.invalidate_neighbors();
  sys.set_dt(dt);
  // Build a shear force with both in-plane components by a relative tangential velocity, positions held.
  set_velocity(sys, a, {0, -0.01, -0.005});
  set_velocity(sys, b, {0, 0.01, 0.005});
  for (int k = 0; k < 100; ++k) sys.compute_forces();
  REQUIRE(sys.ball_pairs().size() == 1);
  const Vec3 f0 = sys.ball_pairs().state[0].shear_force;
  REQUIRE(dem::norm(f0) == Approx(100 * 5e4 * dt * std::sqrt(0.02 * 0.02 + 0.01 * 0.01)).epsilon(1e-12));
  // Rotate the pair rigidly about an axis through c with a component along the normal (twist) and across it.
  const double Omega = 50.0;
  const Vec3 axis = dem::normalized({0.3, 0.5, 1.0});
  const Vec3 omega = Omega * axis;
  const std::int64_t steps = std::int64_t(2.0 * kPi / (Omega * dt)) + 1;  // one full turn
  double max_len_err = 0.0, max_normal = 0.0, max_dir_err = 0.0;
  for (std::int64_t k = 1; k <= steps; ++k) {
    const double ang = Omega * double(k) * dt;
    const Vec3 xa = c + dem::rotate_about_axis(xa0 - c, axis, ang), xb = c + dem::rotate_about_axis(xb0 - c, axis, ang);
    sys.particles.x[a] = xa;
    sys.particles.x[b] = xb;
    set_velocity(sys, a, dem::cross(omega, xa - c));
    set_velocity(sys, b, dem::cross(omega, xb - c));
    set_spin(sys, a, omega);
    set_spin(sys, b, omega);
    sys.compute_forces();
    const Vec3 f = sys.ball_pairs().state[0].shear_force;
    const Vec3 n = dem::normalized(xb - xa);
    max_len_err = std::max(max_len_err, std::abs(dem::norm(f) - dem::norm(f0)) / dem::norm(f0));
    max_normal = std::max(max_normal, std::abs(dem::dot(f, n)) / dem::norm(f));
    max_dir_err = std::max(max_dir_err, dem::norm(f - dem::rotate_about_axis(f0, axis, ang)) / dem::norm(f0));
  }
  std::printf("rigid rotation over %lld steps: |F^s| rel. change %.2e, |F^s.n|/|F^s| %.2e, direction error %.2e, rebuilds %lld\n",
              static_cast<long long>(steps), max_len_err, max_normal, max_dir_err,
              static_cast<long long>(sys.counters().rebuilds));
  CHECK(max_len_err < 1e-9);
  CHECK(max_normal < 1e-12);
  // ... and it turns with the pair. The first-order rotation of (A.3.7) with a uniform rescaling drifted by
  // O(omega dt) per turn (7e-4 rad here); the exact rotation into the new plane leaves O((omega dt)^2), 4e-8 rad.
  CHECK(max_dir_err < 1e-6);
  CHECK(sys.counters().rebuilds > 1);  // the history was carried across neighbour-list rebuilds
}
