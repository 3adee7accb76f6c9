// [stage.end_after_peak] through the command line (tests/data/end_after_peak/shear.toml, a small direct shear test):
// the shear stage ends at the first output row where the bottom half's x force has fallen to 0.9 of its peak, as a
// brute-force pass over the run's own time series finds it; it ends at the same step on 1 and 2 ranks, with the
// same state; a restart from a checkpoint taken after the peak was tracked ends there too (the peak travels in
// the checkpoint).
#include <catch2/catch.hpp>

#include <algorithm>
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

const std::string kDeck = std::string(DEM_SOURCE_DIR) + "/tests/data/end_after_peak/shear.toml";
// The deck's numbers: stages settle 0.35 s, consolidate 0.25 s and bond 0.05 s before the shear (2 s at most);
// the rule tracks the peak from 0.25 s (5 mm at 20 mm/s) into the shear and ends at a 10 % drop.
constexpr double kShearStart = 0.65, kShearEnd = 2.65, kAfter = 0.25, kDrop = 0.1;
const char* const kBottom[] = {"bottom.floor", "bottom.xmin", "bottom.xmax", "bottom.ymin", "bottom.ymax", "bottom.rim"};

}  // namespace

TEST_CASE("a stage with end_after_peak ends at the first row past the peak's drop, on 1 and 2 ranks alike") {
  const fs::path d = dem_cli_test::scratch("end_after_peak");
  const std::string one = (d / "one.h5").string(), two = (d / "two.h5").string();
  const Result r1 = sh(dem_cli_test::dem_run(1, kDeck + " --output " + one + " --digest"));
  INFO(r1.out);
  REQUIRE(r1.status == 0);
  const auto ended = lines_starting(r1.out, "stage shear: ended at");
  REQUIRE(ended.size() == 1);

  // Brute force over the rows the run wrote: the running peak of |sum of the bottom walls' fx| from kAfter on,
  // and the first row at or below (1 - drop) x that peak. The run must end exactly there.
  const std::vector<double> t = read_h5_column(one, "time");
  REQUIRE(t.size() > 10);
  std::vector<double> fx(t.size(), 0.0);
  for (const char* w : kBottom) {
    const std::vector<double> c = read_h5_column(one, std::string("wall.") + w + ".fx");
    REQUIRE(c.size() == t.size());
    for (std::size_t k = 0; k < t.size(); ++k) fx[k] += c[k];
  }
  double peak = 0.0;
  std::size_t first = t.size();
  for (std::size_t k = 0; k < t.size() && first == t.size(); ++k) {
    if (t[k] - kShearStart < kAfter) continue;
    peak = std::max(peak, std::abs(fx[k]));
    if (peak > 0.0 && std::abs(fx[k]) <= (1.0 - kDrop) * peak) first = k;
  }
  std::printf("end_after_peak: peak %.3f N, ended at row %zu of %zu, t = %.4f s (shear from %.2f s, at most to %.2f s)\n",
              peak, first, t.size(), t.back(), kShearStart, kShearEnd);
  REQUIRE(first < t.size());
  CHECK(first == t.size() - 1);  // the last row written is the first that meets the rule
  CHECK(t.back() > kShearStart + kAfter);
  CHECK(t.back() < kShearEnd - 0.5);  // well before the stage's full duration
  CHECK(peak > 10.0);                 // a real shear force, not noise (the lid carries 10 kPa x 0.0225 m2 = 225 N)

  const Result r2 = sh(dem_cli_test::dem_run(2, kDeck + " --output " + two + " --digest"));
  INFO(r2.out);
  REQUIRE(r2.status == 0);
  CHECK(lines_starting(r2.out, "stage shear: ended at") == ended);
  CHECK(lines_starting(r2.out, "digest") == lines_starting(r1.out, "digest"));
  CHECK(read_h5_column(two, "time") == t);
  fs::remove_all(d);
}

TEST_CASE("a run restarted after the peak was tracked ends where the whole run ends") {
  const fs::path d = dem_cli_test::scratch("end_after_peak_restart");
  const fs::path ck = d / "ck";
  const Result whole = sh(dem_cli_test::dem_run(1, kDeck + " --output " + (d / "whole.h5").string() +
                                                       " --checkpoint-every 250 --checkpoint-dir " + ck.string() + " --digest"));
  INFO(whole.out);
  REQUIRE(whole.status == 0);
  // The newest checkpoint lies inside the tracked window (its peak is not zero) and before the end.
  const std::vector<fs::path> cks = dem_cli_test::checkpoints_in(ck);
  REQUIRE(!cks.empty());
  const fs::path last = cks.back();
  fs::copy_file(d / "whole.h5", d / "again.h5");  // a restart continues its run's time series (cut back to its time)
  const Result again = sh(dem_cli_test::dem_run(2, kDeck + " --output " + (d / "again.h5").string() + " --restart " +
                                                       last.string() + " --digest"));
  INFO(again.out);
  REQUIRE(again.status == 0);
  CHECK(lines_starting(again.out, "stage shear: ended at") == lines_starting(whole.out, "stage shear: ended at"));
  CHECK(lines_starting(again.out, "digest") == lines_starting(whole.out, "digest"));
  fs::remove_all(d);
}
