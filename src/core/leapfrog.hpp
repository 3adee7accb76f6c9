#pragma once
// The law of motion of the owned balls (A.4.9-A.4.11) with local non-viscous damping (A.6.1-A.6.5), and the work
// of gravity, local damping and the dashpots over the step, as vector loops over blocks of balls (leapfrog.cpp).
// The bits are those of the ball-at-a-time loop it replaced (tests/test_leapfrog.cpp keeps that loop as the
// reference): the same expressions in the same order, nothing fused (-ffp-contract=off), and exact sums.
#include <cstddef>
#include <cstdint>

#include "core/fixed_sum.hpp"
#include "core/vec3.hpp"

namespace dem {

struct LeapfrogBalls {
  std::size_t n = 0;  // owned balls
  const double* mass = nullptr;
  const double* inertia = nullptr;
  const std::uint8_t* flags = nullptr;  // ParticleFlag
  const Vec3* force = nullptr;           // without gravity
  const Vec3* moment = nullptr;
  const Vec3* dash_force = nullptr;      // the dashpots' share of force and moment; null: no dashpots
  const Vec3* dash_moment = nullptr;
  Vec3* x = nullptr;
  Vec3* v = nullptr;  // in: at t - dt/2; out: at t + dt/2
  Vec3* w = nullptr;
  Vec3* v_prev = nullptr;  // out: the velocity at t - dt/2, for the estimate at t of the next step (eq. 3.3.5)
  Vec3* w_prev = nullptr;
};

struct LeapfrogWork {
  FixedSum gravity, local_damping, viscous;  // lazy: normalised by += into the run's totals
};

// alpha: the local damping coefficient (0: none). The estimate of the velocity at t that local damping needs is
// (3.3.5), 1.5 v - 0.5 v_prev, from the stored velocities.
LeapfrogWork leapfrog_step(const LeapfrogBalls& balls, const Vec3& gravity, double alpha, double dt);

}  // namespace dem
