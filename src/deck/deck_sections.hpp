#pragma once
// Internal to the deck reader: one function per part of the deck. Each reads its tables into `spec`,
// reports every problem through the Section it is given, and never throws.
#include <optional>

#include "core/spec.hpp"
#include "deck/section.hpp"

namespace dem::deck_detail {

// The run-wide tables (deck_globals.cpp): [simulation], [time], [damping], [bonds], [output], [parallel]. read_simulation reads the [simulation] table `sim` and returns
// its duration when given and valid; read_stages later checks that against the [[stage]] tables.
std::optional<double> read_simulation(Section& sim, SimulationSpec& spec);
void read_time(Section& root, TimeSpec& time);
// Overrides only the keys the table gives, so [stage.damping] can start from the run's [damping].
void read_damping_keys(Section& table, DampingSpec& damping);
void read_bonds(Section& root, BondSpec& bonds);
void read_output(Section& root, OutputSpec& output);
void read_parallel(Section& root, ParallelSpec& parallel);
// [domain] (after the fills and particles, which must lie inside it).
void read_domain(Section& root, SimulationSpec& spec);
// [bed] (after the stages, which it names).
void read_bed(Section& root, SimulationSpec& spec);

// The lists of things (deck_entities.cpp). Materials must be read before particles and fills, which refer
// to them by name.
void read_materials(Section& root, SimulationSpec& spec);
void read_walls(Section& root, SimulationSpec& spec);
void read_boxes(Section& root, SimulationSpec& spec);
void read_particles(Section& root, SimulationSpec& spec);
void read_fills(Section& root, SimulationSpec& spec);
void read_stages(Section& root, Section& sim, SimulationSpec& spec, std::optional<double> run_duration);
// [[measurement_sphere]] (deck_measure.cpp), after the boxes, whose extent bounds the spheres.
void read_measurement_spheres(Section& root, SimulationSpec& spec);
// [tine] and [tine.vibration] (deck_tine.cpp): after the boxes (the "bin" gives defaults) and the stages
// (start_stage); appends the tine's walls and sets [output] moment_point/moment_axis unless the deck gives them.
void read_tine(Section& root, SimulationSpec& spec);

// Shared checks (deck_entities.cpp). check_box reports, on key "max", a box whose max does not exceed its
// min in every component; it returns whether the box is valid.
bool check_box(Section& s, const Vec3& lo, const Vec3& hi);

}  // namespace dem::deck_detail
