// The deck reader (src/deck/) and the `dem check` command line: good decks resolve to the right spec, bad
// decks give one error per problem naming its key, and the resolved output is itself a deck.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "deck/deck.hpp"
#include "deck/polygon.hpp"

namespace {

namespace fs = std::filesystem;

// The smallest valid deck; tests add to it or edit it.
const std::string kMinimal = R"(title = "one ball"
[simulation]
duration = 0.01

[[material]]
name = "sand"
density = 2650
kn = 1e6
ks = 5e5
friction = 0.5

[[particle]]
position = [0, 0, 0.1]
radius = 0.01
material = "sand"
)";

// A deck that uses every table, for the round trip.
const std::string kFull = R"(title = "tine in a bin \"quoted\""
[simulation]
gravity = [0, 0, -9.81]
contact_law = "hertz_mindlin"
skin = 0.0015

[time]
step = 1e-6
safety_factor = 0.7
force = true

[damping]
local = 0.1
viscous_normal = 0.2
viscous_shear = 0.05
viscous_mass = "mean"
no_tension = true

[bonds]
install_gap = 1e-4

[bonds.parallel]
kn = 1e9
ks = 5e8
normal_strength = 1e5
shear_strength = 2e5
radius_multiplier = 0.75

[bonds.contact]
normal_strength = 10
shear_strength = 20.5

[output]
print_every = 100
file = "out/series.h5"
every = 25
checkpoint_every = 1000
checkpoint_minutes = 30
checkpoint_dir = "ck"
checkpoint_keep = 2
moment_point = [0.1, 0, 0.2]
moment_axis = [0, 2, 0]

[parallel]
partition = "equal_slabs"
rebalance_threshold = 1.25
rebalance_every = 0

[[material]]
name = "clay"
density = 2000.5
friction = 0.3
rolling_friction = 0.05
shear_modulus = 1e8
poisson = 0.3

[[material]]
name = "steel"
density = 7800
kn = 1e7
friction = 0.0
shear_modulus = 7.9e10
poisson = 0.29

[[wall]]
name = "tine"
vertices = [[0, 0, 0], [0.1, 0, 0], [0.1, 0, 0.3], [0, 0, 0.3]]
kn = 1e7
ks = 1e7
friction = 0.4
friction_rule = "wall"
rolling_friction = 0.02
[wall.motion]
velocity = [0.5, 0, 0]
amplitude = [0.01, 0, 0]
frequency = 5
phase = 0.3
axis = [0, 0, 3]
center = [0.05, 0, 0.3]
angular_rate = 0.1
angle_amplitude = 0.2
angle_frequency = 7.5
angle_phase = 0.1
start = 0.01

[[box]]
name = "bin"
min = [-1, -0.5, 0]
max = [1, 0.5, 0.6]
kn = 1e7
ks = 5e6
friction = 0.5
rolling_friction = 0.01

[[particle]]
position = [0.3, 0.1, 0.2]
radius = 0.012
material = "steel"
velocity = [1, 0, 0]
spin = [0, 2, 0]
fix_spin = true
fix_translation = true

[[fill]]
min = [-0.9, -0.4, 0.0]
max = [0.9, 0.4, 0.5]
count = 500
radius_min = 0.01
radius_max = 0.015
material = "clay"
seed = 42

[[stage]]
name = "settle"
duration = 0.5
install_bonds = true

[[stage]]
name = "till"
duration = 1.25
reset_wall_work = true
[stage.damping]
local = 0.0
)";

dem::DeckResult read(const std::string& text) { return dem::read_deck_text(text, "test.toml"); }

std::string all_errors(const dem::DeckResult& r) {
  std::string s;
  for (const auto& e : r.errors) s += dem::format_error(e) + "\n";
  return s;
}

bool has_error(const dem::DeckResult& r, const std::string& key) {
  return std::any_of(r.errors.begin(), r.errors.end(), [&](const dem::DeckError& e) { return e.key == key; });
}

// The text with the first `from` replaced by `to`; fails the test if `from` is not there.
std::string edit(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  REQUIRE(at != std::string::npos);
  return text.replace(at, from.size(), to);
}

std::string resolved(const dem::SimulationSpec& spec) {
  std::ostringstream out;
  dem::print_resolved_deck(spec, out);
  return out.str();
}

// Expects the deck to fail with an error on exactly `key` (among possibly others).
void expect_error(const std::string& text, const std::string& key) {
  const dem::DeckResult r = read(text);
  INFO(all_errors(r));
  CHECK_FALSE(r.spec.has_value());
  CHECK(has_error(r, key));
}

std::string wall_deck(const std::string& vertices) {
  return kMinimal + "\n[[wall]]\nname = \"w\"\nvertices = " + vertices + "\nkn = 1e6\nks = 1e6\n";
}

}  // namespace

TEST_CASE("a minimal deck resolves with the documented defaults", "[deck]") {
  const dem::DeckResult r = read(kMinimal);
  INFO(all_errors(r));
  REQUIRE(r.errors.empty());
  REQUIRE(r.spec.has_value());
  const dem::SimulationSpec& s = *r.spec;
  CHECK(s.deck_path == "test.toml");
  CHECK(s.deck_text == kMinimal);
  CHECK(s.title == "one ball");
  CHECK(s.gravity.z == -9.81);
  CHECK(s.law == dem::ContactLaw::Linear);
  CHECK(s.skin == Approx(0.001));  // 0.1 * the smallest radius
  CHECK(s.time.automatic);
  CHECK(s.time.safety == 0.8);
  CHECK(s.damping.local == 0.0);
  CHECK(s.damping.mass_rule == dem::ViscousMass::Reduced);
  CHECK_FALSE(s.bonds.parallel.has_value());
  REQUIRE(s.stages.size() == 1);
  CHECK(s.stages[0].name == "run");
  CHECK(s.stages[0].duration == 0.01);
  REQUIRE(s.particles.size() == 1);
  CHECK(s.particles[0].material == 0);
  CHECK(s.particles[0].radius == 0.01);
  CHECK(s.materials[0].rolling_friction == 0.0);  // no rolling resistance unless asked
  CHECK(s.output.moment_axis.y == 1.0);
  CHECK(s.output.file.empty());
  CHECK(s.output.every == 100);
  CHECK(s.output.checkpoint_dir == "checkpoints");
  CHECK(s.parallel.partition == dem::PartitionKind::Metis);
}

TEST_CASE("a full deck maps every table onto the spec", "[deck]") {
  const dem::DeckResult r = read(kFull);
  INFO(all_errors(r));
  REQUIRE(r.spec.has_value());
  const dem::SimulationSpec& s = *r.spec;
  CHECK(s.law == dem::ContactLaw::HertzMindlin);
  CHECK_FALSE(s.time.automatic);
  CHECK(s.time.step == 1e-6);
  CHECK(s.time.force);
  REQUIRE(s.bonds.parallel.has_value());
  CHECK(s.bonds.parallel->radius_multiplier == 0.75);
  REQUIRE(s.bonds.contact.has_value());
  CHECK(s.bonds.contact->shear_strength == 20.5);
  CHECK(s.output.moment_axis.y == 1.0);  // normalised
  CHECK(s.output.file == "out/series.h5");
  CHECK(s.output.every == 25);
  CHECK(s.output.checkpoint_every == 1000);
  CHECK(s.output.checkpoint_minutes == 30.0);
  CHECK(s.output.checkpoint_dir == "ck");
  CHECK(s.output.checkpoint_keep == 2);
  CHECK(s.parallel.partition == dem::PartitionKind::EqualSlabs);
  CHECK(s.parallel.rebalance_threshold == 1.25);
  CHECK(s.parallel.rebalance_every == 0);
  REQUIRE(s.materials.size() == 2);
  CHECK(s.materials[1].kn == 1e7);
  CHECK(s.materials[0].rolling_friction == 0.05);
  CHECK(s.materials[1].rolling_friction == 0.0);
  CHECK(s.walls[0].rolling_friction == 0.02);
  CHECK(s.walls[0].friction_rule == dem::WallFrictionRule::Wall);
  CHECK(s.walls[1].friction_rule == dem::WallFrictionRule::Smaller);  // the bin's faces: PFC's default
  for (std::size_t w = 1; w < s.walls.size(); ++w) CHECK(s.walls[w].rolling_friction == 0.01);  // the bin's faces
  CHECK(s.particles[0].material == 1);
  CHECK(s.fills[0].material == 0);
  CHECK(s.fills[0].seed == 42u);
  CHECK(s.fills[0].count == 500);
  REQUIRE(s.walls.size() == 7);  // the tine, then the six faces of the bin
  CHECK(s.walls[0].motion.axis.z == 1.0);
  CHECK(s.walls[0].motion.angle_frequency == 7.5);
  CHECK(s.walls[1].name == "bin.xmin");
  CHECK(s.walls[6].name == "bin.zmax");
  REQUIRE(s.stages.size() == 2);
  CHECK(s.stages[0].install_bonds);
  CHECK_FALSE(s.stages[0].damping.has_value());
  REQUIRE(s.stages[1].damping.has_value());
  // A stage's damping starts from the run's and overrides only what it gives.
  CHECK(s.stages[1].damping->local == 0.0);
  CHECK(s.stages[1].damping->viscous_normal == 0.2);
  CHECK(s.stages[1].damping->mass_rule == dem::ViscousMass::Mean);
}

TEST_CASE("box faces face into the box", "[deck]") {
  const dem::DeckResult r = read(kFull);
  REQUIRE(r.spec.has_value());
  const dem::Vec3 centre{0.0, 0.0, 0.3};
  for (std::size_t i = 1; i < r.spec->walls.size(); ++i) {
    const auto& v = r.spec->walls[i].vertices;
    REQUIRE(v.size() == 4);
    const dem::Vec3 n = dem::cross(v[1] - v[0], v[2] - v[1]);
    INFO(r.spec->walls[i].name);
    CHECK(dem::dot(n, centre - v[0]) > 0.0);
    CHECK(dem::deck_detail::check_wall_polygon(v).empty());
  }
}

TEST_CASE("the resolved deck reads back to the same resolved deck", "[deck]") {
  for (const std::string& deck : {kMinimal, kFull}) {
    const dem::DeckResult first = read(deck);
    INFO(all_errors(first));
    REQUIRE(first.spec.has_value());
    const std::string once = resolved(*first.spec);
    const dem::DeckResult second = read(once);
    INFO(once);
    INFO(all_errors(second));
    REQUIRE(second.spec.has_value());
    CHECK(resolved(*second.spec) == once);
  }
}

TEST_CASE("numbers survive the round trip bit for bit", "[deck]") {
  const std::string deck = edit(kMinimal, "radius = 0.01", "radius = 0.1234567890123456789e-2");
  const dem::DeckResult first = read(deck);
  REQUIRE(first.spec.has_value());
  const dem::DeckResult second = read(resolved(*first.spec));
  REQUIRE(second.spec.has_value());
  CHECK(second.spec->particles[0].radius == first.spec->particles[0].radius);
  CHECK(second.spec->skin == first.spec->skin);
}

TEST_CASE("unknown keys are errors naming the full key path", "[deck]") {
  expect_error(edit(kMinimal, "friction = 0.5", "frictoin = 0.5"), "material[0].frictoin");
  expect_error(kMinimal + "[damping]\nlocl = 0.1\n", "damping.locl");
  expect_error(kMinimal + "[[material]]\nname = \"b\"\ndensity = 1\nkn = 1\nks = 1\nfrictoin = 1\n", "material[1].frictoin");
  expect_error("colour = \"red\"\n" + kMinimal, "colour");
  expect_error(kMinimal + "[outptu]\n", "outptu");
  expect_error(wall_deck("[[0,0,0],[1,0,0],[0,1,0]]") + "[wall.motoin]\n", "wall[0].motoin");
  // A typo gets a suggestion.
  const dem::DeckResult r = read(edit(kMinimal, "friction = 0.5", "frictoin = 0.5"));
  REQUIRE(!r.errors.empty());
  CHECK_THAT(r.errors[0].reason, Catch::Contains("did you mean 'friction'"));
  CHECK(r.errors[0].line > 0);
}

TEST_CASE("wrong types are errors", "[deck]") {
  expect_error(edit(kMinimal, "radius = 0.01", "radius = \"big\""), "particle[0].radius");
  expect_error(edit(kMinimal, "position = [0, 0, 0.1]", "position = [0, 0]"), "particle[0].position");
  expect_error(edit(kMinimal, "position = [0, 0, 0.1]", "position = [0, \"a\", 0]"), "particle[0].position");
  expect_error(edit(kMinimal, "title = \"one ball\"", "title = 3"), "title");
  expect_error(kMinimal + "[time]\nforce = 1\n", "time.force");
  expect_error(kMinimal + "[time]\nstep = \"fast\"\n", "time.step");
  expect_error(kMinimal + "[output]\nprint_every = 1.5\n", "output.print_every");
  expect_error("damping = 3\n" + kMinimal, "damping");
  expect_error("wall = 3\n" + kMinimal, "wall");
  expect_error(edit(kMinimal, "[simulation]", "[simulation]\ncontact_law = \"hooke\""), "simulation.contact_law");
  expect_error(edit(kMinimal, "kn = 1e6", "kn = inf"), "material[0].kn");
}

TEST_CASE("missing required values are errors", "[deck]") {
  expect_error(edit(kMinimal, "density = 2650\n", ""), "material[0].density");
  expect_error(edit(kMinimal, "kn = 1e6\n", ""), "material[0].kn");
  expect_error(edit(kMinimal, "name = \"sand\"\n", ""), "material[0].name");
  expect_error(edit(kMinimal, "radius = 0.01\n", ""), "particle[0].radius");
  expect_error(edit(kMinimal, "duration = 0.01\n", ""), "simulation.duration");
  expect_error(edit(kMinimal, "[simulation]", "[simulation]\ncontact_law = \"hertz_mindlin\""), "material[0].shear_modulus");
  expect_error(edit(kMinimal, "[simulation]", "[simulation]\ncontact_law = \"hertz_mindlin\""), "material[0].poisson");
  expect_error(kMinimal + "[bonds.parallel]\nkn = 1\nks = 1\nnormal_strength = 1\n", "bonds.parallel.shear_strength");
  expect_error(kMinimal + "[bonds.contact]\nshear_strength = 1\n", "bonds.contact.normal_strength");
  expect_error(kMinimal + "[[wall]]\nname = \"w\"\nkn = 1\nks = 1\n", "wall[0].vertices");
  const std::string no_balls = kMinimal.substr(0, kMinimal.find("[[particle]]"));
  expect_error(no_balls, "particle");
}

TEST_CASE("out-of-range values are errors", "[deck]") {
  expect_error(edit(kMinimal, "radius = 0.01", "radius = -0.01"), "particle[0].radius");
  expect_error(edit(kMinimal, "radius = 0.01", "radius = 0"), "particle[0].radius");
  expect_error(edit(kMinimal, "density = 2650", "density = 0"), "material[0].density");
  expect_error(edit(kMinimal, "ks = 5e5", "ks = -1"), "material[0].ks");
  expect_error(edit(kMinimal, "friction = 0.5", "friction = -0.1"), "material[0].friction");
  expect_error(edit(kMinimal, "friction = 0.5", "friction = 0.5\nrolling_friction = -0.1"), "material[0].rolling_friction");
  expect_error(wall_deck("[[0,0,0],[1,0,0],[0,1,0]]") + "rolling_friction = -0.2\n", "wall[0].rolling_friction");
  expect_error(kMinimal + "\n[[box]]\nname = \"bin\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nkn = 1\nks = 1\nrolling_friction = -1\n",
               "box[0].rolling_friction");
  expect_error(edit(kMinimal, "duration = 0.01", "duration = -1"), "simulation.duration");
  expect_error(kMinimal + "[time]\nstep = -1e-6\n", "time.step");
  expect_error(kMinimal + "[time]\nstep = 0\n", "time.step");
  expect_error(kMinimal + "[time]\nsafety_factor = 1.5\n", "time.safety_factor");
  expect_error(kMinimal + "[time]\nsafety_factor = 0\n", "time.safety_factor");
  expect_error(kMinimal + "[damping]\nlocal = 1.0\n", "damping.local");
  expect_error(kMinimal + "[damping]\nlocal = -0.1\n", "damping.local");
  expect_error(kMinimal + "[damping]\nviscous_normal = -0.1\n", "damping.viscous_normal");
  expect_error(kMinimal + "[damping]\nviscous_mass = \"median\"\n", "damping.viscous_mass");
  expect_error(kMinimal + "[output]\nmoment_axis = [0, 0, 0]\n", "output.moment_axis");
  expect_error(kMinimal + "[output]\nprint_every = -1\n", "output.print_every");
  expect_error(kMinimal + "[output]\nevery = -1\n", "output.every");
  expect_error(kMinimal + "[output]\ncheckpoint_keep = 0\n", "output.checkpoint_keep");
  expect_error(kMinimal + "[output]\ncheckpoint_dir = \"\"\n", "output.checkpoint_dir");
  expect_error(kMinimal + "[output]\ncheckpoint_minutes = -1\n", "output.checkpoint_minutes");
  expect_error(kMinimal + "[parallel]\npartition = \"scotch\"\n", "parallel.partition");
  expect_error(kMinimal + "[parallel]\nrebalance_threshold = 0.9\n", "parallel.rebalance_threshold");
  expect_error(kMinimal + "[parallel]\nrebalance_every = -2\n", "parallel.rebalance_every");
  expect_error(edit(kMinimal, "[simulation]", "[simulation]\nskin = 0"), "simulation.skin");
  expect_error(kMinimal + "[bonds]\ninstall_gap = -1\n", "bonds.install_gap");
  expect_error(kMinimal + "[bonds.parallel]\nkn = 1\nks = 1\nnormal_strength = 1\nshear_strength = 1\nradius_multiplier = 1.5\n",
               "bonds.parallel.radius_multiplier");
  const std::string hertz = edit(kMinimal, "[simulation]", "[simulation]\ncontact_law = \"hertz_mindlin\"");
  expect_error(edit(hertz, "friction = 0.5", "shear_modulus = 1e8\npoisson = 0.5"), "material[0].poisson");
  expect_error(edit(hertz, "friction = 0.5", "shear_modulus = 1e8\npoisson = -1"), "material[0].poisson");
  CHECK(read(edit(hertz, "friction = 0.5", "shear_modulus = 1e8\npoisson = -0.2")).spec.has_value());
}

TEST_CASE("fills and boxes are checked", "[deck]") {
  const std::string fill = "\n[[fill]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ncount = 10\nradius_min = 0.01\n"
                           "radius_max = 0.02\nmaterial = \"sand\"\n";
  REQUIRE(read(kMinimal + fill).spec.has_value());
  expect_error(kMinimal + edit(fill, "max = [1, 1, 1]", "max = [1, 0, 1]"), "fill[0].max");
  expect_error(kMinimal + edit(fill, "radius_min = 0.01", "radius_min = 0.03"), "fill[0].radius_min");
  expect_error(kMinimal + edit(fill, "count = 10", "count = 0"), "fill[0].count");
  expect_error(kMinimal + edit(fill, "count = 10", "count = 10.0"), "fill[0].count");
  expect_error(kMinimal + edit(fill, "material = \"sand\"", "material = \"sandd\""), "fill[0].material");
  expect_error(kMinimal + fill + "seed = -3\n", "fill[0].seed");
  expect_error(kMinimal + fill + "numbering = \"hilbert\"\n", "fill[0].numbering");
  CHECK(read(kMinimal + fill + "numbering = \"morton\"\n").spec->fills[0].numbering == dem::FillNumbering::Morton);
  const std::string box = "\n[[box]]\nname = \"bin\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nkn = 1\nks = 1\n";
  REQUIRE(read(kMinimal + box).spec.has_value());
  expect_error(kMinimal + edit(box, "max = [1, 1, 1]", "max = [1, 1, -1]"), "box[0].max");
  expect_error(kMinimal + box + "[box.motion]\n", "box[0].motion");
  expect_error(kMinimal + box + "\n[[wall]]\nname = \"bin.xmin\"\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\nkn = 1\nks = 1\n",
               "box[0].name");
}

TEST_CASE("names must be unique and references must resolve", "[deck]") {
  expect_error(kMinimal + "[[material]]\nname = \"sand\"\ndensity = 1\nkn = 1\nks = 1\n", "material[1].name");
  expect_error(edit(kMinimal, "material = \"sand\"", "material = \"clay\""), "particle[0].material");
  expect_error(wall_deck("[[0,0,0],[1,0,0],[0,1,0]]") + "[[wall]]\nname = \"w\"\nvertices = [[0,0,0],[1,0,0],[0,1,0]]\nkn = 1\nks = 1\n",
               "wall[1].name");
}

TEST_CASE("stages", "[deck]") {
  const std::string staged = edit(kMinimal, "duration = 0.01\n", "") + "[[stage]]\nname = \"a\"\nduration = 1\n";
  const dem::DeckResult r = read(staged);
  INFO(all_errors(r));
  REQUIRE(r.spec.has_value());
  REQUIRE(r.spec->stages.size() == 1);
  CHECK(r.spec->stages[0].name == "a");
  expect_error(kMinimal + "[[stage]]\nname = \"a\"\nduration = 1\n", "simulation.duration");  // both
  expect_error(staged + "[[stage]]\nname = \"a\"\nduration = 2\n", "stage[1].name");
  expect_error(staged + "[[stage]]\nname = \"b\"\n", "stage[1].duration");
  expect_error(staged + "[[stage]]\nname = \"b\"\nduration = 1\ninstall_bonds = true\n", "stage[1].install_bonds");
  expect_error(staged + "[stage.damping]\nlocl = 0.2\n", "stage[0].damping.locl");
  expect_error(staged + "[stage.damping]\nlocal = 2\n", "stage[0].damping.local");
}

TEST_CASE("end_after_peak: a watched wall force that ends the last stage once past its peak", "[deck]") {
  const std::string walled = wall_deck("[[0,0,0],[1,0,0],[0,1,0]]");
  const std::string staged = edit(walled, "duration = 0.01\n", "") + "[output]\nevery = 10\n" +
                             "[[stage]]\nname = \"a\"\nduration = 1\n[[stage]]\nname = \"shear\"\nduration = 1\n";
  const std::string rule = "[stage.end_after_peak]\nwalls = [\"w\"]\ncomponent = \"y\"\ndrop = 0.15\nafter = 0.2\n";
  const dem::DeckResult r = read(staged + rule);
  INFO(all_errors(r));
  REQUIRE(r.spec.has_value());
  REQUIRE(r.spec->stages[1].end_after_peak.has_value());
  const dem::EndAfterPeakSpec& e = *r.spec->stages[1].end_after_peak;
  CHECK(e.walls == std::vector<std::string>{"w"});
  CHECK(e.component == 1);
  CHECK(e.drop == 0.15);
  CHECK(e.after == 0.2);
  CHECK_FALSE(r.spec->stages[0].end_after_peak.has_value());
  // It survives the resolved deck's round trip.
  const dem::DeckResult back = read(resolved(*r.spec));
  INFO(all_errors(back));
  REQUIRE(back.spec.has_value());
  CHECK(resolved(*back.spec) == resolved(*r.spec));

  expect_error(staged + edit(rule, "[\"w\"]", "[\"v\"]"), "stage[1].end_after_peak.walls");       // no such wall
  expect_error(staged + edit(rule, "[\"w\"]", "[]"), "stage[1].end_after_peak.walls");
  expect_error(staged + edit(rule, "\"y\"", "\"q\""), "stage[1].end_after_peak.component");
  expect_error(staged + edit(rule, "drop = 0.15", "drop = 1.0"), "stage[1].end_after_peak.drop");    // 0 < drop < 1
  expect_error(staged + edit(rule, "drop = 0.15", "drop = 0.0"), "stage[1].end_after_peak.drop");
  expect_error(staged + edit(rule, "drop = 0.15\n", ""), "stage[1].end_after_peak.drop");           // required
  expect_error(staged + edit(rule, "after = 0.2", "after = -1"), "stage[1].end_after_peak.after");
  expect_error(staged + edit(rule, "after = 0.2", "aftr = 0.2"), "stage[1].end_after_peak.aftr");
  // Only the last stage may end early; the test runs on the output rows.
  expect_error(edit(staged, "name = \"a\"\nduration = 1\n", "name = \"a\"\nduration = 1\n" + rule),
               "stage[0].end_after_peak");
  expect_error(edit(staged, "every = 10", "every = 0") + rule, "stage[1].end_after_peak");
}

TEST_CASE("stage wall_friction: a wall's friction coefficient for one stage", "[deck]") {
  const std::string walled = wall_deck("[[0,0,0],[1,0,0],[0,1,0]]") +
                             "[[wall]]\nname = \"v\"\nvertices = [[0,0,1],[1,0,1],[0,1,1]]\nkn = 1e6\nks = 1e6\n";
  const std::string staged = edit(walled, "duration = 0.01\n", "") + "[[stage]]\nname = \"a\"\nduration = 1\n";
  const std::string w = "[[stage.wall_friction]]\nwall = \"w\"\nfriction = 0.1\n";
  const std::string v = "[[stage.wall_friction]]\nwall = \"v\"\nfriction = 3.0\n";
  const std::string plain = "[[stage]]\nname = \"b\"\nduration = 1\n";
  const dem::DeckResult r = read(staged + w + v + plain);
  INFO(all_errors(r));
  REQUIRE(r.spec.has_value());
  REQUIRE(r.spec->stages[0].wall_friction.size() == 2);
  CHECK(r.spec->stages[0].wall_friction[0].wall == "w");
  CHECK(r.spec->stages[0].wall_friction[0].friction == 0.1);
  CHECK(r.spec->stages[0].wall_friction[1].wall == "v");
  CHECK(r.spec->stages[0].wall_friction[1].friction == 3.0);
  CHECK(r.spec->stages[1].wall_friction.empty());
  const dem::DeckResult back = read(resolved(*r.spec));
  INFO(all_errors(back));
  REQUIRE(back.spec.has_value());
  CHECK(resolved(*back.spec) == resolved(*r.spec));

  expect_error(staged + edit(w, "\"w\"", "\"u\""), "stage[0].wall_friction[0].wall");  // no such wall
  expect_error(staged + w + w, "stage[0].wall_friction[1].wall");                        // twice in one stage
  expect_error(staged + edit(w, "wall = \"w\"\n", ""), "stage[0].wall_friction[0].wall");  // required
  expect_error(staged + edit(w, "friction = 0.1\n", ""), "stage[0].wall_friction[0].friction");
  expect_error(staged + edit(w, "0.1", "-0.1"), "stage[0].wall_friction[0].friction");
  expect_error(staged + edit(w, "friction = 0.1", "frction = 0.1"), "stage[0].wall_friction[0].frction");
  expect_error(staged + "wall_friction = 0.1\n", "stage[0].wall_friction");  // not an array of tables
}

TEST_CASE("wall polygons must be planar, convex, simple and have distinct vertices", "[deck][wall]") {
  CHECK(read(wall_deck("[[0,0,0],[1,0,0],[0,1,0]]")).spec.has_value());
  CHECK(read(wall_deck("[[0,0,0],[0,1,0],[1,0,0]]")).spec.has_value());  // either sense
  CHECK(read(wall_deck("[[0,0,0],[1,0,0],[2,0,0],[2,1,0],[0,1,0]]")).spec.has_value());  // a vertex mid-edge
  expect_error(wall_deck("[[0,0,0],[1,0,0]]"), "wall[0].vertices");
  expect_error(wall_deck("[[0,0,0],[1,0,0],[1,1,0.01],[0,1,0]]"), "wall[0].vertices");           // non-planar
  expect_error(wall_deck("[[0,0,0],[2,0,0],[1,0.5,0],[2,2,0],[0,2,0]]"), "wall[0].vertices");   // non-convex
  expect_error(wall_deck("[[0,0,0],[1,0,0],[1,0,0],[0,1,0]]"), "wall[0].vertices");             // repeated
  expect_error(wall_deck("[[0,0,0],[1,0,0],[2,0,0]]"), "wall[0].vertices");                     // collinear
  expect_error(wall_deck("[[0,0,0],[1,0,0],[0,1,0],[1,1,0]]"), "wall[0].vertices");             // bow tie
  expect_error(wall_deck("[[0,0,0],[1,0,0],\"x\"]"), "wall[0].vertices");
  expect_error(wall_deck("[[0,0,0],[1,0,0],[0,1,0]]") + "friction_rule = \"larger\"\n", "wall[0].friction_rule");

  using dem::Vec3;
  // A pentagram turns the same way at every vertex but winds twice.
  std::vector<Vec3> star;
  for (int i = 0; i < 5; ++i) {
    const double a = 2.0 * 3.141592653589793 * (2 * i) / 5.0;
    star.push_back({std::cos(a), std::sin(a), 0.0});
  }
  CHECK_FALSE(dem::deck_detail::check_wall_polygon(star).empty());
  // Planarity is relative to the polygon's size: a tilted 1 mm square far from the origin passes...
  const Vec3 o{1000.0, -500.0, 250.0}, u{0.6e-3, 0.8e-3, 0.0}, w{0.0, 0.0, 1e-3};
  std::vector<Vec3> tilted{o, o + u, o + u + w, o + w};
  CHECK(dem::deck_detail::check_wall_polygon(tilted).empty());
  // ... bent by 1e-13 m it still passes, and bent by a millionth of its size it does not.
  const Vec3 n = dem::normalized(dem::cross(u, w));
  tilted[2] += 1e-13 * n;
  CHECK(dem::deck_detail::check_wall_polygon(tilted).empty());
  tilted[2] += 1e-9 * n;
  CHECK_FALSE(dem::deck_detail::check_wall_polygon(tilted).empty());
}

TEST_CASE("all problems are reported, not only the first", "[deck]") {
  std::string bad = edit(kMinimal, "radius = 0.01", "radius = -1");
  bad = edit(bad, "density = 2650", "density = \"heavy\"");
  bad += "[damping]\nlocl = 0\n";
  const dem::DeckResult r = read(bad);
  INFO(all_errors(r));
  CHECK(r.errors.size() == 3);
  CHECK(has_error(r, "particle[0].radius"));
  CHECK(has_error(r, "material[0].density"));
  CHECK(has_error(r, "damping.locl"));
}

TEST_CASE("file-level problems", "[deck]") {
  SECTION("empty") {
    const dem::DeckResult r = read("  \n\n");
    REQUIRE(r.errors.size() == 1);
    CHECK_THAT(r.errors[0].reason, Catch::Contains("empty"));
  }
  SECTION("not TOML") {
    const dem::DeckResult r = read("[simulation]\nduration = 1\nthis is not toml\n");
    REQUIRE(r.errors.size() == 1);
    CHECK(r.errors[0].line == 3);
    CHECK_THAT(dem::format_error(r.errors[0]), Catch::StartsWith("test.toml: not a valid TOML file") &&
                                                   Catch::Contains("line 3"));
  }
  SECTION("missing") {
    const dem::DeckResult r = dem::read_deck("/nonexistent/deck.toml");
    REQUIRE(r.errors.size() == 1);
    CHECK(r.errors[0].file == "/nonexistent/deck.toml");
    CHECK_FALSE(r.spec.has_value());
  }
  SECTION("a directory") {
    const dem::DeckResult r = dem::read_deck(fs::temp_directory_path().string());
    REQUIRE(r.errors.size() == 1);
  }
}

TEST_CASE("a fixed step above the critical one is refused unless forced", "[deck]") {
  const std::string too_big = kMinimal + "[time]\nstep = 10.0\n";
  const dem::DeckResult r = read(too_big);
  REQUIRE(r.errors.size() == 1);
  CHECK(r.errors[0].key == "time.step");
  CHECK_THAT(r.errors[0].reason, Catch::Contains("10 s exceeds the critical step") && Catch::Contains("time.force"));
  const dem::DeckResult forced = read(too_big + "force = true\n");
  INFO(all_errors(forced));
  CHECK(forced.spec.has_value());
  CHECK(read(kMinimal + "[time]\nstep = 1e-9\n").spec.has_value());
}

TEST_CASE("format_error gives FILE: KEY: REASON", "[deck]") {
  CHECK(dem::format_error({"d.toml", "damping.locl", "unknown key", 7}) == "d.toml: damping.locl: unknown key (line 7)");
  CHECK(dem::format_error({"d.toml", "", "no such file"}) == "d.toml: no such file");
}

// ---- the executable -------------------------------------------------------------------------------------

namespace {

struct Outcome {
  int status = -1;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A scratch directory per test process, so parallel ctest runs do not collide; removed at exit.
struct ScratchDir {
  fs::path path = fs::temp_directory_path() / ("dem_test_deck_" + std::to_string(::getpid()));
  ScratchDir() { fs::create_directories(path); }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

const fs::path& scratch() {
  static const ScratchDir dir;
  return dir.path;
}

fs::path write_file(const std::string& name, const std::string& text) {
  const fs::path p = scratch() / name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

Outcome dem_cli(const std::string& args) {
  const fs::path out = scratch() / "stdout.txt", err = scratch() / "stderr.txt";
  const std::string cmd = std::string("\"") + DEM_EXE + "\" " + args + " >\"" + out.string() + "\" 2>\"" + err.string() + "\"";
  const int raw = std::system(cmd.c_str());
  Outcome o;
  o.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  o.out = slurp(out);
  o.err = slurp(err);
  return o;
}

// `dem check` on a bad deck: status 2 and the key (or the file) named on stderr.
void expect_cli_error(const std::string& name, const std::string& text, const std::string& needle) {
  const fs::path p = write_file(name, text);
  const Outcome o = dem_cli("check \"" + p.string() + "\"");
  INFO(name << "\n" << o.err);
  CHECK(o.status == 2);
  CHECK_THAT(o.err, Catch::Contains(needle));
  CHECK(o.out.empty());
}

}  // namespace

TEST_CASE("dem check rejects bad decks with status 2 and names the key", "[cli]") {
  expect_cli_error("typo.toml", edit(kMinimal, "friction = 0.5", "frictoin = 0.5"), "material[0].frictoin");
  expect_cli_error("type.toml", edit(kMinimal, "radius = 0.01", "radius = \"big\""), "particle[0].radius");
  expect_cli_error("missing_value.toml", edit(kMinimal, "density = 2650\n", ""), "material[0].density");
  expect_cli_error("negative_radius.toml", edit(kMinimal, "radius = 0.01", "radius = -0.01"), "particle[0].radius");
  expect_cli_error("negative_rolling.toml", edit(kMinimal, "friction = 0.5", "friction = 0.5\nrolling_friction = -0.3"),
                   "material[0].rolling_friction");
  expect_cli_error("non_planar.toml", wall_deck("[[0,0,0],[1,0,0],[1,1,0.01],[0,1,0]]"), "wall[0].vertices: not planar");
  expect_cli_error("non_convex.toml", wall_deck("[[0,0,0],[2,0,0],[1,0.5,0],[2,2,0],[0,2,0]]"), "wall[0].vertices: not convex");
  expect_cli_error("empty.toml", "", "empty.toml: the file is empty");
  expect_cli_error("not_toml.toml", "[simulation\nduration = 1\n", "not_toml.toml: not a valid TOML file");
  // A wall without rolling_friction takes the ball's; `dem check` says so in the resolved deck.
  const fs::path w = write_file("wall_rolling.toml", wall_deck("[[0,0,0],[1,0,0],[0,1,0]]"));
  const Outcome ok = dem_cli("check \"" + w.string() + "\"");
  CHECK(ok.status == 0);
  CHECK_THAT(ok.out, Catch::Contains("rolling_friction = 0.0\n") && Catch::Contains("# rolling_friction: not given, the ball's"));
  const std::string missing = (scratch() / "no_such_deck.toml").string();
  const Outcome o = dem_cli("check \"" + missing + "\"");
  CHECK(o.status == 2);
  CHECK_THAT(o.err, Catch::Contains(missing + ": no such file"));
}

TEST_CASE("dem check prints a resolved deck that checks to itself", "[cli]") {
  const fs::path p = write_file("full.toml", kFull);
  const Outcome first = dem_cli("check \"" + p.string() + "\"");
  INFO(first.err);
  REQUIRE(first.status == 0);
  CHECK(first.err.empty());
  const fs::path again = write_file("full_resolved.toml", first.out);
  const Outcome second = dem_cli("check \"" + again.string() + "\"");
  INFO(second.err);
  REQUIRE(second.status == 0);
  CHECK(second.out == first.out);
}

TEST_CASE("dem usage", "[cli]") {
  const Outcome v = dem_cli("--version");
  CHECK(v.status == 0);
  CHECK(v.out == "dem " DEM_VERSION "\n");
  CHECK(dem_cli("").status == 2);
  CHECK(dem_cli("frobnicate x.toml").status == 2);
  CHECK(dem_cli("check").status == 2);
  CHECK(dem_cli("check --no-such-option x.toml").status == 2);
  CHECK(dem_cli("--help").status == 0);
}
