// Prepared beds and deck fragments through the command line: a case deck that includes a bed fragment
// prepares the bed once and saves it; later runs start from the file and reach the same state, bit for bit,
// on any number of ranks; a bed file made from a changed fragment is refused with exit status 2; deck
// fragments report their own file in errors and may not override each other.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "cli_test_util.hpp"
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

namespace fs = std::filesystem;

namespace {

using dem_cli_test::Result;
using dem_cli_test::sh;

std::string last_digest(const std::string& out) {
  const auto p = out.rfind("digest ");
  REQUIRE(p != std::string::npos);
  return out.substr(p + 7, 16);
}

fs::path scratch() {
  const fs::path d = fs::temp_directory_path() / ("dem_cli_bed_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  for (const char* f : {"bed.toml", "case.toml"}) fs::copy_file(fs::path(DEM_SOURCE_DIR) / "tests/data/bed" / f, d / f);
  return d;
}

std::string run(const fs::path& dir, int ranks, const std::string& args) {
  return "cd " + dir.string() + " && " + DEM_MPIEXEC + " -n " + std::to_string(ranks) + " --oversubscribe " + DEM_EXE +
         " " + args;
}

}  // namespace

TEST_CASE("a bed is prepared once, and runs that start from it continue bit for bit on any rank count") {
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT", "1", 1);
  ::setenv("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1", 1);
  const fs::path d = scratch();
  const Result prepare = sh(run(d, 2, "run case.toml --digest"));
  REQUIRE(prepare.status == 0);
  CHECK(prepare.out.find("removed") != std::string::npos);
  CHECK(prepare.out.find("bed saved to small.bed") != std::string::npos);
  REQUIRE(fs::exists(d / "small.bed"));
  for (int ranks : {1, 3}) {
    const Result again = sh(run(d, ranks, "run case.toml --digest"));
    REQUIRE(again.status == 0);
    CHECK(again.out.find("starting from the prepared bed small.bed") != std::string::npos);
    CHECK(again.out.find("installed") == std::string::npos);  // the preparation did not run again
    CHECK(last_digest(again.out) == last_digest(prepare.out));
  }
  // The bed fragment changes: the old bed file no longer describes it.
  { std::ofstream(d / "bed.toml", std::ios::app) << "\n# friction changed by hand\n"; }
  const Result refused = sh(run(d, 1, "run case.toml"));
  CHECK(refused.status == 2);
  CHECK(refused.out.find("cannot start from the bed file") != std::string::npos);
  CHECK(refused.out.find("bed.toml") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("deck fragments: errors name the fragment, and a fragment's value cannot be overridden") {
  const fs::path d = scratch();
  {
    std::ifstream in(d / "bed.toml");
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    text.replace(text.find("skin = 0.003"), 12, "skin = 0.003\nskni = 1.0");
    std::ofstream(d / "bed.toml") << text;
  }
  const Result typo = sh(std::string(DEM_EXE) + " check " + (d / "case.toml").string());
  CHECK(typo.status == 2);
  CHECK(typo.out.find("bed.toml: simulation.skni: unknown key") != std::string::npos);
  std::ofstream(d / "override.toml") << "include = [\"case.toml\"]\n[[material]]\nname = \"soil\"\ndensity = 1.0\nkn = 1.0\nks = 1.0\n";
  const Result dup = sh(std::string(DEM_EXE) + " check " + (d / "override.toml").string());
  CHECK(dup.status == 2);
  std::ofstream(d / "twice.toml") << "include = [\"bed.toml\"]\n[simulation]\nskin = 0.004\n";
  const Result twice = sh(std::string(DEM_EXE) + " check " + (d / "twice.toml").string());
  CHECK(twice.status == 2);
  CHECK(twice.out.find("simulation.skin: set twice") != std::string::npos);
  std::ofstream(d / "missing.toml") << "include = [\"nowhere.toml\"]\n";
  const Result missing = sh(std::string(DEM_EXE) + " check " + (d / "missing.toml").string());
  CHECK(missing.status == 2);
  CHECK(missing.out.find("cannot read the included file \"nowhere.toml\"") != std::string::npos);
  fs::remove_all(d);
}
