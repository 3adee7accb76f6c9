#pragma once
// The arithmetic of a block of ball-wall contacts under the linear law without rolling resistance (A.3.3-A.3.19,
// A.6.9-A.6.10, A.7.11) as vector loops over the block's contacts kept side by side (wall_contact_lanes.cpp). The
// wall pass (wall_contacts.cpp) gathers the touching pairs of one wall, finds each one's nearest point of the
// polygon, calls this, and adds the results onto the balls and the wall in the list's order. The expressions are
// those of the pass's general, pair-at-a-time code, in the same order and unfused, so each lane has its bits; a
// lane whose normal reversed within a step (reversed = 1) is redone by that code.
#include <cstdint>

#include "core/vec3_lanes.hpp"

namespace dem {

constexpr int kWallLanes = 32;  // contacts per block: the block's arrays (about 25 kB) stay in the L1 cache

struct WallContactBlock {
  int size = 0;
  // inputs: the ball, its nearest point of the wall and its distance, the stored contact, the pair's parameters
  Vec3Lanes<kWallLanes> x, v, w, point, shear_old, normal_old;
  double radius[kWallLanes], distance[kWallLanes], mass[kWallLanes];
  double kn[kWallLanes], ks[kWallLanes], mu[kWallLanes];
  // outputs
  Vec3Lanes<kWallLanes> n, rb, shear, force, moment, wall_moment, dash, dash_moment;
  double friction_loss[kWallLanes];  // slip's dissipation; 0 where not sliding
  double viscous_loss[kWallLanes];   // the wall's share of the dashpots' dissipation
  double work[kWallLanes];           // of the wall on the ball
  double stiffness[kWallLanes];      // for the servo gain, in N/m (the pass scales it)
  std::int64_t sliding[kWallLanes], reversed[kWallLanes];
};

// The wall's motion at t: Wall::velocity_at(p) = velocity + omega x (p - center).
struct WallMotionNow {
  Vec3 velocity, omega, center;
};

struct WallDashpots {
  bool on = false;  // viscous damping in the run
  double normal = 0.0, shear = 0.0;
  bool no_tension = false;
};

void wall_contact_lanes(WallContactBlock& b, const WallMotionNow& wall, const WallDashpots& d, double dt);

}  // namespace dem
