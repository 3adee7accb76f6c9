// NeighborGrid against the O(N^2) definition, and the skin guarantee that makes the list reusable.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <utility>
#include <vector>

#include "core/neighbor_grid.hpp"

using dem::CandidatePair;
using dem::NeighborGrid;
using dem::Vec3;

namespace {

using PairList = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

// The documented criterion, in the documented arithmetic order, so that the comparison can be exact.
bool within(const Vec3& a, const Vec3& b, double ra, double rb, double skin) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  const double d2 = dx * dx + dy * dy + dz * dz;
  const double cut = (ra + rb) + skin;
  return d2 < cut * cut;
}

PairList brute_force(const std::vector<Vec3>& x, const std::vector<double>& r, std::size_t n_owned, double skin) {
  PairList p;
  for (std::uint32_t i = 0; i < x.size(); ++i)
    for (std::uint32_t j = i + 1; j < x.size(); ++j)
      if ((i < n_owned || j < n_owned) && within(x[i], x[j], r[i], r[j], skin)) p.emplace_back(i, j);
  return p;
}

// Checks i < j and no duplicates, and returns the pairs sorted.
PairList normalised(const std::vector<CandidatePair>& out) {
  PairList p;
  p.reserve(out.size());
  bool ordered = true;
  for (const auto& c : out) {
    ordered = ordered && c.i < c.j;
    p.emplace_back(c.i, c.j);
  }
  REQUIRE(ordered);
  std::sort(p.begin(), p.end());
  REQUIRE(std::adjacent_find(p.begin(), p.end()) == p.end());
  return p;
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (;;) {
    const Vec3 v{g(rng), g(rng), g(rng)};
    const double n = dem::norm(v);
    if (n > 1e-6) return (1.0 / n) * v;
  }
}

struct Config {
  std::vector<Vec3> x;
  std::vector<double> r;
  std::size_t n_owned;
  double skin;
};

Config random_config(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u(rng); };
  Config c;
  const std::size_t n = 2 + std::size_t(u(rng) * 299.0);
  // Radii in a random range, from monodisperse to a 100:1 spread, at a random overall scale.
  const double scale = std::pow(10.0, uni(-3.0, 1.0));
  const double rmax = scale;
  const double rmin = u(rng) < 0.2 ? rmax : rmax * std::pow(10.0, uni(-2.0, 0.0));
  c.skin = u(rng) < 0.1 ? 0.0 : rmin * uni(0.0, 1.0);
  // Box: each side from "flat" (0 or tiny) to long, relative to the radius, so the grid sees slabs, rods and blocks.
  double side[3];
  for (double& s : side) {
    const double k = u(rng);
    s = k < 0.1 ? 0.0 : rmax * std::pow(10.0, uni(-2.0, 2.5));
  }
  const Vec3 origin{uni(-100.0, 100.0) * scale, uni(-100.0, 100.0) * scale, uni(-100.0, 100.0) * scale};
  const bool clustered = u(rng) < 0.2;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 p{origin.x + side[0] * u(rng), origin.y + side[1] * u(rng), origin.z + side[2] * u(rng)};
    // Occasional far outliers make a huge bounding box with few particles (the cell-count cap).
    if (clustered && u(rng) < 0.05) p += Vec3{uni(-1e4, 1e4) * rmax, uni(-1e4, 1e4) * rmax, 0.0};
    c.x.push_back(p);
    c.r.push_back(uni(rmin, rmax));
  }
  // Some exact duplicates and exactly touching pairs: boundary cases of the strict test.
  if (n > 4 && u(rng) < 0.3) {
    c.x[1] = c.x[0];
    c.x[3] = c.x[2] + Vec3{c.r[2] + c.r[3] + c.skin, 0.0, 0.0};
  }
  c.n_owned = u(rng) < 0.5 ? n : std::size_t(u(rng) * double(n + 1));
  return c;
}

}  // namespace

TEST_CASE("NeighborGrid: trivial inputs", "[neighbor_grid]") {
  NeighborGrid g;
  std::vector<CandidatePair> out{{0, 1}};
  g.build({}, {}, 0, 0.1, out);
  CHECK(out.empty());
  g.build({Vec3{0, 0, 0}}, {1.0}, 1, 0.1, out);
  CHECK(out.empty());
  // Exactly at the cut-off is excluded (strict), just inside is included.
  g.build({Vec3{0, 0, 0}, Vec3{3.0, 0, 0}}, {1.0, 1.0}, 2, 1.0, out);
  CHECK(out.empty());
  g.build({Vec3{0, 0, 0}, Vec3{std::nextafter(3.0, 0.0), 0, 0}}, {1.0, 1.0}, 2, 1.0, out);
  REQUIRE(out.size() == 1);
  CHECK((out[0].i == 0 && out[0].j == 1));
  // Two ghosts never pair; ghost with owned does.
  const std::vector<Vec3> x{{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  g.build(x, {0.6, 0.6, 0.6}, 1, 0.0, out);
  REQUIRE(out.size() == 1);
  CHECK((out[0].i == 0 && out[0].j == 1));
  g.build(x, {0.6, 0.6, 0.6}, 0, 0.0, out);
  CHECK(out.empty());
  // All at one point, zero radii, zero skin: nothing can satisfy d^2 < 0.
  g.build(x, {0.0, 0.0, 0.0}, 3, 0.0, out);
  CHECK(out.empty());
  // Bad input.
  CHECK_THROWS(g.build(x, {1.0, 1.0}, 3, 0.1, out));
  CHECK_THROWS(g.build(x, {1.0, 1.0, 1.0}, 4, 0.1, out));
  CHECK_THROWS(g.build(x, {1.0, 1.0, 1.0}, 3, -0.1, out));
  CHECK_THROWS(g.build(x, {1.0, -1.0, 1.0}, 3, 0.1, out));
  CHECK_THROWS(g.build({{0, 0, 0}, {NAN, 0, 0}}, {1.0, 1.0}, 2, 0.1, out));
}

TEST_CASE("NeighborGrid: random configurations match brute force; skin guarantee holds", "[neighbor_grid]") {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  NeighborGrid grid;  // one object for all cases: buffer reuse across sizes must not leak state
  std::vector<CandidatePair> out, again;
  std::size_t total_pairs = 0, total_touching = 0;
  for (int trial = 0; trial < 1500; ++trial) {
    const Config c = random_config(rng);
    INFO("trial " << trial << " N=" << c.x.size() << " n_owned=" << c.n_owned << " skin=" << c.skin);
    grid.build(c.x, c.r, c.n_owned, c.skin, out);
    CHECK(grid.cell_count() <= 2 * c.x.size() + 64);
    const PairList got = normalised(out);
    const PairList want = brute_force(c.x, c.r, c.n_owned, c.skin);
    REQUIRE(got == want);
    total_pairs += got.size();

    // Same input, same order.
    grid.build(c.x, c.r, c.n_owned, c.skin, again);
    REQUIRE(again.size() == out.size());
    bool same = true;
    for (std::size_t k = 0; k < out.size(); ++k) same = same && again[k].i == out[k].i && again[k].j == out[k].j;
    REQUIRE(same);

    // Skin guarantee: after moves shorter than skin/2, every touching pair was listed.
    if (c.skin > 0.0) {
      std::vector<Vec3> moved = c.x;
      for (Vec3& p : moved) p += (0.4999 * c.skin * u(rng)) * random_unit(rng);
      const PairList touching = brute_force(moved, c.r, c.n_owned, 0.0);
      total_touching += touching.size();
      std::size_t missed = 0;
      for (const auto& pr : touching) missed += !std::binary_search(got.begin(), got.end(), pr);
      REQUIRE(missed == 0);
    }
  }
  // The generator must actually produce contacts, or the comparisons above prove little.
  CHECK(total_pairs > 10000);
  CHECK(total_touching > 1000);
}

TEST_CASE("NeighborGrid: 20k particles against brute force", "[neighbor_grid]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t n = 20000;
  Config c;
  c.skin = 0.002;
  // Radii 10..15 mm in a 0.8 x 0.8 x 0.4 m box: a loose packing with many contacts per particle.
  for (std::size_t i = 0; i < n; ++i) {
    c.x.push_back(Vec3{0.8 * u(rng), 0.8 * u(rng), 0.4 * u(rng)});
    c.r.push_back(0.010 + 0.005 * u(rng));
  }
  c.n_owned = 18000;  // the last 2000 play ghosts
  NeighborGrid grid;
  std::vector<CandidatePair> out;
  grid.build(c.x, c.r, c.n_owned, c.skin, out);
  const PairList got = normalised(out);
  const PairList want = brute_force(c.x, c.r, c.n_owned, c.skin);
  CHECK(want.size() > 10000);
  REQUIRE(got == want);
}
