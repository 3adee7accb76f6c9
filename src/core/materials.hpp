#pragma once
// Pair parameters from per-entity material values, symmetric in the two entities.
#include <optional>
#include <vector>

#include "core/spec.hpp"

namespace dem {

struct PairParams {
  double kn = 0.0;        // K^n in series (A.7.1)
  double ks = 0.0;        // k^s in series (A.7.2)
  double friction = 0.0;  // the smaller mu (A.7.11)
  double rolling_friction = 0.0;  // the smaller mu_r (core/rolling_resistance.hpp)
  double shear_modulus = 0.0;  // mean G (A.7.6), or the ball's at a wall (A.7.9)
  double poisson = 0.0;        // mean nu (A.7.7), or the ball's at a wall (A.7.10)
};

inline double in_series(double a, double b) { return a * b / (a + b); }

class MaterialTable {
 public:
  explicit MaterialTable(const std::vector<MaterialSpec>& materials);
  const PairParams& ball_ball(int a, int b) const { return pairs_[static_cast<std::size_t>(a * n_ + b)]; }
  // A ball of material a on wall w: stiffnesses in series, friction by w's rule, the wall's mu_r or the ball's.
  PairParams ball_wall(int a, const WallSpec& w) const;
  const MaterialSpec& material(int a) const { return materials_[static_cast<std::size_t>(a)]; }
  int size() const { return n_; }

 private:
  std::vector<MaterialSpec> materials_;
  std::vector<PairParams> pairs_;
  int n_ = 0;
};

// Hertz-Mindlin (A.7.3-A.7.5): secant normal stiffness K^n = c_n sqrt(U), tangent shear k_s = c_s |F^n|^(1/3).
struct HertzCoefficients {
  double normal = 0.0, shear = 0.0;
};
HertzCoefficients hertz_coefficients(double shear_modulus, double poisson, double r_equiv);

}  // namespace dem
