#pragma once
// Particle snapshots: one HDF5 file that rank 0 appends the canonical state to (balls and intact bonds in
// global-id order, so the file does not depend on the rank count), plus an XDMF sidecar that ParaView opens.
//
// Layout of FILE
//   /                          attribute "format" = "subsoil-dem particles 1", "code_version"
//   /run/deck                  the deck text (string)
//   /run/resolved_deck         the deck as `dem check` prints it: includes expanded, every default filled in
//   /snapshots/<6 digits>/     one group per snapshot, numbered 000000, 000001, ... in time order
//       attributes  time (s, float64), step (int64), label ("stage_start", "periodic", "stage_end" or
//                   "run_end"), stage (the stage's name)
//       gid                N      uint64   global ids, increasing
//       position           N x 3  float64  m
//       velocity           N x 3  float64  m/s
//       spin               N x 3  float64  rad/s
//       radius             N      float64  m
//       mass               N      float64  kg
//       bonds              M x 2  uint64   gids (lower first) of the intact parallel bonds, in key order
//       bond_rows          M x 2  int64    the same bonds as row indices into gid/position (for the XDMF)
//       bond_normal_force  M      float64  N, compression positive (A.7.18)
//       contact_bonds      K x 2  uint64   gids of the intact contact bonds (A.7.3)
//   Every dataset has a "units" attribute ("1" for ids and indices).
//
// Crash safety: the file is opened, one snapshot group is written, the file is flushed and closed, then the
// sidecar is rewritten. Between snapshots the file is therefore closed and consistent: a run killed at any
// time (SIGKILL included) leaves a file that h5py and ParaView open, holding every snapshot written before
// the one in progress. (HDF5 1.10 has no journal: a kill in the middle of a snapshot's own write loses that
// snapshot and, at worst, could damage the metadata it was updating. The file is written with the earliest
// format bounds, so no "open for write" flag survives a crash.) The writer opens the file without HDF5's file
// lock, so a reader that holds it open (ParaView, h5py) cannot make an append fail; such a reader may see a
// snapshot in the middle of its write, and should reopen the file to see the new ones.
//
// Sidecar <FILE without .h5>.xmf (XDMF 3): a temporal collection with one spatial collection per snapshot,
// holding a Polyvertex grid "balls" (geometry = position; attributes radius, gid, velocity, spin) and a
// Polyline grid "bonds" (bond_rows into the same positions; attribute bond_normal_force). It is written to
// a temporary file and renamed over the old one, so a reader never sees a half-written sidecar.
//
// Only rank 0 uses this class; it makes no MPI calls. Object time stamps are switched off, so the same
// snapshots give the same bytes.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/snapshot.hpp"

namespace dem {

class ParticleSnapshotFile {
 public:
  // Creates (truncating) PATH holding the deck text, the resolved deck and no snapshot; writes an empty sidecar.
  static ParticleSnapshotFile create(const std::string& path, const std::string& deck_text, const std::string& resolved_deck,
                                     const std::string& code_version);
  // Continues a restarted run: opens PATH (created as by create() if it does not exist) and removes every
  // snapshot whose step is after keep_step, and a last one left half-written by a crash, so that the file
  // continues with no duplicate. Throws
  // std::runtime_error if PATH is not a snapshot file or holds another deck.
  static ParticleSnapshotFile reopen(const std::string& path, const std::string& deck_text, const std::string& resolved_deck,
                                     std::int64_t keep_step);

  // Appends the next snapshot group from a canonical snapshot (merge_snapshots order), then flushes, closes
  // and rewrites the sidecar. Returns false (and writes nothing) when the state is already there: the last
  // snapshot has the same step and either this is an end label ("stage_end", "run_end") or the label and
  // stage are the same. Throws std::runtime_error when HDF5 fails.
  bool append(const Snapshot& canonical, const std::string& label, const std::string& stage);

  std::size_t count() const;
  const std::string& path() const;

  ~ParticleSnapshotFile();
  ParticleSnapshotFile(ParticleSnapshotFile&&) noexcept;
  ParticleSnapshotFile& operator=(ParticleSnapshotFile&&) noexcept;
  ParticleSnapshotFile(const ParticleSnapshotFile&) = delete;
  ParticleSnapshotFile& operator=(const ParticleSnapshotFile&) = delete;

 private:
  struct Impl;
  explicit ParticleSnapshotFile(std::unique_ptr<Impl> impl) noexcept;
  std::unique_ptr<Impl> impl_;
};

// "<path without its .h5 or .hdf5 extension>.xmf".
std::string xdmf_sidecar_path(const std::string& h5_path);

// When the run writes snapshots (rank-independent: the same answer on every rank): at every stage start and
// end, and every `every` steps (0 = stage boundaries only).
struct SnapshotSchedule {
  std::string file;  // empty = no snapshots
  std::int64_t every = 0;
  bool enabled() const { return !file.empty(); }
  bool periodic_due(std::int64_t step) const { return enabled() && every > 0 && step % every == 0; }
};

}  // namespace dem
