// Rolling resistance through the parallel layer, as a user runs it (tests/data/rolling/rolling.toml): the rolling
// moments are per-contact history, so the canonical state (which holds them) must be the same on 1-4 ranks
// and across a restart on another rank count; the checkpoint really carries nonzero moments of ball-ball and
// ball-wall contacts; and a checkpoint of the layout before rolling moments (schema 1) is refused.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "cli_test_util.hpp"
#include "core/checkpoint_file.hpp"
#include "core/snapshot.hpp"

namespace fs = std::filesystem;

namespace {

using dem_cli_test::Result;
using dem_cli_test::lines_starting;
using dem_cli_test::scratch;
using dem_cli_test::sh;

const auto& dem_run = dem_cli_test::dem_run;
const std::string kDeck = std::string(DEM_SOURCE_DIR) + "/tests/data/rolling/rolling.toml";

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// The deck's hash as `dem run` computes it (parallel_run.cpp deck_hash; this deck includes nothing).
std::uint64_t deck_hash() {
  const std::string text = slurp(kDeck);
  return dem::fnv1a64(text.data(), text.size());
}

// The canonical state stored in a checkpoint (payload: stage index, entered flag, serialized snapshot).
dem::Snapshot checkpoint_state(const fs::path& p) {
  const dem::CheckpointData d = dem::read_checkpoint(p.string(), dem::kSnapshotSchema, deck_hash());
  dem::ByteReader in(d.payload);
  in.get<std::uint64_t>();
  in.get<std::uint8_t>();
  return dem::deserialize(in.get_vector<std::uint8_t>());
}

std::size_t with_rolling_moment(const std::vector<dem::ContactState>& states) {
  std::size_t n = 0;
  for (const dem::ContactState& s : states) n += dem::norm(s.rolling_moment) > 0.0;
  return n;
}

}  // namespace

TEST_CASE("rolling moments are carried across 1, 2, 3 and 4 ranks bit for bit", "[rolling][parallel]") {
  std::map<int, Result> runs;
  for (int n : {1, 2, 3, 4}) {
    runs[n] = sh(dem_run(n, kDeck + " --steps 2000 --digest-every 250"));
    INFO(runs[n].out);
    REQUIRE(runs[n].status == 0);
  }
  const auto reference = lines_starting(runs[1].out, "digest-at");
  REQUIRE(reference.size() == 8);
  for (int n : {2, 3, 4}) {
    INFO(n << " ranks\n" << runs[n].out);
    CHECK(lines_starting(runs[n].out, "digest-at") == reference);
    CHECK(runs[n].out.find("parallel: 0 balls migrated") == std::string::npos);  // balls crossed rank boundaries
  }
}

TEST_CASE("a restart on another number of ranks continues the rolling moments bit for bit", "[rolling][parallel]") {
  const fs::path d = scratch("rolling_restart");
  const Result whole = sh(dem_run(2, kDeck + " --steps 2000 --digest --quiet"));
  REQUIRE(whole.status == 0);
  const Result first = sh(dem_run(2, kDeck + " --steps 1000 --checkpoint-every 1000 --checkpoint-dir " + d.string() + " --quiet"));
  REQUIRE(first.status == 0);
  const fs::path ck = d / "dem-000001000.ckpt";
  REQUIRE(fs::exists(ck));
  const Result second = sh(dem_run(3, kDeck + " --steps 2000 --digest --quiet --restart " + ck.string()));
  INFO(second.out);
  REQUIRE(second.status == 0);
  CHECK(lines_starting(second.out, "digest") == lines_starting(whole.out, "digest"));

  // The checkpoint holds the rolling history: most touching contacts carry a moment, at balls and at walls.
  const dem::Snapshot s = checkpoint_state(ck);
  const std::size_t balls = with_rolling_moment(s.contacts), walls = with_rolling_moment(s.wall_contacts);
  std::printf("checkpoint at step 1000: %zu of %zu ball-ball and %zu of %zu ball-wall contacts carry a rolling moment\n",
              balls, s.contacts.size(), walls, s.wall_contacts.size());
  CHECK(balls > s.contacts.size() / 2);
  CHECK(walls > s.wall_contacts.size() / 2);
  CHECK(balls > 100);
  CHECK(walls > 20);

  // The same checkpoint written with the layout before rolling moments (schema 1) is refused, exit status 2.
  const dem::CheckpointData data = dem::read_checkpoint(ck.string(), dem::kSnapshotSchema, deck_hash());
  const fs::path old = d / "old.ckpt";
  dem::CheckpointHeader h = data.header;
  h.schema_version = 1;
  dem::write_checkpoint(old.string(), h, data.payload);
  const Result refused = sh(dem_run(1, kDeck + " --steps 2000 --quiet --restart " + old.string()));
  INFO(refused.out);
  CHECK(refused.status == 2);
  CHECK(refused.out.find("schema version 1, this build reads 2") != std::string::npos);
  fs::remove_all(d);
}
