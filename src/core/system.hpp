#pragma once
// The state of a run and the one time-step function that every scenario and test shares.
//
// Order of a step (the PFC cycle of A.2):
//   1. rebuild neighbour lists if any ball or wall moved more than the skin allows (A.8);
//   2. walls to their pose at t;
//   3. forces at t: ball-ball contacts with their parallel bonds, ball-wall contacts (A.3, A.7);
//   4. law of motion with local damping: velocities to t+dt/2, positions to t+dt (A.4.9-A.4.11, A.6.3).
// Each particle's force is summed in a canonical order: its pairs by partner global id, each pair's parallel
// bond before its contact, then walls by wall index. The result does not depend on storage order, on the
// number of ranks or on when the lists were rebuilt.
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "core/ball_stress.hpp"
#include "core/contact_state.hpp"
#include "core/energy.hpp"
#include "core/materials.hpp"
#include "core/neighbor_grid.hpp"
#include "core/particles.hpp"
#include "core/spec.hpp"
#include "core/wall.hpp"

namespace dem {

// Ball-ball candidate pairs within the skin, sorted by (gid of A, gid of B), gid A < gid B.
struct BallPairs {
  std::vector<std::uint32_t> a, b;  // local indices
  std::vector<PairKey> key;
  std::vector<ContactState> state;
  std::vector<std::int32_t> bond;      // index of the pair's parallel bond in Bonds, -1 for none (System::link_bonds)
  std::size_t size() const { return a.size(); }
  void clear() { a.clear(); b.clear(); key.clear(); state.clear(); }
};

// Ball-wall candidates, sorted by (wall, gid).
struct WallPairs {
  std::vector<std::uint32_t> ball;
  std::vector<std::uint32_t> wall;
  std::vector<GlobalId> gid;
  std::vector<ContactState> state;
  std::size_t size() const { return ball.size(); }
  void clear() { ball.clear(); wall.clear(); gid.clear(); state.clear(); }
};

// Intact parallel bonds, sorted by key. Broken bonds are removed after the force pass.
struct Bonds {
  std::vector<std::uint32_t> a, b;
  std::vector<PairKey> key;
  std::vector<ParallelBondState> state;
  std::size_t size() const { return a.size(); }
};

struct WallLoad {
  Vec3 force{};          // total force of the balls on the wall
  Vec3 moment_origin{};  // sum of x_c x F about the origin
  // Moment about the axis through `point` along unit `axis`.
  double moment_about(const Vec3& point, const Vec3& axis) const {
    return dot(moment_origin - cross(point, force), axis);
  }
};

// What the parallel layer provides to the time step (src/parallel/ implements it; the core knows no MPI).
// Called once per step, never per contact.
class Exchange {
 public:
  virtual ~Exchange() = default;
  virtual bool any_rank(bool local) = 0;                // logical or over ranks
  virtual double min_over_ranks(double local) = 0;
  virtual void sum_over_ranks(std::vector<FixedSum>& values) = 0;  // exact
  // Before a neighbour-list rebuild: send owned balls that left this rank's region to their new owners
  // (with their contact and bond histories), then rebuild the ghost copies of neighbours' balls.
  virtual void migrate_and_build_ghosts(class System& sys) = 0;
  // Every other step: refresh the ghost copies' positions, velocities and spins.
  virtual void refresh_ghosts(class System& sys) = 0;
};

struct StepCounters {
  std::int64_t steps = 0;
  std::int64_t rebuilds = 0;
  std::int64_t broken_parallel = 0;  // counted by the rank that owns the bond's entity A: sum over ranks
  std::int64_t broken_contact = 0;
};

// What made this rank ask for its neighbour-list rebuilds (not checkpointed: counted from the run's start or
// restart). Under MPI a rank also rebuilds when another asks, so the causes summed over ranks can exceed the
// rebuilds; a rank that asked for none rebuilt only for others.
struct RebuildCauses {
  std::int64_t ball_motion = 0;  // a ball moved more than half the skin
  std::int64_t wall_motion = 0;  // a wall and a ball together moved more than the skin
  std::int64_t invalidated = 0;  // lists made invalid: start, restart, deletion, walls switched, re-partition
};

class System {
 public:
  explicit System(const SimulationSpec& spec);

  Particles particles;
  std::vector<Wall> walls;

  void step();
  void run_steps(std::int64_t n) { for (std::int64_t k = 0; k < n; ++k) step(); }

  double time() const { return time_; }
  void set_time(double t) { time_ = t; }
  double dt() const { return dt_; }
  void set_dt(double dt) { dt_ = dt; }
  // Critical step of A.5.1-A.5.4 for the present contacts and bonds, reduced for viscous damping (A.6.11-A.6.12).
  double critical_time_step();

  const DampingSpec& damping() const { return damping_; }
  void set_damping(const DampingSpec& d) { damping_ = d; }
  const BondSpec& bond_spec() const { return bond_spec_; }
  Vec3 gravity() const { return gravity_; }
  void set_gravity(const Vec3& g) { gravity_ = g; }

  // Bonds every pair whose gap is at most bond_spec().install_gap: a parallel bond and/or a contact bond.
  // Returns the bonds made whose entity A this rank owns (summed over ranks, each bond once).
  std::size_t install_bonds();
  // Deletes every ball whose centre lies above `z` (owned ones; ghosts are someone's owned balls and every rank
  // sees the same positions, so all ranks agree), with its contacts and bonds. Returns the owned balls removed.
  std::size_t remove_balls_above(double z);
  // Deletes the balls of these gids (every rank must be given the same list: a ghost's owner may have seen it
  // leave), with their contacts and bonds; returns the owned balls removed. Used with owned_gids_outside for
  // [domain]: the gids of the owned balls whose centre lies outside the box [lo, hi].
  std::size_t remove_balls(std::vector<GlobalId> gone);
  std::vector<GlobalId> owned_gids_outside(const Vec3& lo, const Vec3& hi) const;
  // Mass of the owned balls whose centre lies in the box [lo, hi] (exact sum: identical bits on any rank count).
  FixedSum owned_mass_in_box(const Vec3& lo, const Vec3& hi) const;
  // Every ball's mass and moment of inertia (owned and ghosts) times `factor`: its density scaled.
  void scale_masses(double factor);
  // Switches wall `w` on or off; its contacts go with the next neighbour-list rebuild, which this forces.
  void set_wall_enabled(std::size_t w, bool on);
  std::size_t intact_parallel_bonds() const { return bonds_.size(); }
  std::size_t intact_contact_bonds() const;
  std::size_t active_contacts() const;  // touching ball-ball and ball-wall pairs

  // Energies at the time of the last force evaluation (time() - dt() once a step has been taken): call it
  // between steps, not after a bare compute_forces().
  EnergyReport energy() const;
  // Every ball, contact and bond; or, given sorted gids, only those balls and the contacts and bonds they are in.
  EnergyFixed energy_fixed(const std::vector<GlobalId>* only = nullptr) const;
  FixedVec3 wall_force_fixed(std::size_t w) const { return wall_loads_[w].force; }
  FixedVec3 wall_moment_fixed(std::size_t w) const { return wall_loads_[w].moment; }
  WallLoad wall_load(std::size_t w) const { return {wall_loads_[w].force.value(), wall_loads_[w].moment.value()}; }
  FixedSum wall_stiffness_fixed(std::size_t w) const { return wall_loads_[w].stiffness; }  // in kStiffnessUnit
  const StepCounters& counters() const { return counters_; }
  const RebuildCauses& rebuild_causes() const { return rebuild_causes_; }
  void reset_wall_work() { for (FixedSum& w : acc_.wall_work) w = FixedSum{}; }
  EnergyAccumulators accumulators() const { return acc_.value(); }
  FixedAccumulators& fixed_accumulators() { return acc_; }

  const BallPairs& ball_pairs() const { return pairs_; }
  const WallPairs& wall_pairs() const { return wall_pairs_; }
  const Bonds& bonds() const { return bonds_; }
  Bonds& bonds() { return bonds_; }
  BallPairs& ball_pairs() { return pairs_; }
  WallPairs& wall_pairs() { return wall_pairs_; }
  const MaterialTable& materials() const { return materials_; }
  // A stage's ball_friction: every ball's friction coefficient replaced by `mu` (nullopt: the materials' own).
  void set_ball_friction(std::optional<double> mu);
  // A stage's [[stage.wall_friction]]: the named walls' coefficients; every other wall its deck's own.
  void set_wall_friction(const std::vector<WallFrictionSpec>& overrides);
  ContactLaw law() const { return law_; }
  double skin() const { return skin_; }

  // Per-ball stress (thesis E.3.1, src/core/measure_sphere.hpp). Off by default and free when off: the force
  // pass accumulates it only when asked, either for the next force evaluation only, or for every evaluation
  // whose step ends on a multiple of `every` steps (the time-series rows); every = 0 switches the schedule off.
  void request_ball_stress() { stress_once_ = true; }
  void set_ball_stress_every(std::int64_t every) { stress_every_ = every; }
  // sigma^(p) V_p of each ball (owned balls complete; ghosts partial), from the last force evaluation; nullptr
  // when that evaluation did not compute it. Local indices are those of that evaluation, valid until the next.
  const std::vector<BallStress>* ball_stress_volume() const { return stress_valid_ ? &ball_stress_ : nullptr; }

  // The ball-ball pass runs a block of pairs at a time (ball_contacts_block.cpp), and so does the wall pass under
  // the linear law (wall_contact_lanes.cpp); the pair-at-a-time kernel of ball_contacts.cpp and the wall pass's
  // pair-at-a-time code give the same bits and are kept as their references (tests/test_pair_kernels.cpp).
  void use_reference_pair_kernel(bool on) { reference_pair_kernel_ = on; }
  // The blocked ball-ball kernel prefetches by the size of its data (ball_contacts.cpp); tests force either way.
  void force_pair_prefetch(std::optional<bool> on) { pair_prefetch_ = on; }

  // Forces the neighbour lists to be rebuilt before the next force evaluation (after particles were added,
  // removed or moved by hand).
  void invalidate_neighbors() { lists_valid_ = false; }
  void set_exchange(Exchange* e) { exchange_ = e; }
  StepCounters& mutable_counters() { return counters_; }
  // Histories to be carried into the next rebuild (restart, migration): merged by key, duplicates dropped.
  void add_history(std::vector<PairKey> keys, std::vector<ContactState> states);
  void add_wall_history(std::vector<std::uint32_t> wall, std::vector<GlobalId> gid, std::vector<ContactState> states);
  void add_bonds(std::vector<PairKey> keys, std::vector<ParallelBondState> states);
  void ensure_neighbors();
  // Brings the ghost copies to the present state, unless they hold it already (under MPI a collective: every
  // rank calls it at the same step). The energies then take every ball back to the force time the same way.
  void refresh_ghosts_now();
  // Computes forces at the present time without advancing (used by step(), and by tests).
  void compute_forces();

 private:
  void rebuild_neighbors();
  // Owned balls within their radius + skin of wall `iw` now, in storage order (`rmax`: the largest radius).
  void balls_near_wall(std::size_t iw, double rmax, std::vector<std::uint32_t>& near) const;
  void ball_ball_pass();
  void remove_broken_bonds();  // after the force pass
  void link_bonds();           // BallPairs::bond from the two sorted lists
  void wall_pass();
  void integrate();
  enum class RebuildCause { None, BallMotion, WallMotion };
  RebuildCause needs_rebuild() const;

  std::vector<MaterialSpec> material_specs_;  // as the deck gives them
  MaterialTable materials_;
  ContactLaw law_;
  double skin_;
  DampingSpec damping_;
  BondSpec bond_spec_;
  Vec3 gravity_;
  double time_ = 0.0;
  double dt_ = 0.0;

  BallPairs pairs_;
  WallPairs wall_pairs_;
  Bonds bonds_;
  struct FixedLoad {
    FixedVec3 force, moment;
    FixedSum stiffness;  // sum of the normal stiffness of the touching contacts, for the servo gain, in kStiffnessUnit
  };
  // A lid on stiff balls under viscous damping sums 1e10 N/m and more (the dashpot term cn / dt), beyond the
  // +-2.1e9 range of a FixedSum in N/m: the stiffness is summed in units of 2^24 N/m (an exact scaling), which
  // reaches 3.6e16 N/m at a resolution of 9e-13 N/m.
  static constexpr double kStiffnessUnit = 0x1p24;
  void update_servos();
  std::vector<FixedLoad> wall_loads_;
  FixedAccumulators acc_;
  StepCounters counters_;
  RebuildCauses rebuild_causes_;

  NeighborGrid grid_;
  std::vector<CandidatePair> candidates_;
  BallPairs pairs_spare_;  // the list before the last rebuild, whose buffers the next rebuild fills
  std::vector<std::uint32_t> rebuild_rows_, rebuild_fill_, rebuild_partner_;
  std::vector<Vec3> x_at_build_;
  std::vector<std::vector<Vec3>> wall_vertices_at_build_;
  bool lists_valid_ = false;
  std::vector<Vec3> dash_force_, dash_moment_;  // dashpot share of each ball's force and moment, for the energy book
  std::vector<std::uint32_t> broken_;  // bonds broken in this force evaluation
  std::size_t linked_bonds_ = 0;       // bonds_.size() when the links were last made
  Exchange* exchange_ = nullptr;
  std::int64_t ghosts_step_ = -1;  // counters_.steps when the ghost copies were last made or refreshed
  std::vector<BallStress> ball_stress_;
  bool stress_once_ = false, stress_valid_ = false;
  bool reference_pair_kernel_ = false;
  std::optional<bool> pair_prefetch_;
  std::int64_t stress_every_ = 0;
};

}  // namespace dem
