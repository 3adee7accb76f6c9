// Stored and kinetic energies as state functions (issue item 11).
#include <algorithm>
#include <cmath>
#include <vector>

#include "core/parallel_bond.hpp"
#include "core/polygon.hpp"
#include "core/rolling_resistance.hpp"
#include "core/system.hpp"

namespace dem {

EnergyReport System::energy() const {
  const EnergyFixed f = energy_fixed();
  EnergyReport e;
  e.acc = f.acc.value();
  e.kinetic_translation = f.kinetic_translation.value();
  e.kinetic_rotation = f.kinetic_rotation.value();
  e.strain_contacts = f.strain_contacts.value();
  e.strain_bonds = f.strain_bonds.value();
  return e;
}

EnergyFixed System::energy_fixed(const std::vector<GlobalId>* only) const {
  EnergyFixed e;
  e.acc = acc_;
  // With `only` (sorted gids): just those balls' kinetic energy and the strain of the contacts and bonds they are in.
  const std::vector<GlobalId>& gid = particles.gid;
  auto counted = [&](std::uint32_t i) { return !only || std::binary_search(only->begin(), only->end(), gid[i]); };
  // Exact sums over owned balls and over pairs whose entity A is owned: the same bits on any number of ranks.
  FixedSum &kt = e.kinetic_translation, &kr = e.kinetic_rotation, &sc = e.strain_contacts, &sb = e.strain_bonds;
  const std::size_t n = particles.n_owned;
  for (std::size_t i = 0; i < n; ++i) {
    if (only && !counted(static_cast<std::uint32_t>(i))) continue;
    // Mean of the two half-step energies, the leap-frog estimate at t.
    const Vec3 &v = particles.v[i], &vp = particles.v_prev[i], &w = particles.w[i], &wp = particles.w_prev[i];
    kt.add(0.25 * particles.mass[i] * (norm2(v) + norm2(vp)));
    kr.add(0.25 * particles.inertia[i] * (norm2(w) + norm2(wp)));
  }
  // The kinetic energy above is centred on the time of the last force evaluation, t = time_ - dt_ (after a
  // step, v holds v(t + dt/2), v_prev v(t - dt/2)), and so are the contact and bond histories. The strains must
  // be taken there too: with the positions at t + dt, the report mixed two times and was off by F.v dt, an
  // error of first order in omega dt. Owned balls have moved by dt v since (A.4.11). Ghost copies refreshed
  // before the force pass have not; those refreshed since (refresh_ghosts_now, or a time-step estimate after the
  // step) have, and go back the same way, so that a pair across ranks gets the bits of the one-rank run: with
  // their later positions taken as at t, the strain differed from the one-rank run's by 6e-5 of itself.
  // Walls are posed at t as well.
  const bool advanced = counters_.steps > 0;
  const std::size_t moved = exchange_ && ghosts_step_ == counters_.steps ? particles.size() : n;
  std::vector<Vec3> x(particles.x);
  std::vector<Wall> wall_at_t(walls);
  if (advanced) {
    for (std::size_t i = 0; i < moved; ++i) x[i] = particles.x[i] - dt_ * particles.v[i];
    for (Wall& w : wall_at_t) w.set_time(time_ - dt_);
  }
  const auto& R = particles.radius;
  // r_bar: the rolling radius (rolling_resistance.hpp). The rolling spring, 0.5 |M_r|^2 / (k_s r_bar^2), is
  // added only where it holds a moment, so that without rolling resistance every bit is as before.
  auto spring_energy = [&](const PairParams& pp, double U, const ContactState& s, double r_eq, double r_bar) {
    const bool rolling = s.rolling_moment.x != 0.0 || s.rolling_moment.y != 0.0 || s.rolling_moment.z != 0.0;
    if (law_ == ContactLaw::Linear) {
      double e = 0.5 * pp.kn * U * U + (pp.ks > 0 ? 0.5 * norm2(s.shear_force) / pp.ks : 0.0);
      if (rolling) e += rolling_energy(s.rolling_moment, pp.ks * r_bar * r_bar);
      return e;
    }
    const HertzCoefficients hc = hertz_coefficients(pp.shear_modulus, pp.poisson, r_eq);
    const double fn = hc.normal * std::sqrt(U) * U;
    const double ks = hc.shear * std::cbrt(fn);
    double e = 0.4 * fn * U + (ks > 0 ? 0.5 * norm2(s.shear_force) / ks : 0.0);  // integral of c U^1.5 dU = 2/5 F U
    if (rolling) e += rolling_energy(s.rolling_moment, ks * r_bar * r_bar);
    return e;
  };
  for (std::size_t p = 0; p < pairs_.size(); ++p) {
    const ContactState& s = pairs_.state[p];
    if (!s.active()) continue;
    const std::uint32_t a = pairs_.a[p], b = pairs_.b[p];
    if (a >= particles.n_owned) continue;
    if (only && !counted(a) && !counted(b)) continue;
    const double U = R[a] + R[b] - norm(x[b] - x[a]);
    const PairParams& pp = materials_.ball_ball(particles.material[a], particles.material[b]);
    if (U <= 0.0 && !(s.flags & kContactBonded)) continue;
    sc.add(spring_energy(pp, law_ == ContactLaw::Linear ? U : std::max(U, 0.0), s, 2.0 * R[a] * R[b] / (R[a] + R[b]),
                         R[a] * R[b] / (R[a] + R[b])));
  }
  for (std::size_t p = 0; p < wall_pairs_.size(); ++p) {
    const ContactState& s = wall_pairs_.state[p];
    if (!s.active()) continue;
    const std::uint32_t b = wall_pairs_.ball[p];
    if (only && !counted(b)) continue;
    const Wall& w = wall_at_t[wall_pairs_.wall[p]];
    const PolygonPoint q = w.nearest_point(x[b]);
    const double U = R[b] - q.distance;
    if (U <= 0.0) continue;
    const PairParams pp = materials_.ball_wall(particles.material[b], w.spec());
    sc.add(spring_energy(pp, U, s, R[b], R[b]));
  }
  if (bond_spec_.parallel)
    for (std::size_t p = 0; p < bonds_.size(); ++p) {
      if (bonds_.a[p] >= particles.n_owned) continue;
      if (only && !counted(bonds_.a[p]) && !counted(bonds_.b[p])) continue;
      const BondSection c = bond_section(R[bonds_.a[p]], R[bonds_.b[p]], bond_spec_.parallel->radius_multiplier);
      sb.add(bond_strain_energy(bonds_.state[p], c, *bond_spec_.parallel));
    }
  return e;
}

}  // namespace dem
