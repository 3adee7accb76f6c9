#pragma once
// Small helpers shared by the physics tests (tests/test_contact_laws.cpp, test_damping.cpp, test_energy.cpp,
// test_walls_motion.cpp, test_bonds.cpp, test_timestep.cpp). Not a test executable itself.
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
