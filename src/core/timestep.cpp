// Critical time step (A.5.1-A.5.4), reduced for viscous damping (A.6.11-A.6.12).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "core/parallel_bond.hpp"
#include "core/system.hpp"

namespace dem {
namespace {

struct DofStiffness {
  Vec3 trans{}, rot{};
};

// (A.5.3)-(A.5.4) for one spring pair (kn, ks) acting at distance r from the centre along n.
void add_contact(DofStiffness& s, const Vec3& n, double kn, double ks, double r) {
  for (int c = 0; c < 3; ++c) {
    const double n2 = n[c] * n[c];
    s.trans[c] += (kn - ks) * n2 + ks;
    s.rot[c] += r * r * ks * (1.0 - n2);
  }
}

// Rolling resistance (rolling_resistance.hpp): its spring k_r acts on the two bending axes of the contact.
void add_rolling(DofStiffness& s, const Vec3& n, double kr) {
  for (int c = 0; c < 3; ++c) s.rot[c] += kr * (1.0 - n[c] * n[c]);
}

void add_bond(DofStiffness& s, const Vec3& n, const ParallelBondSpec& p, const BondSection& b, double r) {
  for (int c = 0; c < 3; ++c) {
    const double n2 = n[c] * n[c];
    s.trans[c] += b.area * ((p.kn - p.ks) * n2 + p.ks);
    s.rot[c] += b.area * r * r * p.ks * (1.0 - n2) + (b.polar * p.ks - b.inertia * p.kn) * n2 + b.inertia * p.kn;
  }
}

}  // namespace

double System::critical_time_step() {
  ensure_neighbors();
  const std::size_t n = particles.n_owned;
  std::vector<DofStiffness> k(particles.size());
  std::vector<char> touched(particles.size(), 0);
  const auto& x = particles.x;
  const auto& R = particles.radius;
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const std::uint32_t a = pairs_.a[p], b = pairs_.b[p];
    const Vec3 d = x[b] - x[a];
    const double dist = norm(d);
    const bool bonded = pairs_.state[p].flags & kContactBonded;
    if (!bonded && dist >= R[a] + R[b]) continue;
    const Vec3 nn = (1.0 / dist) * d;
    const PairParams& pp = materials_.ball_ball(particles.material[a], particles.material[b]);
    double kn = pp.kn, ks = pp.ks;
    if (law_ == ContactLaw::HertzMindlin) {
      const double U = std::max(0.0, R[a] + R[b] - dist);
      const HertzCoefficients hc = hertz_coefficients(pp.shear_modulus, pp.poisson, 2.0 * R[a] * R[b] / (R[a] + R[b]));
      kn = 1.5 * hc.normal * std::sqrt(U);  // tangent stiffness dF/dU
      ks = hc.shear * std::cbrt(hc.normal * std::sqrt(U) * U);
    }
    add_contact(k[a], nn, kn, ks, R[a]);
    add_contact(k[b], nn, kn, ks, R[b]);
    if (pp.rolling_friction > 0.0) {
      const double rbar = R[a] * R[b] / (R[a] + R[b]);
      add_rolling(k[a], nn, ks * rbar * rbar);
      add_rolling(k[b], nn, ks * rbar * rbar);
    }
    touched[a] = touched[b] = 1;
  }
  if (bond_spec_.parallel)
    for (std::size_t p = 0; p < bonds_.size(); ++p) {
      const std::uint32_t a = bonds_.a[p], b = bonds_.b[p];
      const Vec3 nn = normalized(x[b] - x[a]);
      const BondSection s = bond_section(R[a], R[b], bond_spec_.parallel->radius_multiplier);
      add_bond(k[a], nn, *bond_spec_.parallel, s, R[a]);
      add_bond(k[b], nn, *bond_spec_.parallel, s, R[b]);
      touched[a] = touched[b] = 1;
    }
  // Every ball within its radius + skin of a wall counts the wall's springs, touching or not: a wall is stiffer
  // than the balls, and a ball can reach it before the next estimate. The balls are found from the present state,
  // not from the last wall candidate list: the list's age depends on when lists were rebuilt, which differs with
  // the rank count (a re-partition rebuilds them), and the step would then too.
  if (law_ == ContactLaw::Linear) {  // Hertz walls enter through the Rayleigh bound below
    double rmax = 0.0;
    for (std::size_t i = 0; i < n; ++i) rmax = std::max(rmax, R[i]);
    std::vector<std::uint32_t> near;
    for (std::size_t iw = 0; iw < walls.size(); ++iw) {
      const Wall& w = walls[iw];
      if (!w.enabled()) continue;
      balls_near_wall(iw, rmax, near);
      for (const std::uint32_t b : near) {
        const PairParams pp = materials_.ball_wall(particles.material[b], w.spec());
        add_contact(k[b], w.normal(), pp.kn, pp.ks, R[b]);
        if (pp.rolling_friction > 0.0) add_rolling(k[b], w.normal(), pp.ks * R[b] * R[b]);
        touched[b] = 1;
      }
    }
  }
  double dt = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    const double m = particles.mass[i], I = particles.inertia[i];
    if (!touched[i]) {
      // A free ball: assume one contact with a ball of its own material, so the first impact is resolved.
      const MaterialSpec& mat = materials_.material(particles.material[i]);
      const double kn = std::max(mat.kn, mat.ks);
      if (kn > 0.0) dt = std::min(dt, std::sqrt(m / kn));
      continue;
    }
    for (int c = 0; c < 3; ++c) {
      if (k[i].trans[c] > 0.0) dt = std::min(dt, std::sqrt(m / k[i].trans[c]));  // (A.5.2)
      if (k[i].rot[c] > 0.0) dt = std::min(dt, std::sqrt(I / k[i].rot[c]));
    }
  }
  if (law_ == ContactLaw::HertzMindlin) {
    // Rayleigh-wave bound, the usual estimate for Hertzian contacts whose stiffness grows with load.
    for (std::size_t i = 0; i < n; ++i) {
      const MaterialSpec& mat = materials_.material(particles.material[i]);
      const double nu = mat.poisson;
      const double tr = std::numbers::pi * R[i] * std::sqrt(mat.density / mat.shear_modulus) / (0.1631 * nu + 0.8766);
      dt = std::min(dt, tr);
    }
  }
  // Viscous damping (A.6.11-A.6.12): with lambda = c / (2 k dt0) = beta at the critical spring,
  // dt = dt0 (sqrt(1 + lambda^2) - lambda).
  const double beta = std::max(damping_.viscous_normal, damping_.viscous_shear);
  if (beta > 0.0) dt *= std::sqrt(1.0 + beta * beta) - beta;
  if (exchange_) dt = exchange_->min_over_ranks(dt);
  return dt;
}

}  // namespace dem
