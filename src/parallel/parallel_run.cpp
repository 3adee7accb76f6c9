#include "parallel/parallel_run.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cmath>
#include <filesystem>
#include <fmt/format.h>
#include <memory>
#include <optional>
#include <iostream>
#include <ostream>
#include <sstream>
#include <stdexcept>

#include "core/checkpoint_file.hpp"
#include "core/peak_watch.hpp"
#include "core/rest_watch.hpp"
#include "core/servo_target.hpp"
#include "core/snapshot.hpp"
#include "core/system.hpp"
#include "deck/deck.hpp"
#include "parallel/particle_snapshots.hpp"
#include "parallel/partition.hpp"
#include "parallel/slab_exchange.hpp"
#include "parallel/timeseries.hpp"
#include "scenarios/measurement_spheres.hpp"
#include "scenarios/populate.hpp"
#include "scenarios/tine.hpp"
#include "scenarios/servo_series.hpp"

namespace dem {
namespace {

constexpr std::uint32_t kSchema = kSnapshotSchema;  // of the checkpoint and bed payload (core/snapshot.hpp)
// The automatic step is re-evaluated on this fixed schedule of step numbers (and at each stage start), never
// at neighbour rebuilds: rebuild times depend on the rank count and on restarts, the physics must not.
constexpr std::int64_t kTimeStepInterval = 100;

struct Rank {
  MPI_Comm comm = MPI_COMM_WORLD;
  int rank = 0, size = 1;
  bool root() const { return rank == 0; }
};

// The deck and every fragment it includes: a checkpoint is refused if any of them changed.
std::uint64_t deck_hash(const SimulationSpec& spec) {
  std::uint64_t h = fnv1a64(spec.deck_text.data(), spec.deck_text.size());
  for (const SimulationSpec::Included& f : spec.included) h = fnv1a64(f.text.data(), f.text.size(), h);
  return h;
}

// Rank 0 reads a checkpoint-format file (a checkpoint or a bed) and every rank gets its payload; an error
// message instead when it cannot be used.
std::optional<std::vector<std::uint8_t>> broadcast_checkpoint(const Rank& R, const std::string& path, std::uint64_t hash,
                                                              std::string& error) {
  std::vector<std::uint8_t> payload;
  std::int64_t ok = 1;
  if (R.root()) {
    try {
      payload = read_checkpoint(path, kSchema, hash).payload;
    } catch (const std::exception& e) {
      error = e.what();
      ok = 0;
    }
  }
  MPI_Bcast(&ok, 1, MPI_INT64_T, 0, R.comm);
  if (!ok) return std::nullopt;
  std::uint64_t n = payload.size();
  MPI_Bcast(&n, 1, MPI_UINT64_T, 0, R.comm);
  payload.resize(n);
  MPI_Bcast(payload.data(), static_cast<int>(n), MPI_BYTE, 0, R.comm);
  return payload;
}

// Sums per-rank exact partial sums over ranks, exactly: the same bits on any number of ranks.
std::vector<double> exact_sum(const Rank& r, const std::vector<FixedSum>& local) {
  std::vector<std::int64_t> q(2 * local.size()), g(2 * local.size());
  for (std::size_t k = 0; k < local.size(); ++k) { q[2 * k] = local[k].hi; q[2 * k + 1] = local[k].lo; }
  MPI_Allreduce(q.data(), g.data(), static_cast<int>(q.size()), MPI_INT64_T, MPI_SUM, r.comm);
  std::vector<double> out(local.size());
  for (std::size_t k = 0; k < local.size(); ++k) {
    FixedSum t{g[2 * k], g[2 * k + 1]};
    t.normalize();
    out[k] = t.value();
  }
  return out;
}

FixedSum plus(FixedSum a, const FixedSum& b) { return a += b; }

// This rank's shares: kinetic, strain of contacts, strain of bonds, gravity work, total wall work, friction,
// viscous, local damping, bonds released.
std::vector<FixedSum> energy_shares(System& sys) {
  sys.refresh_ghosts_now();  // a pair across ranks then has the bits of the one-rank run (energy.cpp)
  const EnergyFixed e = sys.energy_fixed();
  FixedSum walls;
  for (const FixedSum& w : e.acc.wall_work) walls += w;
  return {plus(e.kinetic_translation, e.kinetic_rotation), e.strain_contacts, e.strain_bonds, e.acc.gravity_work, walls,
          e.acc.friction, e.acc.viscous, e.acc.local_damping, e.acc.bond_released};
}

// Every rank's list, concatenated in rank order (each rank gets the same vector).
std::vector<std::uint64_t> gather_all(const Rank& r, const std::vector<std::uint64_t>& mine) {
  const int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(r.size)), offsets(static_cast<std::size_t>(r.size), 0);
  MPI_Allgather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, r.comm);
  for (std::size_t k = 1; k < counts.size(); ++k) offsets[k] = offsets[k - 1] + counts[k - 1];
  std::vector<std::uint64_t> all(static_cast<std::size_t>(offsets.back() + counts.back()));
  MPI_Allgatherv(mine.data(), n, MPI_UINT64_T, all.data(), counts.data(), offsets.data(), MPI_UINT64_T, r.comm);
  return all;
}

std::int64_t sum_int(const Rank& r, std::int64_t v) {
  std::int64_t g = 0;
  MPI_Allreduce(&v, &g, 1, MPI_INT64_T, MPI_SUM, r.comm);
  return g;
}

// The canonical snapshot on rank 0 (empty elsewhere).
Snapshot gather_canonical(const Rank& r, const System& sys) {
  const std::vector<std::uint8_t> mine = serialize(extract_local(sys));
  int n = static_cast<int>(mine.size());
  std::vector<int> counts(static_cast<std::size_t>(r.size)), displ(static_cast<std::size_t>(r.size));
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, r.comm);
  std::vector<std::uint8_t> all;
  if (r.root()) {
    int total = 0;
    for (int k = 0; k < r.size; ++k) { displ[static_cast<std::size_t>(k)] = total; total += counts[static_cast<std::size_t>(k)]; }
    all.resize(static_cast<std::size_t>(total));
  }
  MPI_Gatherv(mine.data(), n, MPI_BYTE, all.data(), counts.data(), displ.data(), MPI_BYTE, 0, r.comm);
  if (!r.root()) return {};
  std::vector<Snapshot> shares;
  for (int k = 0; k < r.size; ++k)
    shares.push_back(deserialize(std::vector<std::uint8_t>(all.begin() + displ[static_cast<std::size_t>(k)],
                                                           all.begin() + displ[static_cast<std::size_t>(k)] + counts[static_cast<std::size_t>(k)])));
  return merge_snapshots(shares);
}

struct DomainX {
  double lo, hi;
};

DomainX domain_x(const System& all) {
  DomainX d{1e300, -1e300};
  for (std::size_t i = 0; i < all.particles.size(); ++i) {
    d.lo = std::min(d.lo, all.particles.x[i].x - all.particles.radius[i]);
    d.hi = std::max(d.hi, all.particles.x[i].x + all.particles.radius[i]);
  }
  for (const Wall& w : all.walls)
    for (const Vec3& v : w.vertices()) { d.lo = std::min(d.lo, v.x); d.hi = std::max(d.hi, v.x); }
  return d;
}

PartitionMethod method_of(const SimulationSpec& spec, const std::string& override_name) {
  if (override_name == "metis") return PartitionMethod::Metis;
  if (override_name == "balanced") return PartitionMethod::ContiguousBalanced;
  if (override_name == "equal_slabs") return PartitionMethod::EqualSlabs;
  switch (spec.parallel.partition) {
    case PartitionKind::Metis: return PartitionMethod::Metis;
    case PartitionKind::Balanced: return PartitionMethod::ContiguousBalanced;
    case PartitionKind::EqualSlabs: break;
  }
  return PartitionMethod::EqualSlabs;
}

// Slab costs measured from the present state: balls + live contacts + bonds per slab, and what crosses.
void measure_slabs(const Rank& r, const System& sys, const SlabLayout& l, std::vector<double>& w, std::vector<double>& cut) {
  std::vector<std::int64_t> wl(static_cast<std::size_t>(l.nslabs), 0), cl(static_cast<std::size_t>(std::max(1, l.nslabs - 1)), 0);
  const Particles& p = sys.particles;
  for (std::size_t i = 0; i < p.n_owned; ++i) wl[static_cast<std::size_t>(l.slab_of(p.x[i].x))] += 1;
  auto add_pair = [&](std::uint32_t a, std::uint32_t b) {
    if (a >= p.n_owned) return;
    const int sa = l.slab_of(p.x[a].x), sb = l.slab_of(p.x[b].x);
    wl[static_cast<std::size_t>(sa)] += 1;
    for (int s = std::min(sa, sb); s < std::max(sa, sb); ++s) cl[static_cast<std::size_t>(s)] += 1;
  };
  const BallPairs& bp = sys.ball_pairs();
  for (std::size_t k = 0; k < bp.size(); ++k)
    if (bp.state[k].active()) add_pair(bp.a[k], bp.b[k]);
  const Bonds& b = sys.bonds();
  for (std::size_t k = 0; k < b.size(); ++k) add_pair(b.a[k], b.b[k]);
  std::vector<std::int64_t> wg(wl.size()), cg(cl.size());
  MPI_Allreduce(wl.data(), wg.data(), static_cast<int>(wl.size()), MPI_INT64_T, MPI_SUM, r.comm);
  MPI_Allreduce(cl.data(), cg.data(), static_cast<int>(cl.size()), MPI_INT64_T, MPI_SUM, r.comm);
  w.assign(wg.begin(), wg.end());
  cut.assign(cg.begin(), cg.begin() + std::max(0, l.nslabs - 1));
}

class Series {
 public:
  // The deck's [[measurement_sphere]] tables join the scenario's derived quantities; the per-ball stress they
  // need is computed only on the steps that end on a row.
  void open(const Rank& r, const SimulationSpec& spec, const std::string& path, System& sys, bool restart,
            const std::vector<SeriesQuantity>& extra, const std::vector<DerivedQuantity>& derived) {
    path_ = path;
    extra_ = extra;
    derived_ = derived;
    for (DerivedQuantity& q : measurement_sphere_series(spec)) derived_.push_back(std::move(q));
    for (DerivedQuantity& q : servo_wall_series(sys)) derived_.push_back(std::move(q));  // wall.<servo>.servo_offset
    if (path.empty()) return;
    for (const DerivedQuantity& q : derived_)
      if (q.needs_ball_stress && spec.output.every > 0) sys.set_ball_stress_every(spec.output.every);
    names_.clear();
    for (const Wall& w : sys.walls)
      for (const char* c : {"fx", "fy", "fz", "moment"}) names_.push_back({"wall." + w.name() + "." + c, c[0] == 'm' ? "N m" : "N"});
    for (const char* e : {"kinetic", "kinetic_per_particle", "strain_contacts", "strain_bonds", "gravity_work", "wall_work", "friction",
                          "viscous", "local_damping", "bond_released", "energy_imbalance"})
      names_.push_back({std::string("energy.") + e, "J"});
    for (const Wall& w : sys.walls) names_.push_back({"work." + w.name(), "J"});
    names_.push_back({"contacts", "1"});
    names_.push_back({"intact_bonds", "1"});
    names_.push_back({"balls", "1"});  // falls when balls leave the [domain]
    for (const SeriesQuantity& q : extra_) names_.push_back({q.name, q.units});
    for (const DerivedQuantity& q : derived_)
      for (std::size_t k = 0; k < q.names.size(); ++k) names_.push_back({q.names[k], q.units[k]});
    if (!r.root()) return;
    file_ = std::make_unique<TimeSeriesFile>(restart ? TimeSeriesFile::reopen(path, spec.deck_text, sys.time())
                                                     : TimeSeriesFile::create(path, spec.deck_text, DEM_VERSION));
    for (const auto& [n, u] : names_) file_->add_column(n, u);
  }
  bool enabled() const { return !path_.empty(); }
  void append(const Rank& r, const SimulationSpec& spec, System& sys, double mech0) {
    if (!enabled()) return;
    std::vector<FixedSum> all;
    for (std::size_t w = 0; w < sys.walls.size(); ++w) {
      const FixedVec3 f = sys.wall_force_fixed(w);
      all.insert(all.end(), {f.x, f.y, f.z, FixedSum{}});  // the moment about the axis is taken after the sums
    }
    const std::vector<FixedSum> energies = energy_shares(sys);
    all.insert(all.end(), energies.begin(), energies.end());
    for (std::size_t w = 0; w < sys.walls.size(); ++w) {
      const FixedVec3 m = sys.wall_moment_fixed(w);
      all.insert(all.end(), {m.x, m.y, m.z});
    }
    const EnergyFixed ef = sys.energy_fixed();
    all.insert(all.end(), ef.acc.wall_work.begin(), ef.acc.wall_work.end());
    const std::size_t xo = all.size();
    for (const SeriesQuantity& q : extra_) all.push_back(q.share(sys));
    const std::size_t dq = all.size();
    for (const DerivedQuantity& q : derived_) {
      const std::vector<FixedSum> sh = q.shares(sys);
      if (sh.size() != q.sums) throw std::logic_error("a derived time-series quantity returned the wrong number of sums");
      all.insert(all.end(), sh.begin(), sh.end());
    }
    const std::vector<double> g = exact_sum(r, all);
    std::int64_t contacts = 0, bonds = 0;
    const Particles& p = sys.particles;
    for (std::size_t k = 0; k < sys.ball_pairs().size(); ++k) contacts += sys.ball_pairs().state[k].active() && sys.ball_pairs().a[k] < p.n_owned;
    for (const ContactState& s : sys.wall_pairs().state) contacts += s.active();
    for (std::size_t k = 0; k < sys.bonds().size(); ++k) bonds += sys.bonds().a[k] < p.n_owned;
    for (std::size_t k = 0; k < sys.ball_pairs().size(); ++k)
      bonds += (sys.ball_pairs().state[k].flags & kContactBonded) && sys.ball_pairs().a[k] < p.n_owned;
    contacts = sum_int(r, contacts);
    bonds = sum_int(r, bonds);
    const std::int64_t nballs = sum_int(r, static_cast<std::int64_t>(p.n_owned));
    if (!r.root()) return;
    const std::size_t nw = sys.walls.size();
    std::vector<double> row;
    const std::size_t eo = 4 * nw, mo = eo + energies.size(), wo = mo + 3 * nw;
    for (std::size_t w = 0; w < nw; ++w) {
      WallLoad l{{g[4 * w], g[4 * w + 1], g[4 * w + 2]}, {g[mo + 3 * w], g[mo + 3 * w + 1], g[mo + 3 * w + 2]}};
      row.insert(row.end(), {l.force.x, l.force.y, l.force.z, l.moment_about(spec.output.moment_point, spec.output.moment_axis)});
    }
    const double kin = g[eo], sc = g[eo + 1], sb = g[eo + 2], grav = g[eo + 3], ww = g[eo + 4];
    const double fr = g[eo + 5], vi = g[eo + 6], lo = g[eo + 7], br = g[eo + 8];
    row.insert(row.end(), {kin, nballs > 0 ? kin / double(nballs) : 0.0, sc, sb, grav, ww, fr, vi, lo, br,
                           kin + sc + sb + fr + vi + lo + br - grav - ww - mech0});
    for (std::size_t w = 0; w < nw; ++w) row.push_back(g[wo + w]);
    row.push_back(double(contacts));
    row.push_back(double(bonds));
    row.push_back(double(nballs));
    for (std::size_t k = 0; k < extra_.size(); ++k) row.push_back(g[xo + k]);
    for (std::size_t k = 0, o = dq; k < derived_.size(); o += derived_[k].sums, ++k) {
      const std::vector<double> cols = derived_[k].derive(std::vector<double>(g.begin() + static_cast<std::ptrdiff_t>(o),
                                                                              g.begin() + static_cast<std::ptrdiff_t>(o + derived_[k].sums)));
      if (cols.size() != derived_[k].names.size()) throw std::logic_error("a derived time-series quantity returned the wrong number of columns");
      row.insert(row.end(), cols.begin(), cols.end());
    }
    file_->append(sys.time(), row);
    file_->flush();
  }

 private:
  std::string path_;
  std::vector<std::pair<std::string, std::string>> names_;
  std::unique_ptr<TimeSeriesFile> file_;
  std::vector<SeriesQuantity> extra_;
  std::vector<DerivedQuantity> derived_;
};

double mechanical_energy(const Rank& r, System& sys) {
  const std::vector<double> e = exact_sum(r, energy_shares(sys));
  return e[0] + e[1] + e[2];
}

}  // namespace

int run_parallel(const SimulationSpec& spec, const RunOptions& opt, std::ostream& out, const std::vector<SeriesQuantity>& extra,
                 const std::vector<DerivedQuantity>& derived) {
  Rank R;
  MPI_Comm_rank(R.comm, &R.rank);
  MPI_Comm_size(R.comm, &R.size);
  auto say = [&](const std::string& s) { if (R.root() && !opt.quiet) { out << s; out.flush(); } };
  auto fail = [&](const std::string& s) { if (R.root()) fmt::print(stderr, "{}: {}\n", spec.deck_path, s); return 2; };

  if (!opt.stop_after_stage.empty() &&
      std::none_of(spec.stages.begin(), spec.stages.end(), [&](const StageSpec& st) { return st.name == opt.stop_after_stage; }))
    return fail(fmt::format("--stop-after-stage: the deck has no stage named \"{}\"", opt.stop_after_stage));
  // Every rank places the same balls (deterministic), then keeps its own.
  System all(spec);
  if (const std::string err = populate(all, spec); !err.empty()) return fail(err);
  double rmax = 0.0;
  for (double r : all.particles.radius) rmax = std::max(rmax, r);
  const double halo = 2.0 * rmax + 2.0 * spec.skin + spec.bonds.install_gap;
  const DomainX dx = domain_x(all);
  SlabLayout layout;
  layout.x0 = dx.lo;
  layout.nslabs = std::max(1, static_cast<int>(std::floor((dx.hi - dx.lo) / halo)));
  layout.width = (dx.hi - dx.lo) / layout.nslabs;
  if (R.size > layout.nslabs)
    return fail(fmt::format("{} ranks asked, but the domain ({:.3f} m along x) holds only {} slabs of the interaction range "
                            "{:.4f} m: run on at most {} ranks", R.size, dx.hi - dx.lo, layout.nslabs, halo, layout.nslabs));
  {
    std::vector<double> w(static_cast<std::size_t>(layout.nslabs), 0.0), cut(static_cast<std::size_t>(std::max(0, layout.nslabs - 1)), 1.0);
    for (const Vec3& x : all.particles.x) w[static_cast<std::size_t>(layout.slab_of(x.x))] += 1.0;
    layout.owner = partition_slabs(w, cut, R.size, method_of(spec, opt.partition));
  }

  System sys(spec);
  std::size_t stage_index = 0;
  bool restarted = false;
  bool stage_entered = false;  // the stage's start (damping, bonds, step) has been applied
  PeakWatch watch;             // [stage.end_after_peak] of the present stage
  RestWatch rest;              // [stage.end_at_rest] of the present stage
  if (!opt.bed.empty() && spec.bed.after_stage.empty())
    return fail("--bed: the deck has no [bed] section saying after which stage the bed is prepared");
  // A run starts from a checkpoint (--restart), from a prepared bed ([bed] file, when it exists), or from the
  // deck's fills.
  const std::string bed_file = opt.bed.empty() ? spec.bed.file : opt.bed;
  std::int64_t bed_exists = R.root() && !bed_file.empty() && opt.restart.empty() && std::filesystem::exists(bed_file);
  MPI_Bcast(&bed_exists, 1, MPI_INT64_T, 0, R.comm);
  bool from_bed = false;
  if (!opt.restart.empty() || bed_exists) {
    std::string error;
    const std::optional<std::vector<std::uint8_t>> loaded =
        bed_exists ? broadcast_checkpoint(R, bed_file, spec.bed.identity, error)
                   : broadcast_checkpoint(R, opt.restart, deck_hash(spec), error);
    if (!loaded && bed_exists)
      return fail(fmt::format("cannot start from the bed file: {} (a bed file is valid only for the soil, bin and "
                              "preparation of {} it was made from; delete it to prepare the bed again)", error,
                              spec.bed.source));
    if (!loaded) return fail(fmt::format("cannot restart: {}", error));
    const std::vector<std::uint8_t>& payload = *loaded;
    from_bed = bed_exists;
    ByteReader rd(payload);
    stage_index = static_cast<std::size_t>(rd.get<std::uint64_t>());
    stage_entered = rd.get<std::uint8_t>() != 0;
    const std::vector<std::uint8_t> state = rd.get_vector<std::uint8_t>();
    if (rd.remaining() >= sizeof(double)) watch.peak = rd.get<double>();  // absent from bed files and older checkpoints
    if (rd.remaining() >= sizeof(double)) rest.since = rd.get<double>();
    const Snapshot snap = deserialize(state);
    restore_snapshot(sys, snap, [&](const Vec3& x) { return layout.rank_of(x.x) == R.rank; });
    if (from_bed) {
      // A run from a bed starts its energy book-keeping and bond counts there.
      sys.fixed_accumulators() = FixedAccumulators{};
      sys.fixed_accumulators().wall_work.assign(sys.walls.size(), FixedSum{});
      sys.mutable_counters().broken_parallel = sys.mutable_counters().broken_contact = 0;
    } else if (!R.root()) {
      // The snapshot's totals are global; each rank keeps partial sums, so rank 0 alone carries them on.
      sys.fixed_accumulators() = FixedAccumulators{};
      sys.fixed_accumulators().wall_work.assign(sys.walls.size(), FixedSum{});
      sys.mutable_counters().broken_parallel = sys.mutable_counters().broken_contact = 0;
    }
    restarted = !from_bed;
  } else {
    for (std::size_t i = 0; i < all.particles.size(); ++i)
      if (layout.rank_of(all.particles.x[i].x) == R.rank) {
        const Particles& p = all.particles;
        add_particle_record(sys.particles, {p.gid[i], p.x[i], p.v[i], p.w[i], p.v_prev[i], p.w_prev[i], p.radius[i],
                                            p.mass[i], p.inertia[i], p.material[i], p.flags[i]});
      }
  }
  all = System(SimulationSpec{});  // free

  SlabExchange ex(R.comm, layout, halo);
  sys.set_exchange(&ex);
  sys.invalidate_neighbors();
  say(fmt::format("dem {}: {} ({} balls, {} walls) on {} rank{}, {} slabs of {:.4f} m\n", DEM_VERSION,
                  spec.title.empty() ? spec.deck_path : spec.title, sum_int(R, std::int64_t(sys.particles.n_owned)),
                  sys.walls.size(), R.size, R.size > 1 ? "s" : "", layout.nslabs, layout.width));

  if (spec.tine && !restarted) {
    // The tine must not start inside the soil: checked on the balls the run really starts with (a bed file's
    // included), not only on the deck's fills.
    for (Wall& w : sys.walls) w.set_time(sys.time());
    const std::string problem = tine_overlap_problem(sys);
    std::int64_t bad = problem.empty() ? 0 : 1, any = 0;
    MPI_Allreduce(&bad, &any, 1, MPI_INT64_T, MPI_MAX, R.comm);
    if (any) {
      if (!problem.empty()) fmt::print(stderr, "{}: {}\n", spec.deck_path, problem);
      return 2;
    }
  }
  if (from_bed)
    say(fmt::format("starting from the prepared bed {} (t = {:.4f} s, after stage {})\n", bed_file, sys.time(), spec.bed.after_stage));
  auto choose_dt = [&]() { return spec.time.automatic ? spec.time.safety * sys.critical_time_step() : spec.time.step; };
  Series series;
  series.open(R, spec, opt.output.empty() ? spec.output.file : opt.output, sys, restarted, extra, derived);
  // Particle snapshots (parallel/particle_snapshots.hpp): rank 0 writes the gathered canonical state.
  const SnapshotSchedule snap_plan{opt.snapshots.empty() ? spec.output.snapshot_file : opt.snapshots, spec.output.snapshot_every};
  std::optional<ParticleSnapshotFile> snap_file;
  if (R.root() && snap_plan.enabled()) {
    std::ostringstream resolved;
    print_resolved_deck(spec, resolved);
    snap_file.emplace(restarted ? ParticleSnapshotFile::reopen(snap_plan.file, spec.deck_text, resolved.str(), sys.counters().steps)
                                : ParticleSnapshotFile::create(snap_plan.file, spec.deck_text, resolved.str(), DEM_VERSION));
  }
  auto write_snapshot = [&](const char* label, const std::string& stage_name) {
    if (!snap_plan.enabled()) return;
    const Snapshot canon = gather_canonical(R, sys);
    if (R.root()) snap_file->append(canon, label, stage_name);
  };
  const std::int64_t ck_every = opt.checkpoint_every >= 0 ? opt.checkpoint_every : spec.output.checkpoint_every;
  const std::string ck_dir = opt.checkpoint_dir.empty() ? spec.output.checkpoint_dir : opt.checkpoint_dir;
  auto write_ck = [&](bool entered) {
    const Snapshot canon = gather_canonical(R, sys);
    if (!R.root()) return;
    std::filesystem::create_directories(ck_dir);
    ByteWriter w;
    w.put<std::uint64_t>(stage_index);
    w.put<std::uint8_t>(entered ? 1 : 0);
    w.put_vector(serialize(canon));
    w.put<double>(watch.peak);
    w.put<double>(rest.since);
    write_checkpoint(checkpoint_name(ck_dir, "dem", sys.counters().steps),
                     {kSchema, deck_hash(spec), sys.counters().steps, sys.time()}, w.bytes());
    prune_checkpoints(ck_dir, "dem", static_cast<int>(spec.output.checkpoint_keep));
  };

  double mech0 = 0.0;
  std::vector<double> stage_end(spec.stages.size());
  for (std::size_t k = 0; k < spec.stages.size(); ++k) stage_end[k] = (k ? stage_end[k - 1] : 0.0) + spec.stages[k].duration;
  const auto t_start = std::chrono::steady_clock::now();
  auto last_ck = t_start;
  const std::int64_t step0 = sys.counters().steps;
  std::int64_t rebuilds_seen = sys.counters().rebuilds;
  const std::int64_t rebuilds0 = rebuilds_seen;
  std::int64_t rebalances = 0;
  std::int64_t lost = 0;  // balls deleted for leaving the domain, in this run (since its restart)
  // DEM_KILL_AT_STEP=N makes rank 0 kill itself with SIGKILL after step N: how the tests prove that a run
  // killed between checkpoints resumes with no gap and no duplicate row.
  const char* kill_env = std::getenv("DEM_KILL_AT_STEP");
  const std::int64_t kill_at_step = kill_env ? std::atoll(kill_env) : 0;

  if (!restarted) {
    sys.set_dt(choose_dt());
    mech0 = mechanical_energy(R, sys);
  } else {
    mech0 = 0.0;  // the imbalance column of a restarted run is relative to its restart point
  }
  try {
    if (!restarted && series.enabled()) series.append(R, spec, sys, mech0);
    bool done = opt.steps >= 0 && sys.counters().steps >= opt.steps;
    for (; stage_index < spec.stages.size() && !done; ++stage_index) {
      const StageSpec& stage = spec.stages[stage_index];
      sys.set_damping(stage.damping ? *stage.damping : spec.damping);
      // Both set again at every stage start (a restart too): nothing to store.
      sys.set_ball_friction(stage.ball_friction);
      sys.set_wall_friction(stage.wall_friction);
      // walls_off holds from its stage on: derived from the stage index, so a restart needs nothing stored.
      for (std::size_t w = 0; w < sys.walls.size(); ++w) {
        bool off = false;
        for (std::size_t k = 0; k <= stage_index; ++k)
          off = off || std::count(spec.stages[k].walls_off.begin(), spec.stages[k].walls_off.end(), sys.walls[w].name()) > 0;
        sys.set_wall_enabled(w, !off);
      }
      if (!(restarted && stage_entered)) {
        if (stage.remove_above) {
          // The removed balls take their kinetic and strain energy with them: the balance's baseline drops by it.
          const double before = mechanical_energy(R, sys);
          const std::int64_t gone = sum_int(R, static_cast<std::int64_t>(sys.remove_balls_above(*stage.remove_above)));
          sys.ensure_neighbors();
          mech0 += mechanical_energy(R, sys) - before;
          say(fmt::format("stage {}: removed {} balls above z = {} m, {} left\n", stage.name, gone, *stage.remove_above,
                          sum_int(R, static_cast<std::int64_t>(sys.particles.n_owned))));
        }
        if (stage.scale_density) {
          // Every rank reads the same exact total, so every rank scales by the same bits. The kinetic energy and
          // the gravity baseline change with the masses: the balance's baseline moves by it, as for remove_above.
          const DensityScalingSpec& ds = *stage.scale_density;
          const double mass = exact_sum(R, {sys.owned_mass_in_box(ds.min, ds.max)})[0];
          const Vec3 e = ds.max - ds.min;
          const double measured = mass / (e.x * e.y * e.z);
          if (!(mass > 0.0))
            return fail(fmt::format("stage {}: scale_density: no ball has its centre in the box", stage.name));
          const double before = mechanical_energy(R, sys);
          sys.scale_masses(ds.bulk_density / measured);
          mech0 += mechanical_energy(R, sys) - before;
          say(fmt::format("stage {}: bulk density {:.2f} kg/m3 in the box (target {}): ball masses scaled by {:.6f}\n",
                          stage.name, measured, ds.bulk_density, ds.bulk_density / measured));
        }
        if (stage.install_bonds) {
          const std::int64_t made = sum_int(R, static_cast<std::int64_t>(sys.install_bonds()));
          say(fmt::format("stage {}: installed {} bonds\n", stage.name, made));
        }
        if (stage.reset_wall_work) sys.reset_wall_work();
        watch = PeakWatch{};
        rest = RestWatch{};
        sys.set_dt(choose_dt());
        write_snapshot("stage_start", stage.name);
      }
      restarted = false;
      say(fmt::format("stage {}: until t = {:.4f} s, dt = {:.3e} s\n", stage.name, stage_end[stage_index], sys.dt()));
      std::vector<std::size_t> watched;  // walls of [stage.end_after_peak]
      if (stage.end_after_peak)
        for (const std::string& name : stage.end_after_peak->walls)
          for (std::size_t w = 0; w < sys.walls.size(); ++w)
            if (sys.walls[w].name() == name) watched.push_back(w);
      const double stage_start = stage_end[stage_index] - stage.duration;
      while (sys.time() + 0.5 * sys.dt() < stage_end[stage_index]) {
        if (spec.domain) {
          // A ball whose centre left the domain in the last step is deleted before the next, at the same step on
          // any rank count. It takes its kinetic energy and its contacts' and bonds' strain with it: the balance's
          // baseline drops by that (measured as the rows measure, before the deletion), as for remove_above.
          const std::vector<GlobalId> mine = sys.owned_gids_outside(spec.domain->min, spec.domain->max);
          if (sum_int(R, static_cast<std::int64_t>(mine.size())) > 0) {
            std::vector<GlobalId> gone = gather_all(R, mine);
            std::sort(gone.begin(), gone.end());
            sys.refresh_ghosts_now();
            const EnergyFixed e = sys.energy_fixed(&gone);
            const std::vector<double> g = exact_sum(R, {plus(e.kinetic_translation, e.kinetic_rotation), e.strain_contacts, e.strain_bonds});
            mech0 -= g[0] + g[1] + g[2];
            lost += static_cast<std::int64_t>(gone.size());
            sys.remove_balls(std::move(gone));
          }
        }
        sys.step();
        const std::int64_t s = sys.counters().steps;
        if (spec.time.automatic && s % kTimeStepInterval == 0) sys.set_dt(choose_dt());
        if (series.enabled() && spec.output.every > 0 && s % spec.output.every == 0) series.append(R, spec, sys, mech0);
        if (stage.end_after_peak && s % spec.output.every == 0) {
          const EndAfterPeakSpec& rule = *stage.end_after_peak;
          FixedSum f;
          for (const std::size_t w : watched) {
            const FixedVec3 fw = sys.wall_force_fixed(w);
            f += rule.component == 0 ? fw.x : rule.component == 1 ? fw.y : fw.z;
          }
          const double force = exact_sum(R, {f})[0];  // the same bits on every rank: one decision
          if (watch.update(rule, sys.time() - stage_start, force)) {
            say(fmt::format("stage {}: ended at t = {:.4f} s, the watched force fell to {:.4g} N from its peak {:.4g} N "
                            "(end_after_peak, drop {})\n", stage.name, sys.time(), std::abs(force), watch.peak, rule.drop));
            break;
          }
        }
        if (stage.end_at_rest && s % spec.output.every == 0) {
          // Energies (as the rows take them: ghosts refreshed, so a pair across ranks has the one-rank bits) and
          // the started servo walls' loads, summed exactly: the same bits on every rank count, one decision.
          const EndAtRestSpec& rule = *stage.end_at_rest;
          const std::vector<FixedSum> e = energy_shares(sys);  // kinetic, contact strain, bond strain, ...
          std::vector<FixedSum> sums{e[0], plus(e[1], e[2])};
          std::vector<std::size_t> servos;
          for (std::size_t w = 0; w < sys.walls.size(); ++w) {
            const ServoSpec& sv = sys.walls[w].spec().servo;
            if (!sv.enabled || sys.time() < sv.start) continue;
            servos.push_back(w);
            const FixedVec3 f = sys.wall_force_fixed(w);
            sums.insert(sums.end(), {f.x, f.y, f.z});
          }
          const std::vector<double> v = exact_sum(R, sums);
          double worst = 0.0;  // the largest servo error, as a fraction of its target
          for (std::size_t k = 0; k < servos.size(); ++k) {
            const ServoSpec& sv = sys.walls[servos[k]].spec().servo;
            const double load = -dot(Vec3{v[2 + 3 * k], v[3 + 3 * k], v[4 + 3 * k]}, sv.direction);
            const double target = servo_target(sv, sys.time());
            const double err = std::abs(load - target);
            worst = std::max(worst, target != 0.0 ? err / std::abs(target) : (err > 0.0 ? HUGE_VAL : 0.0));
          }
          if (rest.update(rule, sys.time() - stage_start, assembly_at_rest(rule, v[0], v[1], worst))) {
            say(fmt::format("stage {}: at rest at t = {:.4f} s (kinetic / strain energy {:.3g}, servo loads within {:.3g} % "
                            "of their targets, since t = {:.4f} s): skipped to the stage's end, t = {:.4f} s (end_at_rest)\n",
                            stage.name, sys.time(), v[1] > 0.0 ? v[0] / v[1] : HUGE_VAL, 100.0 * worst, stage_start + rest.since,
                            stage_end[stage_index]));
            sys.set_time(stage_end[stage_index]);
            break;
          }
        }
        if (snap_plan.periodic_due(s)) write_snapshot("periodic", stage.name);
        if (sys.counters().rebuilds != rebuilds_seen) {
          rebuilds_seen = sys.counters().rebuilds;
          if (R.size > 1 && spec.parallel.rebalance_every > 0 && rebuilds_seen % spec.parallel.rebalance_every == 0) {
            std::vector<double> w, cut;
            measure_slabs(R, sys, ex.layout(), w, cut);
            const PartitionQuality q = evaluate_partition(ex.layout().owner, w, cut, R.size);
            if (q.imbalance > spec.parallel.rebalance_threshold) {
              SlabLayout l = ex.layout();
              l.owner = partition_slabs(w, cut, R.size, method_of(spec, opt.partition));
              ex.set_layout(l);
              sys.invalidate_neighbors();  // the next step migrates to the new owners
              ++rebalances;
            }
          }
        }
        bool ck = ck_every > 0 && s % ck_every == 0;
        if (spec.output.checkpoint_minutes > 0.0) {
          std::int64_t due = R.root() && std::chrono::duration<double>(std::chrono::steady_clock::now() - last_ck).count() >
                                             60.0 * spec.output.checkpoint_minutes;
          MPI_Bcast(&due, 1, MPI_INT64_T, 0, R.comm);
          ck = ck || due;
        }
        if (ck) { write_ck(true); last_ck = std::chrono::steady_clock::now(); }
        if (spec.output.print_every > 0 && s % spec.output.print_every == 0) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
          const double rate = double(s - step0) / std::max(el, 1e-9);
          const double remaining = (stage_end.back() - sys.time()) / sys.dt() / std::max(rate, 1e-9);
          // One line per report (ranks' stdout reaches mpirun through a pty, so rewriting a line in place
          // would garble logs): simulated time, steps per second, time left for the whole run.
          say(fmt::format("  t = {:.4f} s  {:.0f} steps/s  ETA {:.0f} s\n", sys.time(), rate, remaining));
        }
        if (opt.digest_every > 0 && s % opt.digest_every == 0) {
          const Snapshot canon = gather_canonical(R, sys);
          if (R.root()) { out << "digest-at " << s << " " << digest(canon) << "\n"; out.flush(); }
        }
        if (kill_at_step > 0 && s == kill_at_step && R.root()) std::raise(SIGKILL);  // test hook, see README
        if (opt.steps >= 0 && s >= opt.steps) { done = true; break; }
      }
      write_snapshot(done ? "run_end" : "stage_end", stage.name);
      if (done) break;
      if (!bed_file.empty() && !from_bed && stage.name == spec.bed.after_stage) {
        const Snapshot canon = gather_canonical(R, sys);
        if (R.root()) {
          const std::filesystem::path parent = std::filesystem::path(bed_file).parent_path();
          if (!parent.empty()) std::filesystem::create_directories(parent);
          ByteWriter w;
          w.put<std::uint64_t>(stage_index + 1);  // a run from the bed enters the next stage
          w.put<std::uint8_t>(0);
          w.put_vector(serialize(canon));
          write_checkpoint(bed_file, {kSchema, spec.bed.identity, sys.counters().steps, sys.time()}, w.bytes());
        }
        say(fmt::format("stage {}: bed saved to {} (runs of decks with this bed start from it)\n", stage.name, bed_file));
        // As a run that starts from the bed file does: the book-keeping of what follows starts here, so the two
        // runs continue with the same state, bit for bit.
        sys.fixed_accumulators() = FixedAccumulators{};
        sys.fixed_accumulators().wall_work.assign(sys.walls.size(), FixedSum{});
        sys.mutable_counters().broken_parallel = sys.mutable_counters().broken_contact = 0;
        mech0 = mechanical_energy(R, sys);
      }
      if (!opt.stop_after_stage.empty() && stage.name == opt.stop_after_stage) {
        ++stage_index;  // the checkpoint resumes with the start of the next stage
        write_ck(false);
        say(fmt::format("stopped after stage {}: checkpoint {}\n", stage.name, checkpoint_name(ck_dir, "dem", sys.counters().steps)));
        --stage_index;
        break;
      }
    }
  } catch (const std::exception& e) {
    fmt::print(stderr, "dem: error on rank {}: {}\n", R.rank, e.what());
    MPI_Abort(R.comm, 1);  // ends every rank: never a hang
  }

  const std::vector<double> es = exact_sum(R, energy_shares(sys));
  const std::vector<double> tot{es[0], es[1] + es[2], es[3], es[4], es[5] + es[6] + es[7] + es[8]};
  const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  const std::int64_t nballs = sum_int(R, std::int64_t(sys.particles.n_owned));
  const std::int64_t nbonds = sum_int(R, [&] { std::int64_t c = 0; for (std::size_t k = 0; k < sys.bonds().size(); ++k) c += sys.bonds().a[k] < sys.particles.n_owned; return c; }());
  const std::int64_t nbroken = sum_int(R, sys.counters().broken_parallel + sys.counters().broken_contact);
  say(fmt::format("end: t = {:.5f} s, {} steps, {} intact parallel bonds, {} broken\n", sys.time(), sys.counters().steps, nbonds,
                  nbroken));
  say(fmt::format("energy: kinetic {:.4e}  stored {:.4e}  gravity work {:.4e}  wall work {:.4e}  dissipated {:.4e} J\n", tot[0],
                  tot[1], tot[2], tot[3], tot[4]));
  if (!restarted || true) {
    const double imbalance = tot[0] + tot[1] + tot[4] - tot[2] - tot[3] - mech0;
    const double scale = std::abs(tot[2]) + std::abs(tot[3]) + std::abs(mech0);
    say(fmt::format("        imbalance {:.3e} J ({:.3f} % of the work)\n", imbalance, scale > 0 ? 100 * imbalance / scale : 0.0));
  }
  {
    std::vector<double> w, cut;
    measure_slabs(R, sys, ex.layout(), w, cut);
    const PartitionQuality q = evaluate_partition(ex.layout().owner, w, cut, R.size);
    say(fmt::format("balance: imbalance {:.3f} (max/mean block cost), {:.0f} interactions cut by rank boundaries, "
                    "{} re-partitions\n", q.imbalance, q.cut_weight, rebalances));
  }
  if (spec.domain)
    say(fmt::format("domain: {} balls left the domain and were deleted in this run\n", lost));
  const std::int64_t migrated = sum_int(R, ex.migrated());
  const std::int64_t ghosts = sum_int(R, static_cast<std::int64_t>(ex.ghosts()));
  say(fmt::format("parallel: {} balls migrated between ranks, {} ghosts ({:.1f} % of the balls)\n", migrated, ghosts,
                  100.0 * double(ghosts) / std::max<double>(1.0, double(nballs))));
  say(fmt::format("timing: {:.2f} s wall, {:.1f} ns per particle-step per rank, communication {:.1f} % on rank 0, {} rebuilds\n",
                  el, el * 1e9 * R.size / std::max(1.0, double(sys.counters().steps - step0) * double(nballs)),
                  100.0 * ex.comm_seconds() / std::max(el, 1e-9), sys.counters().rebuilds));
  {
    const RebuildCauses& c = sys.rebuild_causes();
    say(fmt::format("rebuilds: one every {:.1f} steps; asked for by ball motion {}, wall motion {}, invalid lists {} (summed over ranks)\n",
                    double(sys.counters().steps - step0) / std::max<double>(1.0, double(sys.counters().rebuilds - rebuilds0)),
                    sum_int(R, c.ball_motion), sum_int(R, c.wall_motion), sum_int(R, c.invalidated)));
  }
  if (opt.digest) {
    const Snapshot canon = gather_canonical(R, sys);
    if (R.root()) { out << "digest " << digest(canon) << "\n"; out.flush(); }
  }
  return 0;
}

}  // namespace dem
