// [tine] and [tine.vibration]: the subsoiler tine of chapter 6, read into a TineSpec and expanded into five
// ordinary walls (scenarios/tine.hpp gives the geometry). Runs after [[stage]] (start_stage needs the stage
// durations) and after [[box]] (the defaults come from the box named "bin").
#include <cmath>
#include <numbers>
#include <optional>

#include <fmt/format.h>

#include "deck/deck_sections.hpp"
#include "scenarios/tine.hpp"

namespace dem::deck_detail {
namespace {

constexpr Range kOpenQuarterTurn{0.0, 90.0, false, false};  // degrees, (0, 90)
constexpr Range kHalfOpenQuarterTurn{0.0, 90.0, true, false};  // degrees, [0, 90)
// Default clearance between the share tip and the bin's rear face at t = 0 (6.2.1: the tine starts outside).
constexpr double kStartClearance = 0.05;

struct Bin {
  Vec3 lo, hi;
};

// The [[box]] named "bin", if the deck has one with valid corners (read_boxes reports a bad one).
std::optional<Bin> find_bin(Section& root) {
  const toml::node* n = root.node("box");
  const toml::array* a = n != nullptr ? n->as_array() : nullptr;
  if (a == nullptr) return std::nullopt;
  for (const toml::node& e : *a) {
    const toml::table* t = e.as_table();
    if (t == nullptr || (*t)["name"].value<std::string>() != std::optional<std::string>("bin")) continue;
    Bin b;
    std::string why;
    const toml::node* lo = t->get("min");
    const toml::node* hi = t->get("max");
    if (lo != nullptr && hi != nullptr && to_vec3(*lo, b.lo, why) && to_vec3(*hi, b.hi, why)) return b;
    return std::nullopt;
  }
  return std::nullopt;
}

// Reads a number; false when the deck gave a bad value or left out a required one (the Section reports it).
bool read(Section& s, std::string_view key, double& out, const Range& range, Need need = Need::Optional) {
  return s.number(key, out, range, need) || (!s.has(key) && need == Need::Optional);
}

// The start of the motion: `start` seconds, or the start time of the stage named by `start_stage`.
bool read_start(Section& t, const SimulationSpec& spec, TineSpec& tine) {
  bool ok = read(t, "start", tine.start, kNonNegative);
  if (!t.has("start_stage")) {
    t.node("start_stage");
    return ok;
  }
  if (!t.string("start_stage", tine.start_stage)) return false;
  if (t.has("start")) {
    t.error("start_stage", "give either start or start_stage, not both");
    return false;
  }
  double begin = 0.0;
  std::string known;
  for (const StageSpec& st : spec.stages) {
    if (st.name == tine.start_stage) {
      tine.start = begin;
      return ok;
    }
    begin += st.duration;
    known += fmt::format("{}\"{}\"", known.empty() ? "" : ", ", st.name);
  }
  t.error("start_stage", fmt::format("the deck has no stage named \"{}\" (its stages: {})", tine.start_stage, known));
  return false;
}

bool read_vibration(Section& t, TineSpec& tine) {
  Section v = t.child("vibration");
  bool ok = true;
  if (v.present()) ok &= read(v, "frequency", tine.frequency, kNonNegative, Need::Required);
  ok &= read(v, "amplitude", tine.amplitude, kNonNegative);
  ok &= read(v, "vibrating_angle", tine.vibrating_angle, kHalfOpenQuarterTurn);
  ok &= read(v, "pivot_height", tine.pivot_height, kPositive);
  ok &= read(v, "crank_amplitude", tine.crank_amplitude, kPositive);
  v.finish();
  return ok;
}

// The checks that need several keys at once; each names the key to change.
void check_geometry(Section& t, const TineSpec& tine, const std::optional<Bin>& bin) {
  const double heel_z = tine.tip.z + tine.share_length * std::sin(tine.rake_angle * std::numbers::pi / 180.0);
  if (!(tine.surface_z + tine.shank_height > heel_z))
    t.error("shank_height", fmt::format("the shank's top (surface_z + shank_height = {} m) must be above the share's "
                                        "upper edge (z = {} m)", tine.surface_z + tine.shank_height, heel_z));
  if (!bin) return;
  if (!(tine.tip.z > bin->lo.z))
    t.error("depth", fmt::format("the share tip (surface_z - depth = {} m) must be above the floor of the bin (z = {} m)",
                                 tine.tip.z, bin->lo.z));
  if (tine.surface_z > bin->hi.z)
    t.error("surface_z", fmt::format("{} m is above the top of the bin (z = {} m)", tine.surface_z, bin->hi.z));
  const double half = 0.5 * std::max(tine.share_width, tine.shank_thickness);
  if (tine.y - half < bin->lo.y || tine.y + half > bin->hi.y)
    t.error("y", fmt::format("the tine (y = {} m +- {} m) must lie within the bin's width (y from {} to {} m)", tine.y,
                             half, bin->lo.y, bin->hi.y));
}

// A vibration the pivot cannot give: the pivot in the soil, a swing beyond the small-angle picture, no amplitude.
void check_vibration(Section& t, const TineSpec& tine) {
  if (!(tine.frequency > 0.0)) return;
  Section v = t.child("vibration");
  if (!(tine.amplitude > 0.0)) {
    v.error("amplitude", fmt::format("must be > 0 when frequency > 0 (got {}); set frequency = 0 for no vibration",
                                     tine.amplitude));
    return;
  }
  if (tine.pivot.z < tine.surface_z)
    v.error("pivot_height", fmt::format("the pivot (z = {} m) lies inside the soil, below surface_z = {} m: pivot_height "
                                        "must be at least depth = {} m", tine.pivot.z, tine.surface_z, tine.depth));
  if (tine.angle_amplitude > kMaxTineAngleAmplitude)
    v.error("amplitude", fmt::format("{} m at r = pivot_height / cos(vibrating_angle) = {:.6g} m needs an angle amplitude "
                                     "A = {:.4g} rad > {} rad, where the tip no longer swings along the vibrating angle; "
                                     "lower amplitude or raise pivot_height", tine.amplitude, tine.pivot_radius,
                                     tine.angle_amplitude, kMaxTineAngleAmplitude));
}

}  // namespace

void read_tine(Section& root, SimulationSpec& spec) {
  Section t = root.child("tine");
  if (!t.present()) return;
  TineSpec tine;
  const std::optional<Bin> bin = find_bin(root);
  bool ok = true;
  if (bin) {
    tine.y = 0.5 * (bin->lo.y + bin->hi.y);
    tine.surface_z = bin->hi.z;
  }
  ok &= read(t, "y", tine.y, kAnyValue, bin ? Need::Optional : Need::Required);
  ok &= read(t, "surface_z", tine.surface_z, kAnyValue, bin ? Need::Optional : Need::Required);
  ok &= read(t, "depth", tine.depth, kPositive);
  ok &= read(t, "speed", tine.speed, kNonNegative);
  ok &= read(t, "shank_thickness", tine.shank_thickness, kPositive);
  ok &= read(t, "shank_width", tine.shank_width, kPositive);
  ok &= read(t, "shank_height", tine.shank_height, kPositive);
  ok &= read(t, "share_width", tine.share_width, kPositive);
  ok &= read(t, "share_length", tine.share_length, kPositive);
  ok &= read(t, "rake_angle", tine.rake_angle, kOpenQuarterTurn);
  ok &= read(t, "kn", tine.kn, kPositive);
  ok &= read(t, "ks", tine.ks, kPositive);
  ok &= read(t, "friction", tine.friction, kNonNegative);
  if (t.has("friction_rule"))
    ok &= t.choice("friction_rule", tine.friction_rule, {{"smaller", WallFrictionRule::Smaller}, {"wall", WallFrictionRule::Wall}});
  double mu_r = 0.0;
  if (t.has("rolling_friction")) {
    ok &= read(t, "rolling_friction", mu_r, kNonNegative);
    tine.rolling_friction = mu_r;
  }
  // Default: the share tip kStartClearance behind the bin's rear face (x = 0 without a bin).
  tine.start_x = (bin ? bin->lo.x : 0.0) - kStartClearance - tine.share_length * std::cos(tine.rake_angle * std::numbers::pi / 180.0);
  ok &= read(t, "start_x", tine.start_x, kAnyValue);
  ok &= read_start(t, spec, tine);
  ok &= read_vibration(t, tine);
  t.finish();
  if (!ok) return;

  derive_tine(tine);
  check_geometry(t, tine, bin);
  check_vibration(t, tine);
  std::vector<WallSpec> walls = tine_walls(tine);
  for (const WallSpec& w : walls)
    for (const WallSpec& other : spec.walls)
      if (other.name == w.name) root.error("tine", fmt::format("the tine's wall \"{}\" has the name of another wall", w.name));
  for (WallSpec& w : walls) spec.walls.push_back(std::move(w));
  // E.1: the tine's moment is taken about the pivot, about the y axis; the deck may still choose otherwise.
  Section output = root.child("output");
  if (!output.has("moment_point")) spec.output.moment_point = tine.pivot;
  if (!output.has("moment_axis")) spec.output.moment_axis = {0.0, 1.0, 0.0};
  spec.tine = tine;
}

}  // namespace dem::deck_detail
