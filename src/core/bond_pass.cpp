// Parallel bonds acting in parallel with the contact springs (A.7.3 text). Every bond's pair is a neighbour
// candidate (neighbor_lists.cpp keeps it in the list however far apart its balls move), and the pass over the
// pairs (ball_contacts.cpp) computes each bond with its pair's contact, from the same geometry
// (parallel_bond.hpp, A.7.12-A.7.27). Here: which bond belongs to which pair, and the removal of broken bonds.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "core/system.hpp"

namespace dem {

// BallPairs::bond from the two lists, both sorted by key: one merge.
void System::link_bonds() {
  pairs_.bond.assign(pairs_.size(), -1);
  std::size_t kp = 0;
  for (std::size_t k = 0; k < bonds_.size(); ++k) {
    while (kp < pairs_.size() && pairs_.key[kp] < bonds_.key[k]) ++kp;
    if (!(kp < pairs_.size() && pairs_.key[kp] == bonds_.key[k]))
      throw std::logic_error("bond (" + std::to_string(bonds_.key[k].lo) + ", " + std::to_string(bonds_.key[k].hi) +
                             ") has no pair in the neighbour list");
    pairs_.bond[kp] = static_cast<std::int32_t>(k);
  }
  linked_bonds_ = bonds_.size();
}

// Removes the bonds that broke in this force evaluation (broken_, ascending: the pair pass meets the bonds in
// key order), keeping the list sorted by key, and renumbers the pairs' links.
void System::remove_broken_bonds() {
  if (broken_.empty()) return;
  for (std::uint32_t k : broken_) counters_.broken_parallel += bonds_.a[k] < particles.n_owned ? 1 : 0;  // once per bond
  // Bonds before the first broken one keep their places: the compaction (a few bonds break in most steps of a
  // ploughing run, anywhere in the list) starts there.
  const std::size_t first = broken_.front();
  std::vector<std::int32_t> new_index(bonds_.size() - first);
  std::size_t out = first, next = 0;
  for (std::size_t k = first; k < bonds_.size(); ++k) {
    if (next < broken_.size() && broken_[next] == k) { ++next; new_index[k - first] = -1; continue; }
    new_index[k - first] = static_cast<std::int32_t>(out);
    bonds_.a[out] = bonds_.a[k]; bonds_.b[out] = bonds_.b[k];
    bonds_.key[out] = bonds_.key[k]; bonds_.state[out] = bonds_.state[k];
    ++out;
  }
  bonds_.a.resize(out); bonds_.b.resize(out); bonds_.key.resize(out); bonds_.state.resize(out);
  for (std::int32_t& b : pairs_.bond)
    if (b >= static_cast<std::int32_t>(first)) b = new_index[static_cast<std::size_t>(b) - first];
  linked_bonds_ = bonds_.size();
}

}  // namespace dem
