#include "core/materials.hpp"

#include <algorithm>
#include <cmath>

namespace dem {

MaterialTable::MaterialTable(const std::vector<MaterialSpec>& materials)
    : materials_(materials), n_(static_cast<int>(materials.size())) {
  pairs_.resize(static_cast<std::size_t>(n_ * n_));
  for (int a = 0; a < n_; ++a)
    for (int b = 0; b < n_; ++b) {
      const MaterialSpec& A = materials_[static_cast<std::size_t>(a)];
      const MaterialSpec& B = materials_[static_cast<std::size_t>(b)];
      PairParams& p = pairs_[static_cast<std::size_t>(a * n_ + b)];
      p.kn = A.kn > 0 && B.kn > 0 ? in_series(A.kn, B.kn) : 0.0;  // (A.7.1)
      p.ks = A.ks > 0 && B.ks > 0 ? in_series(A.ks, B.ks) : 0.0;  // (A.7.2)
      p.friction = std::min(A.friction, B.friction);              // (A.7.11)
      p.rolling_friction = std::min(A.rolling_friction, B.rolling_friction);  // as sliding friction
      p.shear_modulus = 0.5 * (A.shear_modulus + B.shear_modulus);  // (A.7.6)
      p.poisson = 0.5 * (A.poisson + B.poisson);                    // (A.7.7)
    }
}

PairParams MaterialTable::ball_wall(int a, const WallSpec& w) const {
  const MaterialSpec& A = materials_[static_cast<std::size_t>(a)];
  PairParams p;
  p.kn = A.kn > 0 ? in_series(A.kn, w.kn) : 0.0;
  p.ks = A.ks > 0 ? in_series(A.ks, w.ks) : 0.0;
  p.friction = w.friction_rule == WallFrictionRule::Wall ? w.friction : std::min(A.friction, w.friction);
  p.rolling_friction = w.rolling_friction ? std::min(A.rolling_friction, *w.rolling_friction) : A.rolling_friction;
  p.shear_modulus = A.shear_modulus;  // (A.7.9)
  p.poisson = A.poisson;              // (A.7.10)
  return p;
}

HertzCoefficients hertz_coefficients(double G, double nu, double r_equiv) {
  HertzCoefficients c;
  c.normal = 2.0 * G * std::sqrt(2.0 * r_equiv) / (3.0 * (1.0 - nu));                  // (A.7.3)
  c.shear = 2.0 * std::cbrt(G * G * 3.0 * (1.0 - nu) * r_equiv) / (2.0 - nu);           // (A.7.4)
  return c;
}

}  // namespace dem
