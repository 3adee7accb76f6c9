#pragma once
// Places the balls a spec describes: explicit [[particle]] entries, then [[fill]] regions.
#include <string>

#include "core/spec.hpp"
#include "core/system.hpp"

namespace dem {

// Returns an empty string on success, else "key: reason" (a fill that cannot hold its count).
std::string populate(System& sys, const SimulationSpec& spec);

// Portable uniform deviate in [0, 1) from a 64-bit Mersenne twister (the standard distributions are not
// specified bit for bit across library implementations).
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed);
  double operator()();

 private:
  std::uint64_t state_[312];
  int index_;
  std::uint64_t next();
};

}  // namespace dem
