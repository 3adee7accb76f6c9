// The [tine] deck section (src/deck/deck_tine.cpp, src/scenarios/tine.*): the walls it expands into, the
// vibration of eq. 6.2.1 about the pivot (checked on the engine's Wall poses), the derived r, A and L of
// appendix E.2, the errors of inconsistent decks, and the check that the tine does not start inside balls.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <string>

#include <catch2/catch.hpp>

#include "core/system.hpp"
#include "core/wall.hpp"
#include "deck/deck.hpp"
#include "scenarios/populate.hpp"
#include "scenarios/tine.hpp"

namespace {

namespace fs = std::filesystem;
using dem::Vec3;

constexpr double kPi = std::numbers::pi;
double deg(double d) { return d * kPi / 180.0; }

// A 2.5 x 1.0 x 1.25 m bin with a few balls in its far end, and a tine (appended by each test).
const std::string kBase = R"(title = "tine"
[[stage]]
name = "settle"
duration = 0.25

[[stage]]
name = "plough"
duration = 1.0

[[material]]
name = "soil"
density = 2960.0
kn = 3.2e5
ks = 3.2e5

[[fill]]
min = [1.5, 0.0, 0.0]
max = [2.5, 1.0, 1.0]
count = 200
radius_min = 0.010
radius_max = 0.015
material = "soil"

[[box]]
name = "bin"
min = [0.0, 0.0, 0.0]
max = [2.5, 1.0, 1.25]
kn = 1.0e8
ks = 1.0e8
friction = 1.0
)";

const std::string kRun1 = "[tine]\nsurface_z = 1.0\n[tine.vibration]\namplitude = 0.030\nfrequency = 12.7\n";
const std::string kRun2 = "[tine]\nsurface_z = 1.0\n[tine.vibration]\namplitude = 0.040\nfrequency = 9.53\ncrank_amplitude = 0.010\n";

std::string all_errors(const dem::DeckResult& r) {
  std::string s;
  for (const dem::DeckError& e : r.errors) s += dem::format_error(e) + "\n";
  return s;
}

dem::SimulationSpec read_ok(const std::string& text) {
  const dem::DeckResult r = dem::read_deck_text(text, "tine.toml");
  INFO(all_errors(r));
  REQUIRE(r.spec.has_value());
  REQUIRE(r.spec->tine.has_value());
  return *r.spec;
}

const dem::WallSpec& wall(const dem::SimulationSpec& s, const std::string& name) {
  for (const dem::WallSpec& w : s.walls)
    if (w.name == name) return w;
  FAIL("no wall named " << name);
  return s.walls.front();
}

// The centre of the share's tip edge (vertices 1 and 2 of "tine.share") of a wall at time t.
Vec3 tip_at(const dem::WallSpec& share, double t) {
  dem::Wall w(share);
  w.set_time(t);
  return 0.5 * (w.vertices()[1] + w.vertices()[2]);
}

// --- command line ---------------------------------------------------------------------------------------

struct ScratchDir {
  fs::path path = fs::temp_directory_path() / ("dem_test_tine_" + std::to_string(::getpid()));
  ScratchDir() { fs::create_directories(path); }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// `dem check` on a deck: exit status and stderr.
std::pair<int, std::string> dem_check(const std::string& text) {
  static const ScratchDir dir;
  const fs::path deck = dir.path / "deck.toml", out = dir.path / "out.txt", err = dir.path / "err.txt";
  std::ofstream(deck, std::ios::binary) << text;
  const std::string cmd = std::string("\"") + DEM_EXE + "\" check \"" + deck.string() + "\" >\"" + out.string() + "\" 2>\"" +
                          err.string() + "\"";
  const int raw = std::system(cmd.c_str());
  return {WIFEXITED(raw) ? WEXITSTATUS(raw) : -1, slurp(err)};
}

// The deck is refused by the reader with an error on `key`, and `dem check` exits 2 naming it.
void expect_error(const std::string& text, const std::string& key, const std::string& words = "") {
  const dem::DeckResult r = dem::read_deck_text(text, "tine.toml");
  INFO("expected an error on " << key << "\n" << all_errors(r));
  CHECK_FALSE(r.spec.has_value());
  bool found = false;
  for (const dem::DeckError& e : r.errors) found = found || (e.key == key && e.reason.find(words) != std::string::npos);
  CHECK(found);
  const auto [status, err] = dem_check(text);
  CHECK(status == 2);
  CHECK_THAT(err, Catch::Contains("tine.toml: " + key + ": ") || Catch::Contains("deck.toml: " + key + ": "));
}

}  // namespace

TEST_CASE("[tine] expands into five walls with the share tip lowest and foremost, at the working depth",
          "[tine][deck]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\nstart_x = -0.3\n");
  const dem::TineSpec& t = *s.tine;
  const std::vector<std::string> names = {"tine.shank.front", "tine.shank.back", "tine.shank.left", "tine.shank.right",
                                          "tine.share"};
  REQUIRE(s.walls.size() == 6 + names.size());
  for (std::size_t k = 0; k < names.size(); ++k) CHECK(s.walls[6 + k].name == names[k]);
  // Defaults: y = the bin's middle, depth 0.30 m, rake 23 deg, share 0.15 m long.
  const Vec3 tip = tip_at(wall(s, "tine.share"), 0.0);
  CHECK(tip.z == Approx(1.0 - 0.30).margin(1e-15));
  CHECK(tip.x == Approx(-0.3 + 0.15 * std::cos(deg(23.0))).margin(1e-15));
  CHECK(tip.y == Approx(0.5).margin(1e-15));
  CHECK(t.tip.x == tip.x);
  CHECK(t.tip.z == tip.z);
  double zmin = std::numeric_limits<double>::infinity(), xmax = -zmin, ztop = -zmin;
  for (const dem::WallSpec& w : s.walls) {
    if (w.name.rfind("tine.", 0) != 0) continue;
    CHECK(w.kn == 1e8);
    CHECK(w.friction == 1.5);
    CHECK_FALSE(w.rolling_friction.has_value());  // the balls' rolling friction unless [tine] gives one
    CHECK(w.motion.velocity.x == 0.889);
    for (const Vec3& v : w.vertices) zmin = std::min(zmin, v.z), xmax = std::max(xmax, v.x), ztop = std::max(ztop, v.z);
  }
  CHECK(zmin == tip.z);
  CHECK(xmax == tip.x);
  CHECK(ztop == Approx(1.0 + 0.25));
  // The shank stands on the share's upper edge: the front face's bottom edge is the share's heel.
  const dem::WallSpec& front = wall(s, "tine.shank.front");
  const dem::WallSpec& share = wall(s, "tine.share");
  CHECK(front.vertices[0].x == -0.3);
  CHECK(front.vertices[0].z == Approx(tip.z + 0.15 * std::sin(deg(23.0))));
  CHECK(share.vertices[0].z == front.vertices[0].z);
  CHECK(std::abs(share.vertices[0].y - share.vertices[3].y) == Approx(0.060));
  CHECK(std::abs(front.vertices[0].y - front.vertices[1].y) == Approx(0.030));
  CHECK(std::abs(front.vertices[0].x - wall(s, "tine.shank.back").vertices[0].x) == Approx(0.060));
  // No vibration: no rotation.
  for (const dem::WallSpec& w : s.walls) CHECK(w.motion.angle_amplitude == 0.0);
}

TEST_CASE("the default start puts the whole tine behind the bin, 0.05 m clear", "[tine][deck]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\n");
  CHECK(s.tine->tip.x == Approx(-0.05).margin(1e-15));
  for (const dem::WallSpec& w : s.walls)
    if (w.name.rfind("tine.", 0) == 0)
      for (const Vec3& v : w.vertices) CHECK(v.x < 0.0);
}

TEST_CASE("vibration: the tip swings +-amplitude along the vibrating angle about the pivot (eq. 6.2.1)", "[tine][motion]") {
  const dem::SimulationSpec s = read_ok(kBase + kRun1);
  const dem::TineSpec& t = *s.tine;
  const double angle = deg(16.7), h = 0.70, r = h / std::cos(angle), A = 0.030 / r, f = 12.7, w = 2 * kPi * f;
  CHECK(t.pivot_radius == Approx(r).epsilon(1e-14));
  CHECK(t.angle_amplitude == Approx(A).epsilon(1e-14));
  CHECK(t.pivot.x == Approx(t.tip.x - h * std::tan(angle)).epsilon(1e-14));
  CHECK(t.pivot.z == Approx(t.tip.z + h).epsilon(1e-14));
  const dem::WallSpec& share = wall(s, "tine.share");
  CHECK(share.motion.angle_amplitude == A);
  CHECK(share.motion.angle_frequency == f);
  CHECK(share.motion.center.x == t.pivot.x);
  CHECK(share.motion.center.z == t.pivot.z);

  // Relative to the pivot, which moves with the tine at `speed`, the tip turns through theta(t) = A sin(w t).
  auto relative = [&](double time) { return tip_at(share, time) - (t.pivot + Vec3{0.889 * time, 0, 0}); };
  const Vec3 rest = relative(0.0);
  CHECK(std::sqrt(dem::norm2(rest)) == Approx(r).epsilon(1e-13));
  for (double time : {0.003, 0.011, 1.0 / (4 * f), 0.052, 0.0789}) {
    const Vec3 d = relative(time);
    CHECK(std::sqrt(dem::norm2(d)) == Approx(r).epsilon(1e-13));
    const double turned = std::atan2(dem::dot(dem::cross(rest, d), Vec3{0, 1, 0}), dem::dot(rest, d));
    CHECK(turned == Approx(A * std::sin(w * time)).margin(1e-13));
  }
  // Displacement amplitude: the arc r theta peaks at `amplitude`; the chord is 2 r sin(A/2), 0.007 % shorter here.
  const double quarter = 1.0 / (4 * f);
  const Vec3 peak = relative(quarter);
  const double turned = std::atan2(dem::dot(dem::cross(rest, peak), Vec3{0, 1, 0}), dem::dot(rest, peak));
  CHECK(r * turned == Approx(0.030).epsilon(1e-12));
  double chord = 0.0;
  for (int k = 0; k <= 400; ++k) chord = std::max(chord, std::sqrt(dem::norm2(relative(k / (400.0 * f)) - rest)));
  CHECK(chord == Approx(2 * r * std::sin(A / 2)).epsilon(1e-6));
  CHECK(chord == Approx(0.030).epsilon(1e-3));

  // The tip's vibration velocity at t = 0+ (engine's velocity minus the translation) makes 16.7 deg with the
  // horizontal; it starts backward and down (Omega(0) = A w > 0 about +y).
  dem::Wall sw(share);
  sw.set_time(1e-12);
  const Vec3 v = sw.velocity_at(0.5 * (sw.vertices()[1] + sw.vertices()[2])) - sw.velocity();
  CHECK(std::atan2(std::abs(v.z), std::abs(v.x)) == Approx(angle).epsilon(1e-9));
  CHECK(v.x < 0.0);
  CHECK(v.z < 0.0);
  CHECK(std::sqrt(dem::norm2(v)) == Approx(A * w * r).epsilon(1e-9));  // peak tip speed a V_c of eq. 2.1.1
  // Same direction from the poses alone: a short step of the rotation.
  const Vec3 step = relative(1e-7) - rest;
  CHECK(std::atan2(std::abs(step.z), std::abs(step.x)) == Approx(angle).epsilon(1e-6));

  // All five walls turn as one body: every vertex keeps its distance to the moving pivot.
  for (const dem::WallSpec& ws : s.walls) {
    if (ws.name.rfind("tine.", 0) != 0) continue;
    dem::Wall a(ws), b(ws);
    b.set_time(0.05);
    const Vec3 p0 = t.pivot, p1 = t.pivot + Vec3{0.889 * 0.05, 0, 0};
    for (std::size_t k = 0; k < ws.vertices.size(); ++k)
      CHECK(dem::norm2(b.vertices()[k] - p1) == Approx(dem::norm2(a.vertices()[k] - p0)).epsilon(1e-12));
  }
}

TEST_CASE("L = crank_amplitude r / amplitude is r / 4 for run 1 (30 / 7.5 mm) and run 2 (40 / 10 mm)", "[tine][E.2]") {
  const double r = 0.70 / std::cos(deg(16.7));
  const dem::SimulationSpec one = read_ok(kBase + kRun1);
  const dem::SimulationSpec two = read_ok(kBase + kRun2);
  CHECK(one.tine->crank_lever == Approx(r / 4).epsilon(1e-14));
  CHECK(two.tine->crank_lever == Approx(r / 4).epsilon(1e-14));
  CHECK(one.tine->angle_amplitude == Approx(0.030 / r).epsilon(1e-14));
  CHECK(two.tine->angle_amplitude == Approx(0.040 / r).epsilon(1e-14));
  // Velocity ratio of eq. 2.1.1 (table 6.2.1): a = amplitude w / V_c = 2.69 at 12.7 Hz (run 1) and 9.53 Hz (run 2).
  CHECK(0.030 * 2 * kPi * 12.7 / 0.889 == Approx(2.69).epsilon(2e-3));
  CHECK(0.040 * 2 * kPi * 9.53 / 0.889 == Approx(2.69).epsilon(2e-3));
}

TEST_CASE("[output] moment_point defaults to the pivot, about y; an explicit one is kept", "[tine][deck]") {
  const dem::SimulationSpec s = read_ok(kBase + kRun1);
  CHECK(s.output.moment_point.x == s.tine->pivot.x);
  CHECK(s.output.moment_point.y == s.tine->pivot.y);
  CHECK(s.output.moment_point.z == s.tine->pivot.z);
  CHECK(s.output.moment_axis.y == 1.0);
  const dem::SimulationSpec e = read_ok(kBase + "[output]\nmoment_point = [1, 2, 3]\nmoment_axis = [1, 0, 0]\n" + kRun1);
  CHECK(e.output.moment_point.x == 1.0);
  CHECK(e.output.moment_point.z == 3.0);
  CHECK(e.output.moment_axis.x == 1.0);
}

TEST_CASE("start_stage starts the tine at that stage's start; start gives it in seconds", "[tine][deck]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\nstart_stage = \"plough\"\n");
  CHECK(s.tine->start == 0.25);
  for (const dem::WallSpec& w : s.walls)
    if (w.name.rfind("tine.", 0) == 0) CHECK(w.motion.start == 0.25);
  // Before its start the tine stands still.
  const Vec3 before = tip_at(wall(s, "tine.share"), 0.2), after = tip_at(wall(s, "tine.share"), 0.35);
  CHECK(before.x == s.tine->tip.x);
  CHECK(after.x == Approx(s.tine->tip.x + 0.889 * 0.10));
  const dem::SimulationSpec t = read_ok(kBase + "[tine]\nsurface_z = 1.0\nstart = 0.125\n");
  CHECK(wall(t, "tine.share").motion.start == 0.125);
}

TEST_CASE("the resolved deck keeps [tine] and reads back to the same walls", "[tine][deck]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\nstart_stage = \"plough\"\n" + kRun2.substr(kRun2.find("[tine.vibration]")));
  std::ostringstream once;
  dem::print_resolved_deck(s, once);
  CHECK_THAT(once.str(), Catch::Contains("[tine.vibration]"));
  CHECK_THAT(once.str(), Catch::Contains("L = crank_amplitude r / amplitude = "));
  const dem::SimulationSpec back = read_ok(once.str());
  REQUIRE(back.walls.size() == s.walls.size());
  for (std::size_t k = 0; k < s.walls.size(); ++k) {
    CHECK(back.walls[k].name == s.walls[k].name);
    for (std::size_t v = 0; v < s.walls[k].vertices.size(); ++v) {
      CHECK(back.walls[k].vertices[v].x == s.walls[k].vertices[v].x);
      CHECK(back.walls[k].vertices[v].z == s.walls[k].vertices[v].z);
    }
    CHECK(back.walls[k].motion.angle_amplitude == s.walls[k].motion.angle_amplitude);
    CHECK(back.walls[k].motion.start == s.walls[k].motion.start);
  }
  CHECK(back.tine->crank_lever == s.tine->crank_lever);
  std::ostringstream twice;
  dem::print_resolved_deck(back, twice);
  CHECK(twice.str() == once.str());
}

TEST_CASE("[tine] rolling_friction goes to its five walls and through the resolved deck", "[tine][deck][rolling]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\nrolling_friction = 0.07\n");
  int tine_walls = 0;
  for (const dem::WallSpec& w : s.walls)
    if (w.name.rfind("tine.", 0) == 0) {
      ++tine_walls;
      CHECK(w.rolling_friction == 0.07);
    }
  CHECK(tine_walls == 5);
  std::ostringstream once;
  dem::print_resolved_deck(s, once);
  CHECK(read_ok(once.str()).tine->rolling_friction == 0.07);
}

TEST_CASE("inconsistent tines are refused with an error naming the key (dem check exits 2)", "[tine][deck][cli]") {
  const std::string t = "[tine]\nsurface_z = 1.0\n";
  // The pivot cannot give the asked amplitude.
  expect_error(kBase + t + "[tine.vibration]\nfrequency = 12.7\npivot_height = 0.2\n", "tine.vibration.pivot_height",
               "inside the soil");
  expect_error(kBase + t + "[tine.vibration]\nfrequency = 12.7\namplitude = 0.3\n", "tine.vibration.amplitude", "0.35 rad");
  expect_error(kBase + t + "[tine.vibration]\nfrequency = 12.7\namplitude = 0.0\n", "tine.vibration.amplitude",
               "when frequency > 0");
  expect_error(kBase + t + "[tine.vibration]\namplitude = 0.03\n", "tine.vibration.frequency", "missing");
  expect_error(kBase + t + "[tine.vibration]\nfrequency = 12.7\nvibrating_angle = 90\n", "tine.vibration.vibrating_angle");
  // Geometry.
  expect_error(kBase + t + "depth = 0.0\n", "tine.depth");
  expect_error(kBase + t + "depth = -0.1\n", "tine.depth");
  expect_error(kBase + t + "depth = 1.2\n", "tine.depth", "floor of the bin");
  expect_error(kBase + "[tine]\nsurface_z = 1.5\n", "tine.surface_z", "top of the bin");
  expect_error(kBase + t + "y = 0.01\n", "tine.y", "width");
  expect_error(kBase + t + "rake_angle = 90\n", "tine.rake_angle");
  expect_error(kBase + t + "share_length = 1.0\ndepth = 0.1\nshank_height = 0.05\n", "tine.shank_height", "upper edge");
  expect_error(kBase + t + "frictoin = 1\n", "tine.frictoin", "unknown key");
  expect_error(kBase + t + "rolling_friction = -0.1\n", "tine.rolling_friction", ">= 0");
  // The start.
  expect_error(kBase + t + "start = 0.1\nstart_stage = \"plough\"\n", "tine.start_stage", "not both");
  expect_error(kBase + t + "start_stage = \"plow\"\n", "tine.start_stage", "no stage named");
  // Without a bin, y and surface_z have no default.
  const std::string no_bin = kBase.substr(0, kBase.find("[[box]]"));
  expect_error(no_bin + "[tine]\ny = 0.5\n", "tine.surface_z", "missing");
  expect_error(no_bin + "[tine]\nsurface_z = 1.0\n", "tine.y", "missing");
  // A wall of the deck already has a tine wall's name.
  expect_error(kBase + "[[wall]]\nname = \"tine.share\"\nvertices = [[5,0,0],[6,0,0],[6,1,0]]\nkn = 1\nks = 1\n" + t, "tine",
               "name of another wall");
  // Started inside the balls: a ball inside the shank, and the share tip in the fill (from x = 1.5 m, z = 0).
  const std::string ball = "[[particle]]\nposition = [-0.33, 0.5, 1.0]\nradius = 0.01\nmaterial = \"soil\"\n";
  expect_error(kBase + ball + t + "start_x = -0.3\n", "tine.start_x", "inside the shank");
  expect_error(kBase + t + "start_x = 1.47\ndepth = 0.99\n", "tine.start_x", "overlaps wall \"tine.share\"");
}

TEST_CASE("tine_overlap_problem flags a ball inside the shank or touching a wall, passes one outside", "[tine][overlap]") {
  const dem::SimulationSpec s = read_ok(kBase + "[tine]\nsurface_z = 1.0\nstart_x = -0.3\nstart = 0.1\n");
  dem::System sys(s);
  REQUIRE(dem::populate(sys, s).empty());
  CHECK(dem::tine_overlap_problem(sys).empty());
  const double x_mid = -0.3 - 0.03;  // middle of the shank's cross-section, between its faces (0.015 m, 0.03 m away)

  SECTION("a ball inside the shank, touching no face") {
    sys.particles.add(100000, {x_mid, 0.5, 1.0}, 0.010, 2960.0, 0);
    const std::string p = dem::tine_overlap_problem(sys);
    CHECK_THAT(p, Catch::StartsWith("tine.start_x: "));
    CHECK_THAT(p, Catch::Contains("inside the shank"));
    CHECK_THAT(p, Catch::Contains("ball 100000"));
  }
  SECTION("a ball through the share") {
    const dem::TineSpec& t = *s.tine;
    sys.particles.add(100001, t.tip + Vec3{-0.01, 0.0, 0.01}, 0.012, 2960.0, 0);
    CHECK_THAT(dem::tine_overlap_problem(sys), Catch::Contains("overlaps wall \"tine.share\""));
  }
  SECTION("a ball just clear of the front face, and one just touching it") {
    sys.particles.add(100002, {-0.3 + 0.0101, 0.5, 1.0}, 0.010, 2960.0, 0);
    CHECK(dem::tine_overlap_problem(sys).empty());
    sys.particles.add(100003, {-0.3 + 0.0099, 0.5, 0.9}, 0.010, 2960.0, 0);
    CHECK_THAT(dem::tine_overlap_problem(sys), Catch::Contains("overlaps wall \"tine.shank.front\""));
    CHECK_THAT(dem::tine_overlap_problem(sys), Catch::Contains("1 ball(s)"));
  }
  SECTION("the walls are taken at the system's time: the tine has moved onto a ball ahead of it") {
    sys.particles.add(100004, {-0.3 + 0.05, 0.5, 1.1}, 0.010, 2960.0, 0);
    CHECK(dem::tine_overlap_problem(sys).empty());
    sys.set_time(0.1 + 0.05 / 0.889);  // the front face has advanced 0.05 m
    CHECK_THAT(dem::tine_overlap_problem(sys), Catch::Contains("ball 100004"));
  }
}
