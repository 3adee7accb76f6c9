// Parallel bonds acting in parallel with the contact springs (A.7.3 text), contributions (A.7.24-A.7.27).
#include <algorithm>

#include "core/parallel_bond.hpp"
#include "core/system.hpp"

namespace dem {

void System::bond_pass() {
  if (bonds_.size() == 0 || !bond_spec_.parallel) return;
  const ParallelBondSpec& pb = *bond_spec_.parallel;
  const Vec3* x = particles.x.data();
  const Vec3* v = particles.v.data();
  const Vec3* w = particles.w.data();
  const double* R = particles.radius.data();
  Vec3* F = particles.force.data();
  Vec3* M = particles.moment.data();
  broken_.clear();
  // Stress: also accumulate each ball's sigma^(p) V_p, the force part (A.7.12) only; a template flag so that the
  // usual pass carries no trace of it.
  auto pass = [&]<bool Stress>(BallStress* S) {
    for (std::size_t k = 0; k < bonds_.size(); ++k) {
      const std::uint32_t ia = bonds_.a[k], ib = bonds_.b[k];
      ParallelBondState& s = bonds_.state[k];
      const Vec3 d = x[ib] - x[ia];
      const double dist = norm(d);
      const Vec3 n = (1.0 / dist) * d;
      const double U = R[ia] + R[ib] - dist;
      const Vec3 xc = x[ia] + (R[ia] - 0.5 * U) * n;  // (A.3.4), also across a gap
      const Vec3 ra = xc - x[ia], rb = xc - x[ib];
      const Vec3 V = (v[ib] + cross(w[ib], rb)) - (v[ia] + cross(w[ia], ra));
      const BondSection c = bond_section(R[ia], R[ib], pb.radius_multiplier);
      update_parallel_bond(s, pb, c, n, V, w[ib] - w[ia], 0.5 * (w[ia] + w[ib]), dt_);
      if (bond_breaks(s, c, pb)) {
        // Broken on the first step a stress exceeds its strength; it transmits nothing from this step on.
        if (ia < particles.n_owned) acc_.bond_released.add(bond_strain_energy(s, c, pb));
        broken_.push_back(static_cast<std::uint32_t>(k));
        continue;
      }
      const Vec3 f = s.normal_force * n + s.shear_force;  // (A.7.12)
      const Vec3 m = s.twist_moment * n + s.bend_moment;  // (A.7.13)
      F[ia] -= f;                     // (A.7.24)
      F[ib] += f;                     // (A.7.25)
      M[ia] -= cross(ra, f) + m;      // (A.7.26)
      M[ib] += cross(rb, f) + m;      // (A.7.27) as printed has -M-bar; the moment acts on B with + sign
      if constexpr (Stress) {
        add_stress(S[ia], ra, -f);
        add_stress(S[ib], rb, f);
      }
    }
  };
  if (stress_valid_) pass.template operator()<true>(ball_stress_.data());
  else pass.template operator()<false>(nullptr);
  if (!broken_.empty()) {
    for (std::uint32_t k : broken_) counters_.broken_parallel += bonds_.a[k] < particles.n_owned ? 1 : 0;  // once per bond
    // Remove broken bonds after the pass, keeping the list sorted by key.
    std::size_t out = 0, next = 0;
    for (std::size_t k = 0; k < bonds_.size(); ++k) {
      if (next < broken_.size() && broken_[next] == k) { ++next; continue; }
      bonds_.a[out] = bonds_.a[k]; bonds_.b[out] = bonds_.b[k];
      bonds_.key[out] = bonds_.key[k]; bonds_.state[out] = bonds_.state[k];
      ++out;
    }
    bonds_.a.resize(out); bonds_.b.resize(out); bonds_.key.resize(out); bonds_.state.resize(out);
  }
}

}  // namespace dem
