// The `dem` command line: a thin driver over the deck reader and the engine.
//   dem --version      prints "dem VERSION"
//   dem check DECK     validates DECK and prints it resolved (every default filled in)
//   dem run DECK       validates DECK and runs it
// Exit status: 0 success, 1 an unexpected failure, 2 a usage error or an invalid deck; `run` otherwise
// returns the engine's status.
#include <exception>
#include <iostream>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "deck/deck.hpp"
#include "parallel/mpi_session.hpp"
#include "parallel/parallel_run.hpp"

namespace {

constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;  // bad command line or bad deck: the user's input, not the program, is wrong

// One struct per subcommand, filled by CLI11; a new option is one field here plus one line in its add_*.
struct CheckOptions {
  std::string deck;
};
struct RunOptions {
  std::string deck;
  dem::RunOptions engine;
};

void add_check(CLI::App& app, CheckOptions& opt) {
  CLI::App* cmd = app.add_subcommand("check", "Validate a deck and print it resolved, every default filled in");
  cmd->add_option("deck", opt.deck, "Input deck (TOML)")->required();
}

void add_run(CLI::App& app, RunOptions& opt) {
  CLI::App* cmd = app.add_subcommand("run", "Validate a deck and run the simulation it describes");
  cmd->add_option("deck", opt.deck, "Input deck (TOML)")->required();
  cmd->add_option("--steps", opt.engine.steps, "Stop after this many time steps in total (from step 0)")->check(CLI::NonNegativeNumber);
  cmd->add_flag("--digest", opt.engine.digest, "Print 'digest <hex>' of the canonical state as the last line");
  cmd->add_option("--output", opt.engine.output, "HDF5 time-series file (overrides [output] file)");
  cmd->add_option("--snapshots", opt.engine.snapshots, "HDF5 particle-snapshot file (overrides [output] snapshot_file)");
  cmd->add_option("--restart", opt.engine.restart, "Continue from this checkpoint file");
  cmd->add_option("--checkpoint-every", opt.engine.checkpoint_every, "Steps between checkpoints (overrides the deck)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--checkpoint-dir", opt.engine.checkpoint_dir, "Directory for checkpoints (overrides the deck)");
  cmd->add_flag("--quiet", opt.engine.quiet, "Print only errors and the digest");
  cmd->add_option("--stop-after-stage", opt.engine.stop_after_stage,
                  "End the run after this stage, writing a checkpoint that --restart continues from");
  cmd->add_option("--partition", opt.engine.partition, "Override [parallel] partition")
      ->check(CLI::IsMember({"metis", "balanced", "equal_slabs"}));
  cmd->add_option("--bed", opt.engine.bed,
                  "Prepared-bed file (overrides [bed] file): start from it if it exists, else prepare and save it");
  cmd->add_option("--digest-every", opt.engine.digest_every, "Also print 'digest-at STEP HEX' every this many steps")
      ->check(CLI::NonNegativeNumber);
}

// The spec, or nothing after printing every error of the deck to stderr.
std::optional<dem::SimulationSpec> load(const std::string& path, bool report = true) {
  dem::DeckResult result = dem::read_deck(path);
  if (report)
    for (const dem::DeckError& e : result.errors) std::cerr << dem::format_error(e) << '\n';
  return std::move(result.spec);
}

int check(const CheckOptions& opt) {
  const std::optional<dem::SimulationSpec> spec = load(opt.deck);
  if (!spec) return kExitUsage;
  dem::print_resolved_deck(*spec, std::cout);
  return 0;
}

// MPI starts here, not in main(): `check` and `--version` must work without it.
int run(const RunOptions& opt, int* argc, char*** argv) {
  dem::MpiSession mpi(argc, argv);
  // Every rank reads and validates the deck (the same file gives the same verdict); rank 0 reports.
  const std::optional<dem::SimulationSpec> spec = load(opt.deck, mpi.rank() == 0);
  if (!spec) return kExitUsage;
  try {
    return dem::run_parallel(*spec, opt.engine, std::cout);
  } catch (const std::exception& e) {
    std::cerr << "dem: error on rank " << mpi.rank() << ": " << e.what() << '\n';
    mpi.abort(kExitFailure);
  }
}

int dem_main(int argc, char** argv) {
  CLI::App app{"subsoil-dem: discrete element simulation of soil", "dem"};
  app.set_version_flag("--version", std::string("dem ") + DEM_VERSION);
  app.require_subcommand(1);
  CheckOptions check_opt;
  RunOptions run_opt;
  add_check(app, check_opt);
  add_run(app, run_opt);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version arrive here too, with status 0; every real usage error becomes 2.
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  if (app.got_subcommand("check")) return check(check_opt);
  return run(run_opt, &argc, &argv);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return dem_main(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "dem: error: " << e.what() << '\n';
  } catch (...) {
    std::cerr << "dem: error: unknown exception\n";
  }
  return kExitFailure;
}
