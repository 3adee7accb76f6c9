// Removing balls (a stage's remove_above: the bed trimmed to its surface, section 5.2) and switching walls
// off (a stage's walls_off: the pre-compression lid released).
#include <algorithm>

#include "core/system.hpp"

namespace dem {

namespace {

bool outside(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return p.x < lo.x || p.x > hi.x || p.y < lo.y || p.y > hi.y || p.z < lo.z || p.z > hi.z;
}

}  // namespace

std::size_t System::remove_balls_above(double z) {
  std::vector<GlobalId> gone;
  for (std::size_t i = 0; i < particles.size(); ++i)
    if (particles.x[i].z > z) gone.push_back(particles.gid[i]);
  return remove_balls(std::move(gone));
}

std::vector<GlobalId> System::owned_gids_outside(const Vec3& lo, const Vec3& hi) const {
  std::vector<GlobalId> gone;
  for (std::size_t i = 0; i < particles.n_owned; ++i)
    if (outside(particles.x[i], lo, hi)) gone.push_back(particles.gid[i]);
  return gone;
}

// `gone` lists owned balls and ghosts alike (every rank that holds a ball sees the same position).
std::size_t System::remove_balls(std::vector<GlobalId> gone) {
  Particles& p = particles;
  std::sort(gone.begin(), gone.end());
  auto removed = [&](GlobalId g) { return std::binary_search(gone.begin(), gone.end(), g); };

  // Bonds by key: both ranks that hold a cut bond see its removed end (owned or ghost) and drop it alike.
  std::size_t out = 0;
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    if (removed(bonds_.key[k].lo) || removed(bonds_.key[k].hi)) continue;
    bonds_.a[out] = bonds_.a[k]; bonds_.b[out] = bonds_.b[k];
    bonds_.key[out] = bonds_.key[k]; bonds_.state[out] = bonds_.state[k];
    ++out;
  }
  bonds_.a.resize(out); bonds_.b.resize(out); bonds_.key.resize(out); bonds_.state.resize(out);

  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < p.n_owned; ++i)
    if (!removed(p.gid[i])) keep.push_back(i);
  const std::size_t n_removed = p.n_owned - keep.size();
  p.permute(keep);  // ghosts go too: the next rebuild makes them again
  p.resize(keep.size());
  p.n_owned = keep.size();
  lists_valid_ = false;  // the pair lists' local indices are stale; their histories are found again by gid
  return n_removed;
}

void System::set_wall_enabled(std::size_t w, bool on) {
  if (walls[w].enabled() == on) return;
  walls[w].set_enabled(on);
  lists_valid_ = false;
}

}  // namespace dem
