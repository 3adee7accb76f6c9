// print_resolved_deck: the spec written back as a deck, every default spelled out. The layout mirrors what
// read_deck accepts key for key, so the output of `dem check` is itself a valid deck; numbers are written
// with round-trip precision so re-reading it reproduces the spec exactly.
#include <numbers>
#include <ostream>
#include <utility>

#include <fmt/format.h>

#include "deck/deck.hpp"
#include "deck/section.hpp"

namespace dem {
namespace {

using deck_detail::toml_number;

std::string quoted(std::string_view s) {
  std::string out = "\"";
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        // Other control characters are not allowed raw in a TOML basic string.
        if (c < 0x20 || c == 0x7f) out += fmt::format("\\u{:04X}", c);
        else out += ch;
    }
  }
  return out + "\"";
}

std::string vec(const Vec3& v) {
  return fmt::format("[{}, {}, {}]", toml_number(v.x), toml_number(v.y), toml_number(v.z));
}

std::string boolean(bool b) { return b ? "true" : "false"; }

// Every line of the output is `key = value`, so one helper per value type keeps the layout uniform.
void kv(std::ostream& out, std::string_view key, const std::string& value) { out << key << " = " << value << '\n'; }
void kv(std::ostream& out, std::string_view key, double value) { kv(out, key, toml_number(value)); }

void print_damping(std::ostream& out, std::string_view header, const DampingSpec& d) {
  out << '\n' << header << '\n';
  kv(out, "local", d.local);
  kv(out, "viscous_normal", d.viscous_normal);
  kv(out, "viscous_shear", d.viscous_shear);
  kv(out, "viscous_mass", quoted(d.mass_rule == ViscousMass::Reduced ? "reduced" : "mean"));
  kv(out, "no_tension", boolean(d.no_tension));
}

void print_globals(const SimulationSpec& s, std::ostream& out) {
  kv(out, "title", quoted(s.title));
  out << "\n[simulation]\n";
  kv(out, "gravity", vec(s.gravity));
  kv(out, "contact_law", quoted(s.law == ContactLaw::Linear ? "linear" : "hertz_mindlin"));
  kv(out, "skin", s.skin);
  out << "\n[time]\n";
  kv(out, "step", s.time.automatic ? quoted("auto") : toml_number(s.time.step));
  kv(out, "safety_factor", s.time.safety);
  kv(out, "force", boolean(s.time.force));
  print_damping(out, "[damping]", s.damping);
  out << "\n[bonds]\n";
  kv(out, "install_gap", s.bonds.install_gap);
  if (const auto& p = s.bonds.parallel) {
    out << "\n[bonds.parallel]\n";
    kv(out, "kn", p->kn);
    kv(out, "ks", p->ks);
    kv(out, "normal_strength", p->normal_strength);
    kv(out, "shear_strength", p->shear_strength);
    kv(out, "radius_multiplier", p->radius_multiplier);
  }
  if (const auto& c = s.bonds.contact) {
    out << "\n[bonds.contact]\n";
    kv(out, "normal_strength", c->normal_strength);
    kv(out, "shear_strength", c->shear_strength);
  }
  out << "\n[output]\n";
  const OutputSpec& o = s.output;
  kv(out, "print_every", fmt::format("{}", o.print_every));
  kv(out, "file", quoted(o.file));
  kv(out, "every", fmt::format("{}", o.every));
  kv(out, "checkpoint_every", fmt::format("{}", o.checkpoint_every));
  kv(out, "checkpoint_minutes", o.checkpoint_minutes);
  kv(out, "checkpoint_dir", quoted(o.checkpoint_dir));
  kv(out, "checkpoint_keep", fmt::format("{}", o.checkpoint_keep));
  kv(out, "moment_point", vec(o.moment_point));
  kv(out, "moment_axis", vec(o.moment_axis));
  kv(out, "snapshot_file", quoted(o.snapshot_file));
  kv(out, "snapshot_every", fmt::format("{}", o.snapshot_every));
  out << "\n[parallel]\n";
  kv(out, "partition", quoted(s.parallel.partition == PartitionKind::Metis ? "metis" : s.parallel.partition == PartitionKind::Balanced ? "balanced" : "equal_slabs"));
  kv(out, "rebalance_threshold", s.parallel.rebalance_threshold);
  kv(out, "rebalance_every", fmt::format("{}", s.parallel.rebalance_every));
}

// A material keeps only the stiffness keys of the law in use (plus any others it gave): an unused key left
// at 0 would not pass the reader's range check when read back.
void print_material(const MaterialSpec& m, ContactLaw law, std::ostream& out) {
  out << "\n[[material]]\n";
  kv(out, "name", quoted(m.name));
  kv(out, "density", m.density);
  if (law == ContactLaw::Linear || m.kn > 0.0) kv(out, "kn", m.kn);
  if (law == ContactLaw::Linear || m.ks > 0.0) kv(out, "ks", m.ks);
  kv(out, "friction", m.friction);
  kv(out, "rolling_friction", m.rolling_friction);
  if (law == ContactLaw::HertzMindlin || m.shear_modulus > 0.0) {
    kv(out, "shear_modulus", m.shear_modulus);
    kv(out, "poisson", m.poisson);
  }
}

void print_wall(const WallSpec& w, std::ostream& out) {
  out << "\n[[wall]]\n";
  kv(out, "name", quoted(w.name));
  out << "vertices = [";
  for (std::size_t i = 0; i < w.vertices.size(); ++i) out << (i == 0 ? "" : ", ") << vec(w.vertices[i]);
  out << "]\n";
  kv(out, "kn", w.kn);
  kv(out, "ks", w.ks);
  kv(out, "friction", w.friction);
  kv(out, "friction_rule", quoted(w.friction_rule == WallFrictionRule::Wall ? "wall" : "smaller"));
  if (w.rolling_friction) kv(out, "rolling_friction", *w.rolling_friction);
  else out << "# rolling_friction: not given, the ball's\n";
  const WallMotionSpec& m = w.motion;
  out << "\n[wall.motion]\n";
  kv(out, "velocity", vec(m.velocity));
  kv(out, "amplitude", vec(m.amplitude));
  kv(out, "frequency", m.frequency);
  kv(out, "phase", m.phase);
  kv(out, "axis", vec(m.axis));
  kv(out, "center", vec(m.center));
  kv(out, "angular_rate", m.angular_rate);
  kv(out, "angle_amplitude", m.angle_amplitude);
  kv(out, "angle_frequency", m.angle_frequency);
  kv(out, "angle_phase", m.angle_phase);
  kv(out, "start", m.start);
  if (w.servo.enabled) {
    const ServoSpec& sv = w.servo;
    out << "\n[wall.servo]\n";
    kv(out, "direction", vec(sv.direction));
    kv(out, "target_force", sv.target_force);
    kv(out, "relaxation", sv.relaxation);
    kv(out, "max_speed", sv.max_speed);
    kv(out, "start", sv.start);
    kv(out, "integral_time", sv.integral_time);
    kv(out, "cycle_period", sv.cycle_period);
    kv(out, "cycles", std::to_string(sv.cycles));
  }
}

void print_particle(const ParticleSpec& p, const SimulationSpec& s, std::ostream& out) {
  out << "\n[[particle]]\n";
  kv(out, "position", vec(p.position));
  kv(out, "radius", p.radius);
  kv(out, "material", quoted(s.materials.at(static_cast<std::size_t>(p.material)).name));
  kv(out, "velocity", vec(p.velocity));
  kv(out, "spin", vec(p.spin));
  kv(out, "fix_spin", boolean(p.fix_spin));
  kv(out, "fix_translation", boolean(p.fix_translation));
}

void print_fill(const FillSpec& f, const SimulationSpec& s, std::ostream& out) {
  out << "\n[[fill]]\n";
  kv(out, "min", vec(f.min));
  kv(out, "max", vec(f.max));
  kv(out, "count", fmt::format("{}", f.count));
  kv(out, "radius_min", f.radius_min);
  kv(out, "radius_max", f.radius_max);
  kv(out, "material", quoted(s.materials.at(static_cast<std::size_t>(f.material)).name));
  kv(out, "seed", fmt::format("{}", f.seed));
  kv(out, "numbering", quoted(f.numbering == FillNumbering::Morton ? "morton" : "layers"));
}

void print_stage(const StageSpec& st, std::ostream& out) {
  out << "\n[[stage]]\n";
  kv(out, "name", quoted(st.name));
  kv(out, "duration", st.duration);
  kv(out, "install_bonds", boolean(st.install_bonds));
  kv(out, "reset_wall_work", boolean(st.reset_wall_work));
  std::string names;
  for (const std::string& w : st.walls_off) names += (names.empty() ? "" : ", ") + quoted(w);
  kv(out, "walls_off", "[" + names + "]");
  if (st.remove_above) kv(out, "remove_above", *st.remove_above);
  if (st.ball_friction) kv(out, "ball_friction", *st.ball_friction);
  for (const WallFrictionSpec& o : st.wall_friction) {
    out << "\n[[stage.wall_friction]]\n";
    kv(out, "wall", quoted(o.wall));
    kv(out, "friction", o.friction);
  }
  if (st.damping) print_damping(out, "[stage.damping]", *st.damping);
  if (st.end_after_peak) {
    const EndAfterPeakSpec& e = *st.end_after_peak;
    out << "\n[stage.end_after_peak]\n";
    std::string names;
    for (const std::string& w : e.walls) names += (names.empty() ? "" : ", ") + quoted(w);
    kv(out, "walls", "[" + names + "]");
    kv(out, "component", quoted(std::string(1, "xyz"[e.component])));
    kv(out, "drop", e.drop);
    kv(out, "after", e.after);
  }
  if (st.end_at_rest) {
    const EndAtRestSpec& e = *st.end_at_rest;
    out << "\n[stage.end_at_rest]\n";
    kv(out, "kinetic_ratio", e.kinetic_ratio);
    kv(out, "servo_tolerance", e.servo_tolerance);
    kv(out, "hold", e.hold);
    kv(out, "after", e.after);
  }
  if (st.scale_density) {
    out << "\n[stage.scale_density]\n";
    kv(out, "bulk_density", st.scale_density->bulk_density);
    kv(out, "min", vec(st.scale_density->min));
    kv(out, "max", vec(st.scale_density->max));
  }
}

void print_measurement_sphere(const MeasurementSphereSpec& m, std::ostream& out) {
  out << "\n[[measurement_sphere]]\n";
  kv(out, "name", quoted(m.name));
  kv(out, "center", vec(m.center));
  kv(out, "radius", m.radius);
}

// [tine] with every key spelled out (its walls are not printed: reading [tine] back makes them again), and
// the derived numbers as comments.
void print_tine(const TineSpec& t, std::ostream& out) {
  out << "\n[tine]\n";
  for (const auto& [key, value] :
       {std::pair<std::string_view, double>{"start_x", t.start_x}, {"y", t.y}, {"surface_z", t.surface_z}, {"depth", t.depth},
        {"speed", t.speed}, {"shank_thickness", t.shank_thickness}, {"shank_width", t.shank_width},
        {"shank_height", t.shank_height}, {"share_width", t.share_width}, {"share_length", t.share_length},
        {"rake_angle", t.rake_angle}, {"kn", t.kn}, {"ks", t.ks}, {"friction", t.friction}})
    kv(out, key, value);
  kv(out, "friction_rule", quoted(t.friction_rule == WallFrictionRule::Wall ? "wall" : "smaller"));
  if (t.rolling_friction) kv(out, "rolling_friction", *t.rolling_friction);
  else out << "# rolling_friction: not given, the balls'\n";
  if (t.start_stage.empty()) kv(out, "start", t.start);
  else kv(out, "start_stage", quoted(t.start_stage));
  out << fmt::format("# derived: motion starts at t = {} s; share tip at t = 0 {}\n", toml_number(t.start), vec(t.tip));
  out << "\n[tine.vibration]\n";
  kv(out, "amplitude", t.amplitude);
  kv(out, "frequency", t.frequency);
  kv(out, "vibrating_angle", t.vibrating_angle);
  kv(out, "pivot_height", t.pivot_height);
  kv(out, "crank_amplitude", t.crank_amplitude);
  out << fmt::format("# derived: pivot at t = 0 {}; r = pivot_height / cos(vibrating_angle) = {} m\n", vec(t.pivot),
                     toml_number(t.pivot_radius));
  out << fmt::format("# derived: A = amplitude / r = {} rad ({} deg); L = crank_amplitude r / amplitude = {} m (E.2.1)\n",
                     toml_number(t.angle_amplitude), toml_number(t.angle_amplitude * 180.0 / std::numbers::pi),
                     toml_number(t.crank_lever));
}

}  // namespace

void print_resolved_deck(const SimulationSpec& spec, std::ostream& out) {
  out << "# Resolved deck written by dem " DEM_VERSION " (dem check): every default is filled in.\n";
  print_globals(spec, out);
  for (const MaterialSpec& m : spec.materials) print_material(m, spec.law, out);
  for (const WallSpec& w : spec.walls)
    if (!spec.tine || w.name.rfind("tine.", 0) != 0) print_wall(w, out);
  for (const ParticleSpec& p : spec.particles) print_particle(p, spec, out);
  for (const FillSpec& f : spec.fills) print_fill(f, spec, out);
  for (const MeasurementSphereSpec& m : spec.measurement_spheres) print_measurement_sphere(m, out);
  for (const StageSpec& st : spec.stages) print_stage(st, out);
  if (spec.tine) print_tine(*spec.tine, out);
  if (spec.domain) {
    out << "\n[domain]  # a ball whose centre leaves this box is deleted\n";
    kv(out, "min", vec(spec.domain->min));
    kv(out, "max", vec(spec.domain->max));
  }
  if (!spec.bed.file.empty()) {
    out << fmt::format("\n# The bed's identity (the hash of {} and what it includes): {:016x}\n[bed]\n", spec.bed.source, spec.bed.identity);
    kv(out, "file", quoted(spec.bed.file));
    kv(out, "after_stage", quoted(spec.bed.after_stage));
  }
}

}  // namespace dem
