#include "core/particles.hpp"

#include <algorithm>
#include <numbers>

namespace dem {

std::size_t Particles::add(GlobalId id, const Vec3& pos, double r, double density, int mat) {
  const std::size_t k = size();
  resize(k + 1);
  gid[k] = id;
  x[k] = pos;
  radius[k] = r;
  mass[k] = density * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  inertia[k] = 0.4 * mass[k] * r * r;  // (A.4.6)
  material[k] = mat;
  flags[k] = 0;
  n_owned = size();
  return k;
}

void Particles::resize(std::size_t n) {
  for_each_field([n](std::string_view, auto& vec) { vec.resize(n); });
}

void Particles::permute(const std::vector<std::size_t>& new_order) {
  // The particles that stay, in their order (migration, removal): new_order rises, so new_order[k] >= k and slot k
  // is read before anything is written over it; no copy of the fields is needed.
  const bool compaction = std::adjacent_find(new_order.begin(), new_order.end(),
                                             [](std::size_t a, std::size_t b) { return b <= a; }) == new_order.end();
  for_each_field([&](std::string_view, auto& vec) {
    if (compaction) {
      for (std::size_t k = 0; k < new_order.size(); ++k) vec[k] = vec[new_order[k]];
      return;
    }
    auto old = vec;
    for (std::size_t k = 0; k < new_order.size(); ++k) vec[k] = old[new_order[k]];
  });
}

}  // namespace dem
