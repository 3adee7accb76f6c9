// Measurement spheres (thesis 6.2.2, E.3; core/measure_sphere.hpp) and the per-ball stress of the force pass.
//  (a) a simple-cubic bed of frictionless columns settled under gravity, with and without parallel bonds: each
//      ball's sigma_zz V_p from the engine equals the closed form from statics (the weight above and below it,
//      times the arms to the contact points), the sphere average equals the same closed form averaged by E.3.1,
//      and it is the weight of what lies above over the area, -(1 - n) rho g h, within 1 % (0.05 % seen);
//  (b) the strain-rate fit recovers an imposed affine velocity field exactly (1e-12);
//  (c) principal stresses and tau_max (E.3.3) of a rotated diagonal tensor;
//  (d) porosity: the lens volume in closed cases, and the simple-cubic packing's 1 - pi/6.
#include <catch2/catch.hpp>

#include <cmath>
#include <random>

#include "core/measure_sphere.hpp"
#include "physics_test_util.hpp"
#include "scenarios/populate.hpp"

using dem::Sym3;
using dem::Vec3;
using namespace dem_test;
namespace ss = dem::sphere_sum;

namespace {

std::vector<double> totals(const std::vector<dem::FixedSum>& s) {
  std::vector<double> t;
  for (const dem::FixedSum& f : s) t.push_back(f.value());
  return t;
}

// The sums of a sphere over every ball of a system, as the time series does on one rank.
std::vector<double> sphere_totals(const dem::System& sys, const Vec3& c, double R) {
  std::vector<dem::FixedSum> s(ss::kSize);
  const std::vector<dem::BallStress>* st = sys.ball_stress_volume();
  for (std::size_t i = 0; i < sys.particles.n_owned; ++i)
    dem::add_ball_to_sphere(s, c, R, sys.particles.x[i], sys.particles.v[i], sys.particles.radius[i], st ? &(*st)[i] : nullptr);
  return totals(s);
}

constexpr double kR = 0.01, kRho = 2000.0, kG = 9.81;
constexpr int kSide = 7, kLevels = 12;
constexpr double kPitch = 2.0 * kR * (1.0 + 1e-6);  // columns side by side, not touching

// kSide x kSide columns of kLevels balls on a frictionless floor at z = 0.
dem::System column_bed(bool bonded) {
  dem::SimulationSpec spec = basic_spec(1e5, 1e5, 0.0);
  spec.gravity = {0.0, 0.0, -kG};
  spec.damping.local = 0.7;
  spec.walls = {rectangle_wall("floor", {0.07, 0.07, 0.0}, {1, 0, 0}, {0, 1, 0}, 0.2, 0.2, 1e5, 1e5, 0.0)};
  if (bonded) {
    spec.bonds.parallel = dem::ParallelBondSpec{1e9, 1e9, 1e12, 1e12, 0.5};
    spec.bonds.install_gap = 1e-6;
  }
  dem::System sys(spec);
  dem::GlobalId id = 0;
  for (int i = 0; i < kSide; ++i)
    for (int j = 0; j < kSide; ++j)
      for (int k = 0; k < kLevels; ++k) sys.particles.add(id++, {i * kPitch, j * kPitch, kR + 2.0 * kR * k}, kR, kRho, 0);
  sys.invalidate_neighbors();
  if (bonded) sys.install_bonds();
  sys.set_dt(0.5 * sys.critical_time_step());
  sys.run_steps(6000);
  return sys;
}

// Statics of a frictionless column: the ball k levels below the top carries k m g from above and passes
// (k + 1) m g below; equal balls touch at the midpoint of their centres (A.3.4), the floor contact lies at
// (R + z) / 2 below the centre. sigma_zz V_p = sum of arm_z F_z.
double closed_form_szz_v(const dem::System& sys, std::size_t i) {
  const dem::Particles& p = sys.particles;
  const double w = p.mass[i] * kG;
  const int level = static_cast<int>(p.gid[i] % kLevels);  // 0 at the floor
  const int above = kLevels - 1 - level;
  double s = 0.0;
  if (above > 0) s += 0.5 * (p.x[i + 1].z - p.x[i].z) * (-above * w);
  const double arm_below = level > 0 ? 0.5 * (p.x[i].z - p.x[i - 1].z) : 0.5 * (kR + p.x[i].z);
  s += -arm_below * (above + 1) * w;
  return s;
}

void check_bed(bool bonded) {
  dem::System sys = column_bed(bonded);
  REQUIRE(sys.ball_stress_volume() == nullptr);  // off unless asked
  const dem::EnergyReport e = sys.energy();
  REQUIRE(e.kinetic() < 1e-12);  // at rest
  sys.request_ball_stress();
  sys.step();
  const std::vector<dem::BallStress>* st = sys.ball_stress_volume();
  REQUIRE(st != nullptr);
  const dem::Particles& p = sys.particles;
  // gids were given in column order, so index i + 1 is the ball above (no rebuild reorders owned balls here).
  for (std::size_t i = 0; i < p.n_owned; ++i) REQUIRE(p.gid[i] == i);
  double max_rel = 0.0, max_lateral = 0.0;
  for (std::size_t i = 0; i < p.n_owned; ++i) {
    const double ref = closed_form_szz_v(sys, i);
    max_rel = std::max(max_rel, std::abs((*st)[i][2] - ref) / std::abs(ref));
    for (int c : {0, 1, 3, 4, 5}) max_lateral = std::max(max_lateral, std::abs((*st)[i][static_cast<std::size_t>(c)]) / std::abs(ref));
  }
  INFO("bonded " << bonded);
  CHECK(max_rel < 1e-6);
  CHECK(max_lateral < 1e-9);

  // The sphere average (E.3.1) against the closed form averaged the same way, and against the overburden.
  const Vec3 c{3 * kPitch, 3 * kPitch, 0.12};
  const double R = 0.055;
  const std::vector<double> t = sphere_totals(sys, c, R);
  const dem::SphereMeasure m = dem::evaluate_sphere(t, R);
  double sum_ref = 0.0, sum_v = 0.0;
  int n = 0;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (norm(p.x[i] - c) < R) {
      sum_ref += closed_form_szz_v(sys, i);
      sum_v += 4.0 / 3.0 * kPi * kR * kR * kR;
      ++n;
    }
  REQUIRE(n > 80);
  CHECK(m.balls == n);
  const double ref = (1.0 - m.porosity) / sum_v * sum_ref;
  CHECK(m.stress[2] == Approx(ref).epsilon(1e-6));
  CHECK(m.stress[2] < 0.0);  // compression is negative
  const double top = kLevels * 2.0 * kR;
  const double overburden = -(1.0 - m.porosity) * kRho * kG * (top - c.z);
  CHECK(m.stress[2] == Approx(overburden).epsilon(0.01));
  CHECK(std::abs(m.stress[0]) < 1e-6 * std::abs(m.stress[2]));
  CHECK(m.principal[2] == Approx(m.stress[2]));
  CHECK(m.tau_max == Approx(-0.5 * m.stress[2]).epsilon(1e-6));
  CHECK(std::abs(m.volumetric_rate) < 1e-6);  // at rest
}

}  // namespace

TEST_CASE("per-ball and sphere stress of a settled bed equal the statics (contacts and walls)") { check_bed(false); }

TEST_CASE("per-ball and sphere stress of a settled bonded bed equal the statics (bond forces included)") { check_bed(true); }

TEST_CASE("computing the per-ball stress does not change the motion") {
  auto make = [] {
    dem::SimulationSpec spec = basic_spec();
    spec.gravity = {0.0, 0.0, -9.81};
    spec.walls = box_walls({0, 0, 0}, {0.1, 0.1, 0.2}, 1e5, 1e5, 0.3);
    spec.fills.push_back(dem::FillSpec{{0, 0, 0}, {0.1, 0.1, 0.2}, 150, 0.004, 0.006, 0, 7});
    spec.damping.viscous_normal = 0.3;
    return spec;
  };
  const dem::SimulationSpec spec = make();
  dem::System a(spec), b(spec);
  REQUIRE(dem::populate(a, spec).empty());
  REQUIRE(dem::populate(b, spec).empty());
  a.set_dt(0.8 * a.critical_time_step());
  b.set_dt(a.dt());
  b.set_ball_stress_every(1);
  a.run_steps(1500);
  b.run_steps(1500);
  REQUIRE(b.ball_stress_volume() != nullptr);
  REQUIRE(a.ball_stress_volume() == nullptr);
  bool same = a.particles.size() == b.particles.size();
  for (std::size_t i = 0; same && i < a.particles.size(); ++i)
    same = a.particles.x[i].x == b.particles.x[i].x && a.particles.x[i].y == b.particles.x[i].y &&
           a.particles.x[i].z == b.particles.x[i].z && a.particles.w[i].x == b.particles.w[i].x;
  CHECK(same);
}

TEST_CASE("the strain-rate fit recovers an affine velocity field exactly") {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 c{1.3, -0.4, 2.0};
  const double R = 0.1;
  double G[3][3];
  for (auto& row : G)
    for (double& g : row) g = 5.0 * u(rng);
  const Vec3 v0{0.3, -1.2, 0.7};
  std::vector<dem::FixedSum> s(ss::kSize);
  int n = 0;
  while (n < 300) {
    const Vec3 d{R * u(rng), R * u(rng), R * u(rng)};
    if (norm(d) >= R) continue;
    const Vec3 x = c + d;
    Vec3 v = v0;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) v[i] += G[i][j] * x[j];  // v = v0 + G x, absolute coordinates
    dem::add_ball_to_sphere(s, c, R, x, v, 0.001, nullptr);
    ++n;
  }
  const std::vector<double> t = totals(s);
  const std::array<double, 9> L = dem::fit_velocity_gradient(t[ss::kCount], {t[ss::kX], t[ss::kX + 1], t[ss::kX + 2]},
                                                             {t[ss::kV], t[ss::kV + 1], t[ss::kV + 2]},
                                                             {t[ss::kXX], t[ss::kXX + 1], t[ss::kXX + 2], t[ss::kXX + 3], t[ss::kXX + 4], t[ss::kXX + 5]},
                                                             {t[ss::kVX], t[ss::kVX + 1], t[ss::kVX + 2], t[ss::kVX + 3], t[ss::kVX + 4],
                                                              t[ss::kVX + 5], t[ss::kVX + 6], t[ss::kVX + 7], t[ss::kVX + 8]});
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) CHECK(std::abs(L[static_cast<std::size_t>(3 * i + j)] - G[i][j]) < 1e-12);
  const dem::SphereMeasure m = dem::evaluate_sphere(t, R);
  CHECK(m.balls == 300);
  CHECK(std::abs(m.strain_rate[0] - G[0][0]) < 1e-12);
  CHECK(std::abs(m.strain_rate[1] - G[1][1]) < 1e-12);
  CHECK(std::abs(m.strain_rate[2] - G[2][2]) < 1e-12);
  CHECK(std::abs(m.strain_rate[3] - 0.5 * (G[0][1] + G[1][0])) < 1e-12);
  CHECK(std::abs(m.strain_rate[4] - 0.5 * (G[0][2] + G[2][0])) < 1e-12);
  CHECK(std::abs(m.strain_rate[5] - 0.5 * (G[1][2] + G[2][1])) < 1e-12);
  CHECK(std::abs(m.volumetric_rate - (G[0][0] + G[1][1] + G[2][2])) < 1e-12);
  CHECK(std::isnan(m.stress[0]));  // no ball carried a stress: not computed, not zero
}

TEST_CASE("the strain rate is undefined for fewer than four balls or coplanar balls") {
  const Vec3 c{0, 0, 0};
  std::vector<dem::FixedSum> s(ss::kSize);
  for (const Vec3& x : {Vec3{0.01, 0, 0}, Vec3{0, 0.01, 0}, Vec3{-0.01, 0, 0}, Vec3{0, -0.01, 0}, Vec3{0.005, 0.005, 0}})
    dem::add_ball_to_sphere(s, c, 0.1, x, {1, 2, 3}, 0.001, nullptr);
  CHECK(std::isnan(dem::evaluate_sphere(totals(s), 0.1).strain_rate[0]));
  std::vector<dem::FixedSum> few(ss::kSize);
  for (const Vec3& x : {Vec3{0.01, 0, 0}, Vec3{0, 0.01, 0}, Vec3{0, 0, 0.01}})
    dem::add_ball_to_sphere(few, c, 0.1, x, {1, 2, 3}, 0.001, nullptr);
  CHECK(std::isnan(dem::evaluate_sphere(totals(few), 0.1).volumetric_rate));
}

TEST_CASE("principal stresses and the maximum shear stress (E.3.3) of a known tensor") {
  const double l1 = 3e3, l2 = -1e3, l3 = -7e3;
  // Q = Rz(0.4) Ry(-1.1) Rx(0.7); sigma = Q diag(l) Q^T.
  auto rot = [](int axis, double a) {
    std::array<std::array<double, 3>, 3> m{};
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;
    m[static_cast<std::size_t>(axis)][static_cast<std::size_t>(axis)] = 1.0;
    m[static_cast<std::size_t>(b)][static_cast<std::size_t>(b)] = std::cos(a);
    m[static_cast<std::size_t>(b)][static_cast<std::size_t>(c)] = -std::sin(a);
    m[static_cast<std::size_t>(c)][static_cast<std::size_t>(b)] = std::sin(a);
    m[static_cast<std::size_t>(c)][static_cast<std::size_t>(c)] = std::cos(a);
    return m;
  };
  auto mul = [](const auto& a, const auto& b) {
    std::array<std::array<double, 3>, 3> m{};
    for (std::size_t i = 0; i < 3; ++i)
      for (std::size_t j = 0; j < 3; ++j)
        for (std::size_t k = 0; k < 3; ++k) m[i][j] += a[i][k] * b[k][j];
    return m;
  };
  const auto Q = mul(rot(2, 0.4), mul(rot(1, -1.1), rot(0, 0.7)));
  const double l[3] = {l1, l2, l3};
  double S[3][3] = {};
  for (std::size_t i = 0; i < 3; ++i)
    for (std::size_t j = 0; j < 3; ++j)
      for (std::size_t k = 0; k < 3; ++k) S[i][j] += Q[i][k] * l[k] * Q[j][k];
  const Sym3 s{S[0][0], S[1][1], S[2][2], S[0][1], S[0][2], S[1][2]};
  const std::array<double, 3> p = dem::principal_values(s);
  CHECK(p[0] == Approx(l1).epsilon(1e-12));
  CHECK(p[1] == Approx(l2).epsilon(1e-12));
  CHECK(p[2] == Approx(l3).epsilon(1e-12));

  // Through a sphere holding one ball that carries this stress: sigma_bar = (1 - n) sigma (E.3.1, one ball).
  const double R = 0.1, r = 0.02;
  const double vp = 4.0 / 3.0 * kPi * r * r * r;
  Sym3 sv;
  for (std::size_t k = 0; k < 6; ++k) sv[k] = s[k] * vp;
  std::vector<dem::FixedSum> sums(ss::kSize);
  dem::add_ball_to_sphere(sums, {0, 0, 0}, R, {0.01, 0, 0}, {}, r, &sv);
  const dem::SphereMeasure m = dem::evaluate_sphere(totals(sums), R);
  const double solid = std::pow(r / R, 3);
  CHECK(m.porosity == Approx(1.0 - solid).epsilon(1e-14));
  CHECK(m.stress[3] == Approx(solid * s[3]).epsilon(1e-12));
  CHECK(m.principal[0] == Approx(solid * l1).epsilon(1e-12));
  CHECK(m.principal[2] == Approx(solid * l3).epsilon(1e-12));
  CHECK(m.tau_max == Approx(solid * 0.5 * (l1 - l3)).epsilon(1e-12));  // (E.3.3)
}

TEST_CASE("porosity from the exact volume the balls share with the sphere") {
  const double R = 0.1;
  // Equal spheres, each centre on the other's surface: two caps of height R/2, 5 pi R^3 / 12.
  CHECK(dem::sphere_ball_overlap_volume(R, R, R) == Approx(5.0 * kPi * R * R * R / 12.0).epsilon(1e-14));
  CHECK(dem::sphere_ball_overlap_volume(R, 0.02, R + 0.02) == 0.0);  // touching from outside
  CHECK(dem::sphere_ball_overlap_volume(R, 0.02, 0.05) == Approx(4.0 / 3.0 * kPi * 8e-6).epsilon(1e-14));
  // Continuous where the ball becomes internally tangent.
  CHECK(dem::sphere_ball_overlap_volume(R, 0.02, 0.08 + 1e-12) == Approx(4.0 / 3.0 * kPi * 8e-6).epsilon(1e-9));
  // A ball whose centre is outside adds volume but is not counted.
  std::vector<dem::FixedSum> s(ss::kSize);
  dem::add_ball_to_sphere(s, {0, 0, 0}, R, {0.0, 0.0, 0.11}, {}, 0.02, nullptr);
  CHECK(s[ss::kCount].value() == 0.0);
  CHECK(s[ss::kLensVolume].value() > 0.0);

  // A simple-cubic packing: porosity 1 - pi/6 = 0.4764; a sphere of 10 ball radii is within 1 %.
  const double r = 0.01;
  std::vector<dem::FixedSum> lattice(ss::kSize);
  for (int i = -15; i <= 15; ++i)
    for (int j = -15; j <= 15; ++j)
      for (int k = -15; k <= 15; ++k)
        dem::add_ball_to_sphere(lattice, {0.003, -0.002, 0.001}, R, {2 * r * i, 2 * r * j, 2 * r * k}, {}, r, nullptr);
  CHECK(dem::evaluate_sphere(totals(lattice), R).porosity == Approx(1.0 - kPi / 6.0).epsilon(0.01));
}
