// [domain]: a ball whose centre leaves the domain is deleted before the next step. A free ball falling from rest
// goes at the step the leap-frog recurrence gives; balls that fall over the edge of an open tray, some still
// bonded, go too; the energy balance stays closed (the deleted balls' energy leaves its baseline), and the
// time series and the state are the same bits on 1 and 2 ranks. Boxes that make no sense are deck errors.
#include <catch2/catch.hpp>

#include "cli_test_util.hpp"
#include "h5_test_util.hpp"
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

namespace fs = std::filesystem;
using dem_cli_test::dem_run;
using dem_cli_test::lines_starting;
using dem_cli_test::Result;
using dem_cli_test::sh;

namespace {

const fs::path kDeck = fs::path(DEM_SOURCE_DIR) / "tests/data/domain/tray.toml";

std::string deck_text() {
  std::ifstream in(kDeck);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// The deck with one line replaced, written to `dir`; returns its path.
std::string variant(const fs::path& dir, const std::string& name, const std::string& from, const std::string& to) {
  std::string text = deck_text();
  REQUIRE(text.find(from) != std::string::npos);
  text.replace(text.find(from), from.size(), to);
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace

TEST_CASE("domain: balls that leave it are deleted at the step they leave, bit for bit on 1 and 2 ranks") {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const fs::path d = dem_cli_test::scratch("domain");
  const std::string h1 = (d / "one.h5").string(), h2 = (d / "two.h5").string();
  const Result one = sh("cd " + d.string() + " && " + dem_run(1, kDeck.string() + " --digest --output " + h1));
  const Result two = sh("cd " + d.string() + " && " + dem_run(2, kDeck.string() + " --digest --output " + h2));
  INFO(one.out);
  REQUIRE(one.status == 0);
  REQUIRE(two.status == 0);
  CHECK(lines_starting(one.out, "digest") == lines_starting(two.out, "digest"));

  const std::vector<double> balls = read_h5_column(h1, "balls");
  REQUIRE(balls.size() == 5001);  // a row per step: step 0 to 5000
  CHECK(balls.front() == 101.0);
  for (const char* c : {"balls", "energy.kinetic", "energy.energy_imbalance", "intact_bonds"}) {
    INFO(c);
    CHECK(read_h5_column(h1, c) == read_h5_column(h2, c));
  }
  // The summary counts what the time series shows gone.
  std::smatch m;
  REQUIRE(std::regex_search(one.out, m, std::regex("domain: ([0-9]+) balls left the domain and were deleted in this run")));
  const int lost = std::stoi(m[1]);
  CHECK(lost == int(balls.front() - balls.back()));
  CHECK(lost > 5);  // the tray sheds balls, not only the free one

  // The free ball (0.55, 0.1, 0.2) falls from rest under gravity alone: z_n by the leap-frog recurrence with the
  // deck's dt; the domain's floor is z = -0.3. It is gone from the row after the step whose end put it outside.
  const double dt = 1.0e-4, g = -9.81;
  double v = 0.0, z = 0.2;
  int n = 0;
  while (z >= -0.3) { v += g * dt; z += v * dt; ++n; }
  CHECK(std::abs(z + 0.3) > 1e-6);  // not a borderline crossing
  REQUIRE(std::size_t(n + 1) < balls.size());
  CHECK(balls[std::size_t(n) + 1] == balls[std::size_t(n)] - 1.0);
  // Nothing else leaves in the neighbouring steps (the tray's balls leave at other times), so this drop is the
  // free ball's, and none came a step early.
  CHECK(balls[std::size_t(n)] == balls[std::size_t(n) - 5]);

  // The energy balance holds through the deletions: the deleted balls carried several joules of kinetic energy,
  // more than a hundred times the imbalance allowed here.
  const std::vector<double> imb = read_h5_column(h1, "energy.energy_imbalance");
  const std::vector<double> grav = read_h5_column(h1, "energy.gravity_work");
  const std::vector<double> kin = read_h5_column(h1, "energy.kinetic");
  double worst = 0.0;
  for (std::size_t k = 1; k < imb.size(); ++k) worst = std::max(worst, std::abs(imb[k]) / grav.back());
  CHECK(worst < 2e-3);
  CHECK(grav.back() - kin.back() > 2.0);  // a third of the work left with balls or was dissipated
  fs::remove_all(d);
}

TEST_CASE("domain: a box with max <= min, or balls placed outside it, is a deck error naming the key") {
  const fs::path d = dem_cli_test::scratch("domain_bad");
  const std::string inverted = variant(d, "inverted.toml", "max = [0.7, 0.3, 0.5]", "max = [0.7, -0.3, 0.5]");
  Result r = sh(std::string(DEM_EXE) + " check " + inverted);
  CHECK(r.status == 2);
  CHECK(r.out.find("domain.max: must exceed min in every component (y component") != std::string::npos);
  const std::string fill_out = variant(d, "fill_out.toml", "max = [0.7, 0.3, 0.5]", "max = [0.35, 0.3, 0.5]");
  r = sh(std::string(DEM_EXE) + " check " + fill_out);
  CHECK(r.status == 2);
  CHECK(r.out.find("[[fill]] 1") != std::string::npos);
  CHECK(r.out.find("does not lie inside the domain") != std::string::npos);
  CHECK(r.out.find("[[particle]] 1 at [0.55, 0.1, 0.2] lies outside the domain") != std::string::npos);
  const std::string missing = variant(d, "missing.toml", "min = [-0.1, -0.1, -0.3]\n", "");
  r = sh(std::string(DEM_EXE) + " check " + missing);
  CHECK(r.status == 2);
  CHECK(r.out.find("domain.min") != std::string::npos);
  fs::remove_all(d);
}
