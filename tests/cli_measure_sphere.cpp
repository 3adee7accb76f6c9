// [[measurement_sphere]] through the command line: the sphere columns of `dem run` have the same bits on 1, 2 and
// 3 ranks while the tine drives balls across rank boundaries; `dem check` prints the spheres and its output
// reads back to the same text; a sphere outside the bin is refused with exit status 2, naming the key.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "cli_test_util.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "h5_test_util.hpp"

namespace fs = std::filesystem;

namespace {

using dem_cli_test::Result;
using dem_cli_test::sh;

using dem_cli_test::dem_run;

using dem_cli_test::scratch;

// The smoke deck (a bonded bed ploughed by a vibrating tine) with measurement spheres appended.
fs::path deck_with_spheres(const fs::path& dir, const std::string& spheres, const std::string& name = "deck.toml") {
  std::ifstream in(std::string(DEM_SOURCE_DIR) + "/inputs/smoke.toml");
  std::stringstream text;
  text << in.rdbuf() << "\n" << spheres;
  const fs::path p = dir / name;
  std::ofstream(p) << text.str();
  return p;
}

const std::string kSpheres = R"(
[[measurement_sphere]]
name = "front"
center = [0.3, 0.15, 0.12]
radius = 0.1

[[measurement_sphere]]
name = "side"
center = [0.5, 0.08, 0.09]
radius = 0.07
)";

const char* const kSuffixes[] = {"sigma_xx", "sigma_yy", "sigma_zz", "sigma_xy", "sigma_xz", "sigma_yz", "sigma_1",
                                 "sigma_2", "sigma_3", "tau_max", "porosity", "strain_rate_xx", "strain_rate_yy",
                                 "strain_rate_zz", "strain_rate_xy", "strain_rate_xz", "strain_rate_yz",
                                 "strain_rate_volumetric", "balls"};

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

}  // namespace

TEST_CASE("measurement-sphere columns have the same bits on 1, 2 and 3 ranks") {
  const fs::path d = scratch("spheres");
  const fs::path deck = deck_with_spheres(d, kSpheres);
  for (int n : {1, 2, 3}) {
    const Result r = sh(dem_run(n, deck.string() + " --steps 600 --quiet --output " + (d / ("s" + std::to_string(n) + ".h5")).string()));
    INFO(r.out);
    REQUIRE(r.status == 0);
  }
  const std::string h1 = (d / "s1.h5").string();
  for (const char* sphere : {"front", "side"})
    for (const char* suffix : kSuffixes) {
      const std::string col = std::string("sphere.") + sphere + "." + suffix;
      INFO(col);
      const std::vector<double> one = read_h5_column(h1, col);
      REQUIRE(one.size() == 13);  // step 0 and every 50 steps
      for (int n : {2, 3}) {
        INFO(n << " ranks");
        CHECK(same_bits(read_h5_column((d / ("s" + std::to_string(n) + ".h5")).string(), col), one));
      }
    }
  const std::vector<double> szz = read_h5_column(h1, "sphere.front.sigma_zz");
  const std::vector<double> balls = read_h5_column(h1, "sphere.front.balls");
  const std::vector<double> porosity = read_h5_column(h1, "sphere.front.porosity");
  const std::vector<double> tau = read_h5_column(h1, "sphere.front.tau_max");
  const std::vector<double> s1 = read_h5_column(h1, "sphere.front.sigma_1");
  const std::vector<double> s3 = read_h5_column(h1, "sphere.front.sigma_3");
  CHECK(std::isnan(szz[0]));  // the row at step 0 follows no force pass: no stress, not a zero stress
  for (std::size_t k = 1; k < szz.size(); ++k) {
    INFO("row " << k);
    CHECK(std::isfinite(szz[k]));
    CHECK(balls[k] > 50);
    CHECK(porosity[k] > 0.3);
    CHECK(porosity[k] < 0.8);
    CHECK(s1[k] >= s3[k]);
    CHECK(tau[k] == 0.5 * (s1[k] - s3[k]));
  }
  CHECK(szz.back() < 0.0);  // the bed under gravity is in compression
  fs::remove_all(d);
}

TEST_CASE("dem check prints the measurement spheres, and its output reads back the same") {
  const fs::path d = scratch("spheres_check");
  const Result first = sh(std::string(DEM_EXE) + " check " + deck_with_spheres(d, kSpheres).string());
  INFO(first.out);
  REQUIRE(first.status == 0);
  CHECK(first.out.find("[[measurement_sphere]]\nname = \"front\"\ncenter = [0.3, 0.15, 0.12]\nradius = 0.1\n") != std::string::npos);
  const fs::path resolved = d / "resolved.toml";
  std::ofstream(resolved) << first.out;
  const Result second = sh(std::string(DEM_EXE) + " check " + resolved.string());
  CHECK(second.status == 0);
  CHECK(second.out == first.out);
  fs::remove_all(d);
}

TEST_CASE("a measurement sphere outside the bin, or a repeated name, is refused with status 2") {
  const fs::path d = scratch("spheres_bad");
  const fs::path outside = deck_with_spheres(d, R"(
[[measurement_sphere]]
name = "ok"
center = [0.3, 0.15, 0.12]
radius = 0.1

[[measurement_sphere]]
name = "out"
center = [0.65, 0.15, 0.12]
radius = 0.1
)", "outside.toml");
  for (const std::string& cmd : {std::string(DEM_EXE) + " check " + outside.string(), dem_run(1, outside.string() + " --steps 1")}) {
    const Result r = sh(cmd);
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK(r.out.find("measurement_sphere[1].center: measurement sphere outside the bin") != std::string::npos);
    CHECK(r.out.find("measurement_sphere[0]") == std::string::npos);
  }
  const fs::path twice = deck_with_spheres(d, kSpheres + R"(
[[measurement_sphere]]
name = "front"
center = [0.3, 0.15, 0.12]
radius = 0.0
)", "twice.toml");
  const Result r = sh(std::string(DEM_EXE) + " check " + twice.string());
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK(r.out.find("measurement_sphere[2].name: another measurement sphere is already named \"front\"") != std::string::npos);
  CHECK(r.out.find("measurement_sphere[2].radius") != std::string::npos);
  fs::remove_all(d);
}
