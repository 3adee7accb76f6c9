// [[stage.wall_friction]] through the command line (tests/data/stage_wall_friction/slide.toml): a ball sliding on a
// floor pulls it along with mu times the normal force (A.7.11), mu the stage's coefficient for the floor while that
// stage runs and the deck's own after it; a run restarted from a checkpoint inside the first stage ends with the
// whole run's bits, so the stage's coefficient is set again on a restart.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "h5_test_util.hpp"

namespace fs = std::filesystem;
using dem_cli_test::Result;
using dem_cli_test::lines_starting;
using dem_cli_test::sh;

namespace {

const std::string kDeck = std::string(DEM_SOURCE_DIR) + "/tests/data/stage_wall_friction/slide.toml";
constexpr double kStageEnd = 0.02, kStageMu = 0.5, kDeckMu = 0.3;  // the deck's numbers

}  // namespace

TEST_CASE("a stage's wall friction holds in that stage only") {
  const fs::path d = dem_cli_test::scratch("stage_wall_friction");
  const std::string out = (d / "slide.h5").string();
  const Result r = sh(dem_cli_test::dem_run(1, kDeck + " --output " + out + " --digest"));
  INFO(r.out);
  REQUIRE(r.status == 0);
  const std::vector<double> t = read_h5_column(out, "time");
  const std::vector<double> fx = read_h5_column(out, "wall.floor.fx");
  const std::vector<double> fz = read_h5_column(out, "wall.floor.fz");
  REQUIRE(t.size() > 20);
  REQUIRE(fx.size() == t.size());
  REQUIRE(fz.size() == t.size());
  int in_stage = 0, after = 0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    if (std::abs(t[k] - kStageEnd) < 1e-3 || std::abs(fz[k]) == 0.0) continue;  // the switch's row; the first row
    const double mu = std::abs(fx[k]) / std::abs(fz[k]);
    INFO("t = " << t[k] << " s: fx " << fx[k] << " N, fz " << fz[k] << " N");
    if (t[k] < kStageEnd) {
      CHECK(mu == Approx(kStageMu).epsilon(1e-9));
      ++in_stage;
    } else {
      CHECK(mu == Approx(kDeckMu).epsilon(1e-9));
      ++after;
    }
  }
  CHECK(in_stage > 5);
  CHECK(after > 5);
  // The normal force is the ball's weight on every row (it starts at rest on the floor), so the pull is mu m g.
  const double m = 2650.0 * 4.0 / 3.0 * M_PI * 1e-6;
  for (std::size_t k = 1; k < t.size(); ++k) CHECK(std::abs(fz[k]) == Approx(m * 9.81).epsilon(1e-3));
  fs::remove_all(d);
}

TEST_CASE("a restart inside the stage keeps its wall friction") {
  const fs::path d = dem_cli_test::scratch("stage_wall_friction_restart");
  const fs::path ck = d / "ck";
  const Result whole = sh(dem_cli_test::dem_run(1, kDeck + " --output " + (d / "whole.h5").string() +
                                                       " --checkpoint-every 200 --checkpoint-dir " + ck.string() + " --digest"));
  INFO(whole.out);
  REQUIRE(whole.status == 0);
  // The first checkpoint lies inside the first stage (step 200 of its 265); the last three are kept.
  const std::vector<fs::path> cks = dem_cli_test::checkpoints_in(ck);
  REQUIRE(!cks.empty());
  fs::copy_file(d / "whole.h5", d / "again.h5");
  const Result again = sh(dem_cli_test::dem_run(1, kDeck + " --output " + (d / "again.h5").string() + " --restart " +
                                                       cks.front().string() + " --digest"));
  INFO(again.out);
  REQUIRE(again.status == 0);
  REQUIRE(!lines_starting(whole.out, "digest").empty());
  CHECK(lines_starting(again.out, "digest") == lines_starting(whole.out, "digest"));
  fs::remove_all(d);
}
