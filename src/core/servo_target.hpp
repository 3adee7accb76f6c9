#pragma once
// The target load of a servo wall at time t (spec.hpp ServoSpec). Constant target_force, or, with
// cycle_period T > 0, a triangle wave from s = t - start on: F(s) = target_force (1 - |1 - 2 frac(s / T)|),
// which rises from 0 to target_force at s = T/2 and is back at 0 at s = T; after `cycles` periods it stays 0.
#include <cmath>

#include "core/spec.hpp"

namespace dem {

inline double servo_target(const ServoSpec& sv, double t) {
  if (sv.cycle_period <= 0.0) return sv.target_force;
  const double phase = std::max(0.0, t - sv.start) / sv.cycle_period;
  if (sv.cycles > 0 && phase >= static_cast<double>(sv.cycles)) return 0.0;
  const double f = phase - std::floor(phase);
  return sv.target_force * (1.0 - std::abs(1.0 - 2.0 * f));
}

}  // namespace dem
