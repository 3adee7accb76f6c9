#pragma once
// Particle storage: structure of arrays, owned particles first, then ghost copies of neighbours' particles.
// One field list (for_each_field) drives permutation, packing for migration, and checkpoints.
#include <cstdint>
#include <string_view>
#include <vector>

#include "core/vec3.hpp"

namespace dem {

using GlobalId = std::uint64_t;

enum ParticleFlag : std::uint8_t {
  kFixSpin = 1u << 0,         // spin held at its current value (PFC "fix spin")
  kFixTranslation = 1u << 1,  // velocity held at its current value
};

struct Particles {
  std::vector<GlobalId> gid;
  std::vector<Vec3> x;       // position at t
  std::vector<Vec3> v;       // velocity at t - dt/2 (leap-frog, A.4.9)
  std::vector<Vec3> w;       // spin at t - dt/2 (A.4.10)
  std::vector<Vec3> v_prev;  // velocity at t - 3dt/2, for the estimate at t (eq. 3.3.5)
  std::vector<Vec3> w_prev;
  std::vector<Vec3> force;   // resultant force at t, without gravity (A.4.1)
  std::vector<Vec3> moment;  // resultant moment at t (A.4.2)
  std::vector<double> radius;
  std::vector<double> mass;
  std::vector<double> inertia;  // 2/5 m R^2 (A.4.6)
  std::vector<std::int32_t> material;
  std::vector<std::uint8_t> flags;
  std::size_t n_owned = 0;

  std::size_t size() const { return gid.size(); }

  // Calls f(name, vector) for every per-particle field, in a fixed order.
  template <class F>
  void for_each_field(F&& f) {
    f("gid", gid); f("x", x); f("v", v); f("w", w); f("v_prev", v_prev); f("w_prev", w_prev);
    f("force", force); f("moment", moment); f("radius", radius); f("mass", mass);
    f("inertia", inertia); f("material", material); f("flags", flags);
  }
  template <class F>
  void for_each_field(F&& f) const { const_cast<Particles*>(this)->for_each_field(f); }

  // Appends an owned particle at rest; mass and inertia from the density (A.4.6).
  std::size_t add(GlobalId id, const Vec3& pos, double r, double density, int mat);
  void resize(std::size_t n);
  // new_order[k] = old index of the particle that goes to slot k.
  void permute(const std::vector<std::size_t>& new_order);
};

}  // namespace dem
