#pragma once
// Energy book-keeping (issue item 11). Accumulators grow every step; stored energies are state functions.
// Balance: d(kinetic + strain) + friction + damping + bond_released = gravity_work + sum(wall_work).
#include <vector>

#include "core/fixed_sum.hpp"

namespace dem {

struct EnergyAccumulators {
  double gravity_work = 0.0;    // work of the body force on the balls
  std::vector<double> wall_work;  // work done by each wall on the balls
  double friction = 0.0;        // dissipated by Coulomb slip (A.7.11)
  double viscous = 0.0;         // dissipated by contact dashpots (A.6.8)
  double local_damping = 0.0;   // dissipated by local damping (A.6.3)
  double bond_released = 0.0;   // strain energy a bond held when it broke
};

// The same accumulators as exact, order-independent sums (fixed_sum.hpp), as the engine keeps them.
struct FixedAccumulators {
  FixedSum gravity_work;
  std::vector<FixedSum> wall_work;
  FixedSum friction, viscous, local_damping, bond_released;
  EnergyAccumulators value() const {
    EnergyAccumulators a;
    a.gravity_work = gravity_work.value();
    for (const FixedSum& w : wall_work) a.wall_work.push_back(w.value());
    a.friction = friction.value();
    a.viscous = viscous.value();
    a.local_damping = local_damping.value();
    a.bond_released = bond_released.value();
    return a;
  }
};

// This rank's share of the energies as exact sums, for reductions over ranks.
struct EnergyFixed {
  FixedSum kinetic_translation, kinetic_rotation, strain_contacts, strain_bonds;
  FixedAccumulators acc;
};

struct EnergyReport {
  double kinetic_translation = 0.0, kinetic_rotation = 0.0;
  double strain_contacts = 0.0, strain_bonds = 0.0;
  EnergyAccumulators acc;
  double kinetic() const { return kinetic_translation + kinetic_rotation; }
  double stored() const { return strain_contacts + strain_bonds; }
  double wall_work_total() const {
    double s = 0.0;
    for (double w : acc.wall_work) s += w;
    return s;
  }
  double dissipated() const { return acc.friction + acc.viscous + acc.local_damping + acc.bond_released; }
  double input() const { return acc.gravity_work + wall_work_total(); }
  // Energy not accounted for: (E_kin + E_stored + dissipated) - input; zero for a perfect integrator.
  double imbalance(double initial_mechanical) const { return kinetic() + stored() + dissipated() - input() - initial_mechanical; }
};

}  // namespace dem
