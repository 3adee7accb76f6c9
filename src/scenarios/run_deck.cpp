// What the deck reader asks of the engine before a run: can the balls be placed, and the critical step.
// (`dem run` itself is src/parallel/parallel_run.cpp, on any number of ranks.)

#include "core/run_api.hpp"
#include "core/system.hpp"
#include "scenarios/populate.hpp"
#include "scenarios/tine.hpp"

namespace dem {

std::string population_problem(const SimulationSpec& spec) {
  System sys(spec);
  std::string problem = populate(sys, spec);
  // A tine wall through balls at t = 0 would fling them out at the first step.
  if (problem.empty() && spec.tine) problem = tine_overlap_problem(sys);
  return problem;
}

double estimate_critical_step(const SimulationSpec& spec) {
  System sys(spec);
  if (!populate(sys, spec).empty()) return 0.0;
  if (!spec.stages.empty() && spec.stages.front().install_bonds) sys.install_bonds();
  return sys.critical_time_step();
}

}  // namespace dem
