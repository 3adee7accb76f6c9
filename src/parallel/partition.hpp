#pragma once
// Assignment of slabs (the x-decomposition of the domain) to ranks.
//
// Slabs 0..S-1 along x form a chain graph: weights[s] >= 0 is the cost of slab s (e.g. contacts + bonds +
// particles), cut[s] >= 0 (size S-1) the interactions crossing the boundary between slab s and s+1.
// Every method returns owner[s] in [0, nranks) with
//   * every rank owning at least one slab,
//   * contiguous blocks in rank order: owner is non-decreasing in s, so rank r's neighbours in x are r-1, r+1.
//
// Methods:
//   EqualSlabs          blocks of floor(S/R) or ceil(S/R) slabs; ignores the weights.
//   ContiguousBalanced  the optimal contiguous partition: minimises the maximum part weight exactly
//                       (dynamic programme over prefix sums, O(R S log S)). Among the optimal partitions it
//                       takes, rank by rank, the last cut whose prefix weight does not exceed the ideal r/R of
//                       the total, so uniform weights give exactly EqualSlabs' blocks. Ignores `cut`.
//   Metis               METIS 5 on the chain, vertex weights = weights, edge weights = cut (both scaled to
//                       integers, minimum 1): METIS_PartGraphRecursive for R < 8 (the METIS manual's advice;
//                       it also balances a chain better there), METIS_PartGraphKway with
//                       METIS_OPTION_CONTIG for R >= 8; fixed seed, so the result is deterministic.
//                       METIS minimises the weight of the cut edges subject to its balance tolerance
//                       (~3% for Kway, ~0.1% per bisection for Recursive) and its parts are then relabelled
//                       in x order. If METIS fails, or returns an empty part or a part that is not one
//                       contiguous block (it does both on chains when R approaches S or a few slabs carry most
//                       of the weight; it then also prints "***Cannot bisect a graph..." to stdout), the
//                       result is ContiguousBalanced's instead, and `diag->metis_fallback` says so.
//
// How the two weight-aware methods compare (chain of S slabs into R parts): on a chain every contiguous
// partition cuts exactly R-1 edges, so the only freedom METIS exploits is *which* edges, trading up to its
// tolerance of imbalance for lighter cut edges. ContiguousBalanced is never worse in imbalance (it is the
// optimum) and ignores the cut; METIS, when its answer is usable, typically gives an equal or lower
// cut_weight with a higher imbalance. Measured in tests/mpi_partition.cpp (a bed of weight 100 per slab
// under a pile of weight 1000 per slab):
//   S=200,  R=8:  imbalance EqualSlabs 2.75, ContiguousBalanced 1.05, Metis 1.19; cut 160 / 430 / 340
//   S=1000, R=16: imbalance EqualSlabs 4.47, ContiguousBalanced 1.02, Metis 1.10; cut 240 / 600 / 600
// For the other piles there METIS's answer was unusable and Metis fell back: S=64, R=2 (its cheapest cut
// around the heavy middle puts both ends of the chain in one part), S=64, R=4 (a part in two pieces) and
// S=1000, R=64 (an empty part).
// For a 1-D slab decomposition ContiguousBalanced is the better default; Metis is there for comparison and
// for the day the decomposition stops being a chain.
#include <vector>

namespace dem {

enum class PartitionMethod { EqualSlabs, ContiguousBalanced, Metis };

// What happened inside partition_slabs (only Metis has anything to report).
struct PartitionDiagnostics {
  bool metis_fallback = false;  // METIS's answer was unusable; ContiguousBalanced's was returned
  int metis_status = 0;         // METIS return code (1 = METIS_OK), 0 if METIS was not called
};

// Throws std::invalid_argument for nranks < 1, nranks > S ("every rank needs at least one slab"), an empty
// slab list, cut.size() != S-1, or negative / non-finite weights or cuts.
std::vector<int> partition_slabs(const std::vector<double>& weights, const std::vector<double>& cut, int nranks,
                                 PartitionMethod m, PartitionDiagnostics* diag = nullptr);

struct PartitionQuality {
  double imbalance;   // max part weight / mean part weight (1 = perfect; 1 if all weights are zero)
  double cut_weight;  // sum of cut[s] over boundaries where the owner changes
};

// Throws std::invalid_argument if sizes disagree or an owner is outside [0, nranks).
PartitionQuality evaluate_partition(const std::vector<int>& owner, const std::vector<double>& weights,
                                    const std::vector<double>& cut, int nranks);

// True if owner is non-decreasing, starts at 0, steps by at most 1 and ends at nranks-1 (i.e. contiguous
// blocks in rank order, every rank non-empty).
bool is_contiguous_partition(const std::vector<int>& owner, int nranks);

}  // namespace dem
