#pragma once
// The rule of [stage.end_at_rest] (spec.hpp): the stage ends once the assembly has been at rest on every output
// row for `hold` seconds. The caller feeds energies and servo loads summed exactly over ranks, so every rank takes
// the same decision at the same step, on any rank count.
#include <cmath>

#include "core/spec.hpp"

namespace dem {

// At rest: kinetic <= kinetic_ratio x stored strain (the energy analogue of PFC's unbalanced-force ratio, free of
// units and of the load level), and each started servo wall's load within servo_tolerance of its target.
inline bool assembly_at_rest(const EndAtRestSpec& rule, double kinetic, double strain, double worst_servo_error) {
  return strain > 0.0 && kinetic <= rule.kinetic_ratio * strain && worst_servo_error <= rule.servo_tolerance;
}

struct RestWatch {
  double since = -1.0;  // stage time of the first row of the present run of rows at rest; < 0: none; in checkpoints

  // `t_stage`: time since the stage started (s). True when the stage should end now.
  bool update(const EndAtRestSpec& rule, double t_stage, bool at_rest) {
    if (t_stage < rule.after || !at_rest) {
      since = -1.0;
      return false;
    }
    if (since < 0.0) since = t_stage;
    return t_stage - since >= rule.hold;
  }
};

}  // namespace dem
