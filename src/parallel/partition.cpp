#include "parallel/partition.hpp"

#include <metis.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>

namespace dem {

namespace {

void validate(const std::vector<double>& weights, const std::vector<double>& cut, int nranks) {
  const std::size_t S = weights.size();
  if (S == 0) throw std::invalid_argument("partition_slabs: no slabs");
  if (cut.size() != S - 1)
    throw std::invalid_argument("partition_slabs: cut has " + std::to_string(cut.size()) + " entries, expected S-1 = " +
                                std::to_string(S - 1));
  if (nranks < 1) throw std::invalid_argument("partition_slabs: nranks must be >= 1, got " + std::to_string(nranks));
  if (static_cast<std::size_t>(nranks) > S)
    throw std::invalid_argument("partition_slabs: nranks = " + std::to_string(nranks) + " exceeds the number of slabs S = " +
                                std::to_string(S) + "; every rank needs at least one slab (nranks <= S)");
  for (std::size_t s = 0; s < S; ++s)
    if (!std::isfinite(weights[s]) || weights[s] < 0.0)
      throw std::invalid_argument("partition_slabs: weights[" + std::to_string(s) + "] = " + std::to_string(weights[s]) +
                                  " is not a finite value >= 0");
  for (std::size_t s = 0; s + 1 < S; ++s)
    if (!std::isfinite(cut[s]) || cut[s] < 0.0)
      throw std::invalid_argument("partition_slabs: cut[" + std::to_string(s) + "] = " + std::to_string(cut[s]) +
                                  " is not a finite value >= 0");
}

// owner[] from the first slab of each block: starts[r] (starts[0] = 0, increasing, starts[R] = S).
std::vector<int> owners_from_starts(const std::vector<std::size_t>& starts) {
  std::vector<int> owner(starts.back());
  for (std::size_t r = 0; r + 1 < starts.size(); ++r)
    std::fill(owner.begin() + static_cast<std::ptrdiff_t>(starts[r]), owner.begin() + static_cast<std::ptrdiff_t>(starts[r + 1]),
              static_cast<int>(r));
  return owner;
}

std::vector<int> equal_slabs(std::size_t S, int R) {
  std::vector<std::size_t> starts(static_cast<std::size_t>(R) + 1);
  for (int r = 0; r <= R; ++r) starts[r] = static_cast<std::size_t>(r) * S / static_cast<std::size_t>(R);
  return owners_from_starts(starts);
}

// Optimal contiguous partition (see partition.hpp). P[j] = sum of weights[0..j-1], summed left to right;
// the weight of block [a, b) is P[b] - P[a]. With non-negative weights P is non-decreasing and so (rounding
// being monotone) is every such difference in b and non-increasing in a, which is all the algorithm uses.
std::vector<int> contiguous_balanced(const std::vector<double>& weights, int R) {
  const std::size_t S = weights.size();
  const std::size_t nR = static_cast<std::size_t>(R);
  std::vector<double> P(S + 1, 0.0);
  for (std::size_t s = 0; s < S; ++s) P[s + 1] = P[s] + weights[s];
  auto W = [&](std::size_t a, std::size_t b) { return P[b] - P[a]; };

  // 1. The optimal bottleneck B. f[j] = least possible maximum block weight when slabs [0, j) form k non-empty
  //    blocks. f_k[j] = min over i in [k-1, j-1] of max(f_{k-1}[i], W(i, j)); f_{k-1} is non-decreasing in i and
  //    W(i, j) non-increasing, so the minimum sits where they cross, found by bisection.
  std::vector<double> f(S + 1, 0.0), g(S + 1, 0.0);
  for (std::size_t j = 1; j <= S; ++j) f[j] = P[j];
  for (std::size_t k = 2; k <= nR; ++k) {
    // Blocks k+1..R still need R-k slabs, so j <= S-(R-k).
    for (std::size_t j = k; j <= S - (nR - k); ++j) {
      std::size_t lo = k - 1, hi = j;  // first i in [k-1, j) with f[i] >= W(i, j); j if none
      while (lo < hi) {
        const std::size_t mid = lo + (hi - lo) / 2;
        if (f[mid] >= W(mid, j)) hi = mid; else lo = mid + 1;
      }
      double best = std::numeric_limits<double>::infinity();
      if (lo < j) best = std::max(f[lo], W(lo, j));
      if (lo > k - 1) best = std::min(best, std::max(f[lo - 1], W(lo - 1, j)));
      g[j] = best;
    }
    std::swap(f, g);
  }
  const double B = f[S];

  // 2. Among partitions with bottleneck B, choose cuts one by one. minstart[r] = the smallest start of block r
  //    (0-based) for which blocks r..R-1 can still be formed with weight <= B each (greedy from the right).
  std::vector<std::size_t> minstart(nR + 1);
  minstart[nR] = S;
  for (std::size_t r = nR - 1; r >= 1; --r) {
    const std::size_t end = minstart[r + 1];
    std::size_t lo = r, hi = end - 1;  // smallest s in [r, end-1] with W(s, end) <= B (s = end-1 always works)
    while (lo < hi) {
      const std::size_t mid = lo + (hi - lo) / 2;
      if (W(mid, end) <= B) hi = mid; else lo = mid + 1;
    }
    minstart[r] = lo;
  }
  minstart[0] = 0;
  std::vector<std::size_t> starts(nR + 1);
  starts[0] = 0;
  starts[nR] = S;
  const double total = P[S];
  for (std::size_t r = 1; r < nR; ++r) {
    const std::size_t a = starts[r - 1];
    // Block r-1 = [a, c): c in [max(minstart[r], a+1), cmax] where cmax is the furthest c with W(a, c) <= B,
    // leaving at least R-r slabs.
    const std::size_t cmin = std::max(minstart[r], a + 1);
    std::size_t lo = cmin, hi = S - (nR - r);  // largest c in [cmin, S-(R-r)] with W(a, c) <= B
    while (lo < hi) {
      const std::size_t mid = hi - (hi - lo) / 2;
      if (W(a, mid) <= B) lo = mid; else hi = mid - 1;
    }
    const std::size_t cmax = lo;
    const double target = total * static_cast<double>(r) / static_cast<double>(R);
    // The last prefix not above the ideal share r/R of the total, within [cmin, cmax] (rounding down like
    // EqualSlabs does, so that uniform weights give exactly EqualSlabs' blocks).
    std::size_t c = static_cast<std::size_t>(std::upper_bound(P.begin() + static_cast<std::ptrdiff_t>(cmin),
                                                              P.begin() + static_cast<std::ptrdiff_t>(cmax) + 1, target) -
                                             P.begin());
    c = c > cmin ? c - 1 : cmin;
    // Zero-weight slabs make runs of equal prefixes, all equally good: within such a run take the cut nearest
    // EqualSlabs' (so e.g. all-zero weights give equal blocks).
    std::size_t b = c, e = c;
    while (b > cmin && P[b - 1] == P[c]) --b;
    while (e < cmax && P[e + 1] == P[c]) ++e;
    if (b < e) c = std::clamp(S * r / nR, b, e);
    starts[r] = c;
  }
  return owners_from_starts(starts);
}

// Integer weights for METIS: scaled so that the total is about kTarget (well inside idx_t, also after METIS
// sums them), each at least 1.
std::vector<idx_t> scale_weights(const std::vector<double>& w, double kTarget) {
  double total = 0.0;
  for (double x : w) total += x;
  const double scale = total > 0.0 ? kTarget / total : 0.0;
  std::vector<idx_t> out(w.size());
  for (std::size_t i = 0; i < w.size(); ++i)
    out[i] = static_cast<idx_t>(std::max<double>(1.0, std::llround(w[i] * scale)));
  return out;
}

// METIS's partition if it is usable (contiguous, every part non-empty), relabelled in x order; else empty.
std::vector<int> metis_partition(const std::vector<double>& weights, const std::vector<double>& cut, int R,
                                 PartitionDiagnostics& diag) {
  const std::size_t S = weights.size();
  // Headroom: idx_t may be 32 bit; METIS adds weights (and twice each edge weight) and scales them by ubfactors.
  constexpr double kTarget = sizeof(idx_t) >= 8 ? 1e15 : 1e8;
  if (static_cast<double>(S) > kTarget) return {};
  std::vector<idx_t> vwgt = scale_weights(weights, kTarget);
  const std::vector<idx_t> ewgt = scale_weights(cut, kTarget / 2);
  std::vector<idx_t> xadj(S + 1), adjncy, adjwgt;
  adjncy.reserve(2 * S);
  adjwgt.reserve(2 * S);
  for (std::size_t s = 0; s < S; ++s) {
    xadj[s] = static_cast<idx_t>(adjncy.size());
    if (s > 0) { adjncy.push_back(static_cast<idx_t>(s - 1)); adjwgt.push_back(ewgt[s - 1]); }
    if (s + 1 < S) { adjncy.push_back(static_cast<idx_t>(s + 1)); adjwgt.push_back(ewgt[s]); }
  }
  xadj[S] = static_cast<idx_t>(adjncy.size());

  idx_t nvtxs = static_cast<idx_t>(S), ncon = 1, nparts = R, objval = 0;
  std::vector<idx_t> part(S, 0);
  idx_t options[METIS_NOPTIONS];
  METIS_SetDefaultOptions(options);
  options[METIS_OPTION_SEED] = 20240601;  // fixed: identical answers on every rank and every run
  options[METIS_OPTION_NUMBERING] = 0;
  int rc;
  if (R < 8) {
    rc = METIS_PartGraphRecursive(&nvtxs, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr, adjwgt.data(), &nparts,
                                  nullptr, nullptr, options, &objval, part.data());
  } else {
    options[METIS_OPTION_CONTIG] = 1;
    rc = METIS_PartGraphKway(&nvtxs, &ncon, xadj.data(), adjncy.data(), vwgt.data(), nullptr, adjwgt.data(), &nparts,
                             nullptr, nullptr, options, &objval, part.data());
  }
  diag.metis_status = rc;
  if (rc != METIS_OK) return {};

  // Usable iff the slabs fall into exactly R runs with R distinct labels; runs are then numbered in x order.
  std::vector<int> rank_of_part(static_cast<std::size_t>(R), -1);
  std::vector<int> owner(S);
  int next = 0;
  for (std::size_t s = 0; s < S; ++s) {
    const idx_t p = part[s];
    if (p < 0 || p >= R) return {};
    if (s == 0 || p != part[s - 1]) {
      if (rank_of_part[static_cast<std::size_t>(p)] != -1) return {};  // part p is split
      rank_of_part[static_cast<std::size_t>(p)] = next++;
    }
    owner[s] = rank_of_part[static_cast<std::size_t>(p)];
  }
  if (next != R) return {};  // empty parts
  return owner;
}

}  // namespace

std::vector<int> partition_slabs(const std::vector<double>& weights, const std::vector<double>& cut, int nranks,
                                 PartitionMethod m, PartitionDiagnostics* diag) {
  validate(weights, cut, nranks);
  PartitionDiagnostics local;
  PartitionDiagnostics& d = diag ? *diag : local;
  d = PartitionDiagnostics{};
  const std::size_t S = weights.size();
  if (nranks == 1) return std::vector<int>(S, 0);
  switch (m) {
    case PartitionMethod::EqualSlabs:
      return equal_slabs(S, nranks);
    case PartitionMethod::ContiguousBalanced:
      return contiguous_balanced(weights, nranks);
    case PartitionMethod::Metis: {
      if (static_cast<std::size_t>(nranks) == S) return equal_slabs(S, nranks);  // one slab each: nothing to choose
      std::vector<int> owner = metis_partition(weights, cut, nranks, d);
      if (!owner.empty()) return owner;
      d.metis_fallback = true;
      return contiguous_balanced(weights, nranks);
    }
  }
  throw std::invalid_argument("partition_slabs: unknown method");
}

PartitionQuality evaluate_partition(const std::vector<int>& owner, const std::vector<double>& weights,
                                    const std::vector<double>& cut, int nranks) {
  const std::size_t S = weights.size();
  if (nranks < 1) throw std::invalid_argument("evaluate_partition: nranks must be >= 1");
  if (owner.size() != S)
    throw std::invalid_argument("evaluate_partition: owner has " + std::to_string(owner.size()) + " entries, weights " +
                                std::to_string(S));
  if (S > 0 && cut.size() != S - 1)
    throw std::invalid_argument("evaluate_partition: cut has " + std::to_string(cut.size()) + " entries, expected S-1");
  std::vector<double> part(static_cast<std::size_t>(nranks), 0.0);
  double total = 0.0;
  for (std::size_t s = 0; s < S; ++s) {
    if (owner[s] < 0 || owner[s] >= nranks)
      throw std::invalid_argument("evaluate_partition: owner[" + std::to_string(s) + "] = " + std::to_string(owner[s]) +
                                  " outside [0, " + std::to_string(nranks) + ")");
    part[static_cast<std::size_t>(owner[s])] += weights[s];
    total += weights[s];
  }
  PartitionQuality q{1.0, 0.0};
  if (total > 0.0) q.imbalance = *std::max_element(part.begin(), part.end()) / (total / nranks);
  for (std::size_t s = 0; s + 1 < S; ++s)
    if (owner[s] != owner[s + 1]) q.cut_weight += cut[s];
  return q;
}

bool is_contiguous_partition(const std::vector<int>& owner, int nranks) {
  if (owner.empty() || owner.front() != 0 || owner.back() != nranks - 1) return false;
  for (std::size_t s = 1; s < owner.size(); ++s) {
    const int step = owner[s] - owner[s - 1];
    if (step != 0 && step != 1) return false;
  }
  return true;
}

}  // namespace dem
