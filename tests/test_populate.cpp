// Fills (scenarios/populate.cpp): the lattice numbering orders of [[fill]] numbering give the same balls, and the
// Morton order numbers them along the Z-order curve of their lattice cells, checked against a bit-by-bit key.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <tuple>
#include <vector>

#include <catch2/catch.hpp>

#include "core/system.hpp"
#include "scenarios/populate.hpp"

namespace {

dem::SimulationSpec fill_spec(dem::FillNumbering numbering) {
  dem::SimulationSpec s;
  dem::MaterialSpec m;
  m.name = "sand";
  m.density = 2650.0;
  m.kn = m.ks = 1e5;
  m.friction = 0.5;
  s.materials.push_back(m);
  // 10 x 9 x 11 cells of 40 mm: not powers of two, and a partial top layer (850 of 990 sites).
  dem::FillSpec f{{0.0, 0.0, 0.0}, {0.401, 0.361, 0.441}, 850, 0.012, 0.02, 0, 5};
  f.numbering = numbering;
  s.fills.push_back(f);
  return s;
}

// Bit i of ix, iy, iz goes to bit 3i, 3i + 1, 3i + 2 of the key.
std::uint64_t interleave(std::uint64_t ix, std::uint64_t iy, std::uint64_t iz) {
  std::uint64_t key = 0;
  for (int bit = 0; bit < 21; ++bit)
    key += (((ix >> bit) & 1u) << (3 * bit)) + (((iy >> bit) & 1u) << (3 * bit + 1)) + (((iz >> bit) & 1u) << (3 * bit + 2));
  return key;
}

using Ball = std::tuple<double, double, double, double>;  // x, y, z, R

std::vector<Ball> balls_of(const dem::System& sys) {
  std::vector<Ball> out;
  for (std::size_t i = 0; i < sys.particles.size(); ++i) {
    const dem::Vec3& x = sys.particles.x[i];
    out.emplace_back(x.x, x.y, x.z, sys.particles.radius[i]);
  }
  return out;
}

}  // namespace

TEST_CASE("a Morton-numbered fill holds the layer-numbered fill's balls, numbered along the Z-order curve", "[populate]") {
  const dem::SimulationSpec layers_spec = fill_spec(dem::FillNumbering::Layers);
  const dem::SimulationSpec morton_spec = fill_spec(dem::FillNumbering::Morton);
  dem::System layers(layers_spec), morton(morton_spec);
  REQUIRE(dem::populate(layers, layers_spec).empty());
  REQUIRE(dem::populate(morton, morton_spec).empty());
  REQUIRE(layers.particles.size() == 850);
  REQUIRE(morton.particles.size() == 850);

  // The same balls, bit for bit, in another order.
  std::vector<Ball> a = balls_of(layers), b = balls_of(morton);
  CHECK(a != b);
  std::sort(a.begin(), a.end());
  std::sort(b.begin(), b.end());
  CHECK(a == b);

  // Each ball lies inside its own lattice cell (pitch 2 r_max), so its cell follows from its centre.
  const double pitch = 2.0 * 0.02 * 1.0001;
  auto cell = [&](const dem::Vec3& x, int c) { return static_cast<std::uint64_t>(std::floor(x[c] / pitch)); };
  auto key_of = [&](const dem::System& sys, std::size_t i, bool z_order) {
    const dem::Vec3& x = sys.particles.x[i];
    const std::uint64_t ix = cell(x, 0), iy = cell(x, 1), iz = cell(x, 2);
    return z_order ? interleave(ix, iy, iz) : (iz * 10 + ix) * 9 + iy;  // layers: z outermost, then x, then y
  };
  for (std::size_t i = 0; i + 1 < 850; ++i) {
    REQUIRE(morton.particles.gid[i] + 1 == morton.particles.gid[i + 1]);
    REQUIRE(layers.particles.gid[i] + 1 == layers.particles.gid[i + 1]);
    REQUIRE(key_of(morton, i, true) < key_of(morton, i + 1, true));
    REQUIRE(key_of(layers, i, false) < key_of(layers, i + 1, false));
  }
  // The layer order keeps the lowest 850 sites; so does the Morton order (the same balls, above).
  CHECK(key_of(layers, 849, false) == 849);

  // What the numbering is for: a ball's neighbour in the layer above is 90 ids away in layer order, and mostly
  // far fewer along the Z-order curve (measured over every pair of vertical lattice neighbours).
  auto median_vertical_gap = [&](const dem::System& sys) {
    std::vector<std::uint64_t> id_of_key(1u << 12, ~std::uint64_t{0});
    for (std::size_t i = 0; i < 850; ++i) {
      const dem::Vec3& x = sys.particles.x[i];
      id_of_key[(cell(x, 2) * 16 + cell(x, 0)) * 16 + cell(x, 1)] = sys.particles.gid[i];
    }
    std::vector<std::uint64_t> gaps;
    for (std::uint64_t k = 0; k + 256 < id_of_key.size(); ++k)
      if (id_of_key[k] != ~std::uint64_t{0} && id_of_key[k + 256] != ~std::uint64_t{0})
        gaps.push_back(id_of_key[k + 256] > id_of_key[k] ? id_of_key[k + 256] - id_of_key[k] : id_of_key[k] - id_of_key[k + 256]);
    std::nth_element(gaps.begin(), gaps.begin() + static_cast<std::ptrdiff_t>(gaps.size() / 2), gaps.end());
    return gaps[gaps.size() / 2];
  };
  CHECK(median_vertical_gap(layers) == 90);
  CHECK(median_vertical_gap(morton) < 45);
}
