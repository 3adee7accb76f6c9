// The in-place density loop of a stage's scale_density (spec.hpp, DensityScalingSpec; thesis section 5.2).
#include "core/system.hpp"

namespace dem {

FixedSum System::owned_mass_in_box(const Vec3& lo, const Vec3& hi) const {
  FixedSum m;
  for (std::size_t i = 0; i < particles.n_owned; ++i) {
    const Vec3& p = particles.x[i];
    if (p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z) m.add(particles.mass[i]);
  }
  return m;
}

void System::scale_masses(double factor) {
  // Ghosts too: every rank applies the same factor to the same bits, so a ghost stays its owner's copy.
  for (std::size_t i = 0; i < particles.size(); ++i) {
    particles.mass[i] *= factor;
    particles.inertia[i] *= factor;  // 2/5 m R^2 (A.4.6) at the same radius
  }  // the dashpots' constants 2 beta sqrt(m k) (A.6.10) follow: the pass computes them from the masses
}

}  // namespace dem
