// Energy book-keeping: conservation for undamped frictionless systems (no drift, leap-frog fluctuation of
// order (omega dt)^2) and the closure of the energy balance with friction, viscous and local damping, gravity
// and a moving wall (energy.hpp).
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "physics_test_util.hpp"

using namespace dem_test;
using dem::Vec3;

namespace {

struct EnergyTrace {
  double e0 = 0.0;          // mechanical energy before the first step
  double first = 0.0;       // mean over the first 10 % of the run
  double last = 0.0;        // mean over the last 10 %
  double fluctuation = 0.0; // root-mean-square deviation from the run's mean, relative to e0
  double max_dev = 0.0;     // largest |E - mean| / e0
};

template <class Setup>
EnergyTrace trace_energy(Setup&& setup, double dt_scale, std::int64_t steps) {
  dem::System sys = setup();
  sys.invalidate_neighbors();
  sys.set_dt(dt_scale);
  EnergyTrace t;
  t.e0 = total_mechanical(sys);
  std::vector<double> e(static_cast<std::size_t>(steps));
  for (std::int64_t k = 0; k < steps; ++k) {
    sys.step();
    e[static_cast<std::size_t>(k)] = total_mechanical(sys);
  }
  const std::size_t n = e.size(), w = n / 10;
  double mean = 0.0;
  for (double x : e) mean += x;
  mean /= double(n);
  for (std::size_t k = 0; k < w; ++k) {
    t.first += e[k] / double(w);
    t.last += e[n - w + k] / double(w);
  }
  double ss = 0.0;
  for (double x : e) {
    ss += (x - mean) * (x - mean);
    t.max_dev = std::max(t.max_dev, std::abs(x - mean) / t.e0);
  }
  t.fluctuation = std::sqrt(ss / double(n)) / t.e0;
  return t;
}

// A parallel-bonded pair across a gap (no contact), oscillating along the bond axis with some spin and
// shear so that every bond spring works. No gravity, no damping.
constexpr double kBondR = 0.02, kBondGap = 0.002;
dem::System bonded_pair() {
  dem::SimulationSpec s = basic_spec(1e6, 1e6, 0.0);
  s.materials[0].density = 2500;
  s.skin = 2 * kBondGap;  // install_bonds() looks for pairs among the neighbour candidates
  dem::ParallelBondSpec pb;
  pb.kn = 1.6e9;
  pb.ks = 1.0e9;
  pb.normal_strength = pb.shear_strength = 1e30;
  pb.radius_multiplier = 0.5;
  s.bonds.parallel = pb;
  s.bonds.install_gap = 2 * kBondGap;
  dem::System sys(s);
  const auto a = sys.particles.add(0, {0, 0, 0}, kBondR, 2500, 0);
  const auto b = sys.particles.add(1, {2 * kBondR + kBondGap, 0, 0}, kBondR, 2500, 0);
  REQUIRE(sys.install_bonds() == 1);
  set_velocity(sys, a, {0.1, 0.002, 0.0});
  set_velocity(sys, b, {-0.1, -0.002, 0.001});
  set_spin(sys, a, {0.5, 0.1, 0.0});
  set_spin(sys, b, {-0.3, 0.0, 0.2});
  return sys;
}
double bonded_pair_omega() {  // axial mode: k = kn_bar A on the reduced mass m / 2
  const double m = sphere_mass(2500, kBondR), rb = 0.5 * kBondR;
  return std::sqrt(1.6e9 * kPi * rb * rb / (0.5 * m));
}

// Ten balls bouncing in a closed box: frictionless, undamped, no gravity.
constexpr double kGasR = 0.02;
dem::System gas_in_box(std::uint64_t seed = 42) {
  dem::SimulationSpec s = basic_spec(1e6, 1e6, 0.0);
  s.materials[0].density = 2500;
  s.walls = box_walls({0, 0, 0}, {0.2, 0.2, 0.2}, 1e6, 1e6, 0.0);
  dem::System sys(s);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int id = 0;
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j)
      for (int k = 0; k < 3 && id < 10; ++k) {
        const Vec3 p{0.05 + 0.1 * i + 0.01 * u(rng), 0.05 + 0.1 * j + 0.01 * u(rng), 0.04 + 0.06 * k};
        const auto b = sys.particles.add(static_cast<dem::GlobalId>(id++), p, kGasR, 2500, 0);
        set_velocity(sys, b, {u(rng), u(rng), u(rng)});
      }
  return sys;
}
double gas_omega() {  // ball-ball contact: series kn on the reduced mass
  return std::sqrt(dem::in_series(1e6, 1e6) / (0.5 * sphere_mass(2500, kGasR)));
}

// Energy statistics of a gas of balls that spend most of the time in free flight. Each collision of a
// linear spring contact changes the leap-frog energy by a random O((omega dt)^2) amount (the force has a kink
// at zero overlap); while a contact is on, the reported energy deviates by O((omega dt)^2) as well.
struct GasTrace {
  double e0 = 0.0, drift = 0.0;   // (mean of the last 10 % - mean of the first 10 %) / e0
  double jump_rms = 0.0;          // r.m.s. change of the free-flight energy across a collision period, / e0
  double jump_mean = 0.0;
  int jumps = 0;
  double contact_rms = 0.0;       // r.m.s. of (E - last free-flight energy) over steps with a contact, / e0
  std::int64_t contact_steps = 0;
  double max_dev = 0.0;           // largest |E - e0| / e0
};

GasTrace trace_gas(double dt, std::int64_t steps, std::uint64_t seed = 42) {
  dem::System sys = gas_in_box(seed);
  sys.invalidate_neighbors();
  sys.set_dt(dt);
  GasTrace t;
  t.e0 = total_mechanical(sys);
  std::vector<double> e(static_cast<std::size_t>(steps));
  double last_free = t.e0, ss_contact = 0.0, ss_jump = 0.0, sum_jump = 0.0;
  std::int64_t n_contact = 0;
  bool in_contact = false;
  for (std::int64_t k = 0; k < steps; ++k) {
    sys.step();
    const double ek = total_mechanical(sys);
    e[static_cast<std::size_t>(k)] = ek;
    t.max_dev = std::max(t.max_dev, std::abs(ek - t.e0) / t.e0);
    if (sys.active_contacts() > 0) {
      in_contact = true;
      ss_contact += (ek - last_free) * (ek - last_free);
      ++n_contact;
    } else {
      if (in_contact) {
        ss_jump += (ek - last_free) * (ek - last_free);
        sum_jump += ek - last_free;
        ++t.jumps;
      }
      in_contact = false;
      last_free = ek;
    }
  }
  const std::size_t n = e.size(), w = n / 10;
  double first = 0.0, last = 0.0;
  for (std::size_t k = 0; k < w; ++k) {
    first += e[k] / double(w);
    last += e[n - w + k] / double(w);
  }
  t.drift = (last - first) / t.e0;
  t.jump_rms = std::sqrt(ss_jump / t.jumps) / t.e0;
  t.jump_mean = sum_jump / t.jumps / t.e0;
  t.contact_rms = std::sqrt(ss_contact / double(n_contact)) / t.e0;
  t.contact_steps = n_contact;
  return t;
}

}  // namespace

TEST_CASE("Undamped parallel-bonded pair: no energy drift, fluctuation ~ (omega dt)^2", "[energy][bond]") {
  const double w = bonded_pair_omega();
  const double wdt = 0.05;
  const EnergyTrace a = trace_energy(bonded_pair, wdt / w, 100000);
  const EnergyTrace b = trace_energy(bonded_pair, 0.5 * wdt / w, 100000);
  std::printf("bonded pair, omega dt %.3f: drift %.3e  rms fluct %.3e  max %.3e; dt/2: drift %.3e  rms %.3e  ratio %.3f\n",
              wdt, (a.last - a.first) / a.e0, a.fluctuation, a.max_dev, (b.last - b.first) / b.e0, b.fluctuation,
              a.fluctuation / b.fluctuation);
  CHECK(std::abs(a.last - a.first) / a.e0 < 1e-2 * wdt * wdt);
  CHECK(std::abs(b.last - b.first) / b.e0 < 1e-2 * wdt * wdt);
  CHECK(a.fluctuation > 1e-2 * wdt * wdt);  // of order (omega dt)^2: neither zero ...
  CHECK(a.max_dev < wdt * wdt);             // ... nor larger
  const double ratio = a.fluctuation / b.fluctuation;
  CHECK(ratio > 3.0);
  CHECK(ratio < 5.0);
}

TEST_CASE("Undamped frictionless balls in a box: no energy drift, fluctuation ~ (omega dt)^2", "[energy][walls]") {
  // A linear contact lasts pi / omega. The energy error a collision leaves behind depends on where the contact
  // time falls between steps (it vanishes when pi / (omega dt) is an integer), so dt is chosen with
  // pi / (omega dt) = 60 + 1/3 for ball-ball contacts (85.3 for ball-wall ones): at dt / 2 the fractional
  // parts become 2/3, and sin(pi/3) = sin(2 pi/3) makes the expected ratio the plain (omega dt)^2 one, 4.
  // The collision statistics are heavy-tailed (a few energetic collisions dominate), so four gases are pooled.
  const double w = gas_omega();
  const double wdt = kPi / (60.0 + 1.0 / 3.0);
  double jump_ss[2] = {0, 0}, contact_ss[2] = {0, 0}, jumps[2] = {0, 0}, contact_n[2] = {0, 0};
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const GasTrace a = trace_gas(wdt / w, 100000, seed);
    const GasTrace b = trace_gas(0.5 * wdt / w, 200000, seed);
    int h = 0;
    for (const GasTrace* t : {&a, &b}) {
      std::printf("gas %d, omega dt %.4f: drift %+.2e  collision periods %d: rms %.2e mean %+.2e  in-contact rms %.2e  max %.2e\n",
                  int(seed), h == 0 ? wdt : 0.5 * wdt, t->drift, t->jumps, t->jump_rms, t->jump_mean, t->contact_rms,
                  t->max_dev);
      REQUIRE(t->jumps > 100);
      // No drift: the end-to-end change is no more than a random walk of the collision errors would give (4 sigma),
      // and their mean is zero within 4 standard errors.
      CHECK(std::abs(t->drift) < 4.0 * t->jump_rms * std::sqrt(double(t->jumps)));
      CHECK(std::abs(t->jump_mean) < 4.0 * t->jump_rms / std::sqrt(double(t->jumps)));
      CHECK(t->max_dev < wdt * wdt);
      jump_ss[h] += t->jumps * t->jump_rms * t->jump_rms;
      jumps[h] += t->jumps;
      contact_ss[h] += double(t->contact_steps) * t->contact_rms * t->contact_rms;
      contact_n[h] += double(t->contact_steps);
      ++h;
    }
  }
  const double jump_rms[2] = {std::sqrt(jump_ss[0] / jumps[0]), std::sqrt(jump_ss[1] / jumps[1])};
  const double contact_rms[2] = {std::sqrt(contact_ss[0] / contact_n[0]), std::sqrt(contact_ss[1] / contact_n[1])};
  std::printf("gas, pooled: collision jumps rms %.2e -> %.2e (ratio %.2f), in-contact rms %.2e -> %.2e (ratio %.2f); (omega dt)^2 = %.2e\n",
              jump_rms[0], jump_rms[1], jump_rms[0] / jump_rms[1], contact_rms[0], contact_rms[1],
              contact_rms[0] / contact_rms[1], wdt * wdt);
  CHECK(contact_rms[0] < 0.1 * wdt * wdt);
  CHECK(jump_rms[0] < 0.1 * wdt * wdt);
  CHECK(jump_rms[0] / jump_rms[1] > 3.0);
  CHECK(jump_rms[0] / jump_rms[1] < 5.0);
  CHECK(contact_rms[0] / contact_rms[1] > 3.0);
  CHECK(contact_rms[0] / contact_rms[1] < 5.0);
}

namespace {

struct BalanceRun {
  dem::EnergyReport e;
  double imbalance = 0.0, work = 0.0, gravity_pe = 0.0;
  std::int64_t steps = 0;
};

// 216 balls of random size, velocity and spin fall into a box (friction 0.5 at balls, 0.4 at walls, viscous
// beta 0.3 normal and shear, local alpha 0.1); from t = 0.25 s one side wall pushes them at 0.1 m/s.
// `scale` shrinks every length by that factor (stiffness with it, times and speeds by its square root).
// `mu_r`: the balls' rolling friction; `wall_spin`: the pushing wall also turns about the vertical through its
// centre at this rate (rad/s), so that it works on the balls through the rolling couples as well.
BalanceRun heap_in_box(double dt_factor, double scale = 1.0, double mu_r = 0.0, double wall_spin = 0.0) {
  const double L = scale, T = std::sqrt(scale);
  dem::SimulationSpec s = basic_spec(1e5 * L, 1e5 * L, 0.5);
  s.materials[0].density = 2500;
  s.gravity = {0, 0, -9.81};
  s.skin = 0.002 * L;
  s.damping.viscous_normal = 0.3;
  s.damping.viscous_shear = 0.3;
  s.damping.local = 0.1;
  s.walls = box_walls({0, 0, 0}, {0.2 * L, 0.2 * L, 0.6 * L}, 1e5 * L, 1e5 * L, 0.4);
  s.walls[1].motion.velocity = {-0.1 * T, 0, 0};
  s.walls[1].motion.start = 0.25 * T;
  s.materials[0].rolling_friction = mu_r;
  if (wall_spin != 0.0) {
    s.walls[1].motion.axis = {0, 0, 1};
    s.walls[1].motion.center = L * Vec3{0.2, 0.1, 0.3};
    s.walls[1].motion.angular_rate = wall_spin / T;
  }
  dem::System sys(s);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double R = 0.012 * L;
  int id = 0;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      for (int k = 0; k < 6; ++k) {
        const Vec3 p{0.025 + 0.03 * i + 0.002 * u(rng), 0.025 + 0.03 * j + 0.002 * u(rng), 0.05 + 0.03 * k};
        const auto b = sys.particles.add(static_cast<dem::GlobalId>(id++), L * p, R * (1.0 + 0.1 * u(rng)), 2500, 0);
        set_velocity(sys, b, T * Vec3{0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng)});
        set_spin(sys, b, (1.0 / T) * Vec3{5 * u(rng), 5 * u(rng), 5 * u(rng)});
      }
  sys.invalidate_neighbors();
  sys.set_dt(dt_factor * std::sqrt(sphere_mass(2500, R) / (1e5 * L)));
  const double e0 = total_mechanical(sys);
  std::vector<Vec3> x0(sys.particles.x.begin(), sys.particles.x.begin() + sys.particles.n_owned);
  BalanceRun r;
  r.steps = std::int64_t(0.4 * T / sys.dt());
  sys.run_steps(r.steps);
  r.e = sys.energy();
  r.work = std::abs(r.e.acc.gravity_work) + std::abs(r.e.wall_work_total());
  r.imbalance = r.e.imbalance(e0);
  for (std::size_t i = 0; i < x0.size(); ++i)
    r.gravity_pe += sys.particles.mass[i] * dem::dot(sys.gravity(), sys.particles.x[i] - x0[i]);
  return r;
}

}  // namespace

TEST_CASE("Energy balance closes with gravity, friction, viscous and local damping and a moving wall", "[energy][balance]") {
  const BalanceRun a = heap_in_box(0.1), b = heap_in_box(0.05);
  for (const BalanceRun* r : {&a, &b}) {
    const dem::EnergyReport& e = r->e;
    std::printf("balance after %lld steps: kinetic %.5f stored %.5f | gravity %.5f walls %.5f | friction %.5f viscous %.5f "
                "local %.5f | imbalance %.3e (%.3e of the work) | gravity work vs m g.dx: %.7f %.7f\n",
                static_cast<long long>(r->steps), e.kinetic(), e.stored(), e.acc.gravity_work, e.wall_work_total(),
                e.acc.friction, e.acc.viscous, e.acc.local_damping, r->imbalance, r->imbalance / r->work,
                e.acc.gravity_work, r->gravity_pe);
    // Every term is really exercised, the moving wall (index 1) included.
    CHECK(e.acc.friction > 0.02 * r->work);
    CHECK(e.acc.viscous > 0.02 * r->work);
    CHECK(e.acc.local_damping > 0.02 * r->work);
    CHECK(e.acc.wall_work[1] > 0.02 * r->work);
    CHECK(std::abs(r->imbalance) < 0.01 * r->work);
    // Gravity's work equals the loss of potential energy, sum m g . (x - x0), up to the half step by which
    // the accumulator and the positions are apart.
    CHECK(e.acc.gravity_work == Approx(r->gravity_pe).epsilon(1e-3));
  }
  // Every term is booked to second order: halving dt cuts the imbalance about 4x (a first-order slip, such as
  // booking a dashpot's power at the lagged velocity, gives 2x).
  std::printf("imbalance ratio dt -> dt/2: %.2f\n", (a.imbalance / a.work) / (b.imbalance / b.work));
  CHECK(std::abs(a.imbalance / a.work) > 3.0 * std::abs(b.imbalance / b.work));
}

// The engine books every energy term as an exact fixed-point sum (core/fixed_sum.hpp), one term per ball or
// contact and step. With a resolution of 2^-32 J the heap above scaled down 10x (1.2 mm balls, terms of
// ~1e-11 J) booked gravity's work 7 % short; the 2^-64 resolution must keep it.
TEST_CASE("Energy balance of the heap scaled down to 1.2 mm balls", "[fixedsum-resolution]") {
  const BalanceRun r = heap_in_box(0.1, 0.1);
  std::printf("1.2 mm heap: gravity work %.6e (m g.dx %.6e), imbalance %.3e of the work\n", r.e.acc.gravity_work,
              r.gravity_pe, r.imbalance / r.work);
  CHECK(r.e.acc.gravity_work == Approx(r.gravity_pe).epsilon(1e-3));
  CHECK(std::abs(r.imbalance) < 0.01 * r.work);
}

// The same heap with rolling resistance mu_r = 0.3 (core/rolling_resistance.hpp), its pushing wall also turning
// at 0.2 rad/s: the rolling slip is booked as friction, the rolling springs as strain, the turning wall's
// couples as its work, and the balance closes as tightly and to the same (second) order as without it.
TEST_CASE("Energy balance closes with rolling resistance and a turning wall", "[energy][balance][rolling]") {
  const BalanceRun plain = heap_in_box(0.1);
  const BalanceRun a = heap_in_box(0.1, 1.0, 0.3, 0.2), b = heap_in_box(0.05, 1.0, 0.3, 0.2);
  for (const BalanceRun* r : {&a, &b}) {
    const dem::EnergyReport& e = r->e;
    std::printf("balance with mu_r 0.3 after %lld steps: kinetic %.5f stored %.5f | gravity %.5f walls %.5f | friction %.5f "
                "(%.5f without rolling) viscous %.5f local %.5f | imbalance %.3e (%.3e of the work)\n",
                static_cast<long long>(r->steps), e.kinetic(), e.stored(), e.acc.gravity_work, e.wall_work_total(),
                e.acc.friction, plain.e.acc.friction, e.acc.viscous, e.acc.local_damping, r->imbalance, r->imbalance / r->work);
    CHECK(e.acc.friction > 0.02 * r->work);
    CHECK(e.acc.wall_work[1] > 0.02 * r->work);
    CHECK(std::abs(r->imbalance) < 0.01 * r->work);
  }
  CHECK(a.e.kinetic_rotation < plain.e.kinetic_rotation);  // the rolling resistance really acted
  std::printf("imbalance ratio dt -> dt/2 with rolling resistance: %.2f\n", (a.imbalance / a.work) / (b.imbalance / b.work));
  CHECK(std::abs(a.imbalance / a.work) > 3.0 * std::abs(b.imbalance / b.work));
}
