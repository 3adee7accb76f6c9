// A scenario's own time-series column (core/series_quantity.hpp) is summed exactly over ranks: on 2 ranks the
// total mass of the smoke bed, registered as each rank's share over its owned balls, equals the serial exact
// sum in every row, while balls migrate between the ranks.
#define CATCH_CONFIG_RUNNER
#include <mpi.h>
#include <unistd.h>

#include <catch2/catch.hpp>

#include "h5_test_util.hpp"
#include <filesystem>
#include <sstream>

#include "core/system.hpp"
#include "deck/deck.hpp"
#include "parallel/parallel_run.hpp"
#include "scenarios/populate.hpp"

TEST_CASE("a registered quantity is summed exactly over ranks") {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  const dem::DeckResult deck = dem::read_deck(std::string(DEM_SOURCE_DIR) + "/inputs/smoke.toml");
  REQUIRE(deck.spec);
  const std::string h5 = (std::filesystem::temp_directory_path() / "dem_mpi_series_quantity.h5").string();

  dem::SeriesQuantity mass{"owned_mass", "kg", [](const dem::System& sys) {
                             dem::FixedSum s;
                             for (std::size_t i = 0; i < sys.particles.n_owned; ++i) s.add(sys.particles.mass[i]);
                             return s;
                           }};
  dem::RunOptions opt;
  opt.steps = 600;
  opt.quiet = true;
  opt.output = h5;
  std::ostringstream out;
  REQUIRE(dem::run_parallel(*deck.spec, opt, out, {mass}) == 0);

  int ok = 1;
  if (rank == 0) {
    // CHECK, not REQUIRE, on one rank: leaving early would strand the other rank in the broadcast below.
    dem::System all(*deck.spec);
    CHECK(dem::populate(all, *deck.spec).empty());
    dem::FixedSum serial;
    for (double m : all.particles.mass) serial.add(m);
    const std::vector<double> column = read_h5_column(h5, "owned_mass");
    CHECK(column.size() == 13);  // step 0 and every 50 steps
    for (double v : column) {
      CHECK(v == serial.value());
      ok = ok && v == serial.value();
    }
    std::filesystem::remove(h5);
  }
  MPI_Bcast(&ok, 1, MPI_INT, 0, MPI_COMM_WORLD);
  CHECK(ok == 1);
  CHECK(size == 2);
}

int main(int argc, char* argv[]) {
  MPI_Init(&argc, &argv);
  int failed = Catch::Session().run(argc, argv);
  int any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any;
}
