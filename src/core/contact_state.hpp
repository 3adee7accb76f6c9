#pragma once
// Per-contact and per-bond state, kept apart from the pair parameters (material tables).
// Every pair is stored with the lower global id as entity A, so that two ranks that both compute a pair get
// identical bits; swapping A and B would negate every stored vector, and no code ever does it.
#include <cstdint>

#include "core/particles.hpp"
#include "core/vec3.hpp"

namespace dem {

enum ContactFlag : std::uint8_t {
  kContactBonded = 1u << 0,  // intact contact bond (A.7.3): tension allowed, slip off
  kSliding = 1u << 1,        // Coulomb limit reached this step (A.7.11)
};

struct ContactState {
  Vec3 shear_force{};  // F^s acting on B (A.3.15)
  Vec3 normal_old{};   // contact normal of the previous step, for (A.3.7); zero marks a new contact
  Vec3 rolling_moment{};  // M_r acting on B, in the contact plane (core/rolling_resistance.hpp); zero when mu_r = 0
  std::uint8_t flags = 0;
  bool was_touching() const { return !is_zero(normal_old); }  // touched at the step before
  bool active() const { return flags != 0 || was_touching(); }
};

// Parallel bond (A.7.12-A.7.21): force and moment acting on B, incremental.
struct ParallelBondState {
  double normal_force = 0.0;  // F-bar^n along n, compression positive (A.7.18)
  Vec3 shear_force{};         // F-bar^s (A.7.19)
  double twist_moment = 0.0;  // M-bar^n about n (A.7.20)
  Vec3 bend_moment{};         // M-bar^s (A.7.21)
  Vec3 normal_old{};          // zero marks a new bond
};

struct PairKey {
  GlobalId lo = 0, hi = 0;
  friend constexpr bool operator<(const PairKey& a, const PairKey& b) {
    return a.lo < b.lo || (a.lo == b.lo && a.hi < b.hi);
  }
  friend constexpr bool operator==(const PairKey& a, const PairKey& b) = default;
};

}  // namespace dem
