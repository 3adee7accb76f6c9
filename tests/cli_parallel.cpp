// The parallel layer through the command line, as a user runs it: the same deck on 1-4 ranks gives the same
// canonical state at every checked step; a restart on another rank count continues bit for bit; a run killed
// by SIGKILL between checkpoints resumes with a time series that has no gap and no duplicate row; bad
// checkpoints and impossible rank counts are refused with exit status 2.
#include <sys/wait.h>

#include <catch2/catch.hpp>

#include "cli_test_util.hpp"

#include "h5_test_util.hpp"
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using dem_cli_test::Result;
using dem_cli_test::lines_starting;
using dem_cli_test::sh;

const auto& dem = dem_cli_test::dem_run;

const std::string kSmoke = std::string(DEM_SOURCE_DIR) + "/inputs/smoke.toml";

long long number_after(const std::string& text, const std::string& key) {
  const auto p = text.find(key);
  REQUIRE(p != std::string::npos);
  return std::stoll(text.substr(p + key.size()));
}

using dem_cli_test::scratch;


}  // namespace

TEST_CASE("the same deck gives the same state on 1, 2, 3 and 4 ranks, while balls migrate and bonds break") {
  std::map<int, Result> runs;
  for (int n : {1, 2, 3, 4}) {
    runs[n] = sh(dem(n, kSmoke + " --steps 2000 --digest-every 250"));
    INFO(runs[n].out);
    REQUIRE(runs[n].status == 0);
  }
  const auto reference = lines_starting(runs[1].out, "digest-at");
  REQUIRE(reference.size() == 8);
  for (int n : {2, 3, 4}) {
    INFO(n << " ranks");
    CHECK(lines_starting(runs[n].out, "digest-at") == reference);
    CHECK(number_after(runs[n].out, "parallel: ") > 0);  // balls crossed rank boundaries
  }
  CHECK(number_after(runs[1].out, "intact parallel bonds, ") > 100);  // the tine broke bonds
  CHECK(number_after(runs[4].out, "rank boundaries, ") > 0);  // the load was re-partitioned during the run
}

TEST_CASE("a restart on another number of ranks continues bit for bit") {
  const fs::path d = scratch("restart");
  const Result whole = sh(dem(2, kSmoke + " --steps 1600 --digest --quiet"));
  REQUIRE(whole.status == 0);
  const Result first = sh(dem(2, kSmoke + " --steps 800 --checkpoint-every 400 --checkpoint-dir " + d.string() + " --quiet"));
  REQUIRE(first.status == 0);
  REQUIRE(fs::exists(d / "dem-000000800.ckpt"));
  REQUIRE(fs::exists(d / "dem-000000400.ckpt"));
  const Result second = sh(dem(3, kSmoke + " --steps 1600 --digest --quiet --restart " + (d / "dem-000000800.ckpt").string()));
  INFO(second.out);
  REQUIRE(second.status == 0);
  CHECK(lines_starting(second.out, "digest") == lines_starting(whole.out, "digest"));
  fs::remove_all(d);
}

TEST_CASE("a run killed between checkpoints resumes with no gap and no duplicate row") {
  const fs::path d = scratch("kill");
  const std::string h5_whole = (d / "whole.h5").string(), h5_killed = (d / "killed.h5").string();
  const std::string ck = " --checkpoint-every 300 --checkpoint-dir " + (d / "ck").string();
  REQUIRE(sh(dem(2, kSmoke + " --steps 1000 --quiet --output " + h5_whole)).status == 0);
  const Result killed = sh("DEM_KILL_AT_STEP=750 " + dem(2, kSmoke + " --steps 1000 --quiet --output " + h5_killed + ck));
  REQUIRE(killed.status != 0);
  REQUIRE(fs::exists(d / "ck" / "dem-000000600.ckpt"));
  // The killed file holds the rows up to step 750 (past the checkpoint at 600).
  CHECK(read_h5_column(h5_killed, "time").size() > read_h5_column(h5_whole, "time").size() * 7 / 10);
  const Result resumed = sh(dem(3, kSmoke + " --steps 1000 --quiet --output " + h5_killed + ck + " --restart " +
                                       (d / "ck" / "dem-000000600.ckpt").string()));
  INFO(resumed.out);
  REQUIRE(resumed.status == 0);
  const auto t_whole = read_h5_column(h5_whole, "time"), t_resumed = read_h5_column(h5_killed, "time");
  REQUIRE(t_resumed.size() == t_whole.size());
  CHECK(t_resumed == t_whole);
  for (const char* c : {"wall.tine.fx", "energy.kinetic", "intact_bonds", "contacts"}) {
    INFO(c);
    CHECK(read_h5_column(h5_killed, c) == read_h5_column(h5_whole, c));
  }
  fs::remove_all(d);
}

TEST_CASE("the time series holds every declared column with units") {
  const fs::path d = scratch("h5");
  const std::string h5 = (d / "s.h5").string();
  REQUIRE(sh(dem(2, kSmoke + " --steps 500 --quiet --output " + h5)).status == 0);
  const auto t = read_h5_column(h5, "time");
  REQUIRE(t.size() == 11);  // step 0 and every 50 steps
  for (std::size_t k = 1; k < t.size(); ++k) CHECK(t[k] > t[k - 1]);
  const auto bonds = read_h5_column(h5, "intact_bonds");
  CHECK(bonds.back() > 0);
  const auto fx = read_h5_column(h5, "wall.tine.fx");
  CHECK(fx.size() == t.size());
  fs::remove_all(d);
}

TEST_CASE("bad checkpoints are refused with exit status 2") {
  const fs::path d = scratch("badck");
  REQUIRE(sh(dem(1, kSmoke + " --steps 100 --checkpoint-every 100 --quiet --checkpoint-dir " + d.string())).status == 0);
  const fs::path good = d / "dem-000000100.ckpt";
  REQUIRE(fs::exists(good));
  auto refused = [&](const fs::path& p, const std::string& why) {
    const Result r = sh(dem(2, kSmoke + " --steps 200 --quiet --restart " + p.string()));
    INFO(r.out);
    CHECK(r.status == 2);
    CHECK(r.out.find(why) != std::string::npos);
  };
  refused(d / "missing.ckpt", "cannot restart");
  const auto size = fs::file_size(good);
  fs::copy_file(good, d / "truncated.ckpt");
  fs::resize_file(d / "truncated.ckpt", size / 2);
  refused(d / "truncated.ckpt", "truncated");
  fs::copy_file(good, d / "flipped.ckpt");
  {
    std::fstream f(d / "flipped.ckpt", std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(size / 2));
    char c = 0;
    f.read(&c, 1);
    f.seekp(static_cast<std::streamoff>(size / 2));
    c = static_cast<char>(c ^ 0x5a);
    f.write(&c, 1);
  }
  refused(d / "flipped.ckpt", "checksum");
  // A checkpoint of another deck.
  const Result other = sh(dem(1, std::string(DEM_SOURCE_DIR) + "/inputs/demo_bonded_bed.toml --steps 10 --checkpoint-every 10 --quiet --checkpoint-dir " + (d / "other").string()));
  REQUIRE(other.status == 0);
  refused(d / "other" / "dem-000000010.ckpt", "another deck");
  { std::ofstream(d / "text.ckpt") << "this is not a checkpoint\n"; }
  refused(d / "text.ckpt", "cannot restart");
  fs::remove_all(d);
}

TEST_CASE("more ranks than the decomposition can use is a clear error") {
  const fs::path d = scratch("ranks");
  const fs::path deck = d / "narrow.toml";
  std::ofstream(deck) << R"(
[simulation]
duration = 0.001
skin = 0.001
[[material]]
name = "m"
density = 2000.0
kn = 1.0e5
ks = 1.0e5
[[particle]]
position = [0.0, 0.0, 0.0]
radius = 0.01
material = "m"
[[particle]]
position = [0.0, 0.1, 0.0]
radius = 0.01
material = "m"
)";
  const Result r = sh(dem(2, deck.string()));
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK(r.out.find("run on at most 1 ranks") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("the bonded-bed demo deck runs on 2 ranks") {
  const Result r = sh(dem(2, std::string(DEM_SOURCE_DIR) + "/inputs/demo_bonded_bed.toml"));
  INFO(r.out);
  REQUIRE(r.status == 0);
  CHECK(r.out.find("bonds") != std::string::npos);
}
