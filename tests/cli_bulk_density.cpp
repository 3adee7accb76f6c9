// A stage's scale_density (the density loop of thesis section 5.2, done in place): the balls' masses are scaled
// so that the bed's bulk density meets the target, a second measurement finds exactly the target, the result is
// the same bits on 1 and 2 ranks, and a box with max <= min is refused with exit status 2.
#include <catch2/catch.hpp>

#include "cli_test_util.hpp"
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

const fs::path kDeck = fs::path(DEM_SOURCE_DIR) / "tests/data/bulk_density/bed.toml";

// "stage NAME: bulk density X kg/m3 in the box (target T): ball masses scaled by F" -> {X, F}
std::pair<double, double> measured(const std::string& out, const std::string& stage) {
  const std::regex re("stage " + stage + ": bulk density ([0-9.]+) kg/m3 in the box \\(target 1690\\): ball masses scaled by ([0-9.]+)");
  std::smatch m;
  REQUIRE(std::regex_search(out, m, re));
  return {std::stod(m[1]), std::stod(m[2])};
}

}  // namespace

TEST_CASE("scale_density: the bed meets its bulk density after one scaling, bit for bit on 1 and 2 ranks") {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const fs::path d = dem_cli_test::scratch("bulk_density");
  const Result one = sh("cd " + d.string() + " && " + dem_run(1, kDeck.string() + " --digest"));
  const Result two = sh("cd " + d.string() + " && " + dem_run(2, kDeck.string() + " --digest"));
  REQUIRE(one.status == 0);
  REQUIRE(two.status == 0);
  const auto [before, factor] = measured(one.out, "trim");
  CHECK(before < 1600.0);  // the settled bed of 2960 kg/m3 balls is lighter than the target: the scaling acts
  CHECK(factor == Approx(1690.0 / before).epsilon(1e-5));
  // Stage "again" measures the same balls (it has no time to move them): exactly the target, no further scaling.
  const auto [again, factor_again] = measured(one.out, "again");
  CHECK(again == Approx(1690.0).epsilon(1e-6));
  CHECK(factor_again == Approx(1.0).epsilon(1e-6));
  CHECK(lines_starting(one.out, "digest") == lines_starting(two.out, "digest"));
  // Each bond counted once on any rank count.
  CHECK(lines_starting(one.out, "stage trim: installed") == lines_starting(two.out, "stage trim: installed"));
  fs::remove_all(d);
}

TEST_CASE("scale_density: a box with max <= min is a deck error naming the key") {
  const fs::path d = dem_cli_test::scratch("bulk_density_bad");
  std::ifstream in(kDeck);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::string good = "max = [0.3, 0.2, 0.2]\n[[stage]]";
  REQUIRE(text.find(good) != std::string::npos);
  text.replace(text.find(good), good.size(), "max = [0.3, 0.2, -0.2]\n[[stage]]");
  std::ofstream(d / "bad.toml") << text;
  const Result r = sh(std::string(DEM_EXE) + " check " + (d / "bad.toml").string());
  CHECK(r.status == 2);
  CHECK(r.out.find("scale_density.max: the box must have max > min on every axis") != std::string::npos);
  fs::remove_all(d);
}
