// TimeSeriesFile (src/parallel/timeseries.*): create/append/read back, reopen with truncation,
// error paths, and a writer killed by SIGKILL. Runs under `mpiexec -n 2`; every rank works on its
// own temporary files (the class itself makes no MPI calls). Set DEM_TIMESERIES_KEEP=1 to keep the
// files (their paths are printed) for inspection, e.g. with scripts/plot_timeseries.py.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <mpi.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "parallel/h5_handle.hpp"
#include "parallel/timeseries.hpp"

namespace fs = std::filesystem;
using dem::TimeSeriesFile;

namespace {

int g_rank = 0;

// A per-rank, per-process temporary path, removed at scope exit unless DEM_TIMESERIES_KEEP is set.
struct TempFile {
  std::string path;
  explicit TempFile(const std::string& tag) {
    path = (fs::temp_directory_path() / ("dem_ts_" + tag + "_r" + std::to_string(g_rank) + "_p" +
                                         std::to_string(::getpid()) + ".h5"))
               .string();
    fs::remove(path);
  }
  ~TempFile() {
    if (std::getenv("DEM_TIMESERIES_KEEP"))
      std::printf("rank %d kept %s\n", g_rank, path.c_str());
    else
      fs::remove(path);
  }
};

const std::string kDeck =
    "# demo deck\n[run]\nt_end = 1.0\ndt = 1e-6\n[[ball]]\nradius = 0.01 # UTF-8: \xc2\xb5m\n";

// Deterministic test values for row i of column c (not representable exactly in decimal).
double value(std::size_t i, std::size_t c) { return std::sin(0.1 * double(i) + double(c)) * 1e3 + 1.0 / 3.0; }
double time_of(std::size_t i) { return 1e-4 * double(i); }

// ---- readers written directly against the HDF5 C API (independent of the writer) ----
std::vector<double> read_column(hid_t file, const std::string& name) {
  auto ds = dem::h5::make<dem::h5::Dataset>(H5Dopen2(file, ("/timeseries/" + name).c_str(), H5P_DEFAULT), name);
  auto space = dem::h5::make<dem::h5::Dataspace>(H5Dget_space(ds.get()), name);
  REQUIRE(H5Sget_simple_extent_ndims(space.get()) == 1);
  hsize_t n = 0;
  H5Sget_simple_extent_dims(space.get(), &n, nullptr);
  std::vector<double> out(n);
  if (n > 0) dem::h5::check(H5Dread(ds.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()), name);
  return out;
}

std::string read_fixed_string(hid_t type, const std::vector<char>& buf) {
  REQUIRE(H5Tget_class(type) == H5T_STRING);
  REQUIRE(H5Tis_variable_str(type) == 0);
  std::string s(buf.begin(), buf.end());
  s.erase(s.find_last_not_of('\0') + 1);
  return s;
}

std::string read_attr(hid_t loc, const std::string& obj, const std::string& name) {
  auto attr = dem::h5::make<dem::h5::Attribute>(
      H5Aopen_by_name(loc, obj.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT), obj + "@" + name);
  auto type = dem::h5::make<dem::h5::Datatype>(H5Aget_type(attr.get()), name);
  std::vector<char> buf(H5Tget_size(type.get()));
  dem::h5::check(H5Aread(attr.get(), type.get(), buf.data()), name);
  return read_fixed_string(type.get(), buf);
}

std::string read_deck(hid_t file) {
  auto ds = dem::h5::make<dem::h5::Dataset>(H5Dopen2(file, "/run/deck", H5P_DEFAULT), "deck");
  auto type = dem::h5::make<dem::h5::Datatype>(H5Dget_type(ds.get()), "deck");
  std::vector<char> buf(H5Tget_size(type.get()));
  dem::h5::check(H5Dread(ds.get(), type.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()), "deck");
  return read_fixed_string(type.get(), buf);
}

dem::h5::File open_ro(const std::string& path) {
  return dem::h5::make<dem::h5::File>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), "open " + path);
}

const std::vector<std::pair<std::string, std::string>> kColumns = {
    {"kinetic_energy", "J"}, {"wall_force_z", "N"}, {"contacts", "1"}, {"porosity", ""}};

void declare(TimeSeriesFile& ts) {
  for (const auto& [name, units] : kColumns) ts.add_column(name, units);
}

void append_rows(TimeSeriesFile& ts, std::size_t from, std::size_t to, bool flush_each = false) {
  std::vector<double> row(kColumns.size());
  for (std::size_t i = from; i < to; ++i) {
    for (std::size_t c = 0; c < row.size(); ++c) row[c] = value(i, c);
    ts.append(time_of(i), row);
    if (flush_each) ts.flush();
  }
}

// The file holds exactly rows 0..n-1 of the reference series, bit for bit.
void check_series(const std::string& path, std::size_t n) {
  auto file = open_ro(path);
  const auto t = read_column(file.get(), "time");
  REQUIRE(t.size() == n);
  for (std::size_t i = 0; i < n; ++i) REQUIRE(t[i] == time_of(i));
  for (std::size_t c = 0; c < kColumns.size(); ++c) {
    const auto v = read_column(file.get(), kColumns[c].first);
    REQUIRE(v.size() == n);
    for (std::size_t i = 0; i < n; ++i) REQUIRE(v[i] == value(i, c));
  }
}

// HDF5 objects (files, groups, datasets, datatypes, attributes) still open anywhere in the process.
ssize_t open_hdf5_objects() { return H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL); }

}  // namespace

TEST_CASE("create, declare columns, append 1000 rows and read back with the C API") {
  TempFile tmp("create");
  {
    auto ts = TimeSeriesFile::create(tmp.path, kDeck, "0.1.0-test");
    declare(ts);
    append_rows(ts, 0, 1000);
    ts.flush();
    CHECK(ts.rows() == 1000);
  }
  check_series(tmp.path, 1000);

  auto file = open_ro(tmp.path);
  CHECK(read_deck(file.get()) == kDeck);
  CHECK(read_attr(file.get(), "/run", "code_version") == "0.1.0-test");
  const std::string created = read_attr(file.get(), "/run", "created");
  CHECK(created.size() == 20);  // YYYY-MM-DDThh:mm:ssZ
  CHECK(created.back() == 'Z');
  CHECK(read_attr(file.get(), "/", "format") == "subsoil-dem timeseries 1");
  CHECK(read_attr(file.get(), "/timeseries/time", "units") == "s");
  for (const auto& [name, units] : kColumns) CHECK(read_attr(file.get(), "/timeseries/" + name, "units") == units);

  // Columns are extendible chunked 1-D datasets.
  auto ds = dem::h5::make<dem::h5::Dataset>(H5Dopen2(file.get(), "/timeseries/kinetic_energy", H5P_DEFAULT), "ds");
  auto dcpl = dem::h5::make<dem::h5::PropList>(H5Dget_create_plist(ds.get()), "dcpl");
  CHECK(H5Pget_layout(dcpl.get()) == H5D_CHUNKED);
  auto space = dem::h5::make<dem::h5::Dataspace>(H5Dget_space(ds.get()), "space");
  hsize_t dims = 0, maxdims = 0;
  H5Sget_simple_extent_dims(space.get(), &dims, &maxdims);
  CHECK(maxdims == H5S_UNLIMITED);
}

TEST_CASE("an empty deck, empty units and a file with no rows round-trip") {
  TempFile tmp("empty");
  {
    auto ts = TimeSeriesFile::create(tmp.path, "", "v");
    ts.add_column("x", "");
    CHECK(ts.rows() == 0);
  }
  {
    auto file = open_ro(tmp.path);
    CHECK(read_deck(file.get()).empty());
    CHECK(read_column(file.get(), "time").empty());
    CHECK(read_column(file.get(), "x").empty());
  }
  auto ts = TimeSeriesFile::reopen(tmp.path, "", 1.0);
  CHECK(ts.rows() == 0);
  ts.add_column("x", "");
  ts.append(0.0, {1.0});
  CHECK(ts.rows() == 1);
}

TEST_CASE("reopen truncates after t_keep and the series continues with no gap or duplicate") {
  TempFile tmp("reopen");
  {
    auto ts = TimeSeriesFile::create(tmp.path, kDeck, "v");
    declare(ts);
    append_rows(ts, 0, 700);  // "crashed" run got to row 699 ...
  }
  const std::size_t restart_row = 400;  // ... but the checkpoint is at row 400's time

  SECTION("t_keep within 1e-12 relative of a row's time keeps that row") {
    const double t_keep = GENERATE(as<double>{}, 1.0 - 1e-14, 1.0, 1.0 + 1e-14);
    {
      auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, time_of(restart_row) * t_keep);
      CHECK(ts.rows() == restart_row + 1);
      declare(ts);
      append_rows(ts, restart_row + 1, 1000);
      CHECK(ts.rows() == 1000);
    }
    check_series(tmp.path, 1000);  // identical to an uninterrupted run
  }

  SECTION("t_keep between two rows") {
    {
      auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, 0.5 * (time_of(restart_row) + time_of(restart_row + 1)));
      CHECK(ts.rows() == restart_row + 1);
    }
    check_series(tmp.path, restart_row + 1);
  }

  SECTION("t_keep before the first row empties the series; after the last keeps all") {
    {
      auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, 1e9);
      CHECK(ts.rows() == 700);
    }
    check_series(tmp.path, 700);
    {
      auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, -1.0);
      CHECK(ts.rows() == 0);
      declare(ts);
      append_rows(ts, 0, 10);
    }
    check_series(tmp.path, 10);
  }

  SECTION("the continued series refuses a duplicate or earlier time") {
    auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, time_of(restart_row));
    declare(ts);
    const std::vector<double> row(kColumns.size(), 0.0);
    CHECK_THROWS_AS(ts.append(time_of(restart_row), row), std::invalid_argument);
    CHECK_THROWS_AS(ts.append(time_of(restart_row - 1), row), std::invalid_argument);
    CHECK(ts.rows() == restart_row + 1);
    append_rows(ts, restart_row + 1, restart_row + 2);
    CHECK(ts.rows() == restart_row + 2);
  }

  SECTION("a new column on a reopened file is back-filled with NaN") {
    {
      auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, time_of(9));
      declare(ts);
      ts.add_column("late", "m");
      std::vector<double> row(kColumns.size() + 1, 2.5);
      ts.append(time_of(10), row);
    }
    auto file = open_ro(tmp.path);
    const auto late = read_column(file.get(), "late");
    REQUIRE(late.size() == 11);
    for (std::size_t i = 0; i < 10; ++i) CHECK(std::isnan(late[i]));
    CHECK(late[10] == 2.5);
    CHECK(read_attr(file.get(), "/timeseries/late", "units") == "m");
  }
}

TEST_CASE("reopen cuts datasets of unequal length (crash inside an append) to the common length") {
  TempFile tmp("ragged");
  {
    auto ts = TimeSeriesFile::create(tmp.path, kDeck, "v");
    declare(ts);
    append_rows(ts, 0, 50);
  }
  {  // simulate a crash after time and the first column grew but the others did not
    auto file = dem::h5::make<dem::h5::File>(H5Fopen(tmp.path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), "open");
    for (const char* name : {"/timeseries/time", "/timeseries/kinetic_energy"}) {
      auto ds = dem::h5::make<dem::h5::Dataset>(H5Dopen2(file.get(), name, H5P_DEFAULT), name);
      const hsize_t n = 51;
      REQUIRE(H5Dset_extent(ds.get(), &n) >= 0);
    }
  }
  {
    auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, 1e9);
    CHECK(ts.rows() == 50);
    declare(ts);
    append_rows(ts, 50, 60);
  }
  check_series(tmp.path, 60);
}

TEST_CASE("misuse and bad files give clear errors") {
  TempFile tmp("errors");
  {
    auto ts = TimeSeriesFile::create(tmp.path, kDeck, "v");
    declare(ts);
    CHECK_THROWS_AS(ts.add_column("kinetic_energy", "J"), std::invalid_argument);  // duplicate
    CHECK_THROWS_AS(ts.add_column("time", "s"), std::invalid_argument);            // reserved
    CHECK_THROWS_AS(ts.add_column("a/b", "s"), std::invalid_argument);
    CHECK_THROWS_AS(ts.add_column("", "s"), std::invalid_argument);
    CHECK_THROWS_AS(ts.append(0.0, {1.0}), std::invalid_argument);  // wrong number of values
    CHECK_THROWS_AS(ts.append(std::nan(""), std::vector<double>(kColumns.size())), std::invalid_argument);
    append_rows(ts, 0, 5);
    CHECK_THROWS_AS(ts.add_column("late", "m"), std::logic_error);  // after the first append
    CHECK(ts.rows() == 5);

    TimeSeriesFile moved = std::move(ts);
    CHECK(moved.rows() == 5);
    CHECK(ts.rows() == 0);  // NOLINT(bugprone-use-after-move): moved-from state is defined
    CHECK_THROWS_AS(ts.append(1.0, {}), std::logic_error);
  }
  check_series(tmp.path, 5);

  SECTION("missing file") {
    const std::string missing = tmp.path + ".missing";
    CHECK_THROWS_WITH(TimeSeriesFile::reopen(missing, kDeck, 0.0), Catch::Contains("does not exist"));
    CHECK(open_hdf5_objects() == 0);
  }
  SECTION("not an HDF5 file") {
    const std::string text = tmp.path + ".txt";
    std::ofstream(text) << "not hdf5\n";
    CHECK_THROWS_WITH(TimeSeriesFile::reopen(text, kDeck, 0.0), Catch::Contains("not an HDF5 file"));
    CHECK(open_hdf5_objects() == 0);
    fs::remove(text);
  }
  SECTION("an HDF5 file that is not a time series") {
    const std::string other = tmp.path + ".other.h5";
    { auto f = dem::h5::make<dem::h5::File>(H5Fcreate(other.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "c"); }
    CHECK_THROWS_WITH(TimeSeriesFile::reopen(other, kDeck, 0.0), Catch::Contains("not a subsoil-dem time-series file"));
    CHECK(open_hdf5_objects() == 0);
    fs::remove(other);
  }
  SECTION("deck differs") {
    CHECK_THROWS_WITH(TimeSeriesFile::reopen(tmp.path, kDeck + " ", 0.0), Catch::Contains("deck text differs"));
    CHECK_THROWS_AS(TimeSeriesFile::reopen(tmp.path, "", 0.0), std::runtime_error);
    CHECK(open_hdf5_objects() == 0);  // the half-built object closed everything it opened
  }
  SECTION("units differ on re-declaration") {
    auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, 1.0);
    CHECK_THROWS_WITH(ts.add_column("wall_force_z", "kN"), Catch::Contains("units 'N'"));
  }
  SECTION("a column of the file not declared again") {
    auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, 1.0);
    ts.add_column("kinetic_energy", "J");
    CHECK_THROWS_WITH(ts.append(1.0, {1.0}), Catch::Contains("not declared again"));
  }
  SECTION("create in a directory that does not exist") {
    CHECK_THROWS_AS(TimeSeriesFile::create("/nonexistent-dir/x.h5", kDeck, "v"), std::runtime_error);
    CHECK(open_hdf5_objects() == 0);
  }
}

TEST_CASE("a writer killed by SIGKILL leaves a readable file with every flushed row") {
  TempFile tmp("sigkill");
  const std::size_t n = 1500;  // more than one 1024-row chunk
  const pid_t child = ::fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    // Child: HDF5 only (no MPI, no Catch); dies without closing anything.
    try {
      auto ts = TimeSeriesFile::create(tmp.path, kDeck, "v");
      declare(ts);
      append_rows(ts, 0, n, /*flush_each=*/true);
      ::raise(SIGKILL);
    } catch (...) {
    }
    ::_exit(3);
  }
  int status = 0;
  REQUIRE(::waitpid(child, &status, 0) == child);
  REQUIRE(WIFSIGNALED(status));
  REQUIRE(WTERMSIG(status) == SIGKILL);

  check_series(tmp.path, n);
  {
    auto file = open_ro(tmp.path);
    CHECK(read_deck(file.get()) == kDeck);
  }
  // ... and the restarted run continues it.
  {
    auto ts = TimeSeriesFile::reopen(tmp.path, kDeck, time_of(n - 1));
    CHECK(ts.rows() == n);
    declare(ts);
    append_rows(ts, n, n + 10);
  }
  check_series(tmp.path, n + 10);
}

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
  int failed = Catch::Session().run(argc, argv);
  if (const ssize_t leaked = open_hdf5_objects(); leaked != 0) {
    std::fprintf(stderr, "rank %d: %zd HDF5 objects left open after the tests\n", g_rank, leaked);
    failed = 1;
  }
  int any_failed = 0;
  MPI_Allreduce(&failed, &any_failed, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any_failed;
}
