// Entry points of the deck reader: file handling, TOML parsing, the order of the sections, the checks that
// span several sections, and the time-step check that needs the engine.
#include "deck/deck.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>

#include <fmt/format.h>

#include "core/run_api.hpp"
#include "core/checkpoint_file.hpp"
#include "deck/deck_include.hpp"
#include "deck/deck_sections.hpp"

namespace dem {
namespace {

using deck_detail::Diagnostics;
using deck_detail::Section;

bool is_blank(const std::string& text) {
  return std::all_of(text.begin(), text.end(), [](unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; });
}

// The skin when the deck gives none: a tenth of the smallest radius, so the neighbour list stays cheap to
// rebuild for any size of ball.
double default_skin(const SimulationSpec& spec) {
  double r = std::numeric_limits<double>::infinity();
  for (const ParticleSpec& p : spec.particles) r = std::min(r, p.radius);
  for (const FillSpec& f : spec.fills) r = std::min(r, f.radius_min);
  return std::isfinite(r) ? 0.1 * r : 0.0;
}

// The bed's identity: the fragment that declares [bed] and every fragment included after it (what it
// includes, recursively, is merged right after it in `included`); the whole deck when [bed] is in the deck.
void set_bed_identity(SimulationSpec& spec) {
  std::string where = spec.deck_path;
  for (const SimulationSpec::Included& f : spec.included)
    if (f.declares_bed) where = f.path;
  spec.bed.source = where;
  std::uint64_t h = fnv1a64("bed", 3);
  auto add = [&](const std::string& text) { h = fnv1a64(text.data(), text.size(), h); };
  if (where == spec.deck_path) {
    add(spec.deck_text);
    for (const SimulationSpec::Included& f : spec.included) add(f.text);
  } else {
    int depth = 0;  // > 0 while inside the declaring fragment's subtree
    for (const SimulationSpec::Included& f : spec.included) {
      if (depth > 0 && f.depth <= depth) break;
      if (depth == 0 && f.path == where) depth = f.depth;
      if (depth > 0) add(f.text);
    }
  }
  spec.bed.identity = h;
}

bool prescribes_motion(const WallMotionSpec& m) {
  return !is_zero(m.velocity) || !is_zero(m.amplitude) || m.angular_rate != 0.0 || m.angle_amplitude != 0.0;
}

// [stage.end_at_rest] skips the rest of its stage (core/rest_watch.hpp): nothing in the deck may depend on time
// inside it. A prescribed wall motion that has started by its end, a servo target cycled during it, or a servo
// that starts inside it (the skip would move its start) are refused. Run after [tine], whose walls move.
void check_end_at_rest(Section& root, const SimulationSpec& spec) {
  std::vector<Section> stages = root.children("stage");
  double t0 = 0.0;
  for (std::size_t k = 0; k < spec.stages.size(); ++k) {
    const double t1 = t0 + spec.stages[k].duration;
    if (spec.stages[k].end_at_rest && k < stages.size()) {
      for (const WallSpec& w : spec.walls) {
        const ServoSpec& sv = w.servo;
        std::string why;
        if (prescribes_motion(w.motion) && w.motion.start < t1)
          why = fmt::format("wall \"{}\" moves by prescription from t = {} s, before the stage ends at {} s", w.name,
                            w.motion.start, t1);
        else if (sv.enabled && sv.start > t0 && sv.start < t1)
          why = fmt::format("the servo of wall \"{}\" starts at t = {} s, inside the stage ({} to {} s)", w.name, sv.start,
                            t0, t1);
        else if (sv.enabled && sv.cycle_period > 0.0 && sv.start < t1 &&
                 (sv.cycles == 0 || sv.start + static_cast<double>(sv.cycles) * sv.cycle_period > t0))
          why = fmt::format("the servo target of wall \"{}\" is cycled during the stage", w.name);
        if (!why.empty()) {
          stages[k].error("end_at_rest", why + ": the rest of the stage cannot be skipped");
          break;
        }
      }
    }
    t0 = t1;
  }
}

void check_whole_deck(Section& root, SimulationSpec& spec, Diagnostics& diag) {
  if (!root.has("particle") && !root.has("fill"))
    diag.add("particle", "the deck has no balls: give at least one [[particle]] or [[fill]]");
  if (spec.skin == 0.0) spec.skin = default_skin(spec);
  check_end_at_rest(root, spec);
}

// Sections are read in the order their dependencies need: the contact law before the materials, the
// materials before what refers to them, the damping and bonds before the stages that override or use them.
void read_spec(const toml::table& table, SimulationSpec& spec, Diagnostics& diag) {
  using namespace deck_detail;
  Section root(table, "", diag);
  root.string("title", spec.title);
  Section sim = root.child("simulation");
  const std::optional<double> run_duration = read_simulation(sim, spec);  // it reports sim's unknown keys
  read_time(root, spec.time);
  Section damping = root.child("damping");
  read_damping_keys(damping, spec.damping);
  read_bonds(root, spec.bonds);
  read_output(root, spec.output);
  read_parallel(root, spec.parallel);
  read_materials(root, spec);
  read_walls(root, spec);
  read_boxes(root, spec);
  read_particles(root, spec);
  read_fills(root, spec);
  read_domain(root, spec);
  read_stages(root, sim, spec, run_duration);
  read_measurement_spheres(root, spec);
  read_tine(root, spec);
  read_bed(root, spec);
  root.finish();
  check_whole_deck(root, spec, diag);
}

// The balls the deck asks for must fit where it puts them (a fill's count on its lattice).
void check_population(const SimulationSpec& spec, Diagnostics& diag) {
  const std::string problem = population_problem(spec);
  if (problem.empty()) return;
  const auto colon = problem.find(": ");
  diag.add(problem.substr(0, colon), colon == std::string::npos ? problem : problem.substr(colon + 2));
}

// A fixed step above the critical one makes the explicit scheme blow up, so it is refused unless forced.
// Run last: the estimate needs a spec that is valid in every other respect.
void check_time_step(const SimulationSpec& spec, Diagnostics& diag) {
  if (spec.time.automatic || spec.time.force) return;
  try {
    const double critical = estimate_critical_step(spec);
    // The engine answers 0 when it cannot build the initial state (e.g. a fill that does not fit).
    if (!(critical > 0.0))
      diag.add("time.step", fmt::format("the critical step could not be estimated (got {} s); set time.force = true "
                                        "to run anyway", critical));
    else if (spec.time.step > critical)
      diag.add("time.step", fmt::format("{} s exceeds the critical step {:.9g} s (A.5); set time.force = true to run "
                                        "anyway", spec.time.step, critical));
  } catch (const std::exception& e) {
    diag.add("time.step", fmt::format("the critical step could not be estimated: {}", e.what()));
  }
}

DeckResult finish(SimulationSpec&& spec, Diagnostics& diag) {
  DeckResult result;
  if (diag.empty()) result.spec = std::move(spec);
  result.errors = diag.take();
  return result;
}

DeckResult read_text(const std::string& text, const std::string& path) {
  Diagnostics diag(path);
  if (is_blank(text)) {
    diag.add("", "the file is empty");
    return finish(SimulationSpec{}, diag);
  }
  toml::table table;
  try {
    table = toml::parse(text, path);
  } catch (const toml::parse_error& e) {
    diag.add("", fmt::format("not a valid TOML file: {}", e.description()),
             static_cast<int>(e.source().begin.line), static_cast<int>(e.source().begin.column));
    return finish(SimulationSpec{}, diag);
  }
  SimulationSpec spec;
  spec.deck_path = path;
  spec.deck_text = text;
  std::vector<deck_detail::DeckSource> sources;
  if (!deck_detail::resolve_includes(table, path, diag, sources)) return finish(SimulationSpec{}, diag);
  for (deck_detail::DeckSource& s : sources) spec.included.push_back({std::move(s.path), std::move(s.text), s.depth, s.declares_bed});
  read_spec(table, spec, diag);
  if (diag.empty() && !spec.bed.file.empty()) set_bed_identity(spec);
  if (diag.empty()) check_population(spec, diag);
  if (diag.empty()) check_time_step(spec, diag);
  return finish(std::move(spec), diag);
}

// Reads the whole file, or says why it cannot.
std::optional<std::string> slurp(const std::string& path, Diagnostics& diag) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) {
    diag.add("", "no such file");
    return std::nullopt;
  }
  if (fs::is_directory(st)) {
    diag.add("", "is a directory, not a deck file");
    return std::nullopt;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    diag.add("", fmt::format("cannot be opened for reading: {}", std::strerror(errno)));
    return std::nullopt;
  }
  std::string text{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  if (in.bad()) {
    diag.add("", "could not be read to the end");
    return std::nullopt;
  }
  return text;
}

// read_deck promises never to throw; anything unexpected (bad_alloc, a bug) becomes an error line instead.
template <class F>
DeckResult guarded(const std::string& path, F&& f) {
  try {
    return f();
  } catch (const std::exception& e) {
    Diagnostics diag(path);
    diag.add("", fmt::format("internal error while reading the deck: {}", e.what()));
    return finish(SimulationSpec{}, diag);
  } catch (...) {
    Diagnostics diag(path);
    diag.add("", "internal error while reading the deck");
    return finish(SimulationSpec{}, diag);
  }
}

}  // namespace

DeckResult read_deck_text(const std::string& text, const std::string& path_for_messages) {
  return guarded(path_for_messages, [&] { return read_text(text, path_for_messages); });
}

DeckResult read_deck(const std::string& path) {
  return guarded(path, [&] {
    Diagnostics diag(path);
    std::optional<std::string> text = slurp(path, diag);
    return text ? read_text(*text, path) : finish(SimulationSpec{}, diag);
  });
}

std::string format_error(const DeckError& e) {
  std::string line = e.file + ": ";
  if (!e.key.empty()) line += e.key + ": ";
  line += e.reason;
  if (e.line > 0 && e.column > 0) line += fmt::format(" (line {}, column {})", e.line, e.column);
  else if (e.line > 0) line += fmt::format(" (line {})", e.line);
  return line;
}

}  // namespace dem
