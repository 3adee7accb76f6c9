#include "core/neighbor_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace dem {

namespace {

struct Range {
  std::uint32_t begin, end;
};

}  // namespace

void NeighborGrid::build(const std::vector<Vec3>& x, const std::vector<double>& radius, std::size_t n_owned,
                         double skin, std::vector<CandidatePair>& out) {
  out.clear();
  const std::size_t n = x.size();
  if (radius.size() != n) throw std::invalid_argument("NeighborGrid::build: x and radius differ in size");
  if (n_owned > n) throw std::invalid_argument("NeighborGrid::build: n_owned exceeds the particle count");
  if (!(skin >= 0.0) || !std::isfinite(skin)) throw std::invalid_argument("NeighborGrid::build: bad skin");
  // Indices are stored as uint32, and the cell count (<= 2N + 64) must fit as well.
  if (n > std::size_t(std::numeric_limits<std::int32_t>::max()))
    throw std::invalid_argument("NeighborGrid::build: too many particles");

  // Bounding box and largest radius; the same pass rejects NaN/inf, which would break the binning.
  Vec3 lo{0.0, 0.0, 0.0}, hi{0.0, 0.0, 0.0};
  double rmax = 0.0;
  if (n > 0) lo = hi = x[0];
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = x[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw std::invalid_argument("NeighborGrid::build: non-finite position");
    const double r = radius[i];
    if (!(r >= 0.0) || !std::isfinite(r)) throw std::invalid_argument("NeighborGrid::build: bad radius");
    lo.x = std::min(lo.x, p.x); lo.y = std::min(lo.y, p.y); lo.z = std::min(lo.z, p.z);
    hi.x = std::max(hi.x, p.x); hi.y = std::max(hi.y, p.y); hi.z = std::max(hi.z, p.z);
    rmax = std::max(rmax, r);
  }
  h_ = 0.0;
  nx_ = ny_ = nz_ = 0;
  if (n < 2 || n_owned == 0) return;
  // Every listed pair is closer than 2*rmax + skin; if that is 0 no pair can pass the strict test.
  const double h0 = 2.0 * rmax + skin;
  if (!(h0 > 0.0)) return;

  const Vec3 ext = hi - lo;
  const double emax = std::max(ext.x, std::max(ext.y, ext.z));
  if (!std::isfinite(emax)) throw std::invalid_argument("NeighborGrid::build: positions span overflows");
  // Pad the cell edge: the pair test and the binning are both rounded, and cell indices of two particles
  // closer than h0 must never differ by 2. Rounding of (x - lo) * inv_h is about 1e-16 * emax, far below this.
  double h = h0 + 1e-12 * (h0 + emax);
  // Cap the cell count at 2N + 64 so that a few particles spread over a huge box cost O(N), not O(volume).
  const double cap = 2.0 * double(n) + 64.0;
  h = std::max(h, emax / cap);  // each axis then has <= cap + 1 cells, so the product below cannot overflow
  double cx, cy, cz;
  for (;;) {
    cx = std::floor(ext.x / h) + 1.0;
    cy = std::floor(ext.y / h) + 1.0;
    cz = std::floor(ext.z / h) + 1.0;
    const double prod = cx * cy * cz;
    if (prod <= cap) break;
    // cbrt is exact when all three axes have many cells; the floor of 1.01 ends the loop when some have one.
    h *= std::max(1.01, std::cbrt(prod / cap));
  }
  h_ = h;
  nx_ = std::uint32_t(cx);
  ny_ = std::uint32_t(cy);
  nz_ = std::uint32_t(cz);
  const std::uint32_t nx = nx_, ny = ny_, nz = nz_;
  const std::size_t ncells = std::size_t(nx) * ny * nz;
  const double inv_h = 1.0 / h;

  // Bin. x - lo >= 0 exactly, so only the top end needs clamping (a monotone clamp keeps neighbours adjacent).
  cell_of_.resize(n);
  cell_start_.assign(ncells + 1, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3& p = x[i];
    const std::uint32_t ix = std::min(std::uint32_t((p.x - lo.x) * inv_h), nx - 1);
    const std::uint32_t iy = std::min(std::uint32_t((p.y - lo.y) * inv_h), ny - 1);
    const std::uint32_t iz = std::min(std::uint32_t((p.z - lo.z) * inv_h), nz - 1);
    const std::uint32_t c = ix + nx * (iy + ny * iz);
    cell_of_[i] = c;
    ++cell_start_[c];
  }
  // Counting sort: inclusive prefix sums give each cell's end; filling from the last particle backwards
  // leaves each cell's start in cell_start_ and keeps ascending particle order inside a cell (determinism).
  std::uint32_t sum = 0;
  for (std::size_t c = 0; c < ncells; ++c) {
    sum += cell_start_[c];
    cell_start_[c] = sum;
  }
  cell_start_[ncells] = sum;
  sorted_.resize(n);
  sorted_id_.resize(n);
  for (std::size_t i = n; i-- > 0;) {
    const std::uint32_t k = --cell_start_[cell_of_[i]];
    sorted_[k] = Sorted{x[i].x, x[i].y, x[i].z, radius[i]};
    sorted_id_[k] = std::uint32_t(i);
  }

  const Sorted* s = sorted_.data();
  const std::uint32_t* id = sorted_id_.data();
  const std::uint32_t* cs = cell_start_.data();
  const std::uint32_t nown = std::uint32_t(n_owned);

  // Compares particle a with particles [b0, b1). Same arithmetic order as documented in the header, and
  // symmetric in a, b (d^2 and r_a + r_b are), so the result does not depend on which one is a. A pair is written
  // either way and kept only if it counts: whether it does is close to random along the cells, and a branch on it
  // is mispredicted often. `out` is kept at least (b1 - b0) entries longer than what it holds.
  std::size_t kept = 0;
  out.resize(out.capacity());  // the last build's length: usually enough, so scan() rarely grows it
  auto scan = [&](std::uint32_t a, std::uint32_t b0, std::uint32_t b1) {
    if (kept + (b1 - b0) > out.size()) out.resize(std::max(2 * out.size(), kept + (b1 - b0) + 1024));
    CandidatePair* o = out.data();
    const Sorted pa = s[a];
    const std::uint32_t ia = id[a];
    const bool a_ghost = ia >= nown;
    for (std::uint32_t b = b0; b < b1; ++b) {
      const double dx = pa.x - s[b].x;
      const double dy = pa.y - s[b].y;
      const double dz = pa.z - s[b].z;
      const double d2 = dx * dx + dy * dy + dz * dz;
      const double cut = (pa.r + s[b].r) + skin;
      const std::uint32_t ib = id[b];
      o[kept] = CandidatePair{std::min(ia, ib), std::max(ia, ib)};
      kept += static_cast<std::size_t>((d2 < cut * cut) & !(a_ghost & (ib >= nown)));  // ghost-ghost pairs skipped
    }
  };

  // Forward half of the 26 neighbours: (+1,0,0), (-1..1,+1,0), (-1..1,-1..1,+1). Cells adjacent in x are
  // adjacent in memory, so these are the rest of this cell plus cell x+1 (one run) and four rows of three cells.
  static constexpr int kRows[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};  // (dy, dz)
  for (std::uint32_t iz = 0; iz < nz; ++iz) {
    for (std::uint32_t iy = 0; iy < ny; ++iy) {
      const std::uint32_t row = nx * (iy + ny * iz);
      for (std::uint32_t ix = 0; ix < nx; ++ix) {
        const std::uint32_t c = row + ix;
        const std::uint32_t begin = cs[c], end = cs[c + 1];
        if (begin == end) continue;
        const std::uint32_t run_end = ix + 1 < nx ? cs[c + 2] : end;
        const std::uint32_t xlo = ix > 0 ? ix - 1 : ix;
        const std::uint32_t xhi = ix + 1 < nx ? ix + 1 : ix;
        Range ranges[4];
        int nr = 0;
        for (const auto& d : kRows) {
          const std::int64_t jy = std::int64_t(iy) + d[0], jz = std::int64_t(iz) + d[1];
          if (jy < 0 || jy >= std::int64_t(ny) || jz >= std::int64_t(nz)) continue;
          const std::uint32_t jrow = nx * (std::uint32_t(jy) + ny * std::uint32_t(jz));
          const Range r{cs[jrow + xlo], cs[jrow + xhi + 1]};
          if (r.begin < r.end) ranges[nr++] = r;
        }
        for (std::uint32_t a = begin; a < end; ++a) {
          scan(a, a + 1, run_end);
          for (int k = 0; k < nr; ++k) scan(a, ranges[k].begin, ranges[k].end);
        }
      }
    }
  }
  out.resize(kept);
}

}  // namespace dem
