#include "scenarios/populate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>
#include <fmt/format.h>

namespace dem {

// MT19937-64 (Matsumoto & Nishimura), written out so the sequence is fixed by this file alone.
Uniform::Uniform(std::uint64_t seed) : index_(312) {
  state_[0] = seed;
  for (int i = 1; i < 312; ++i)
    state_[i] = 6364136223846793005ULL * (state_[i - 1] ^ (state_[i - 1] >> 62)) + static_cast<std::uint64_t>(i);
}

std::uint64_t Uniform::next() {
  constexpr std::uint64_t upper = 0xFFFFFFFF80000000ULL, lower = 0x7FFFFFFFULL, a = 0xB5026F5AA96619E9ULL;
  if (index_ >= 312) {
    for (int i = 0; i < 312; ++i) {
      const std::uint64_t x = (state_[i] & upper) | (state_[(i + 1) % 312] & lower);
      std::uint64_t xa = x >> 1;
      if (x & 1ULL) xa ^= a;
      state_[i] = state_[(i + 156) % 312] ^ xa;
    }
    index_ = 0;
  }
  std::uint64_t y = state_[index_++];
  y ^= (y >> 29) & 0x5555555555555555ULL;
  y ^= (y << 17) & 0x71D67FFFEDA60000ULL;
  y ^= (y << 37) & 0xFFF7EEE000000000ULL;
  y ^= y >> 43;
  return y;
}

double Uniform::operator()() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

namespace {

// The lattice cell's position on the Z-order curve: the bits of ix, iy and iz interleaved (21 bits each).
std::uint64_t morton_key(std::uint64_t ix, std::uint64_t iy, std::uint64_t iz) {
  std::uint64_t key = 0;
  for (int bit = 0; bit < 21; ++bit) {
    key |= ((ix >> bit) & 1u) << (3 * bit + 0);
    key |= ((iy >> bit) & 1u) << (3 * bit + 1);
    key |= ((iz >> bit) & 1u) << (3 * bit + 2);
  }
  return key;
}

}  // namespace

std::string populate(System& sys, const SimulationSpec& spec) {
  GlobalId next_id = 0;
  for (const GlobalId g : sys.particles.gid) next_id = std::max(next_id, g + 1);
  for (const ParticleSpec& p : spec.particles) {
    const MaterialSpec& m = spec.materials[static_cast<std::size_t>(p.material)];
    const std::size_t k = sys.particles.add(next_id++, p.position, p.radius, m.density, p.material);
    sys.particles.v[k] = sys.particles.v_prev[k] = p.velocity;
    sys.particles.w[k] = sys.particles.w_prev[k] = p.spin;
    sys.particles.flags[k] = static_cast<std::uint8_t>((p.fix_spin ? kFixSpin : 0) | (p.fix_translation ? kFixTranslation : 0));
  }
  for (std::size_t f = 0; f < spec.fills.size(); ++f) {
    const FillSpec& fs = spec.fills[f];
    // A cubic lattice of pitch 2 r_max with each ball jittered inside its own cell: no initial overlaps.
    const double pitch = 2.0 * fs.radius_max * 1.0001;
    long cells[3];
    for (int c = 0; c < 3; ++c) cells[c] = static_cast<long>(std::floor((fs.max[c] - fs.min[c]) / pitch));
    const long sites = cells[0] > 0 && cells[1] > 0 && cells[2] > 0 ? cells[0] * cells[1] * cells[2] : 0;
    if (fs.count > sites)
      return fmt::format("fill[{}].count: the box holds at most {} balls of radius_max {} m on its lattice, {} asked",
                         f, sites, fs.radius_max, fs.count);
    Uniform rnd(fs.seed);
    const MaterialSpec& m = spec.materials[static_cast<std::size_t>(fs.material)];
    // Fill the lowest layers first (z outermost), so a partial fill settles as a bed; the numbering comes after.
    struct Site {
      std::uint64_t key;
      Vec3 c;
      double r;
    };
    std::vector<Site> made;
    made.reserve(static_cast<std::size_t>(fs.count));
    for (long iz = 0; iz < cells[2] && std::ssize(made) < fs.count; ++iz)
      for (long ix = 0; ix < cells[0] && std::ssize(made) < fs.count; ++ix)
        for (long iy = 0; iy < cells[1] && std::ssize(made) < fs.count; ++iy) {
          const double r = fs.radius_min + (fs.radius_max - fs.radius_min) * rnd();
          const double play = 0.5 * pitch - r;
          Vec3 c{fs.min.x + (ix + 0.5) * pitch, fs.min.y + (iy + 0.5) * pitch, fs.min.z + (iz + 0.5) * pitch};
          for (int d = 0; d < 3; ++d) c[d] += play * (2.0 * rnd() - 1.0);
          made.push_back({morton_key(static_cast<std::uint64_t>(ix), static_cast<std::uint64_t>(iy),
                                     static_cast<std::uint64_t>(iz)),
                          c, r});
        }
    if (fs.numbering == FillNumbering::Morton)  // the layer order is the order they were made in
      std::sort(made.begin(), made.end(), [](const Site& a, const Site& b) { return a.key < b.key; });
    for (const Site& site : made) sys.particles.add(next_id++, site.c, site.r, m.density, fs.material);
  }
  sys.invalidate_neighbors();
  return {};
}

}  // namespace dem
