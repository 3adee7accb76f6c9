// Single-process throughput benchmark of the engine core (issue 2): a settled, polydisperse bed in a box,
// timed unbonded and with parallel bonds at every contact. Prints figures; asserts nothing.
//   bench_core [--particles N] [--steps S] [--repeats K] [--settle SECONDS] [--packing FILE] [--load FILE]
//              [--stress-every K]
// --rebuild-every K forces a neighbour-list rebuild every K steps.
// --stress-every K times the runs with the per-ball stress (measurement spheres) computed every K steps.
// --load starts from a packing a previous run wrote (id radius x y z, at rest) instead of pouring one.
#include <sys/resource.h>
#include <ctime>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fmt/format.h>
#include <string>
#include <vector>

#include "core/system.hpp"
#include "scenarios/populate.hpp"

using namespace dem;

namespace {

WallSpec rect(const std::string& name, Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  WallSpec w;
  w.name = name;
  w.vertices = {a, b, c, d};
  w.kn = w.ks = 1e8;  // bin walls, section 6.1
  w.friction = 1.0;
  return w;
}

std::vector<WallSpec> box_walls(Vec3 lo, Vec3 hi) {
  return {rect("zmin", {lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z}),
          rect("zmax", {lo.x, lo.y, hi.z}, {lo.x, hi.y, hi.z}, {hi.x, hi.y, hi.z}, {hi.x, lo.y, hi.z}),
          rect("xmin", {lo.x, lo.y, lo.z}, {lo.x, hi.y, lo.z}, {lo.x, hi.y, hi.z}, {lo.x, lo.y, hi.z}),
          rect("xmax", {hi.x, lo.y, lo.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {hi.x, hi.y, lo.z}),
          rect("ymin", {lo.x, lo.y, lo.z}, {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, lo.y, lo.z}),
          rect("ymax", {lo.x, hi.y, lo.z}, {hi.x, hi.y, lo.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z})};
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// rebuild_every > 0 forces a neighbour-list rebuild every that many steps (the plough's rate, where the moving
// tine and the fast balls beside it trigger one every few steps), to measure what a rebuild costs.
std::int64_t rebuild_every = 0;

// Process CPU time of the last time_block, ns per particle-step: on a shared machine, time-slicing with other jobs
// inflates the wall time but not this.
double last_cpu_ns = 0.0;

double cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

double time_block(System& sys, std::int64_t steps) {
  const double c0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t k = 0; k < steps; ++k) {
    if (rebuild_every > 0 && k % rebuild_every == 0) sys.invalidate_neighbors();
    sys.step();
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  last_cpu_ns = 1e9 * (cpu_seconds() - c0) / (double(steps) * double(sys.particles.size()));
  return 1e9 * s / (double(steps) * double(sys.particles.size()));
}

double touching_per_particle(const System& sys) {
  std::size_t c = 0;
  const auto& p = sys.ball_pairs();
  for (std::size_t k = 0; k < p.size(); ++k) {
    const double d = norm(sys.particles.x[p.b[k]] - sys.particles.x[p.a[k]]);
    c += d < sys.particles.radius[p.a[k]] + sys.particles.radius[p.b[k]] ? 1 : 0;
  }
  return 2.0 * double(c) / double(sys.particles.size());
}

}  // namespace

int main(int argc, char** argv) {
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::int64_t n = 100000, steps = 200, repeats = 3;
  double settle = 0.8;
  std::string packing = "bench_packing.txt", load;
  std::int64_t stress_every = 0;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--particles")) n = std::stoll(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--steps")) steps = std::stoll(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--repeats")) repeats = std::stoll(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--settle")) settle = std::stod(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--packing")) packing = argv[i + 1];
    else if (!std::strcmp(argv[i], "--load")) load = argv[i + 1];
    else if (!std::strcmp(argv[i], "--stress-every")) stress_every = std::stoll(argv[i + 1]);
    else if (!std::strcmp(argv[i], "--rebuild-every")) rebuild_every = std::stoll(argv[i + 1]);
    else { fmt::print(stderr, "bench_core: unknown option {}\n", argv[i]); return 2; }
  }
  // Thesis bed values: radii 10-15 mm, density 2960 kg/m3, kn = ks = 3.2e5 N/m, friction 1.3 (tables 5.2.1-5.4.2).
  SimulationSpec spec;
  spec.skin = 0.002;
  MaterialSpec soil{"soil", 2960.0, 3.2e5, 3.2e5, 1.3, 0.0, 0.0};
  spec.materials = {soil};
  const double lx = 2.5, ly = 1.0;
  const double pitch = 2.0 * 0.015 * 1.0001;
  const double per_layer = std::floor(lx / pitch) * std::floor(ly / pitch);
  const double lz = (std::ceil(double(n) / per_layer) + 1.0) * pitch;
  const Vec3 lo{0, 0, 0}, hi{lx, ly, lz};
  spec.walls = box_walls(lo, hi);
  spec.fills.push_back(FillSpec{lo, hi, n, 0.010, 0.015, 0, 12345});
  spec.bonds.parallel = ParallelBondSpec{5e7, 5e7, 130e3, 130e3, 0.5};  // table 5.4.2
  spec.bonds.install_gap = 0.0;

  if (!load.empty()) spec.fills.clear();
  System sys(spec);
  if (auto err = populate(sys, spec); !err.empty()) { fmt::print(stderr, "{}\n", err); return 2; }
  if (!load.empty()) {
    std::FILE* f = std::fopen(load.c_str(), "r");
    if (!f) { fmt::print(stderr, "bench_core: cannot open {}\n", load); return 2; }
    char line[256];
    unsigned long long id;
    double r, x, y, z;
    while (std::fgets(line, sizeof line, f))
      if (line[0] != '#' && std::sscanf(line, "%llu %lf %lf %lf %lf", &id, &r, &x, &y, &z) == 5)
        sys.particles.add(id - 1, {x, y, z}, r, soil.density, 0);
    std::fclose(f);
    sys.invalidate_neighbors();
    settle = 0.0;
  }
  fmt::print("bench_core: {} balls, radii [10, 15] mm, box {} x {} x {:.3f} m\n", sys.particles.size(), lx, ly, lz);
  n = static_cast<std::int64_t>(sys.particles.size());

  // Settle under gravity, then switch to viscous damping 0.5 (section 5.6). The pour uses viscous damping 0.3:
  // local damping 0.7 (section 5.2) caps every ball's acceleration at 0.3 g, and a poured bed then takes
  // seconds of simulated time to come down.
  DampingSpec settle_damping;
  settle_damping.viscous_normal = settle_damping.viscous_shear = 0.3;
  sys.set_damping(settle_damping);
  sys.set_dt(0.8 * sys.critical_time_step());
  const auto ts = std::chrono::steady_clock::now();
  std::int64_t k = 0;
  while (sys.time() < settle) {
    sys.step();
    if (++k % 500 == 0) sys.set_dt(0.8 * sys.critical_time_step());
  }
  const double settle_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - ts).count();
  if (k > 0)
    fmt::print("settled {:.2f} s simulated in {} steps, {:.1f} s wall ({:.1f} ns per particle-step), contacts per particle {:.2f}\n",
               sys.time(), sys.counters().steps, settle_s, 1e9 * settle_s / (double(k) * double(n)), touching_per_particle(sys));

  DampingSpec viscous;
  viscous.viscous_normal = 0.5;
  viscous.viscous_shear = 0.5;
  sys.set_damping(viscous);
  // Both runs use the bonded assembly's step, so the unbonded and LIGGGHTS timings use the same dt.
  {
    System probe = sys;
    probe.install_bonds();
    sys.set_dt(0.8 * probe.critical_time_step());
  }
  if (std::FILE* f = std::fopen(packing.c_str(), "w")) {
    std::fprintf(f, "# id radius x y z\n");
    for (std::size_t i = 0; i < sys.particles.size(); ++i)
      std::fprintf(f, "%llu %.9g %.9g %.9g %.9g\n", (unsigned long long)sys.particles.gid[i] + 1, sys.particles.radius[i],
                   sys.particles.x[i].x, sys.particles.x[i].y, sys.particles.x[i].z);
    std::fclose(f);
  }

  sys.set_ball_stress_every(stress_every);
  if (stress_every > 0) fmt::print("per-ball stress computed every {} steps\n", stress_every);
  const auto rebuilds0 = sys.counters().rebuilds;
  std::vector<double> unbonded, unbonded_cpu, bonded_cpu;
  for (std::int64_t r = 0; r < repeats; ++r) {
    unbonded.push_back(time_block(sys, steps));
    unbonded_cpu.push_back(last_cpu_ns);
  }
  const auto rebuilds_unbonded = sys.counters().rebuilds - rebuilds0;
  const double contacts_pp = touching_per_particle(sys);
  const double pairs_pp = double(sys.ball_pairs().size()) / double(n);

  const std::size_t bonds = sys.install_bonds();
  const auto rebuilds1 = sys.counters().rebuilds;
  std::vector<double> bonded;
  for (std::int64_t r = 0; r < repeats; ++r) {
    bonded.push_back(time_block(sys, steps));
    bonded_cpu.push_back(last_cpu_ns);
  }
  const auto rebuilds_bonded = sys.counters().rebuilds - rebuilds1;

  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  const double u = median(unbonded), b = median(bonded);
  fmt::print("dt {:.4e} s, skin {} m, {} steps x {} repeats (median)\n", sys.dt(), spec.skin, steps, repeats);
  fmt::print("contacts per particle {:.2f}, candidate pairs per particle {:.2f}, bonds per particle {:.2f}\n", contacts_pp,
             pairs_pp, 2.0 * double(bonds) / double(n));
  fmt::print("neighbour rebuilds: {} in {} unbonded steps, {} in {} bonded steps\n", rebuilds_unbonded, steps * repeats,
             rebuilds_bonded, steps * repeats);
  fmt::print("peak memory {:.0f} bytes per particle ({:.1f} MiB)\n", 1024.0 * double(ru.ru_maxrss) / double(n),
             double(ru.ru_maxrss) / 1024.0);
  fmt::print("unbonded: {:.1f} ns per particle-step\n", u);
  fmt::print("bonded:   {:.1f} ns per particle-step (bonded / unbonded = {:.2f})\n", b, b / u);
  fmt::print("cpu time: unbonded {:.1f}, bonded {:.1f} ns per particle-step\n", median(unbonded_cpu), median(bonded_cpu));
  fmt::print("packing written to {} (dt={:.6e})\n", packing, sys.dt());
  return 0;
}
