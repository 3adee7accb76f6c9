// Rebuild of the contact candidate lists ("virtual contacts", A.8) with contact history carried across.
#include <algorithm>
#include <numeric>
#include <stdexcept>
#include <string>

#include "core/polygon.hpp"
#include "core/system.hpp"

namespace dem {
namespace {

// Local indices sorted by global id, and the inverse map.
struct GidOrder {
  std::vector<std::uint32_t> order;  // order[r] = local index with the r-th smallest gid
  std::vector<std::uint32_t> rank;   // rank[i] = position of i in that order
  std::vector<GlobalId> sorted_gid;
  std::int64_t local_of(GlobalId g) const {
    auto it = std::lower_bound(sorted_gid.begin(), sorted_gid.end(), g);
    if (it == sorted_gid.end() || *it != g) return -1;
    return order[static_cast<std::size_t>(it - sorted_gid.begin())];
  }
};

GidOrder make_gid_order(const std::vector<GlobalId>& gid) {
  GidOrder o;
  const std::size_t n = gid.size();
  o.order.resize(n);
  std::iota(o.order.begin(), o.order.end(), 0u);
  if (!std::is_sorted(gid.begin(), gid.end()))
    std::sort(o.order.begin(), o.order.end(), [&](std::uint32_t a, std::uint32_t b) { return gid[a] < gid[b]; });
  o.rank.resize(n);
  o.sorted_gid.resize(n);
  for (std::size_t r = 0; r < n; ++r) {
    o.rank[o.order[r]] = static_cast<std::uint32_t>(r);
    o.sorted_gid[r] = gid[o.order[r]];
  }
  return o;
}

struct Box {
  Vec3 lo, hi;
};

Box wall_box(const Wall& w, double pad) {
  Box b{w.vertices()[0], w.vertices()[0]};
  for (const Vec3& v : w.vertices())
    for (int c = 0; c < 3; ++c) {
      b.lo[c] = std::min(b.lo[c], v[c]);
      b.hi[c] = std::max(b.hi[c], v[c]);
    }
  for (int c = 0; c < 3; ++c) { b.lo[c] -= pad; b.hi[c] += pad; }
  return b;
}

}  // namespace

void System::balls_near_wall(std::size_t iw, double rmax, std::vector<std::uint32_t>& near) const {
  const Wall& wall = walls[iw];
  const Box box = wall_box(wall, rmax + skin_);
  // Owned balls in storage order (a sequential pass).
  near.clear();
  for (std::uint32_t i = 0; i < particles.n_owned; ++i) {
    const Vec3& p = particles.x[i];
    if (p.x < box.lo.x || p.x > box.hi.x || p.y < box.lo.y || p.y > box.hi.y || p.z < box.lo.z || p.z > box.hi.z) continue;
    const PolygonPoint q = wall.nearest_point(p);
    if (q.distance < particles.radius[i] + skin_) near.push_back(i);
  }
}

System::RebuildCause System::needs_rebuild() const {
  // Owned balls only: ghosts are someone's owned balls, and the decision is or-ed over ranks.
  const std::size_t n = particles.n_owned;
  double d2 = 0.0;
  for (std::size_t i = 0; i < n; ++i) d2 = std::max(d2, norm2(particles.x[i] - x_at_build_[i]));
  const double ball = std::sqrt(d2);
  if (2.0 * ball > skin_) return RebuildCause::BallMotion;
  for (std::size_t w = 0; w < walls.size(); ++w)
    if (walls[w].enabled() && ball + walls[w].max_displacement_since(wall_vertices_at_build_[w]) > skin_)
      return RebuildCause::WallMotion;
  return RebuildCause::None;
}

void System::rebuild_neighbors() {
  ++counters_.rebuilds;
  const std::size_t n = particles.size();
  const std::vector<GlobalId>& gid = particles.gid;
  const GidOrder go = make_gid_order(gid);
  grid_.build(particles.x, particles.radius, particles.n_owned, skin_, candidates_);

  // Contact-bonded pairs stay in the list however far apart they move. Only install_bonds() sets the flag, and only
  // with a [bonds.contact] law, so without one the scan (a pass over every stored state) is skipped.
  for (std::size_t k = 0; bond_spec_.contact && k < pairs_.size(); ++k) {
    if (!(pairs_.state[k].flags & kContactBonded)) continue;
    const std::int64_t ia = go.local_of(pairs_.key[k].lo), ib = go.local_of(pairs_.key[k].hi);
    if (ia >= 0 && ib >= 0) candidates_.push_back({static_cast<std::uint32_t>(ia), static_cast<std::uint32_t>(ib)});
  }

  // Rows by the gid rank of the pair's lower-gid particle, each row sorted by the partner's gid (counting sort).
  // The buffers are members: a rebuild allocates nothing once it has seen the largest list.
  std::vector<std::uint32_t>& row_start = rebuild_rows_;
  row_start.assign(n + 1, 0);
  for (CandidatePair& c : candidates_) {
    if (gid[c.i] > gid[c.j]) std::swap(c.i, c.j);
    ++row_start[go.rank[c.i] + 1];
  }
  for (std::size_t r = 0; r < n; ++r) row_start[r + 1] += row_start[r];
  std::vector<std::uint32_t>& fill = rebuild_fill_;
  fill.assign(row_start.begin(), row_start.end() - 1);
  std::vector<std::uint32_t>& partner = rebuild_partner_;
  partner.resize(candidates_.size());
  for (const CandidatePair& c : candidates_) partner[fill[go.rank[c.i]]++] = c.j;

  // The new list, in key order, each pair with its state carried over from the old list (both sorted by key).
  // Every parallel bond's pair is in it, however far apart its balls have moved: the force pass computes a bond
  // with its pair's contact, so the place of a bond in the summation order is its pair's on every rank and after
  // every rebuild history. The grid finds nearly all of them; the few stretched past the skin are merged in here,
  // in the same pass (bonds_ is sorted by key too), where a partner is on this rank and one of the two is owned.
  BallPairs& fresh = pairs_spare_;
  fresh.clear();
  const std::size_t reserve = candidates_.size();  // plus the few stretched bonds, which grow it if need be
  fresh.a.reserve(reserve); fresh.b.reserve(reserve); fresh.key.reserve(reserve); fresh.state.reserve(reserve);
  std::size_t old = 0;
  auto append = [&](std::uint32_t ia, std::uint32_t ib, const PairKey& key) {
    while (old < pairs_.size() && pairs_.key[old] < key) ++old;
    fresh.a.push_back(ia);
    fresh.b.push_back(ib);
    fresh.key.push_back(key);
    fresh.state.push_back(old < pairs_.size() && pairs_.key[old] == key ? pairs_.state[old] : ContactState{});
  };
  const std::size_t nbonds = bonds_.size();
  std::size_t kb = 0;  // the next bond not yet matched, by key
  auto append_stretched = [&](std::uint32_t ia) {
    const std::int64_t ib = go.local_of(bonds_.key[kb].hi);
    const bool neither_ours = std::size_t(ia) >= particles.n_owned && std::size_t(ib) >= particles.n_owned;
    // A partner not on this rank: the bond remap below decides.
    if (ib >= 0 && !neither_ours) append(ia, static_cast<std::uint32_t>(ib), bonds_.key[kb]);
    ++kb;
  };
  for (std::size_t r = 0; r < n; ++r) {
    auto first = partner.begin() + row_start[r], last = partner.begin() + row_start[r + 1];
    std::sort(first, last, [&](std::uint32_t p, std::uint32_t q) { return gid[p] < gid[q]; });
    last = std::unique(first, last);
    const std::uint32_t ia = go.order[r];
    const GlobalId ga = gid[ia];
    while (kb < nbonds && bonds_.key[kb].lo < ga) ++kb;  // its lower ball is not on this rank
    for (auto it = first; it != last; ++it) {
      const PairKey key{ga, gid[*it]};
      while (kb < nbonds && bonds_.key[kb].lo == ga && bonds_.key[kb].hi < key.hi) append_stretched(ia);
      if (kb < nbonds && bonds_.key[kb] == key) ++kb;  // the grid found it
      append(ia, *it, key);
    }
    while (kb < nbonds && bonds_.key[kb].lo == ga) append_stretched(ia);
  }
  std::swap(pairs_, fresh);

  // Ball-wall candidates: owned balls within radius + skin of each polygon, by (wall, gid).
  double rmax = 0.0;
  for (std::size_t i = 0; i < n; ++i) rmax = std::max(rmax, particles.radius[i]);
  WallPairs wfresh;
  std::size_t wold = 0;
  std::vector<std::uint32_t> near;
  for (std::size_t iw = 0; iw < walls.size(); ++iw) {
    const Wall& wall = walls[iw];
    if (!wall.enabled()) continue;
    balls_near_wall(iw, rmax, near);
    std::sort(near.begin(), near.end(), [&](std::uint32_t a, std::uint32_t b) { return gid[a] < gid[b]; });
    for (const std::uint32_t i : near) {
      while (wold < wall_pairs_.size() &&
             (wall_pairs_.wall[wold] < iw || (wall_pairs_.wall[wold] == iw && wall_pairs_.gid[wold] < gid[i])))
        ++wold;
      const bool same = wold < wall_pairs_.size() && wall_pairs_.wall[wold] == iw && wall_pairs_.gid[wold] == gid[i];
      wfresh.ball.push_back(i);
      wfresh.wall.push_back(static_cast<std::uint32_t>(iw));
      wfresh.gid.push_back(gid[i]);
      wfresh.state.push_back(same ? wall_pairs_.state[wold] : ContactState{});
    }
  }
  wall_pairs_ = std::move(wfresh);

  // Bonds keep their state; their local indices follow the particles: those of their pair (one merge, both lists
  // sorted by key), which also links each pair to its bond (BallPairs::bond). A bond without a pair has a partner
  // that is not on this rank.
  pairs_.bond.assign(pairs_.size(), -1);
  std::size_t out = 0, kp = 0;
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    while (kp < pairs_.size() && pairs_.key[kp] < bonds_.key[k]) ++kp;
    const bool paired = kp < pairs_.size() && pairs_.key[kp] == bonds_.key[k];
    const std::int64_t ia = paired ? std::int64_t(pairs_.a[kp]) : go.local_of(bonds_.key[k].lo);
    const std::int64_t ib = paired ? std::int64_t(pairs_.b[kp]) : go.local_of(bonds_.key[k].hi);
    if (ia < 0 || ib < 0) {
      // With a parallel layer, a bond partner that is neither owned nor a ghost means the halo is too thin:
      // dropping the bond would silently lose it, so stop instead.
      const bool mine = (ia >= 0 && std::size_t(ia) < particles.n_owned) || (ib >= 0 && std::size_t(ib) < particles.n_owned);
      if (exchange_ && mine)
        throw std::runtime_error("a bond (" + std::to_string(bonds_.key[k].lo) + ", " + std::to_string(bonds_.key[k].hi) +
                                 ") is longer than the halo width; its partner is not on this rank");
      continue;
    }
    if (std::size_t(ia) >= particles.n_owned && std::size_t(ib) >= particles.n_owned) continue;
    if (!paired) throw std::logic_error("bond (" + std::to_string(bonds_.key[k].lo) + ", " + std::to_string(bonds_.key[k].hi) +
                                        ") has no pair in the neighbour list");
    pairs_.bond[kp] = static_cast<std::int32_t>(out);
    bonds_.a[out] = static_cast<std::uint32_t>(ia); bonds_.b[out] = static_cast<std::uint32_t>(ib);
    bonds_.key[out] = bonds_.key[k]; bonds_.state[out] = bonds_.state[k];
    ++out;
  }
  bonds_.a.resize(out); bonds_.b.resize(out); bonds_.key.resize(out); bonds_.state.resize(out);

  linked_bonds_ = bonds_.size();
  x_at_build_.assign(particles.x.begin(), particles.x.begin() + static_cast<std::ptrdiff_t>(n));
  wall_vertices_at_build_.resize(walls.size());
  for (std::size_t w = 0; w < walls.size(); ++w) wall_vertices_at_build_[w] = walls[w].vertices();
  lists_valid_ = true;
}

}  // namespace dem
