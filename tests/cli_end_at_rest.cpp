// [stage.end_at_rest] through the command line (tests/data/end_at_rest/consolidate.toml, a small shear box whose
// consolidation may last 1.2 s): the stage ends at the first output row where the assembly has been at rest for
// the hold time, as a brute-force pass over the run's own time series finds it; the clock then moves to the
// stage's planned end, so the next stage (and the bottom half's motion, tied to it) starts when the durations say;
// 1 and 2 ranks end at the same step with the same state; a deck that moves a wall inside such a stage is refused.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "h5_test_util.hpp"

namespace fs = std::filesystem;
using dem_cli_test::Result;
using dem_cli_test::lines_starting;
using dem_cli_test::sh;

namespace {

const std::string kDeck = std::string(DEM_SOURCE_DIR) + "/tests/data/end_at_rest/consolidate.toml";
// The deck's numbers: settle 0.35 s, then consolidate for at most 1.2 s, tested from 0.1 s in; at rest when the
// kinetic energy is at most 1e-3 of the strain energy and the lid within 1 % of its target, for 0.02 s.
constexpr double kConsolidateStart = 0.35, kConsolidateEnd = 1.55, kAfter = 0.1, kRatio = 1e-3, kTolerance = 0.01,
                 kHold = 0.02;

std::string fmt_time(double t) {  // as the run prints it: "at rest at t = 0.7256 s"
  char buf[64];
  std::snprintf(buf, sizeof buf, "at rest at t = %.4f s", t);
  return buf;
}

}  // namespace

TEST_CASE("a stage with end_at_rest ends at the first row after the hold at rest and skips to its end") {
  const fs::path d = dem_cli_test::scratch("end_at_rest");
  const std::string one = (d / "one.h5").string(), two = (d / "two.h5").string();
  const Result r1 = sh(dem_cli_test::dem_run(1, kDeck + " --output " + one + " --digest"));
  INFO(r1.out);
  REQUIRE(r1.status == 0);
  const auto ended = lines_starting(r1.out, "stage consolidate: at rest at");
  REQUIRE(ended.size() == 1);

  // Brute force over the rows: kinetic <= ratio x (contact + bond strain) and |lid load - target| <= tol x target
  // (the lid pushes down, so its load is the balls' +z force on it), held on every row for kHold.
  const std::vector<double> t = read_h5_column(one, "time");
  const std::vector<double> ke = read_h5_column(one, "energy.kinetic");
  const std::vector<double> sc = read_h5_column(one, "energy.strain_contacts");
  const std::vector<double> sb = read_h5_column(one, "energy.strain_bonds");
  const std::vector<double> lid = read_h5_column(one, "wall.lid.fz");
  const std::vector<double> target = read_h5_column(one, "wall.lid.servo_target");
  REQUIRE(t.size() > 10);
  std::size_t first = t.size();
  double since = -1.0;
  for (std::size_t k = 0; k < t.size() && first == t.size(); ++k) {
    if (t[k] <= kConsolidateStart + 1e-9 || t[k] > kConsolidateEnd) continue;
    const double strain = sc[k] + sb[k];
    const bool rest = t[k] - kConsolidateStart >= kAfter && strain > 0.0 && ke[k] <= kRatio * strain &&
                      std::abs(lid[k] - target[k]) <= kTolerance * target[k];
    if (!rest) { since = -1.0; continue; }
    if (since < 0.0) since = t[k];
    if (t[k] - since >= kHold) first = k;
  }
  REQUIRE(first < t.size());
  std::printf("end_at_rest: at rest from t = %.4f s, ended at row %zu, t = %.4f s (planned end %.2f s)\n", since, first,
              t[first], kConsolidateEnd);
  CHECK(t[first] < kConsolidateEnd - 0.3);  // well before the planned end: the test shows a real skip
  CHECK(ended[0].find(fmt_time(t[first])) != std::string::npos);
  // The row after it is the shear stage's first: the clock jumped to the planned end, not on from t[first].
  REQUIRE(first + 1 < t.size());
  CHECK(t[first + 1] > kConsolidateEnd);
  CHECK(t[first + 1] < kConsolidateEnd + 0.01);
  CHECK(r1.out.find("stage shear: until t = 1.6500 s") != std::string::npos);
  // The bottom half moves from the shear stage's start (1.55 s) at 20 mm/s: by the end it has done work.
  CHECK(std::abs(read_h5_column(one, "work.bottom.floor").back()) + std::abs(read_h5_column(one, "work.bottom.xmin").back()) > 0.0);

  const Result r2 = sh(dem_cli_test::dem_run(2, kDeck + " --output " + two + " --digest"));
  INFO(r2.out);
  REQUIRE(r2.status == 0);
  CHECK(lines_starting(r2.out, "stage consolidate: at rest at") == ended);
  CHECK(lines_starting(r2.out, "digest") == lines_starting(r1.out, "digest"));
  CHECK(read_h5_column(two, "time") == t);
  fs::remove_all(d);
}

TEST_CASE("end_at_rest is refused where the deck depends on time inside the stage") {
  const fs::path d = dem_cli_test::scratch("end_at_rest_refused");
  std::ifstream in(kDeck);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  auto refused = [&](const std::string& from, const std::string& to, const std::string& why) {
    std::string deck = text;
    const std::size_t at = deck.find(from);
    REQUIRE(at != std::string::npos);
    deck.replace(at, from.size(), to);
    const fs::path p = d / "bad.toml";
    std::ofstream(p) << deck;
    const Result r = sh(std::string(DEM_EXE) + " check " + p.string());
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK(r.out.find("end_at_rest") != std::string::npos);
    CHECK(r.out.find(why) != std::string::npos);
  };
  // The bottom half moving from the consolidation's start, a servo starting inside it, a key misspelt.
  refused("start_stage = \"shear\"", "start_stage = \"consolidate\"", "wall \"bottom.floor\" moves by prescription");
  refused("start = 0.13999999999999999", "start = 0.5", "the servo of wall \"lid\" starts at t = 0.5 s");
  refused("kinetic_ratio = 1e-3", "kinetic_ratio = 1e-3\nhodl = 0.1", "hodl");
  fs::remove_all(d);
}
