#pragma once
// The rule of [stage.end_after_peak] (spec.hpp): track the largest magnitude a watched force reaches in the stage
// and end the stage once the force has fallen to (1 - drop) of it. The caller feeds the force summed exactly over
// ranks on the output rows, so every rank takes the same decision at the same step, on any rank count.
#include <cmath>

#include "core/spec.hpp"

namespace dem {

struct PeakWatch {
  double peak = 0.0;  // largest |force| seen since `after` (N); stored in checkpoints

  // `t_stage`: time since the stage started (s); `force`: the watched component of the summed wall force (N).
  // True when the stage should end now.
  bool update(const EndAfterPeakSpec& rule, double t_stage, double force) {
    if (t_stage < rule.after) return false;
    const double m = std::abs(force);
    if (m > peak) peak = m;
    return peak > 0.0 && m <= (1.0 - rule.drop) * peak;
  }
};

}  // namespace dem
