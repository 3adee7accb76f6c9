#pragma once
// The parallel layer's verbs for the time step (core/system.hpp's Exchange), in the order a step calls them:
//   any_rank (rebuild decision) -> migrate_and_build_ghosts (on rebuild steps) | refresh_ghosts (otherwise)
//   -> forces -> integrate -> min_over_ranks (time-step estimate).
//
// Ownership rule (the README repeats it):
// - A ball is owned by the rank whose slabs contain its centre; ranks hold ghost copies of every ball within
//   the halo width of their slabs. Ghost positions, velocities and spins are refreshed every step.
// - A contact or bond whose balls live on two ranks is stored and computed on BOTH ranks, always with the
//   lower global id as entity A, from bitwise-identical inputs; each rank applies the result only to its own
//   ball. No force is communicated back.
// - Because both copies compute the same bits, both decide a break in the same step; nothing else is needed.
// - Totals count a pair once: on the rank that owns its entity A (core/snapshot.cpp, ball_contacts.cpp).
// - A migrating ball carries every contact, wall-contact and bond state it is part of; the receiver merges
//   them by key (identical duplicates collapse), so nothing is lost or duplicated.
#include <mpi.h>

#include <cstdint>
#include <vector>

#include "core/system.hpp"
#include "parallel/slab_layout.hpp"

namespace dem {

class SlabExchange : public Exchange {
 public:
  SlabExchange(MPI_Comm comm, SlabLayout layout, double halo);

  bool any_rank(bool local) override;
  double min_over_ranks(double local) override;
  void sum_over_ranks(std::vector<FixedSum>& values) override;
  void migrate_and_build_ghosts(System& sys) override;
  void refresh_ghosts(System& sys) override;

  const SlabLayout& layout() const { return layout_; }
  void set_layout(const SlabLayout& l) { layout_ = l; }
  int rank() const { return rank_; }
  int size() const { return size_; }
  MPI_Comm comm() const { return comm_; }
  double halo() const { return halo_; }
  // Statistics of the last rebuild, for benchmarks.
  std::size_t ghosts() const { return ghosts_; }
  double comm_seconds() const { return comm_seconds_; }
  std::int64_t migrated() const { return migrated_; }  // balls this rank sent to another owner, in total

 private:
  void migrate(System& sys);
  void build_ghosts(System& sys);
  std::vector<std::uint8_t> alltoallv(const std::vector<std::vector<std::uint8_t>>& out);

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  SlabLayout layout_;
  double halo_;
  std::vector<std::vector<std::uint32_t>> send_idx_;  // per destination rank, owned balls sent as ghosts
  std::vector<int> recv_count_;                       // ghosts received per source rank
  std::size_t ghosts_ = 0;
  double comm_seconds_ = 0.0;
  std::int64_t migrated_ = 0;
};

}  // namespace dem
