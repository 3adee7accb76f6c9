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
  double rolling_friction = 0.0;  // mu_r of the rolling resistance (core/rolling_resistance.hpp); 0 = none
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
  std::string start_stage;  // when set, `start` is that stage's start time (resolved by the deck reader)
};

// A servo-controlled wall (PFC style): on top of its prescribed motion it advances along `direction` (into
// the sample) at u = G (P_target - P), P = the balls' load on it against `direction`, with the gain limited for
// stability, G = relaxation / (sum of its contacts' normal stiffness * dt), and |u| <= max_speed.
// With integral_time T_i > 0 the servo is PI, as LIGGGHTS's servo walls (kp, ki): u = u_p + s, s += u_p dt / T_i,
// so a lid that must follow a dilating sample at speed v holds its target instead of lagging it by v / G.
struct ServoSpec {
  bool enabled = false;
  Vec3 direction{0.0, 0.0, -1.0};  // unit
  double target_force = 0.0;       // N; a deck may give target_stress instead (times the polygon's area)
  double relaxation = 0.5;         // alpha in (0, 1]
  double max_speed = 1.0;          // m/s
  double start = 0.0;              // s
  double integral_time = 0.0;      // s; 0: proportional only (PFC's servo)
  // Cycled target (the loading cycles of section 5.3, the pre-compression and slow release of 5.2): with
  // cycle_period > 0 the target rises linearly from 0 to target_force and falls back to 0 in each period
  // (src/core/servo_target.hpp); after `cycles` periods (0 = no end) it stays 0, which releases the wall.
  double cycle_period = 0.0;       // s
  std::int64_t cycles = 0;
};

// The sliding friction of a ball-wall contact: the smaller of the ball's and the wall's (PFC, A.7.11), or the
// wall's own, a coefficient of the soil-steel pair (as EDEM's and LIGGGHTS's per-pair coefficients): a measured
// soil-steel angle above the soil's own friction (table C.2.1) is then within reach.
enum class WallFrictionRule { Smaller, Wall };

struct WallSpec {
  std::string name;
  std::vector<Vec3> vertices;  // planar convex polygon, in order around its boundary
  double kn = 0.0, ks = 0.0, friction = 0.0;
  WallFrictionRule friction_rule = WallFrictionRule::Smaller;
  std::optional<double> rolling_friction;  // mu_r; none: ball-wall pairs use the ball's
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

// The order in which a fill numbers its balls (their global ids). The pair lists run in id order, so the numbering
// sets how far apart in memory a ball's neighbours are used: Layers numbers the lattice z-layer by z-layer, which
// puts a ball's neighbours in the layer above a whole layer later; Morton numbers it along the Z-order curve of the
// lattice cells, which keeps most neighbours within a few hundred balls. The balls are the same either way.
enum class FillNumbering { Layers, Morton };

// Random balls on a jittered lattice inside a box, radii uniform in [radius_min, radius_max].
struct FillSpec {
  Vec3 min{}, max{};
  std::int64_t count = 0;
  double radius_min = 0.0, radius_max = 0.0;
  int material = 0;
  std::uint64_t seed = 1;
  FillNumbering numbering = FillNumbering::Layers;
};

// The density loop of section 5.2 done in place: at the start of a stage (after its remove_above), every ball's
// mass and inertia are scaled by one factor so that the mass of the balls whose centre lies in the box, divided by
// the box's volume, is the target bulk density. The bulk density is solid fraction x particle density, and the
// solid fraction of a settled bed hardly depends on the particle density, so one scaling meets the target that a
// prepare-measure-adjust loop would.
struct DensityScalingSpec {
  double bulk_density = 0.0;  // kg/m3
  Vec3 min{}, max{};          // m, the box the bed fills (a bin's inside up to the trimmed surface)
};

// A stage that ends once a watched wall force has passed its peak: a direct shear test is over when the shear
// force has fallen a set fraction below the largest value it reached, as the lab operator stops the machine after
// the peak (core/peak_watch.hpp). Tested on the output rows; only the last stage may end early.
struct EndAfterPeakSpec {
  std::vector<std::string> walls;  // the walls whose forces are summed
  int component = 0;               // 0, 1, 2: x, y, z of that sum; its magnitude is watched
  double drop = 0.0;               // end once the magnitude is at or below (1 - drop) x its peak, 0 < drop < 1
  double after = 0.0;              // s into the stage before the peak is tracked
};

// A stage that ends once the assembly is at rest, as PFC's `solve ratio` cycles until the unbalanced force has
// died away: on every output row the kinetic energy is compared with the strain energy stored in the contacts
// and bonds, and every servo wall's load with its target. When both have held for `hold` seconds the stage ends
// and the clock moves on to the stage's end: an assembly at rest under constant loads stays as it is, so the rest
// of the stage is skipped instead of computed. The deck reader refuses the rule in a stage that a prescribed
// wall motion or a cycled servo target reaches, or whose servo walls start inside it (core/rest_watch.hpp).
struct EndAtRestSpec {
  double kinetic_ratio = 0.0;     // at rest while kinetic energy <= kinetic_ratio x stored strain energy
  double servo_tolerance = 0.01;  // ... and every started servo wall's load is within this fraction of its target
  double hold = 0.0;              // s: both must hold on every row over this long
  double after = 0.0;             // s into the stage before the rule is tested
};

// A stage's friction coefficient for one wall: the soil/metal sample is prepared against a plate at the
// preparation friction and sheared at the steel's, so that one prepared sample serves every steel friction.
struct WallFrictionSpec {
  std::string wall;
  double friction = 0.0;
};

struct StageSpec {
  std::string name;
  double duration = 0.0;            // s
  std::optional<DampingSpec> damping;  // replaces the run's damping for this stage
  bool install_bonds = false;       // bond every close pair at the start of the stage
  bool reset_wall_work = false;
  std::vector<std::string> walls_off;  // walls that stop touching balls from this stage on (a released lid)
  std::optional<double> remove_above;  // at the stage start, delete the balls whose centre lies above this z (m)
  std::optional<double> ball_friction; // every ball's friction during the stage (a denser pour); none: the materials'
  std::vector<WallFrictionSpec> wall_friction;  // these walls' friction during the stage; the others keep the deck's
  std::optional<DensityScalingSpec> scale_density;  // at the stage start, after remove_above
  std::optional<EndAfterPeakSpec> end_after_peak;    // the stage may end before its duration
  std::optional<EndAtRestSpec> end_at_rest;          // the rest of the stage is skipped once the assembly is at rest
};

// A prepared bed saved once and reused (issue 4): the run saves its state at the end of stage `after_stage`
// to `file`; a later run of any deck with the same bed identity starts from that file instead of preparing
// the bed again. The identity is the hash of the deck fragment that declares [bed] and of what it includes,
// so a bed file prepared from different soil, bin or preparation is refused.
struct BedSpec {
  std::string file;         // empty: no bed file
  std::string after_stage;  // the last preparation stage
  std::uint64_t identity = 0;
  std::string source;       // the fragment that declares [bed]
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
  std::string snapshot_file;        // particle snapshots (parallel/particle_snapshots.hpp); empty = none
  std::int64_t snapshot_every = 0;  // steps between snapshots; 0 = stage starts and ends only
};

// The subsoiler tine of a [tine] deck section (src/deck/deck_tine.cpp), as given and as derived. The deck
// reader expands it into the walls "tine.shank.front/back/left/right" and "tine.share" of `walls`; this
// record keeps the keys (for the resolved deck) and the derived numbers (for post-processing).
struct TineSpec {
  double start_x = 0.0;          // m, x of the shank's front face at t = 0
  double y = 0.0;                // m, centre line
  double surface_z = 0.0;        // m, bed surface
  double depth = 0.30;           // m, share tip below surface_z (6.2.1)
  double speed = 0.889;          // m/s along +x (6.2.1)
  double shank_thickness = 0.030, shank_width = 0.060, shank_height = 0.25;  // m: along y, along x, above surface
  double share_width = 0.060, share_length = 0.15;  // m: along y, along the share's slope
  double rake_angle = 23.0;      // deg from horizontal
  double kn = 1e8, ks = 1e8, friction = 1.5;  // 6.1, 5.5
  WallFrictionRule friction_rule = WallFrictionRule::Smaller;
  std::optional<double> rolling_friction;     // of the tine's walls; none: the balls'
  double start = 0.0;            // s, resolved start of the motion
  std::string start_stage;       // the stage whose start is `start`; empty when the deck gave `start`
  double amplitude = 0.030;      // m at the share tip (table 6.2.1)
  double frequency = 0.0;        // Hz; 0 = no vibration
  double vibrating_angle = 16.7; // deg (table 4.4.1)
  double pivot_height = 0.70;    // m above the share tip
  double crank_amplitude = 0.0075;  // m (E.2)
  // Derived, at t = 0:
  Vec3 tip{};                    // centre of the share's tip edge
  Vec3 pivot{};                  // tip + (-pivot_height tan(angle), 0, pivot_height)
  double pivot_radius = 0.0;     // r = pivot_height / cos(angle)
  double angle_amplitude = 0.0;  // A = amplitude / r (rad, eq. 6.2.1)
  double crank_lever = 0.0;      // L = crank_amplitude r / amplitude (eq. E.2.1)
};

// A PFC measurement sphere (thesis 6.2.2, E.3): time-series columns sphere.<name>.* (core/measure_sphere.hpp).
struct MeasurementSphereSpec {
  std::string name;
  Vec3 center{};       // m
  double radius = 0.0;  // m
};

// The model's domain (PFC's domain with the "destroy" condition, LIGGGHTS's fixed boundary with lost atoms
// ignored): a ball whose centre leaves the box at the end of a step is deleted, with its contacts and bonds.
// Without it, balls that leave an open bin fall for ever, and their growing speed forces a neighbour-list
// rebuild every few steps and fills the kinetic energy.
struct DomainSpec {
  Vec3 min{}, max{};  // m
};

struct SimulationSpec {
  std::string deck_path;
  std::string deck_text;
  struct Included { std::string path, text; int depth = 1; bool declares_bed = false; };
  std::vector<Included> included;  // each `include`d fragment, in merge order (a fragment's own includes follow it)
  BedSpec bed;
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
  std::vector<MeasurementSphereSpec> measurement_spheres;
  std::optional<TineSpec> tine;   // [tine]; its walls are already in `walls`
  std::optional<DomainSpec> domain;  // [domain]; none: balls are never deleted for where they are
  OutputSpec output;
  ParallelSpec parallel;
};

}  // namespace dem
