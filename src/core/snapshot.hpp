#pragma once
// The canonical state of a run: every ball in global-id order, every live contact, wall contact and bond in
// key order, plus time, step and the exact energy accumulators. Each rank extracts its share (owned balls;
// pairs whose entity A it owns), the shares are merged, and the result is the same on any number of ranks.
// It is what checkpoints store, what a restart scatters, and what `--digest` hashes.
#include <cstdint>
#include <string>
#include <vector>

#include "core/contact_state.hpp"
#include "core/energy.hpp"
#include "core/system.hpp"

namespace dem {

struct ParticleRecord {
  GlobalId gid = 0;
  Vec3 x, v, w, v_prev, w_prev;
  double radius = 0, mass = 0, inertia = 0;
  std::int32_t material = 0;
  std::uint8_t flags = 0;
};

struct Snapshot {
  double time = 0.0, dt = 0.0;
  StepCounters counters;
  std::vector<std::int64_t> accumulators;  // FixedAccumulators, flattened (see snapshot.cpp)
  std::vector<double> wall_servo;          // per wall: servo offset, servo speed (and with a PI servo, its integral)
  std::vector<ParticleRecord> particles;
  std::vector<PairKey> contact_keys;
  std::vector<ContactState> contacts;
  std::vector<std::uint32_t> wall_contact_wall;
  std::vector<GlobalId> wall_contact_gid;
  std::vector<ContactState> wall_contacts;
  std::vector<PairKey> bond_keys;
  std::vector<ParallelBondState> bonds;
};

// This rank's share, each list sorted.
Snapshot extract_local(const System& sys);
// Merges shares (from all ranks) into the canonical snapshot; scalars come from the first share.
Snapshot merge_snapshots(const std::vector<Snapshot>& shares);
// Puts the balls for which keep(x) is true into sys as owned balls, with the histories and the scalars.
// Histories of balls that are not kept are carried too: the next rebuild drops what no local ball needs.
template <class Keep>
void restore_snapshot(System& sys, const Snapshot& s, Keep keep);
void restore_scalars(System& sys, const Snapshot& s);
void restore_histories(System& sys, const Snapshot& s);
void add_particle_record(Particles& p, const ParticleRecord& r);

// Version of the layout serialize() writes, stored in checkpoints and bed files so that a file of another
// layout is refused rather than misread. 2: every contact carries its rolling moment.
inline constexpr std::uint32_t kSnapshotSchema = 2;
std::vector<std::uint8_t> serialize(const Snapshot& s);
Snapshot deserialize(const std::vector<std::uint8_t>& bytes);  // throws std::runtime_error on malformed input
// FNV-1a 64-bit hash of the canonical serialization, as 16 hex digits.
std::string digest(const Snapshot& canonical);
std::uint64_t hash_bytes(const std::uint8_t* data, std::size_t n);

template <class Keep>
void restore_snapshot(System& sys, const Snapshot& s, Keep keep) {
  for (const ParticleRecord& r : s.particles)
    if (keep(r.x)) add_particle_record(sys.particles, r);
  restore_scalars(sys, s);
  restore_histories(sys, s);
}

}  // namespace dem
