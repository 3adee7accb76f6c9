#include "core/particles.hpp"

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
  for_each_field([&](std::string_view, auto& vec) {
    auto old = vec;
    for (std::size_t k = 0; k < new_order.size(); ++k) vec[k] = old[new_order[k]];
  });
}

}  // namespace dem
