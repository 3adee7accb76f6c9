#pragma once
// Small helpers shared by the physics tests (tests/test_contact_laws.cpp, test_damping.cpp, test_energy.cpp,
// test_walls_motion.cpp, test_bonds.cpp, test_timestep.cpp, test_rolling.cpp). Not a test executable itself.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "core/spec.hpp"
#include "core/system.hpp"
#include "core/wall.hpp"

namespace dem_test {

using dem::Vec3;
constexpr double kPi = std::numbers::pi;

inline dem::MaterialSpec material(const std::string& name, double density, double kn, double ks, double mu) {
  dem::MaterialSpec m;
  m.name = name;
  m.density = density;
  m.kn = kn;
  m.ks = ks;
  m.friction = mu;
  return m;
}

// A spec with one material "a" (rho 2000, kn = ks = 1e5 N/m, mu 0.5), no gravity unless asked, skin 1 mm.
inline dem::SimulationSpec basic_spec(double kn = 1e5, double ks = 1e5, double mu = 0.5) {
  dem::SimulationSpec s;
  s.gravity = {0.0, 0.0, 0.0};
  s.skin = 0.001;
  s.materials = {material("a", 2000.0, kn, ks, mu)};
  return s;
}

inline double sphere_mass(double rho, double r) { return rho * 4.0 / 3.0 * kPi * r * r * r; }

// A rectangle with corners c +- a u +- b v (u, v orthonormal), vertices in order around the boundary.
inline dem::WallSpec rectangle_wall(const std::string& name, const Vec3& c, const Vec3& u, const Vec3& v, double a,
                                    double b, double kn, double ks, double mu) {
  dem::WallSpec w;
  w.name = name;
  w.vertices = {c - a * u - b * v, c + a * u - b * v, c + a * u + b * v, c - a * u + b * v};
  w.kn = kn;
  w.ks = ks;
  w.friction = mu;
  return w;
}

// Six walls bounding the box [lo, hi].
inline std::vector<dem::WallSpec> box_walls(const Vec3& lo, const Vec3& hi, double kn, double ks, double mu) {
  const Vec3 c = 0.5 * (lo + hi), h = 0.5 * (hi - lo);
  const Vec3 ex{1, 0, 0}, ey{0, 1, 0}, ez{0, 0, 1};
  return {
      rectangle_wall("xmin", {lo.x, c.y, c.z}, ey, ez, h.y, h.z, kn, ks, mu),
      rectangle_wall("xmax", {hi.x, c.y, c.z}, ey, ez, h.y, h.z, kn, ks, mu),
      rectangle_wall("ymin", {c.x, lo.y, c.z}, ex, ez, h.x, h.z, kn, ks, mu),
      rectangle_wall("ymax", {c.x, hi.y, c.z}, ex, ez, h.x, h.z, kn, ks, mu),
      rectangle_wall("zmin", {c.x, c.y, lo.z}, ex, ey, h.x, h.y, kn, ks, mu),
      rectangle_wall("zmax", {c.x, c.y, hi.z}, ex, ey, h.x, h.y, kn, ks, mu),
  };
}

// Sets a ball's velocity for a leap-frog start: v (t - dt/2) and v_prev (t - 3dt/2) both equal to v.
inline void set_velocity(dem::System& sys, std::size_t i, const Vec3& v) {
  sys.particles.v[i] = v;
  sys.particles.v_prev[i] = v;
}
inline void set_spin(dem::System& sys, std::size_t i, const Vec3& w) {
  sys.particles.w[i] = w;
  sys.particles.w_prev[i] = w;
}

inline double total_mechanical(const dem::System& sys) {
  const dem::EnergyReport e = sys.energy();
  return e.kinetic() + e.stored();
}

inline double rel_err(double got, double want) { return std::abs(got - want) / std::abs(want); }

// A ball (R = 10 mm, rho = 2000) released on a plane inclined by theta (a square wall rotated about y), sliding
// friction mu, rolling friction mu_r at the ball (the wall gives none). Returns the acceleration along the
// slope from the velocity change between t = 0.05 s and 0.25 s, the largest slip speed at the contact
// relative to the ball's speed over that window, the distance travelled in it and the largest speed.
struct InclineResult {
  double accel, slip_ratio, travelled, max_speed;
};
inline InclineResult incline(double theta_deg, bool fix_spin, double mu = 0.3, double mu_r = 0.0) {
  const double th = theta_deg * kPi / 180.0, R = 0.01, g = 9.81;
  const Vec3 down{std::cos(th), 0, -std::sin(th)}, up_n{std::sin(th), 0, std::cos(th)};
  dem::SimulationSpec s = basic_spec(1e5, 1e5, mu);
  s.materials[0].rolling_friction = mu_r;
  s.gravity = {0, 0, -g};
  s.damping.viscous_normal = 0.3;  // settles the start-up transients; no effect on steady rolling or sliding
  s.damping.viscous_shear = 0.3;
  s.walls.push_back(rectangle_wall("slope", {0, 0, 0}, down, {0, 1, 0}, 1.0, 0.1, 1e5, 1e5, mu));
  dem::System sys(s);
  const double m = sphere_mass(2000, R);
  const double U0 = m * g * std::cos(th) / dem::in_series(1e5, 1e5);  // start at the equilibrium overlap
  const auto a = sys.particles.add(0, -0.5 * down + (R - U0) * up_n, R, 2000, 0);
  if (fix_spin) sys.particles.flags[a] |= dem::kFixSpin;
  sys.invalidate_neighbors();
  sys.set_dt(0.05 * sys.critical_time_step());
  const auto n1 = std::int64_t(0.05 / sys.dt()), n2 = std::int64_t(0.25 / sys.dt());
  sys.run_steps(n1);
  const double v1 = dem::dot(sys.particles.v[a], down);
  const Vec3 x1 = sys.particles.x[a];
  double slip = 0.0, speed = 0.0;
  for (std::int64_t k = n1; k < n2; ++k) {
    sys.step();
    const Vec3 vc = sys.particles.v[a] + dem::cross(sys.particles.w[a], -R * up_n);  // contact point velocity
    slip = std::max(slip, dem::norm(vc));
    speed = std::max(speed, dem::norm(sys.particles.v[a]));
  }
  REQUIRE(sys.active_contacts() == 1);
  const double v2 = dem::dot(sys.particles.v[a], down);
  return {(v2 - v1) / (double(n2 - n1) * sys.dt()), speed > 0 ? slip / speed : 0.0,
          dem::norm(sys.particles.x[a] - x1), speed};
}

// A one-ball deck whose wall "lid" has a [wall.servo] with only its direction: the servo tests add the rest.
inline constexpr const char* kServoLidDeck = R"(
[simulation]
duration = 0.01
[[material]]
name = "m"
density = 2000.0
kn = 1.0e5
ks = 1.0e5
[[particle]]
position = [0.0, 0.0, 0.0]
radius = 0.01
material = "m"
[[wall]]
name = "lid"
vertices = [[-0.1, -0.1, 0.1], [0.1, -0.1, 0.1], [0.1, 0.1, 0.1], [-0.1, 0.1, 0.1]]
kn = 1.0e8
ks = 1.0e8
[wall.servo]
direction = [0.0, 0.0, -1.0]
)";

}  // namespace dem_test
