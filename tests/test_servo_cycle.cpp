// Cycled servo targets ([wall.servo] cycle_period, cycles; core/servo_target.hpp) and the servo walls'
// time-series columns (scenarios/servo_series.hpp): the load cycles of the confined compression test (5.3)
// and the pre-compression and slow release of the density test (5.2).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <utility>

#include "core/servo_target.hpp"
#include "deck/deck.hpp"
#include "physics_test_util.hpp"
#include "scenarios/populate.hpp"
#include "scenarios/servo_series.hpp"

using namespace dem_test;

TEST_CASE("a cycled servo target is a triangle wave that ends after its cycles") {
  dem::ServoSpec sv;
  sv.target_force = 50e3;
  CHECK(dem::servo_target(sv, 123.0) == 50e3);  // no cycle_period: constant
  sv.start = 1.0;
  sv.cycle_period = 2.0;
  sv.cycles = 4;
  CHECK(dem::servo_target(sv, 0.5) == 0.0);  // before the start
  CHECK(dem::servo_target(sv, 1.0) == 0.0);
  CHECK(dem::servo_target(sv, 1.5) == Approx(25e3));  // a quarter period: half way up
  CHECK(dem::servo_target(sv, 2.0) == Approx(50e3));  // half a period: the peak
  CHECK(dem::servo_target(sv, 2.5) == Approx(25e3));  // three quarters: half way down
  CHECK(dem::servo_target(sv, 3.0 + 1e-9) == Approx(0.0).margin(1e-3));
  CHECK(dem::servo_target(sv, 7.0 + 0.5) == Approx(25e3));  // the fourth cycle
  CHECK(dem::servo_target(sv, 9.0) == 0.0);                 // four cycles done: released
  CHECK(dem::servo_target(sv, 20.0) == 0.0);
  sv.cycles = 0;
  CHECK(dem::servo_target(sv, 22.0) == Approx(50e3));  // no end: still cycling (phase 10.5)
}

TEST_CASE("cycle_period and cycles are read, checked and printed back") {
  const std::string base = std::string(dem_test::kServoLidDeck) + "target_force = 50.0e3\n";
  const dem::DeckResult ok = dem::read_deck_text(base + "cycle_period = 2.0\ncycles = 4\n", "cycle.toml");
  REQUIRE(ok.spec);
  CHECK(ok.spec->walls[0].servo.cycle_period == 2.0);
  CHECK(ok.spec->walls[0].servo.cycles == 4);
  std::ostringstream resolved;
  dem::print_resolved_deck(*ok.spec, resolved);
  const dem::DeckResult again = dem::read_deck_text(resolved.str(), "resolved.toml");
  REQUIRE(again.spec);
  CHECK(again.spec->walls[0].servo.cycle_period == 2.0);
  CHECK(again.spec->walls[0].servo.cycles == 4);
  const dem::DeckResult orphan = dem::read_deck_text(base + "cycles = 4\n", "cycle.toml");
  REQUIRE_FALSE(orphan.errors.empty());
  CHECK(orphan.errors[0].key.find("cycles") != std::string::npos);
  const dem::DeckResult negative = dem::read_deck_text(base + "cycle_period = -1.0\n", "cycle.toml");
  REQUIRE_FALSE(negative.errors.empty());
  CHECK(negative.errors[0].key.find("cycle_period") != std::string::npos);
}

// A 0.2 x 0.2 m box of thesis-like balls (kn = ks = 3.2e5, density 2960) whose top wall is replaced by a servo lid
// at z = 0.125, returned apart for each test to configure and append.
std::pair<dem::SimulationSpec, dem::WallSpec> lidded_box() {
  dem::SimulationSpec s = basic_spec(3.2e5, 3.2e5, 1.0);
  s.gravity = {0.0, 0.0, -9.81};
  s.skin = 0.002;
  s.materials[0].density = 2960.0;
  s.walls = box_walls({0, 0, 0}, {0.2, 0.2, 0.4}, 1e8, 1e8, 0.0);
  s.walls.pop_back();  // the servo lid replaces the box's own
  dem::WallSpec lid = rectangle_wall("lid", {0.1, 0.1, 0.125}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 0.0);
  return {s, lid};
}

TEST_CASE("a servo lid follows a cycled target on a small packing, then lets go") {
  auto [s, lid] = lidded_box();
  lid.servo.enabled = true;
  lid.servo.direction = {0, 0, -1};
  lid.servo.target_force = 800.0;  // 20 kPa on 0.2 x 0.2 m
  lid.servo.max_speed = 0.5;
  lid.servo.start = 0.3;           // after the balls have settled
  lid.servo.cycle_period = 0.4;
  lid.servo.cycles = 2;
  s.walls.push_back(lid);
  s.fills.push_back(dem::FillSpec{{0, 0, 0}, {0.2, 0.2, 0.12}, 300, 0.008, 0.010, 0, 5});
  s.damping.local = 0.7;
  dem::System sys(s);
  REQUIRE(dem::populate(sys, s).empty());
  const std::size_t w = sys.walls.size() - 1;
  const std::vector<dem::DerivedQuantity> cols = dem::servo_wall_series(sys);
  REQUIRE(cols.size() == 1);
  CHECK(cols[0].names == std::vector<std::string>{"wall.lid.servo_offset", "wall.lid.servo_target"});
  double worst_peak = 0.0, worst_mid = 0.0, offset_at_end = 0.0;
  sys.set_dt(0.5 * sys.critical_time_step());
  // The second cycle (t in [0.7, 1.1] s): the lid met the bed in the first. Load checked at the peak (0.9 s)
  // and half way up and down (0.8, 1.0 s); after the two cycles (1.1 s) the target is 0 and the lid leaves.
  const double probes[] = {0.8, 0.9, 1.0};
  std::size_t next = 0;
  while (sys.time() < 1.2) {
    if (sys.counters().steps % 200 == 0) sys.set_dt(0.5 * sys.critical_time_step());
    sys.step();
    if (next < 3 && sys.time() >= probes[next]) {
      const double want = dem::servo_target(sys.walls[w].spec().servo, sys.time());
      const double got = sys.wall_load(w).force.z;
      const double err = std::abs(got - want) / 800.0;
      std::printf("t = %.3f s: lid load %.1f N, target %.1f N\n", sys.time(), got, want);
      (next == 1 ? worst_peak : worst_mid) = std::max(next == 1 ? worst_peak : worst_mid, err);
      ++next;
    }
    if (std::abs(sys.time() - 1.1) < 0.5 * sys.dt()) offset_at_end = sys.walls[w].servo_offset();
  }
  CHECK(next == 3);
  CHECK(worst_peak < 0.03);  // within 3 % of the peak load
  CHECK(worst_mid < 0.05);   // following the ramp within 5 % of the peak load
  CHECK(sys.wall_load(w).force.z == 0.0);                      // released: no contact left
  CHECK(sys.walls[w].servo_offset() < offset_at_end - 0.005);  // it moved back up, away from the bed
  const std::vector<double> v = cols[0].derive({});
  CHECK(v[0] == sys.walls[w].servo_offset());
  CHECK(v[1] == 0.0);
}

TEST_CASE("a servo lid under viscous damping holds its target (the gain counts the dashpots)") {
  auto [s, lid] = lidded_box();
  lid.servo.enabled = true;
  lid.servo.direction = {0, 0, -1};
  lid.servo.target_force = 800.0;
  lid.servo.max_speed = 0.5;
  lid.servo.start = 0.3;
  s.walls.push_back(lid);  // relaxation: the default 0.5
  s.fills.push_back(dem::FillSpec{{0, 0, 0}, {0.2, 0.2, 0.12}, 300, 0.008, 0.010, 0, 5});
  s.damping.local = 0.7;
  dem::System sys(s);
  REQUIRE(dem::populate(sys, s).empty());
  const std::size_t w = sys.walls.size() - 1;
  dem::DampingSpec viscous;
  viscous.viscous_normal = viscous.viscous_shear = 0.5;  // section 5.6
  bool switched = false;
  double sum = 0.0, worst = 0.0;
  int n = 0;
  sys.set_dt(0.5 * sys.critical_time_step());
  while (sys.time() < 1.0) {
    if (!switched && sys.time() >= 0.7) {
      sys.set_damping(viscous);
      switched = true;
    }
    if (sys.counters().steps % 200 == 0) sys.set_dt(0.8 * sys.critical_time_step());
    sys.step();
    if (sys.time() >= 0.8) {  // every step: a period-2 chatter would show in the worst deviation
      const double f = sys.wall_load(w).force.z;
      sum += f;
      worst = std::max(worst, std::abs(f - 800.0) / 800.0);
      ++n;
    }
  }
  std::printf("viscous servo: mean %.1f N (target 800), worst deviation %.2f %%\n", sum / n, 100.0 * worst);
  CHECK(std::abs(sum / n - 800.0) / 800.0 < 0.01);
  CHECK(worst < 0.05);
}
