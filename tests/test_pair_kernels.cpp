// The blocked ball-ball kernel (src/core/ball_contacts_block.cpp) against its reference, the pair-at-a-time
// kernel (ball_contacts.cpp), and the wall pass's blocks (wall_contact_lanes.cpp) against its pair-at-a-time
// code (wall_contacts.cpp), on a floor that turns and shakes: from the same state, a bonded bed that is shaken until bonds break and contacts
// slide gives the same bits with both -- positions, velocities, contact and bond states (the digest), and every
// energy account -- under each contact law and option the blocked kernel has to carry through its scalar part.
#include <catch2/catch.hpp>

#include <cstdio>
#include <random>

#include "core/snapshot.hpp"
#include "physics_test_util.hpp"
#include "scenarios/populate.hpp"

using namespace dem_test;

namespace {

struct Variant {
  const char* name;
  dem::ContactLaw law = dem::ContactLaw::Linear;
  double viscous = 0.5, local = 0.0, rolling = 0.0;
  bool contact_bonds = false;
  std::int64_t stress_every = 0;
};

// 250 balls poured into a 0.15 m box, bonded where they touch, then every ball kicked at random: bonds break,
// contacts open, close and slide.
dem::System shaken_bed(const Variant& var) {
  dem::SimulationSpec s = basic_spec(3.2e5, 3.2e5, 0.6);
  s.law = var.law;
  s.materials[0].density = 2960.0;
  s.materials[0].rolling_friction = var.rolling;
  s.materials[0].shear_modulus = 5e6;
  s.materials[0].poisson = 0.3;
  s.gravity = {0.0, 0.0, -9.81};
  s.skin = 0.002;
  const Vec3 lo{0, 0, 0}, hi{0.15, 0.15, 0.3};
  s.walls = box_walls(lo, hi, 1e8, 1e8, 0.5);
  // The floor turns to and fro about the vertical through its centre and shakes along x, so that the wall pass's
  // contacts see a wall velocity and spin.
  dem::WallMotionSpec& floor = s.walls[4].motion;
  floor.axis = {0.0, 0.0, 1.0};
  floor.center = {0.075, 0.075, 0.0};
  floor.angle_amplitude = 0.05;
  floor.angle_frequency = 5.0;
  floor.amplitude = {0.001, 0.0, 0.0};
  floor.frequency = 7.0;
  s.fills.push_back(dem::FillSpec{lo, {0.15, 0.15, 0.2}, 250, 0.008, 0.012, 0, 7});
  s.bonds.parallel = dem::ParallelBondSpec{5e7, 5e7, 60e3, 60e3, 0.5};
  if (var.contact_bonds) s.bonds.contact = dem::ContactBondSpec{2.0, 2.0};
  s.bonds.install_gap = 0.0005;
  dem::System sys(s);
  REQUIRE(dem::populate(sys, s).empty());
  dem::DampingSpec d;
  d.viscous_normal = d.viscous_shear = var.viscous;
  d.local = var.local > 0.0 ? var.local : 0.0;
  sys.set_damping(d);
  sys.set_dt(0.5 * sys.critical_time_step());
  sys.run_steps(3000);  // settle a little
  REQUIRE(sys.install_bonds() > 100);
  sys.set_dt(0.5 * sys.critical_time_step());
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    set_velocity(sys, i, {0.6 * u(rng), 0.6 * u(rng), 0.6 * u(rng)});
    set_spin(sys, i, {40.0 * u(rng), 40.0 * u(rng), 40.0 * u(rng)});
  }
  sys.set_ball_stress_every(var.stress_every);
  return sys;
}

}  // namespace

TEST_CASE("the blocked pair kernel gives the reference kernel's bits", "[pairs][kernel]") {
  const Variant var = GENERATE(Variant{"linear, viscous 0.5, parallel bonds"},
                               Variant{"linear, local damping 0.7", dem::ContactLaw::Linear, 0.0, 0.7},
                               Variant{"Hertz-Mindlin, viscous 0.3", dem::ContactLaw::HertzMindlin, 0.3},
                               Variant{"linear, rolling 0.1", dem::ContactLaw::Linear, 0.5, 0.0, 0.1},
                               Variant{"linear, contact bonds too", dem::ContactLaw::Linear, 0.5, 0.0, 0.0, true},
                               Variant{"linear, ball stress every 7 steps", dem::ContactLaw::Linear, 0.5, 0.0, 0.0,
                                       false, 7});
  INFO(var.name);
  dem::System blocked = shaken_bed(var);
  dem::System reference = blocked;
  reference.use_reference_pair_kernel(true);
  // This bed is small enough that the blocked kernel would not prefetch; the variants with viscous damping 0.5 force
  // it (hints only, but their address arithmetic runs ahead of the pair loop and must stay inside the lists).
  blocked.force_pair_prefetch(var.viscous >= 0.5);
  const std::size_t bonds0 = blocked.bonds().size();
  for (int block = 0; block < 8; ++block) {
    blocked.run_steps(250);
    reference.run_steps(250);
    REQUIRE(dem::digest(dem::extract_local(blocked)) == dem::digest(dem::extract_local(reference)));
    // The walls' loads of the last step and their work so far: exact sums, compared as their integers.
    for (std::size_t w = 0; w < blocked.walls.size(); ++w) {
      INFO("wall " << w);
      for (auto [fa, fb] : {std::pair{blocked.wall_force_fixed(w), reference.wall_force_fixed(w)},
                            std::pair{blocked.wall_moment_fixed(w), reference.wall_moment_fixed(w)}})
        for (auto [ca, cb] : {std::pair{fa.x, fb.x}, std::pair{fa.y, fb.y}, std::pair{fa.z, fb.z}}) {
          CHECK(ca.hi == cb.hi);
          CHECK(ca.lo == cb.lo);
        }
      CHECK(blocked.wall_stiffness_fixed(w).hi == reference.wall_stiffness_fixed(w).hi);
      CHECK(blocked.wall_stiffness_fixed(w).lo == reference.wall_stiffness_fixed(w).lo);
      CHECK(blocked.accumulators().wall_work[w] == reference.accumulators().wall_work[w]);
    }
  }
  const dem::Vec3 floor_force = blocked.wall_load(4).force;
  std::printf("%s: floor force (%.3e, %.3e, %.3e) N, its work %.3e J\n", var.name, floor_force.x, floor_force.y,
              floor_force.z, blocked.accumulators().wall_work[4]);
  CHECK(floor_force.z != 0.0);
  const dem::EnergyAccumulators a = blocked.accumulators(), b = reference.accumulators();
  CHECK(a.friction == b.friction);
  CHECK(a.viscous == b.viscous);
  CHECK(a.local_damping == b.local_damping);
  CHECK(a.bond_released == b.bond_released);
  CHECK(blocked.counters().broken_parallel == reference.counters().broken_parallel);
  CHECK(blocked.counters().broken_contact == reference.counters().broken_contact);
  // The comparison is only worth something if the shaking exercised the branches: broken bonds, slip.
  std::printf("%s: %zu of %zu bonds broke, friction %.3e J, released %.3e J\n", var.name,
              bonds0 - blocked.bonds().size(), bonds0, a.friction, a.bond_released);
  CHECK(blocked.bonds().size() < bonds0);
  CHECK(a.friction > 0.0);
  if (var.contact_bonds) CHECK(blocked.counters().broken_contact > 0);
}
