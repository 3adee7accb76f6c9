// The run-wide tables of a deck: [simulation], [time], [damping], [bonds], [output], [parallel].
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "deck/deck_sections.hpp"

namespace dem::deck_detail {
namespace {

constexpr Range kUnitInterval{0.0, 1.0, false, true};      // (0, 1]
constexpr Range kLocalDamping{0.0, 1.0, true, false};      // [0, 1): alpha = 1 would cancel every force
// [1, inf): a load imbalance max/mean is never below 1, so a lower threshold would re-partition every check.
constexpr Range kAtLeastOne{1.0, kPositive.hi, true, true};

}  // namespace

std::optional<double> read_simulation(Section& sim, SimulationSpec& spec) {
  sim.vec3("gravity", spec.gravity);
  sim.choice<ContactLaw>("contact_law", spec.law,
                         {{"linear", ContactLaw::Linear}, {"hertz_mindlin", ContactLaw::HertzMindlin}});
  // Left at 0 when absent: the caller then derives it from the smallest radius.
  sim.number("skin", spec.skin, kPositive);
  double duration = 0.0;
  const bool valid = sim.number("duration", duration, kNonNegative);
  sim.finish();
  return valid ? std::optional<double>(duration) : std::nullopt;
}

void read_time(Section& root, TimeSpec& time) {
  Section t = root.child("time");
  if (const toml::node* n = t.node("step")) {
    const std::optional<std::string> word = n->value<std::string>();
    const std::optional<double> value = n->is_number() ? n->value<double>() : std::nullopt;
    if (word && *word == "auto") {
      time.automatic = true;
    } else if (value && std::isfinite(*value) && *value > 0.0) {
      time.automatic = false;
      time.step = *value;
    } else {
      const std::string got = word ? fmt::format("\"{}\"", *word)
                              : value ? fmt::format("{}", *value)
                                      : fmt::format("a {}", type_name(*n));
      t.error("step", fmt::format("must be \"auto\" or a positive number of seconds (got {})", got));
    }
  }
  t.number("safety_factor", time.safety, kUnitInterval);
  t.boolean("force", time.force);
  t.finish();
}

void read_damping_keys(Section& table, DampingSpec& damping) {
  table.number("local", damping.local, kLocalDamping);
  table.number("viscous_normal", damping.viscous_normal, kNonNegative);
  table.number("viscous_shear", damping.viscous_shear, kNonNegative);
  table.choice<ViscousMass>("viscous_mass", damping.mass_rule,
                            {{"reduced", ViscousMass::Reduced}, {"mean", ViscousMass::Mean}});
  table.boolean("no_tension", damping.no_tension);
  table.finish();
}

void read_bonds(Section& root, BondSpec& bonds) {
  Section b = root.child("bonds");
  b.number("install_gap", bonds.install_gap, kNonNegative);
  Section par = b.child("parallel");
  if (par.present()) {
    ParallelBondSpec p;
    par.number("kn", p.kn, kPositive, Need::Required);
    par.number("ks", p.ks, kPositive, Need::Required);
    par.number("normal_strength", p.normal_strength, kPositive, Need::Required);
    par.number("shear_strength", p.shear_strength, kPositive, Need::Required);
    par.number("radius_multiplier", p.radius_multiplier, kUnitInterval);
    bonds.parallel = p;
  }
  par.finish();
  Section con = b.child("contact");
  if (con.present()) {
    ContactBondSpec c;
    con.number("normal_strength", c.normal_strength, kPositive, Need::Required);
    con.number("shear_strength", c.shear_strength, kPositive, Need::Required);
    bonds.contact = c;
  }
  con.finish();
  b.finish();
}

void read_output(Section& root, OutputSpec& output) {
  Section o = root.child("output");
  o.integer("print_every", output.print_every, 0);
  o.string("file", output.file);
  o.integer("every", output.every, 0);
  o.integer("checkpoint_every", output.checkpoint_every, 0);
  o.number("checkpoint_minutes", output.checkpoint_minutes, kNonNegative);
  if (o.string("checkpoint_dir", output.checkpoint_dir) && output.checkpoint_dir.empty())
    o.error("checkpoint_dir", "must not be empty (use \".\" for the working directory)");
  o.integer("checkpoint_keep", output.checkpoint_keep, 1);
  o.vec3("moment_point", output.moment_point);
  o.direction("moment_axis", output.moment_axis);
  o.string("snapshot_file", output.snapshot_file);
  o.integer("snapshot_every", output.snapshot_every, 0);
  o.finish();
}

void read_bed(Section& root, SimulationSpec& spec) {
  Section b = root.child("bed");
  if (!b.present()) return;
  if (b.string("file", spec.bed.file, Need::Required) && spec.bed.file.empty()) b.error("file", "must not be empty");
  if (b.string("after_stage", spec.bed.after_stage, Need::Required) &&
      std::none_of(spec.stages.begin(), spec.stages.end(), [&](const StageSpec& st) { return st.name == spec.bed.after_stage; }))
    b.error("after_stage", fmt::format("there is no stage named \"{}\"", spec.bed.after_stage));
  else if (!spec.stages.empty() && spec.stages.back().name == spec.bed.after_stage)
    b.error("after_stage", "the bed must be saved before the last stage: a run that starts from it would have nothing left to do");
  b.finish();
}

void read_domain(Section& root, SimulationSpec& spec) {
  Section d = root.child("domain");
  if (!d.present()) return;
  DomainSpec dom;
  const bool have_lo = d.vec3("min", dom.min, Need::Required);
  const bool have_hi = d.vec3("max", dom.max, Need::Required);
  d.finish();
  if (!(have_lo && have_hi) || !check_box(d, dom.min, dom.max)) return;
  auto vec = [](const Vec3& v) { return fmt::format("[{}, {}, {}]", v.x, v.y, v.z); };
  // Balls that start outside would be deleted at once: a deck that asks for that has a typo in one of the boxes.
  auto inside = [&](const Vec3& p) {
    return p.x >= dom.min.x && p.x <= dom.max.x && p.y >= dom.min.y && p.y <= dom.max.y && p.z >= dom.min.z && p.z <= dom.max.z;
  };
  for (std::size_t k = 0; k < spec.fills.size(); ++k)
    if (!inside(spec.fills[k].min) || !inside(spec.fills[k].max))
      d.error("max", fmt::format("[[fill]] {} ({} to {}) does not lie inside the domain ({} to {}): its balls would be deleted", k + 1,
                                 vec(spec.fills[k].min), vec(spec.fills[k].max), vec(dom.min), vec(dom.max)));
  for (std::size_t k = 0; k < spec.particles.size(); ++k)
    if (!inside(spec.particles[k].position))
      d.error("max", fmt::format("[[particle]] {} at {} lies outside the domain ({} to {}): it would be deleted", k + 1,
                                 vec(spec.particles[k].position), vec(dom.min), vec(dom.max)));
  spec.domain = dom;
}

void read_parallel(Section& root, ParallelSpec& parallel) {
  Section p = root.child("parallel");
  p.choice<PartitionKind>("partition", parallel.partition,
                          {{"metis", PartitionKind::Metis}, {"equal_slabs", PartitionKind::EqualSlabs}, {"balanced", PartitionKind::Balanced}});
  p.number("rebalance_threshold", parallel.rebalance_threshold, kAtLeastOne);
  p.integer("rebalance_every", parallel.rebalance_every, 0);
  p.finish();
}

}  // namespace dem::deck_detail
