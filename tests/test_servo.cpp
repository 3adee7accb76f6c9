// Servo-controlled walls (spec.hpp ServoSpec): a lid driven onto a small packing holds the target stress
// within 1 %, and its displacement is part of the canonical state (a restart continues it).
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>

#include "core/snapshot.hpp"
#include "deck/deck.hpp"
#include "physics_test_util.hpp"
#include "scenarios/populate.hpp"

using namespace dem_test;

namespace {

dem::SimulationSpec servo_box(double target_stress) {
  dem::SimulationSpec s = basic_spec(3.2e5, 3.2e5, 1.0);
  s.gravity = {0.0, 0.0, -9.81};
  s.skin = 0.002;
  s.materials[0].density = 2960.0;
  const Vec3 lo{0, 0, 0}, hi{0.2, 0.2, 0.4};
  s.walls = box_walls(lo, hi, 1e8, 1e8, 1.0);
  s.walls.pop_back();  // the box's own lid goes; the servo lid replaces it
  dem::WallSpec lid = rectangle_wall("lid", {0.1, 0.1, 0.125}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 1.0);
  lid.servo.enabled = true;
  lid.servo.direction = {0, 0, -1};
  lid.servo.target_force = target_stress * 0.2 * 0.2;
  lid.servo.max_speed = 0.5;
  lid.servo.start = 0.3;  // after the balls have settled under gravity
  s.walls.push_back(lid);
  s.fills.push_back(dem::FillSpec{{0, 0, 0}, {0.2, 0.2, 0.12}, 300, 0.008, 0.010, 0, 5});
  s.damping.local = 0.7;
  return s;
}

}  // namespace

TEST_CASE("a servo lid holds its target stress within 1 %") {
  const double target = 10e3;  // 10 kPa, the pre-compression of section 5.2
  const dem::SimulationSpec spec = servo_box(target);
  dem::System sys(spec);
  REQUIRE(dem::populate(sys, spec).empty());
  sys.set_dt(0.5 * sys.critical_time_step());
  const std::size_t lid = sys.walls.size() - 1;
  double sum = 0.0, worst = 0.0;
  int n = 0;
  for (int k = 0; k < 48000; ++k) {
    if (k % 200 == 0) sys.set_dt(0.5 * sys.critical_time_step());
    sys.step();
    // The last 4000 steps: the lid reaches the bed at step ~13,500, and the bed creeps for long after, slipping now
    // and then. A proportional servo lags a creeping bed by (creep speed) x (contact stiffness) x dt / relaxation:
    // a slip of 0.4 mm at step 22,500 in one rounding of the shear rotation dipped the stress by 1.6 %, and with the
    // wall term of the time step taken from the present state (not the lists' age) the bed crept until step ~40,000,
    // 1.4-1.6 % low in steps 36k-40k. From 40k on it holds within 0.25 %, within 0.02 % by 52k (2000-step blocks).
    if (k >= 44000) {
      const double stress = sys.wall_load(lid).force.z / (0.2 * 0.2);
      sum += stress;
      worst = std::max(worst, std::abs(stress - target) / target);
      ++n;
    }
  }
  const double mean = sum / n;
  std::printf("servo lid: mean stress %.1f Pa (target %.1f), worst deviation %.3f %%, lid moved %.4f m\n", mean, target,
              100.0 * worst, sys.walls[lid].servo_offset());
  CHECK(std::abs(mean - target) / target < 0.01);
  CHECK(worst < 0.01);
  CHECK(sys.walls[lid].servo_offset() > 0.04);  // it travelled down to the bed
}

TEST_CASE("a servo lid on a layer of stiff balls under viscous damping holds its target") {
  // The servo's gain divides by the sum of its contacts' stiffness, dashpot term cn / dt included. Here 400 balls
  // of kn 1e7 under the lid give about 1.7e10 N/m, more than the 2.1e9 range of a plain FixedSum: summed in it,
  // the gain came out wrong and the lid stuck (a kn 1.47e6 shear box read 128-219 kPa against 27.5 kPa).
  dem::SimulationSpec s = basic_spec(1e7, 1e7, 0.5);
  s.skin = 0.001;
  s.materials[0].density = 2650.0;
  s.damping.viscous_normal = s.damping.viscous_shear = 0.5;
  const double r = 0.005, side = 0.2, target = 50e3;
  s.walls = {rectangle_wall("floor", {0.1, 0.1, 0.0}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 0.5)};
  dem::WallSpec lid = rectangle_wall("lid", {0.1, 0.1, 2 * r + 0.0005}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 0.5);
  lid.servo.enabled = true;
  lid.servo.direction = {0, 0, -1};
  lid.servo.target_force = target * side * side;
  lid.servo.max_speed = 0.5;
  s.walls.push_back(lid);
  dem::System sys(s);
  const int per_side = static_cast<int>(side / (2 * r));
  dem::GlobalId id = 0;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j)
      sys.particles.add(id++, {r + 2 * r * i, r + 2 * r * j, r}, r, 2650.0, 0);
  for (std::size_t k = 0; k < sys.particles.size(); ++k) sys.particles.flags[k] |= dem::kFixTranslation | dem::kFixSpin;
  sys.invalidate_neighbors();
  sys.set_dt(0.5 * sys.critical_time_step());
  sys.run_steps(4000);
  const std::size_t w = sys.walls.size() - 1;
  double worst = 0.0;
  for (int k = 0; k < 1000; ++k) {
    sys.step();
    worst = std::max(worst, std::abs(sys.wall_load(w).force.z / (side * side) - target) / target);
  }
  std::printf("stiff servo: %zu balls, lid stress %.1f Pa (target %.1f), worst deviation %.3f %%\n",
              sys.particles.size(), sys.wall_load(w).force.z / (side * side), target, 100.0 * worst);
  CHECK(worst < 0.01);
}

namespace {

constexpr double kLayerRadius = 0.01;  // m: the rising layer's balls, 10 x 10 on a 0.2 m square

// A 10 x 10 layer of balls that rises at `rise` (m/s, fixed translation: a sample dilating under shear) below a
// servo lid at 10 kPa, under viscous damping (whose dashpots lower the proportional servo's gain, cn / dt).
struct RisingLayer {
  dem::SimulationSpec spec;
  double target = 0.0;
};

RisingLayer rising_layer(double integral_time) {
  RisingLayer r;
  dem::SimulationSpec& s = r.spec;
  s = basic_spec(1e6, 1e6, 0.5);
  s.materials[0].density = 2650.0;
  s.damping.viscous_normal = s.damping.viscous_shear = 0.5;
  const double side = 20 * kLayerRadius;
  r.target = 10e3 * side * side;
  dem::WallSpec lid = rectangle_wall("lid", {0.1, 0.1, 2 * kLayerRadius + 0.0005}, {1, 0, 0}, {0, 1, 0}, 0.1, 0.1, 1e8, 1e8, 0.5);
  lid.servo.enabled = true;
  lid.servo.direction = {0, 0, -1};
  lid.servo.target_force = r.target;
  lid.servo.max_speed = 0.5;
  lid.servo.integral_time = integral_time;
  s.walls = {lid};
  return r;
}

void add_layer(dem::System& sys, double rise) {
  const double r = kLayerRadius;
  dem::GlobalId id = 0;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) sys.particles.add(id++, {r + 2 * r * i, r + 2 * r * j, r}, r, 2650.0, 0);
  for (std::size_t k = 0; k < sys.particles.size(); ++k) {
    sys.particles.flags[k] |= dem::kFixTranslation | dem::kFixSpin;
    sys.particles.v[k] = {0.0, 0.0, rise};
  }
  sys.invalidate_neighbors();
}

// Mean of (load - target) / target over steps 5000-6000 (the lid touches at step ~30; the P loop settles in tens
// of steps, the PI loop of integral time 0.01 s in about 1500).
double servo_lag(double rise, double integral_time) {
  const RisingLayer r = rising_layer(integral_time);
  dem::System sys(r.spec);
  add_layer(sys, rise);
  sys.set_dt(0.5 * sys.critical_time_step());
  sys.run_steps(5000);
  double sum = 0.0;
  for (int k = 0; k < 1000; ++k) {
    sys.step();
    sum += (sys.wall_load(0).force.z - r.target) / r.target;
  }
  return sum / 1000.0;
}

}  // namespace

TEST_CASE("a PI servo follows a dilating layer without the proportional servo's lag") {
  // A proportional servo moves at u = G (target - load), so following the layer at speed v it holds load - target
  // = v / G: linear in v. The integral term takes over that speed, and the load returns to the target.
  const double lag1 = servo_lag(1e-3, 0.0), lag2 = servo_lag(2e-3, 0.0);
  const double pi1 = servo_lag(1e-3, 0.01), pi2 = servo_lag(2e-3, 0.01);
  std::printf("servo lag behind a layer rising at 1 and 2 mm/s: proportional %+.4f %% and %+.4f %%, PI %+.6f %% and %+.6f %%\n",
              100 * lag1, 100 * lag2, 100 * pi1, 100 * pi2);
  CHECK(lag1 > 0.02);  // the lag the PI term removes is there to remove
  CHECK(lag2 / lag1 == Approx(2.0).epsilon(0.01));
  CHECK(std::abs(pi1) < 1e-4);
  CHECK(std::abs(pi2) < 1e-4);
}

TEST_CASE("a PI servo's integral is part of the canonical state") {
  const RisingLayer r = rising_layer(0.01);
  dem::System a(r.spec);
  add_layer(a, 1e-3);
  a.set_dt(0.5 * a.critical_time_step());
  a.run_steps(300);  // the integral is still growing
  REQUIRE(a.walls[0].servo_integral() != 0.0);
  const dem::Snapshot snap = dem::extract_local(a);
  CHECK(snap.wall_servo.size() == 3);
  dem::System b(r.spec);
  dem::restore_snapshot(b, dem::deserialize(dem::serialize(snap)), [](const Vec3&) { return true; });
  CHECK(b.walls[0].servo_integral() == a.walls[0].servo_integral());
  a.run_steps(500);
  b.run_steps(500);
  CHECK(dem::digest(dem::extract_local(a)) == dem::digest(dem::extract_local(b)));
}

TEST_CASE("the servo state is part of the canonical state") {
  const dem::SimulationSpec spec = servo_box(5e3);
  dem::System a(spec);
  REQUIRE(dem::populate(a, spec).empty());
  a.set_dt(0.5 * a.critical_time_step());
  a.run_steps(3000);
  const dem::Snapshot snap = dem::extract_local(a);
  dem::System b(spec);
  dem::restore_snapshot(b, dem::deserialize(dem::serialize(snap)), [](const Vec3&) { return true; });
  a.run_steps(500);
  b.run_steps(500);
  CHECK(a.walls.back().servo_offset() == b.walls.back().servo_offset());
  CHECK(dem::digest(dem::extract_local(a)) == dem::digest(dem::extract_local(b)));
}

TEST_CASE("a deck's [wall.servo] is read and checked") {
  const std::string base = dem_test::kServoLidDeck;
  const dem::DeckResult ok = dem::read_deck_text(base + "target_stress = 10.0e3\n", "servo.toml");
  REQUIRE(ok.spec);
  CHECK(ok.spec->walls[0].servo.enabled);
  CHECK(ok.spec->walls[0].servo.target_force == Approx(10e3 * 0.04).epsilon(1e-12));
  const dem::DeckResult both = dem::read_deck_text(base + "target_stress = 1.0\ntarget_force = 1.0\n", "servo.toml");
  REQUIRE_FALSE(both.errors.empty());
  CHECK(both.errors[0].key.find("wall[0].servo") != std::string::npos);
  const dem::DeckResult bad = dem::read_deck_text(base + "target_force = 1.0\nrelaxation = 1.5\n", "servo.toml");
  REQUIRE_FALSE(bad.errors.empty());
  CHECK(bad.errors[0].key.find("relaxation") != std::string::npos);
  const dem::DeckResult pi = dem::read_deck_text(base + "target_force = 1.0\nintegral_time = 0.01\n", "servo.toml");
  REQUIRE(pi.spec);
  CHECK(pi.spec->walls[0].servo.integral_time == 0.01);
  CHECK(ok.spec->walls[0].servo.integral_time == 0.0);  // proportional unless asked
  const dem::DeckResult negative = dem::read_deck_text(base + "target_force = 1.0\nintegral_time = -1.0\n", "servo.toml");
  REQUIRE_FALSE(negative.errors.empty());
  CHECK(negative.errors[0].key.find("integral_time") != std::string::npos);
}
