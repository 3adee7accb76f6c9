// Particle snapshots through the command line (src/parallel/particle_snapshots.hpp): a two-stage deck derived
// from inputs/smoke.toml writes the same file, byte for byte, on 1 and 2 ranks; the snapshots come at the stage
// starts and ends and every snapshot_every steps, hold every ball and exactly the bonds the run reports; a run
// killed by SIGKILL leaves a readable file, and its restart continues it to the same snapshots as a run that
// was never interrupted (even with a half-written last snapshot, and a reader holding the file open);
// disturbance.py reads the file.
#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "cli_test_util.hpp"
#include <fmt/format.h>
#include <hdf5.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

using dem_cli_test::Result;
using dem_cli_test::sh;

const auto& dem = dem_cli_test::dem_run;

using dem_cli_test::scratch;

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void replace_once(std::string& text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  REQUIRE(at != std::string::npos);
  text.replace(at, from.size(), to);
}

// The smoke deck as two short stages: "settle" without bonds, then "plough", which installs them; snapshots
// every 50 steps into `file`.
fs::path write_deck(const fs::path& dir, const std::string& file) {
  std::string deck = read_text(std::string(DEM_SOURCE_DIR) + "/inputs/smoke.toml");
  replace_once(deck, "[[stage]]\nname = \"plough\"\nduration = 0.2\ninstall_bonds = true\n",
               "[[stage]]\nname = \"settle\"\nduration = 0.004\n\n[[stage]]\nname = \"plough\"\nduration = 0.008\ninstall_bonds = true\n");
  replace_once(deck, "[output]\n", "[output]\nsnapshot_file = \"" + file + "\"\nsnapshot_every = 50\n");
  const fs::path p = dir / "deck.toml";
  std::ofstream(p) << deck;
  return p;
}

long long number_after(const std::string& text, const std::string& key) {
  const auto p = text.find(key);
  REQUIRE(p != std::string::npos);
  return std::stoll(text.substr(p + key.size()));
}

struct Snap {
  std::string name, label, stage;
  double time = 0;
  long long step = 0;
  std::vector<std::uint64_t> gid, bonds;
  std::vector<double> position, radius;
};

std::string string_attr(hid_t g, const char* name) {
  const hid_t a = H5Aopen(g, name, H5P_DEFAULT);
  const hid_t t = H5Aget_type(a);
  std::string s(H5Tget_size(t), '\0');
  H5Aread(a, t, s.data());
  H5Tclose(t);
  H5Aclose(a);
  s.erase(s.find_last_not_of('\0') + 1);
  return s;
}

template <class T>
std::vector<T> dataset(hid_t g, const char* name, hid_t mem) {
  const hid_t d = H5Dopen2(g, name, H5P_DEFAULT);
  REQUIRE(d >= 0);
  const hid_t s = H5Dget_space(d);
  std::vector<T> v(static_cast<std::size_t>(H5Sget_simple_extent_npoints(s)));
  if (!v.empty()) H5Dread(d, mem, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Sclose(s);
  H5Dclose(d);
  return v;
}

std::vector<Snap> read_snapshots(const fs::path& file) {
  std::vector<Snap> out;
  const hid_t f = H5Fopen(file.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(f >= 0);
  const hid_t snaps = H5Gopen2(f, "snapshots", H5P_DEFAULT);
  H5G_info_t info;
  H5Gget_info(snaps, &info);
  for (hsize_t i = 0; i < info.nlinks; ++i) {
    char name[64];
    H5Lget_name_by_idx(snaps, ".", H5_INDEX_NAME, H5_ITER_INC, i, name, sizeof name, H5P_DEFAULT);
    const hid_t g = H5Gopen2(snaps, name, H5P_DEFAULT);
    Snap s;
    s.name = name;
    s.label = string_attr(g, "label");
    s.stage = string_attr(g, "stage");
    const hid_t ta = H5Aopen(g, "time", H5P_DEFAULT), sa = H5Aopen(g, "step", H5P_DEFAULT);
    H5Aread(ta, H5T_NATIVE_DOUBLE, &s.time);
    H5Aread(sa, H5T_NATIVE_LLONG, &s.step);
    H5Aclose(ta);
    H5Aclose(sa);
    s.gid = dataset<std::uint64_t>(g, "gid", H5T_NATIVE_UINT64);
    s.bonds = dataset<std::uint64_t>(g, "bonds", H5T_NATIVE_UINT64);
    s.position = dataset<double>(g, "position", H5T_NATIVE_DOUBLE);
    s.radius = dataset<double>(g, "radius", H5T_NATIVE_DOUBLE);
    H5Gclose(g);
    out.push_back(std::move(s));
  }
  H5Gclose(snaps);
  H5Fclose(f);
  return out;
}

void require_same(const std::vector<Snap>& a, const std::vector<Snap>& b) {
  REQUIRE(a.size() == b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    INFO("snapshot " << a[k].name);
    CHECK(a[k].label == b[k].label);
    CHECK(a[k].stage == b[k].stage);
    CHECK(a[k].step == b[k].step);
    CHECK(a[k].time == b[k].time);
    CHECK(a[k].gid == b[k].gid);
    CHECK(a[k].bonds == b[k].bonds);
    CHECK(a[k].position == b[k].position);
  }
}

}  // namespace

TEST_CASE("snapshots are the same file on 1 and 2 ranks, at the stage boundaries and every snapshot_every steps") {
  const fs::path dir = scratch("snapshots");
  const fs::path deck = write_deck(dir, (dir / "one.h5").string());
  const Result one = sh(dem(1, deck.string()));
  INFO(one.out);
  REQUIRE(one.status == 0);
  const Result two = sh(dem(2, deck.string() + " --snapshots " + (dir / "two.h5").string()));  // the option overrides the deck
  INFO(two.out);
  REQUIRE(two.status == 0);
  REQUIRE(fs::exists(dir / "two.h5"));
  CHECK(read_text(dir / "one.h5") == read_text(dir / "two.h5"));  // byte for byte

  const std::vector<Snap> s = read_snapshots(dir / "one.h5");
  require_same(s, read_snapshots(dir / "two.h5"));
  REQUIRE(s.size() >= 5);
  // settle: start, periodic..., end; plough: start (bonds installed), periodic..., end.
  CHECK(s.front().label == "stage_start");
  CHECK(s.front().stage == "settle");
  CHECK(s.front().step == 0);
  CHECK(s.front().bonds.empty());
  std::size_t plough_start = 0;
  for (std::size_t k = 0; k < s.size(); ++k) {
    INFO("snapshot " << s[k].name << " " << s[k].label << " step " << s[k].step);
    CHECK(s[k].name == fmt::format("{:06d}", k));
    CHECK(s[k].gid.size() == 1300);
    CHECK(s[k].position.size() == 3 * 1300);
    for (std::size_t i = 1; i < s[k].gid.size(); ++i) CHECK(s[k].gid[i - 1] < s[k].gid[i]);
    if (k > 0) CHECK(s[k].time >= s[k - 1].time);
    if (s[k].label == "periodic") CHECK(s[k].step % 50 == 0);
    if (s[k].label == "stage_start" && s[k].stage == "plough") plough_start = k;
  }
  REQUIRE(plough_start > 0);
  CHECK(s[plough_start - 1].label == "stage_end");
  CHECK(s[plough_start - 1].stage == "settle");
  CHECK(s[plough_start - 1].step == s[plough_start].step);
  CHECK(s[plough_start - 1].bonds.empty());
  CHECK(static_cast<long long>(s[plough_start].bonds.size() / 2) == number_after(one.out, "stage plough: installed "));
  CHECK(s.back().label == "stage_end");
  CHECK(s.back().stage == "plough");
  const std::string end = one.out.substr(one.out.find("end: t = "));  // "end: t = T s, STEPS steps, BONDS intact ..."
  CHECK(s.back().step == number_after(end, " s, "));
  CHECK(static_cast<long long>(s.back().bonds.size() / 2) == number_after(end, " steps, "));
  for (std::size_t m = 0; m < s.back().bonds.size(); m += 2) CHECK(s.back().bonds[m] < s.back().bonds[m + 1]);

  // The sidecar lists every snapshot and points into the file next to it.
  const std::string xmf = read_text(dir / "one.xmf");
  std::size_t grids = 0;
  for (auto p = xmf.find("CollectionType=\"Spatial\""); p != std::string::npos; p = xmf.find("CollectionType=\"Spatial\"", p + 1)) ++grids;
  CHECK(grids == s.size());
  CHECK(xmf.find("NumberOfElements=\"1300\"") != std::string::npos);
  CHECK(xmf.find("one.h5:/snapshots/000000/position") != std::string::npos);
  CHECK(!fs::exists(dir / "one.xmf.tmp"));
  fs::remove_all(dir);
}

TEST_CASE("a run killed by SIGKILL leaves a readable snapshot file, and its restart continues it with no duplicate") {
  const fs::path dir = scratch("snapshots_kill");
  const fs::path deck = write_deck(dir, (dir / "whole.h5").string());
  const Result whole = sh(dem(1, deck.string()));
  INFO(whole.out);
  REQUIRE(whole.status == 0);

  const std::string ck = " --checkpoint-every 100 --checkpoint-dir " + (dir / "ck").string();
  const Result killed = sh("DEM_KILL_AT_STEP=170 " + dem(1, deck.string() + " --snapshots " + (dir / "cut.h5").string() + ck));
  REQUIRE(killed.status != 0);
  const std::vector<Snap> left = read_snapshots(dir / "cut.h5");  // opens: every snapshot before the kill is there
  REQUIRE(!left.empty());
  CHECK(left.back().step == 150);
  const std::vector<Snap> ref = read_snapshots(dir / "whole.h5");
  require_same(left, std::vector<Snap>(ref.begin(), ref.begin() + static_cast<std::ptrdiff_t>(left.size())));

  // A kill in the middle of a snapshot's write would leave a half-written last group: make one.
  {
    const hid_t f = H5Fopen((dir / "cut.h5").c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
    REQUIRE(f >= 0);
    const hid_t g = H5Gcreate2(f, fmt::format("snapshots/{:06d}", left.size()).c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    REQUIRE(g >= 0);
    H5Gclose(g);
    H5Fclose(f);
  }
  // The checkpoint is at step 100: the restart drops the snapshot of step 150 and the half-written one, and
  // writes them again, while a reader holds the file open (HDF5's file lock must not stop the writer).
  const hid_t reader = H5Fopen((dir / "cut.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  REQUIRE(reader >= 0);
  const Result resumed =
      sh(dem(2, deck.string() + " --snapshots " + (dir / "cut.h5").string() + ck + " --restart " + (dir / "ck" / "dem-000000100.ckpt").string()));
  H5Fclose(reader);
  INFO(resumed.out);
  REQUIRE(resumed.status == 0);
  require_same(read_snapshots(dir / "cut.h5"), ref);
  fs::remove_all(dir);
}

TEST_CASE("disturbance.py reads a snapshot file written by dem") {
  if (!fs::exists("/usr/bin/python3")) return;
  const fs::path dir = scratch("snapshots_py");
  const fs::path deck = write_deck(dir, (dir / "s.h5").string());
  REQUIRE(sh(dem(1, deck.string() + " --quiet")).status == 0);
  const Result py = sh("/usr/bin/python3 " + std::string(DEM_SOURCE_DIR) + "/scripts/subsoiler/disturbance.py " + (dir / "s.h5").string() +
                       " --out " + (dir / "post").string());
  INFO(py.out);
  REQUIRE(py.status == 0);
  const std::string summary = read_text(dir / "post" / "disturbance.json");
  CHECK(summary.find("\"loosened_area_mm2\"") != std::string::npos);
  for (const char* png : {"top_view.png", "side_view.png", "cross_section.png", "clod_sizes.png"}) CHECK(fs::exists(dir / "post" / png));
  fs::remove_all(dir);
}

TEST_CASE("the snapshot keys are validated like every deck key") {
  const fs::path dir = scratch("snapshots_deck");
  std::string deck = read_text(std::string(DEM_SOURCE_DIR) + "/inputs/smoke.toml");
  replace_once(deck, "[output]\n", "[output]\nsnapshot_every = -1\nsnapshot_files = \"x.h5\"\n");
  std::ofstream(dir / "bad.toml") << deck;
  const Result r = sh(std::string(DEM_EXE) + " check " + (dir / "bad.toml").string());
  INFO(r.out);
  CHECK(r.status == 2);
  CHECK(r.out.find("output.snapshot_every: must be >= 0") != std::string::npos);
  CHECK(r.out.find("output.snapshot_files: unknown key") != std::string::npos);
  fs::remove_all(dir);
}
