#pragma once
// `dem run` on any number of MPI ranks (1 included): stages, time series, checkpoints, restart, digest.
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "core/series_quantity.hpp"
#include "core/spec.hpp"

namespace dem {

struct RunOptions {
  std::int64_t steps = -1;          // stop after this many steps in total (counted from step 0); -1 = the deck's stages
  bool digest = false;              // print "digest <hex>" of the canonical state as the last line
  std::string output;               // overrides [output] file
  std::string restart;              // checkpoint to continue from
  std::int64_t checkpoint_every = -1;  // overrides [output] checkpoint_every
  std::string checkpoint_dir;       // overrides [output] checkpoint_dir
  bool quiet = false;
  std::int64_t digest_every = 0;    // also print "digest-at STEP HEX" every this many steps (for tests)
  std::string stop_after_stage;     // end the run, with a checkpoint, once this stage is done
  std::string snapshots;            // overrides [output] snapshot_file (particle snapshots)
  std::string partition;            // overrides [parallel] partition: metis, balanced or equal_slabs
  std::string bed;                  // overrides [bed] file
};

// Collective over MPI_COMM_WORLD. Returns the exit status (0, or 2 for input errors such as a bad checkpoint).
// `extra` are the scenario's own time-series columns, appended after the engine's; `derived` its columns that
// are functions of exact sums, appended after those, followed by the deck's [[measurement_sphere]] columns.
int run_parallel(const SimulationSpec& spec, const RunOptions& options, std::ostream& out,
                 const std::vector<SeriesQuantity>& extra = {}, const std::vector<DerivedQuantity>& derived = {});

}  // namespace dem
