#pragma once
// What the command line needs from the engine, kept apart so the deck reader and main() stay thin.
#include <string>

#include "core/spec.hpp"

namespace dem {

// Critical time step (A.5.1-A.5.4, reduced for viscous damping by A.6.11-A.6.12), without the safety
// factor, for the initial state the spec describes (balls placed, bonds of the first stage installed).
double estimate_critical_step(const SimulationSpec& spec);

// Empty if the balls of the spec can be placed; otherwise "key: reason" (a fill that cannot hold its count,
// or balls that overlap the [tine] at t = 0).
std::string population_problem(const SimulationSpec& spec);

}  // namespace dem
