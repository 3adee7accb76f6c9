#pragma once
// Cell-grid contact detection with a skin ("virtual contacts", thesis A.8).
// A pair whose gap is below the skin is listed as a candidate, so the list stays valid until some particle
// has moved by skin/2 since the build: only then can a pair that was not listed come into contact.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "core/vec3.hpp"

namespace dem {

struct CandidatePair {
  std::uint32_t i, j;  // local indices, i < j
};

class NeighborGrid {
 public:
  // Writes into `out` (cleared first) every unordered pair (i, j), i < j, with
  //   dx*dx + dy*dy + dz*dz < (r_i + r_j + skin)^2,   d = x_i - x_j   (evaluated exactly in this order),
  // where at least one of i, j is < n_owned (indices >= n_owned are ghosts; ghost-ghost pairs are skipped).
  // Cost O(N). The order of `out` depends only on the input. Buffers are kept between calls, so build()
  // allocates nothing once it has seen the largest N and cell count.
  // Throws std::invalid_argument on mismatched sizes, n_owned > N, a negative or non-finite skin or radius,
  // or a non-finite coordinate.
  void build(const std::vector<Vec3>& x, const std::vector<double>& radius, std::size_t n_owned, double skin,
             std::vector<CandidatePair>& out);

  // Grid of the last build, for diagnostics and tests.
  double cell_edge() const { return h_; }
  std::size_t cell_count() const { return std::size_t(nx_) * ny_ * nz_; }

 private:
  struct Sorted {  // a particle copied into cell order: the inner loop reads these contiguously
    double x, y, z, r;
  };
  std::vector<std::uint32_t> cell_of_;     // cell index of particle i
  std::vector<std::uint32_t> cell_start_;  // particles of cell c are sorted_[cell_start_[c] .. cell_start_[c+1])
  std::vector<Sorted> sorted_;
  std::vector<std::uint32_t> sorted_id_;   // original index of sorted_[k]
  double h_ = 0.0;
  std::uint32_t nx_ = 0, ny_ = 0, nz_ = 0;
};

}  // namespace dem
