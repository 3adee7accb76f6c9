#pragma once
// The ball-ball pass a block of pairs at a time (ball_contacts_block.cpp): the same pair laws as the
// pair-at-a-time kernel of ball_contacts.cpp, with the same bits.
#include <cstdint>
#include <vector>

#include "core/ball_pair_law.hpp"
#include "core/system.hpp"

namespace dem {

// prefetch: ask for each pair's data ahead of its use (hints only: the bits are the same either way).
template <ContactLaw Law, bool Viscous, bool Stress, bool Bonded>
void ball_ball_block_kernel(const PairPassContext& c, BallPairs& pairs, const BondSpec& bonds, Bonds& pbonds,
                            std::vector<std::uint32_t>& broken, bool prefetch);

}  // namespace dem
