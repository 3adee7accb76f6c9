#pragma once
// The resolved description of a run: what a validated deck turns into. Every value is in SI units and has
// already been checked by the deck reader (src/deck/), so nothing downstream re-checks it.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "core/vec3.hpp"

namespace dem {

enum class ContactLaw { Linear, HertzMindlin };
// Mass used for the critical damping constant of a ball-ball contact (A.6.10). Itasca's manual uses the
// reduced mass m1 m2 / (m1 + m2), which makes beta a true critical damping ratio, so that eq. 5.6.1 holds;
// the thesis's text of A.6.10 says "the average mass of the balls". Ball-wall contacts use the ball's mass.
enum class ViscousMass { Reduced, Mean };

struct MaterialSpec {
  std::string name;
  double density = 0.0;        // kg/m^3
  double kn = 0.0, ks = 0.0;   // N/m, per-entity stiffness of the linear law (A.7.1-A.7.2)
  double friction = 0.0;       // mu (A.7.11)
  double shear_modulus = 0.0;  // Pa, Hertz-Mindlin (A.7.3-A.7.4)
  double poisson = 0.0;        // Hertz-Mindlin
};

struct DampingSpec {
  double local = 0.0;           // alpha of A.6.3
  double viscous_normal = 0.0;  // beta_n of A.6.9
  double viscous_shear = 0.0;   // beta_s of A.6.9
  ViscousMass mass_rule = ViscousMass::Reduced;
  bool no_tension = false;      // forbid the normal dashpot from pulling the entities together
};

struct ParallelBondSpec {
  double kn = 0.0, ks = 0.0;               // Pa/m (stress per displacement)
  double normal_strength = 0.0;            // Pa, sigma_c
  double shear_strength = 0.0;             // Pa, tau_c
  double radius_multiplier = 0.5;          // lambda: R_bar = lambda min(RA, RB)
};

struct ContactBondSpec {
  double normal_strength = 0.0;  // N
  double shear_strength = 0.0;   // N
};

struct BondSpec {
  std::optional<ParallelBondSpec> parallel;
  std::optional<ContactBondSpec> contact;
  // Pairs whose gap (distance minus the radii sum) is at most this are bonded when bonds are installed.
  double install_gap = 0.0;
};

// Kinematic wall motion. Displacement of every wall point:
//   u(t) = velocity * s + amplitude * (sin(2 pi f s + phase) - sin(phase)),   s = max(0, t - start)
// then rotation by angle(t) = angular_rate * s + angle_amplitude * (sin(2 pi fa s + angle_phase) - sin(angle_phase))
// about `axis` through `center` (the centre is carried along by the translation). The tine of eq. 6.2.1,
// Omega(t) = A w cos(w t), is angle_amplitude = A, angle_frequency = w / 2pi.
struct WallMotionSpec {
  Vec3 velocity{};
  Vec3 amplitude{};
  double frequency = 0.0;
  double phase = 0.0;
  Vec3 axis{0.0, 1.0, 0.0};
  Vec3 center{};
  double angular_rate = 0.0;
  double angle_amplitude = 0.0;
  double angle_frequency = 0.0;
  double angle_phase = 0.0;
  double start = 0.0;
};

// A servo-controlled wall (PFC style): on top of its prescribed motion it advances along `direction` (into
// the sample) at u = G (P_target - P), P = the balls' load on it against `direction`, with the gain limited for
// stability, G = relaxation / (sum of its contacts' normal stiffness * dt), and |u| <= max_speed.
struct ServoSpec {
  bool enabled = false;
  Vec3 direction{0.0, 0.0, -1.0};  // unit
  double target_force = 0.0;       // N; a deck may give target_stress instead (times the polygon's area)
  double relaxation = 0.5;         // alpha in (0, 1]
  double max_speed = 1.0;          // m/s
  double start = 0.0;              // s
};

struct WallSpec {
  std::string name;
  std::vector<Vec3> vertices;  // planar convex polygon, in order around its boundary
  double kn = 0.0, ks = 0.0, friction = 0.0;
  WallMotionSpec motion;
  ServoSpec servo;
};

struct ParticleSpec {  // one explicitly placed ball
  Vec3 position{}, velocity{}, spin{};
  double radius = 0.0;
  int material = 0;
  bool fix_spin = false;
  bool fix_translation = false;
};

// Random balls on a jittered lattice inside a box, radii uniform in [radius_min, radius_max].
struct FillSpec {
  Vec3 min{}, max{};
  std::int64_t count = 0;
  double radius_min = 0.0, radius_max = 0.0;
  int material = 0;
  std::uint64_t seed = 1;
};

struct StageSpec {
  std::string name;
  double duration = 0.0;            // s
  std::optional<DampingSpec> damping;  // replaces the run's damping for this stage
  bool install_bonds = false;       // bond every close pair at the start of the stage
  bool reset_wall_work = false;
};

struct TimeSpec {
  bool automatic = true;     // dt = safety * critical step (A.5.1-A.5.4, A.6.11-A.6.12)
  double step = 0.0;         // fixed step when !automatic
  double safety = 0.8;
  bool force = false;        // accept a fixed step above the critical one
};

// How slabs are assigned to ranks (src/parallel/partition.hpp): METIS on the weighted slab graph, equal
// slab counts, or the optimal contiguous split of the measured cost.
enum class PartitionKind { Metis, EqualSlabs, Balanced };

struct ParallelSpec {
  PartitionKind partition = PartitionKind::Metis;
  double rebalance_threshold = 1.10;  // re-partition when max/mean slab-block cost exceeds this
  std::int64_t rebalance_every = 20;  // check the balance every this many neighbour rebuilds
};

struct OutputSpec {
  std::int64_t print_every = 0;  // steps between progress lines; 0 = stage ends only
  std::string file;              // HDF5 time series (rank 0); empty = none
  std::int64_t every = 100;      // steps between time-series rows
  std::int64_t checkpoint_every = 0;   // steps between checkpoints; 0 = none
  double checkpoint_minutes = 0.0;     // wall-clock minutes between checkpoints; 0 = none
  std::string checkpoint_dir = "checkpoints";
  std::int64_t checkpoint_keep = 3;
  Vec3 moment_point{};            // walls' moments are reported about this point ...
  Vec3 moment_axis{0.0, 1.0, 0.0};  // ... and this axis
};

struct SimulationSpec {
  std::string deck_path;
  std::string deck_text;
  std::string title;
  Vec3 gravity{0.0, 0.0, -9.81};
  ContactLaw law = ContactLaw::Linear;
  double skin = 0.0;  // m, neighbour-list skin (A.8 "virtual contacts")
  TimeSpec time;
  DampingSpec damping;
  BondSpec bonds;
  std::vector<MaterialSpec> materials;
  std::vector<WallSpec> walls;
  std::vector<ParticleSpec> particles;
  std::vector<FillSpec> fills;
  std::vector<StageSpec> stages;  // run in order; at least one
  OutputSpec output;
  ParallelSpec parallel;
};

}  // namespace dem
