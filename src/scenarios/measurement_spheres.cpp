// A measurement sphere as a derived time-series quantity: each rank's exact linear sums over the balls it owns
// (complete per-ball stresses: the engine computes boundary pairs on both ranks), the measures on the totals.
#include "scenarios/measurement_spheres.hpp"

#include "core/measure_sphere.hpp"
#include "core/system.hpp"

namespace dem {

std::vector<DerivedQuantity> measurement_sphere_series(const SimulationSpec& spec) {
  std::vector<DerivedQuantity> out;
  for (const MeasurementSphereSpec& ms : spec.measurement_spheres) {
    DerivedQuantity q;
    for (const ColumnName& c : sphere_column_names()) {
      q.names.push_back("sphere." + ms.name + "." + c.suffix);
      q.units.push_back(c.units);
    }
    q.sums = sphere_sum::kSize;
    const Vec3 centre = ms.center;
    const double R = ms.radius;
    q.shares = [centre, R](const System& sys) {
      std::vector<FixedSum> s(sphere_sum::kSize);
      const Particles& p = sys.particles;
      const std::vector<BallStress>* stress = sys.ball_stress_volume();
      if (stress && stress->size() < p.n_owned) stress = nullptr;  // not from this set of balls
      for (std::size_t i = 0; i < p.n_owned; ++i)
        add_ball_to_sphere(s, centre, R, p.x[i], p.v[i], p.radius[i], stress ? &(*stress)[i] : nullptr);
      return s;
    };
    q.derive = [R](const std::vector<double>& totals) { return sphere_columns(evaluate_sphere(totals, R)); };
    q.needs_ball_stress = true;
    out.push_back(std::move(q));
  }
  return out;
}

}  // namespace dem
