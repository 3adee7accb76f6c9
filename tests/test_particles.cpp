// Particles::permute: every field follows its particle, for the staying particles in their order (migration and
// removal, done in place) and for any other order, against a brute-force copy; and the merge of the contact
// histories that come with migrated balls.
#include <catch2/catch.hpp>

#include <cstddef>
#include <vector>

#include "core/particles.hpp"
#include "core/system.hpp"
#include "physics_test_util.hpp"

namespace {

bool same(const dem::Vec3& a, const dem::Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

dem::Particles numbered(std::size_t n) {
  dem::Particles p;
  for (std::size_t i = 0; i < n; ++i) {
    const double f = static_cast<double>(i);
    p.add(100 + i, {f, 2 * f, 3 * f}, 0.01 + 1e-4 * f, 2000.0 + f, static_cast<int>(i % 3));
    p.v[i] = {f + 0.5, 0, 0};
    p.w[i] = {0, f + 0.25, 0};
    p.v_prev[i] = {0, 0, f + 0.125};
    p.w_prev[i] = {f, f, f};
    p.force[i] = {-f, 0, 0};
    p.moment[i] = {0, -f, 0};
    p.flags[i] = static_cast<std::uint8_t>(i % 4);
  }
  p.n_owned = n;
  return p;
}

// Slot k of `got` holds what slot order[k] of `before` held, in every field.
void check_moved(const dem::Particles& before, const dem::Particles& got, const std::vector<std::size_t>& order) {
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::size_t i = order[k];
    CHECK(got.gid[k] == before.gid[i]);
    CHECK(same(got.x[k], before.x[i]));
    CHECK(same(got.v[k], before.v[i]));
    CHECK(same(got.w[k], before.w[i]));
    CHECK(same(got.v_prev[k], before.v_prev[i]));
    CHECK(same(got.w_prev[k], before.w_prev[i]));
    CHECK(same(got.force[k], before.force[i]));
    CHECK(same(got.moment[k], before.moment[i]));
    CHECK(got.radius[k] == before.radius[i]);
    CHECK(got.mass[k] == before.mass[i]);
    CHECK(got.inertia[k] == before.inertia[i]);
    CHECK(got.material[k] == before.material[i]);
    CHECK(got.flags[k] == before.flags[i]);
  }
}

}  // namespace

TEST_CASE("Particles::permute moves every field with its particle", "[particles]") {
  const dem::Particles before = numbered(9);
  SECTION("the staying particles, in their order (in place)") {
    const std::vector<std::size_t> keep{0, 2, 3, 7, 8};
    dem::Particles p = before;
    p.permute(keep);
    check_moved(before, p, keep);
  }
  SECTION("none leave") {
    std::vector<std::size_t> all{0, 1, 2, 3, 4, 5, 6, 7, 8};
    dem::Particles p = before;
    p.permute(all);
    check_moved(before, p, all);
  }
  SECTION("any other order") {
    const std::vector<std::size_t> order{8, 0, 5, 5, 1};  // falling, and a slot read twice
    dem::Particles p = before;
    p.permute(order);
    check_moved(before, p, order);
  }
}


namespace {

dem::ContactState tagged(double f) {
  dem::ContactState s;
  s.shear_force = {f, 0, 0};
  s.normal_old = {0, 0, 1};
  return s;
}

}  // namespace

TEST_CASE("Histories that arrive with migrated balls merge into the sorted list, one entry per key",
          "[particles][migration]") {
  dem::System sys(dem_test::basic_spec());
  using dem::PairKey;
  sys.add_history({PairKey{1, 5}, PairKey{0, 3}}, {tagged(15), tagged(3)});  // unsorted as it arrives
  // Another sender: one key the list has (its copy stays), a new one twice (the first stays), one in between.
  sys.add_history({PairKey{0, 3}, PairKey{2, 4}, PairKey{0, 1}, PairKey{2, 4}}, {tagged(-3), tagged(24), tagged(1), tagged(-24)});
  const dem::BallPairs& p = sys.ball_pairs();
  const std::vector<PairKey> want{{0, 1}, {0, 3}, {1, 5}, {2, 4}};
  const std::vector<double> tag{1, 3, 15, 24};
  REQUIRE(p.key.size() == want.size());
  REQUIRE(p.state.size() == want.size());
  for (std::size_t k = 0; k < want.size(); ++k) {
    CHECK(p.key[k] == want[k]);
    CHECK(p.state[k].shear_force.x == tag[k]);
  }
}
