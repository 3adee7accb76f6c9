// Runs a deck's stages on one process: the generic driver behind `dem run`.
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <fmt/ostream.h>
#include <ostream>

#include "core/run_api.hpp"
#include "core/system.hpp"
#include "scenarios/populate.hpp"
#include "scenarios/tine.hpp"

namespace dem {
namespace {

double choose_dt(System& sys, const SimulationSpec& spec) {
  return spec.time.automatic ? spec.time.safety * sys.critical_time_step() : spec.time.step;
}

void print_state(std::ostream& out, const System& sys, const char* label) {
  const EnergyReport e = sys.energy();
  out << fmt::format("{:>8} t={:.5f} s  step={}  contacts={}  bonds={}  KE={:.4e} J\n", label, sys.time(),
                     sys.counters().steps, sys.active_contacts(), sys.intact_parallel_bonds() + sys.intact_contact_bonds(),
                     e.kinetic());
}

}  // namespace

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

int run_simulation(const SimulationSpec& spec, std::ostream& out) {
  System sys(spec);
  if (const std::string err = populate(sys, spec); !err.empty()) {
    out.flush();
    fmt::print(stderr, "{}: {}\n", spec.deck_path, err);
    return 2;
  }
  out << fmt::format("dem {}: {} ({} balls, {} walls, {} law)\n", DEM_VERSION, spec.title.empty() ? spec.deck_path : spec.title,
                     sys.particles.size(), sys.walls.size(), spec.law == ContactLaw::Linear ? "linear" : "Hertz-Mindlin");
  const auto t0 = std::chrono::steady_clock::now();
  sys.set_dt(choose_dt(sys, spec));
  const EnergyReport e0 = sys.energy();
  const double mech0 = e0.kinetic() + e0.stored();
  std::vector<double> peak_force(sys.walls.size(), 0.0);

  for (const StageSpec& stage : spec.stages) {
    sys.set_damping(stage.damping ? *stage.damping : spec.damping);
    if (stage.install_bonds) {
      const std::size_t made = sys.install_bonds();
      out << fmt::format("stage {}: installed {} bonds\n", stage.name, made);
    }
    if (stage.reset_wall_work) sys.reset_wall_work();
    sys.set_dt(choose_dt(sys, spec));
    const double t_end = sys.time() + stage.duration;
    const auto broken0 = sys.counters().broken_parallel + sys.counters().broken_contact;
    out << fmt::format("stage {}: {:.4f} s with dt = {:.3e} s\n", stage.name, stage.duration, sys.dt());
    std::int64_t rebuilds_seen = sys.counters().rebuilds;
    while (sys.time() + 0.5 * sys.dt() < t_end) {
      sys.step();
      for (std::size_t w = 0; w < sys.walls.size(); ++w)
        peak_force[w] = std::max(peak_force[w], norm(sys.wall_load(w).force));
      if (spec.time.automatic && sys.counters().rebuilds != rebuilds_seen) {
        rebuilds_seen = sys.counters().rebuilds;
        sys.set_dt(choose_dt(sys, spec));
      }
      if (spec.output.print_every > 0 && sys.counters().steps % spec.output.print_every == 0) print_state(out, sys, "");
    }
    print_state(out, sys, stage.name.c_str());
    const auto broken = sys.counters().broken_parallel + sys.counters().broken_contact - broken0;
    if (broken > 0) out << fmt::format("stage {}: {} bonds broke\n", stage.name, broken);
  }

  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const EnergyReport e = sys.energy();
  out << fmt::format("walls (peak |force| over the run, final force, moment about the output axis):\n");
  for (std::size_t w = 0; w < sys.walls.size(); ++w) {
    const WallLoad& l = sys.wall_load(w);
    out << fmt::format("  {:<14} peak {:.4e} N  F=({:.3e}, {:.3e}, {:.3e}) N  M={:.3e} N m  work={:.4e} J\n",
                       sys.walls[w].name(), peak_force[w], l.force.x, l.force.y, l.force.z,
                       l.moment_about(spec.output.moment_point, spec.output.moment_axis), e.acc.wall_work[w]);
  }
  const double imbalance = e.imbalance(mech0);
  const double scale = std::abs(e.acc.gravity_work) + std::abs(e.wall_work_total()) + std::abs(mech0);
  out << fmt::format("energy: kinetic {:.4e}  strain {:.4e}  gravity work {:.4e}  wall work {:.4e} J\n", e.kinetic(),
                     e.stored(), e.acc.gravity_work, e.wall_work_total());
  out << fmt::format("        friction {:.4e}  viscous {:.4e}  local damping {:.4e}  bonds released {:.4e} J\n",
                     e.acc.friction, e.acc.viscous, e.acc.local_damping, e.acc.bond_released);
  out << fmt::format("        imbalance {:.3e} J ({:.3f} % of the work)\n", imbalance, scale > 0 ? 100.0 * imbalance / scale : 0.0);
  out << fmt::format("bonds: {} intact, {} broken; {} steps, {} neighbour rebuilds, {:.2f} s wall time, {:.1f} ns per particle-step\n",
                     sys.intact_parallel_bonds() + sys.intact_contact_bonds(),
                     sys.counters().broken_parallel + sys.counters().broken_contact, sys.counters().steps,
                     sys.counters().rebuilds, wall_s,
                     sys.counters().steps > 0 ? 1e9 * wall_s / (double(sys.counters().steps) * double(sys.particles.size())) : 0.0);
  return 0;
}

}  // namespace dem
