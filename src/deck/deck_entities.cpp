// The lists of a deck: [[material]], [[wall]], [[box]], [[particle]], [[fill]], [[stage]].
#include <algorithm>

#include <fmt/format.h>

#include "deck/deck_sections.hpp"
#include "deck/polygon.hpp"

namespace dem::deck_detail {
namespace {

constexpr Range kPoisson{-1.0, 0.5, false, false};  // (-1, 0.5): the bounds make G or E/(1-nu) degenerate

// A name that must be non-empty and differ from every name already in `taken`.
template <class T>
bool read_unique_name(Section& s, const std::vector<T>& taken, std::string_view what, std::string& out) {
  if (!s.string("name", out, Need::Required)) return false;
  if (out.empty()) {
    s.error("name", "must not be empty");
    return false;
  }
  for (const T& t : taken) {
    if (t.name == out) {
      s.error("name", fmt::format("another {} is already named \"{}\"", what, out));
      return false;
    }
  }
  return true;
}

// A material-law value that is required only under one contact law.
void read_law_number(Section& s, std::string_view key, double& out, const Range& range, bool required,
                     std::string_view law) {
  if (required && !s.has(key)) {
    s.node(key);
    s.error(key, fmt::format("required when contact_law = \"{}\"", law));
    return;
  }
  s.number(key, out, range);
}

// The `material` key of a [[particle]] or [[fill]]: a name, stored as an index into spec.materials.
void read_material_ref(Section& s, const SimulationSpec& spec, int& out) {
  std::string name;
  if (!s.string("material", name, Need::Required)) return;
  std::string known;
  for (std::size_t i = 0; i < spec.materials.size(); ++i) {
    if (spec.materials[i].name == name) {
      out = static_cast<int>(i);
      return;
    }
    const std::string quoted = fmt::format("\"{}\"", spec.materials[i].name);
    if (known.find(quoted) == std::string::npos) known += (known.empty() ? "" : ", ") + quoted;
  }
  s.error("material", known.empty() ? fmt::format("unknown material \"{}\": the deck has no [[material]]", name)
                                    : fmt::format("unknown material \"{}\" (the deck defines {})", name, known));
}

void read_vertices(Section& w, std::vector<Vec3>& out) {
  const toml::node* n = w.node("vertices");
  if (n == nullptr) {
    w.missing("vertices");
    return;
  }
  const toml::array* a = n->as_array();
  if (a == nullptr) {
    w.error("vertices", fmt::format("must be an array of [x, y, z] points (got {})", type_name(*n)));
    return;
  }
  for (std::size_t i = 0; i < a->size(); ++i) {
    Vec3 v;
    std::string why;
    if (!to_vec3((*a)[i], v, why)) {
      w.error("vertices", fmt::format("vertex {} {}", i, why));
      return;
    }
    out.push_back(v);
  }
  if (const std::string why = check_wall_polygon(out); !why.empty()) w.error("vertices", why);
}

void read_motion(Section& wall, WallMotionSpec& m) {
  Section s = wall.child("motion");
  s.vec3("velocity", m.velocity);
  s.vec3("amplitude", m.amplitude);
  s.number("frequency", m.frequency, kNonNegative);
  s.number("phase", m.phase);
  s.direction("axis", m.axis);
  s.vec3("center", m.center);
  s.number("angular_rate", m.angular_rate);
  s.number("angle_amplitude", m.angle_amplitude);
  s.number("angle_frequency", m.angle_frequency, kNonNegative);
  s.number("angle_phase", m.angle_phase);
  if (s.number("start", m.start, kNonNegative) && s.has("start_stage"))
    s.error("start_stage", "give either start or start_stage, not both");
  s.string("start_stage", m.start_stage);
  s.finish();
}

// [wall.servo]: present means enabled; exactly one of target_force (N) and target_stress (Pa, times the
// polygon's area) is required.
void read_servo(Section& wall, const std::vector<Vec3>& vertices, ServoSpec& sv) {
  Section s = wall.child("servo");
  if (!s.present()) return;
  sv.enabled = true;
  if (!s.has("direction")) s.error("direction", "a servo wall needs the direction it advances in");
  s.direction("direction", sv.direction);
  const bool force = s.has("target_force"), stress = s.has("target_stress");
  if (force == stress) s.error(force ? "target_stress" : "target_force", "give exactly one of target_force and target_stress");
  double target_stress = 0.0;
  s.number("target_force", sv.target_force, kNonNegative);
  s.number("target_stress", target_stress, kNonNegative);
  if (stress && vertices.size() >= 3) {
    Vec3 area2{};  // Newell: twice the vector area
    for (std::size_t k = 0; k < vertices.size(); ++k) area2 += cross(vertices[k], vertices[(k + 1) % vertices.size()]);
    sv.target_force = target_stress * 0.5 * norm(area2);
  }
  s.number("relaxation", sv.relaxation, Range{0.0, 1.0, false, true});
  s.number("max_speed", sv.max_speed, kPositive);
  s.number("start", sv.start, kNonNegative);
  s.number("integral_time", sv.integral_time, kNonNegative);  // PI servo (spec.hpp ServoSpec); 0: proportional
  s.number("cycle_period", sv.cycle_period, kNonNegative);  // cycled target (spec.hpp ServoSpec)
  s.integer("cycles", sv.cycles, 0);
  if (s.has("cycles") && !s.has("cycle_period")) s.error("cycles", "needs cycle_period (the length of one cycle)");
  s.finish();
}

void read_contact_numbers(Section& s, WallSpec& w) {
  s.number("kn", w.kn, kPositive, Need::Required);
  s.number("ks", w.ks, kPositive, Need::Required);
  s.number("friction", w.friction, kNonNegative);
  s.choice("friction_rule", w.friction_rule, {{"smaller", WallFrictionRule::Smaller}, {"wall", WallFrictionRule::Wall}});
  double mu_r = 0.0;
  if (s.number("rolling_friction", mu_r, kNonNegative)) w.rolling_friction = mu_r;  // none: the ball's
}

// Face `axis` of the box, at its min or max. Every face is listed so that its right-hand normal points
// into the box, towards the balls it holds: (b, c) = the next two axes in cyclic order, and
// e_b x e_c = +e_axis.
std::vector<Vec3> box_face(const Vec3& lo, const Vec3& hi, int axis, bool upper) {
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  auto point = [&](double vb, double vc) {
    Vec3 p;
    p[axis] = upper ? hi[axis] : lo[axis];
    p[b] = vb;
    p[c] = vc;
    return p;
  };
  if (!upper) return {point(lo[b], lo[c]), point(hi[b], lo[c]), point(hi[b], hi[c]), point(lo[b], hi[c])};
  return {point(lo[b], lo[c]), point(lo[b], hi[c]), point(hi[b], hi[c]), point(hi[b], lo[c])};
}

// Every name in `names` (the value of `key`) must be a [[wall]] of the deck.
void check_wall_names(Section& s, std::string_view key, const std::vector<std::string>& names, const SimulationSpec& spec) {
  for (const std::string& name : names)
    if (std::none_of(spec.walls.begin(), spec.walls.end(), [&](const WallSpec& w) { return w.name == name; }))
      s.error(key, fmt::format("there is no wall named \"{}\"", name));
}

}  // namespace

// Used by [[box]], [[fill]] and [domain].
bool check_box(Section& s, const Vec3& lo, const Vec3& hi) {
  for (int i = 0; i < 3; ++i) {
    if (!(hi[i] > lo[i])) {
      s.error("max", fmt::format("must exceed min in every component ({} component: max {} <= min {})",
                                 "xyz"[i], hi[i], lo[i]));
      return false;
    }
  }
  return true;
}

void read_materials(Section& root, SimulationSpec& spec) {
  const bool linear = spec.law == ContactLaw::Linear;
  for (Section& m : root.children("material")) {
    MaterialSpec mat;
    read_unique_name(m, spec.materials, "material", mat.name);
    m.number("density", mat.density, kPositive, Need::Required);
    read_law_number(m, "kn", mat.kn, kPositive, linear, "linear");
    read_law_number(m, "ks", mat.ks, kPositive, linear, "linear");
    m.number("friction", mat.friction, kNonNegative);
    m.number("rolling_friction", mat.rolling_friction, kNonNegative);
    read_law_number(m, "shear_modulus", mat.shear_modulus, kPositive, !linear, "hertz_mindlin");
    read_law_number(m, "poisson", mat.poisson, kPoisson, !linear, "hertz_mindlin");
    m.finish();
    spec.materials.push_back(mat);
  }
}

void read_walls(Section& root, SimulationSpec& spec) {
  for (Section& s : root.children("wall")) {
    WallSpec w;
    read_unique_name(s, spec.walls, "wall", w.name);
    read_vertices(s, w.vertices);
    read_contact_numbers(s, w);
    read_motion(s, w.motion);
    read_servo(s, w.vertices, w.servo);
    s.finish();
    spec.walls.push_back(std::move(w));
  }
}

void read_boxes(Section& root, SimulationSpec& spec) {
  static constexpr std::string_view kFaces[3][2] = {{"xmin", "xmax"}, {"ymin", "ymax"}, {"zmin", "zmax"}};
  for (Section& s : root.children("box")) {
    WallSpec proto;
    std::string name;
    const bool named = s.string("name", name, Need::Required);
    Vec3 lo, hi;
    const bool have_lo = s.vec3("min", lo, Need::Required);
    if (s.vec3("max", hi, Need::Required) && have_lo) check_box(s, lo, hi);
    read_contact_numbers(s, proto);
    s.finish();
    for (int axis = 0; axis < 3; ++axis) {
      for (int upper = 0; upper < 2; ++upper) {
        WallSpec w = proto;
        w.name = fmt::format("{}.{}", name, kFaces[axis][upper]);
        w.vertices = box_face(lo, hi, axis, upper != 0);
        for (const WallSpec& other : spec.walls)
          if (named && other.name == w.name) s.error("name", fmt::format("another wall is already named \"{}\"", w.name));
        spec.walls.push_back(std::move(w));
      }
    }
  }
}

void read_particles(Section& root, SimulationSpec& spec) {
  for (Section& s : root.children("particle")) {
    ParticleSpec p;
    s.vec3("position", p.position, Need::Required);
    s.number("radius", p.radius, kPositive, Need::Required);
    read_material_ref(s, spec, p.material);
    s.vec3("velocity", p.velocity);
    s.vec3("spin", p.spin);
    s.boolean("fix_spin", p.fix_spin);
    s.boolean("fix_translation", p.fix_translation);
    s.finish();
    spec.particles.push_back(p);
  }
}

void read_fills(Section& root, SimulationSpec& spec) {
  for (Section& s : root.children("fill")) {
    FillSpec f;
    const bool have_lo = s.vec3("min", f.min, Need::Required);
    if (s.vec3("max", f.max, Need::Required) && have_lo) check_box(s, f.min, f.max);
    s.integer("count", f.count, 1, Need::Required);
    const bool have_rmin = s.number("radius_min", f.radius_min, kPositive, Need::Required);
    if (s.number("radius_max", f.radius_max, kPositive, Need::Required) && have_rmin && f.radius_min > f.radius_max)
      s.error("radius_min", fmt::format("must not exceed radius_max (got {} > {})", f.radius_min, f.radius_max));
    read_material_ref(s, spec, f.material);
    std::int64_t seed = static_cast<std::int64_t>(f.seed);
    if (s.integer("seed", seed, 0)) f.seed = static_cast<std::uint64_t>(seed);
    s.choice("numbering", f.numbering, {{"layers", FillNumbering::Layers}, {"morton", FillNumbering::Morton}});
    s.finish();
    spec.fills.push_back(f);
  }
}

void read_stages(Section& root, Section& sim, SimulationSpec& spec, std::optional<double> run_duration) {
  const bool have_bonds = spec.bonds.parallel.has_value() || spec.bonds.contact.has_value();
  for (Section& s : root.children("stage")) {
    StageSpec st;
    read_unique_name(s, spec.stages, "stage", st.name);
    s.number("duration", st.duration, kNonNegative, Need::Required);
    if (s.boolean("install_bonds", st.install_bonds) && st.install_bonds && !have_bonds)
      s.error("install_bonds", "there are no bonds to install: the deck has no [bonds.parallel] or [bonds.contact]");
    s.boolean("reset_wall_work", st.reset_wall_work);
    if (s.strings("walls_off", st.walls_off)) check_wall_names(s, "walls_off", st.walls_off, spec);
    double z = 0.0;
    if (s.number("remove_above", z)) st.remove_above = z;
    double mu = 0.0;
    if (s.number("ball_friction", mu, kNonNegative)) st.ball_friction = mu;
    for (Section& wf : s.children("wall_friction")) {
      WallFrictionSpec o;
      if (wf.string("wall", o.wall, Need::Required)) {
        check_wall_names(wf, "wall", {o.wall}, spec);
        if (std::any_of(st.wall_friction.begin(), st.wall_friction.end(),
                        [&](const WallFrictionSpec& e) { return e.wall == o.wall; }))
          wf.error("wall", fmt::format("\"{}\" is given twice in this stage", o.wall));
      }
      wf.number("friction", o.friction, kNonNegative, Need::Required);
      wf.finish();
      st.wall_friction.push_back(o);
    }
    Section sd = s.child("scale_density");
    if (sd.present()) {
      DensityScalingSpec ds;
      const bool ok = sd.number("bulk_density", ds.bulk_density, kPositive, Need::Required) &
                      sd.vec3("min", ds.min, Need::Required) & sd.vec3("max", ds.max, Need::Required);
      if (ok && !(ds.min.x < ds.max.x && ds.min.y < ds.max.y && ds.min.z < ds.max.z))
        sd.error("max", "the box must have max > min on every axis");
      sd.finish();
      st.scale_density = ds;
    }
    Section ep = s.child("end_after_peak");
    if (ep.present()) {
      EndAfterPeakSpec e;
      if (ep.strings("walls", e.walls)) {
        if (e.walls.empty()) ep.error("walls", "name at least one wall whose force is watched");
        check_wall_names(ep, "walls", e.walls, spec);
      } else if (!ep.has("walls")) {
        ep.missing("walls");
      }
      ep.choice("component", e.component, {{"x", 0}, {"y", 1}, {"z", 2}});
      if (!ep.has("component")) ep.missing("component");
      ep.number("drop", e.drop, Range{0.0, 1.0, false, false}, Need::Required);
      ep.number("after", e.after, kNonNegative);
      ep.finish();
      st.end_after_peak = e;
    }
    Section er = s.child("end_at_rest");
    if (er.present()) {
      EndAtRestSpec e;
      er.number("kinetic_ratio", e.kinetic_ratio, kPositive, Need::Required);
      er.number("servo_tolerance", e.servo_tolerance, kPositive);
      er.number("hold", e.hold, kNonNegative);
      er.number("after", e.after, kNonNegative);
      er.finish();
      st.end_at_rest = e;
    }
    Section d = s.child("damping");
    DampingSpec damping = spec.damping;  // a stage's damping starts from the run's
    read_damping_keys(d, damping);
    if (d.present()) st.damping = damping;
    s.finish();
    spec.stages.push_back(std::move(st));
  }
  // A stage that ends early moves the start of every later one: only the last may (the later stages' start
  // times, and wall motions tied to them, are fixed by the durations). Its test runs on the output rows.
  std::vector<Section> stage_sections = root.children("stage");
  for (std::size_t k = 0; k < spec.stages.size() && k < stage_sections.size(); ++k) {
    if (!spec.stages[k].end_after_peak) continue;
    if (k + 1 != spec.stages.size())
      stage_sections[k].error("end_after_peak", "only the last stage can end early: the stages after it start at "
                                                "times fixed by the durations");
    else if (spec.output.every <= 0)
      stage_sections[k].error("end_after_peak", "needs [output] every > 0: the watched force is tested on the output rows");
  }
  for (std::size_t k = 0; k < spec.stages.size() && k < stage_sections.size(); ++k) {
    if (!spec.stages[k].end_at_rest) continue;
    if (spec.stages[k].end_after_peak)
      stage_sections[k].error("end_at_rest", "give either end_at_rest or end_after_peak in a stage, not both");
    else if (spec.output.every <= 0)
      stage_sections[k].error("end_at_rest", "needs [output] every > 0: the rest is tested on the output rows");
  }
  // [simulation] duration is the short form of a single stage; both at once would be ambiguous.
  const bool duration_given = sim.has("duration"), staged = root.has("stage");
  if (staged && duration_given) {
    sim.error("duration", "give either [simulation] duration or [[stage]] tables, not both");
  } else if (!staged && !duration_given) {
    sim.error("duration", "required when the deck has no [[stage]] tables");
  } else if (!staged && run_duration) {
    StageSpec st;
    st.name = "run";
    st.duration = *run_duration;
    spec.stages.push_back(std::move(st));
  }
  // [wall.motion] start_stage: the wall starts moving when that stage starts.
  std::vector<Section> walls = root.children("wall");
  for (std::size_t w = 0; w < spec.walls.size() && w < walls.size(); ++w) {
    WallMotionSpec& m = spec.walls[w].motion;
    if (m.start_stage.empty()) continue;
    double t = 0.0;
    bool found = false;
    for (const StageSpec& st : spec.stages) {
      if (st.name == m.start_stage) { found = true; break; }
      t += st.duration;
    }
    Section motion = walls[w].child("motion");
    if (!found) motion.error("start_stage", fmt::format("there is no stage named \"{}\"", m.start_stage));
    m.start = t;
  }
}

}  // namespace dem::deck_detail
