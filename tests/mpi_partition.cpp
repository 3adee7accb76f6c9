// Slab-to-rank partitioning: every method on every rank (each rank also runs its own random cases), and
// cross-rank checks that all ranks compute the identical partition from identical input.
#define CATCH_CONFIG_RUNNER
#include <catch2/catch.hpp>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>
#include <stdexcept>
#include <vector>

#include "parallel/partition.hpp"

using dem::PartitionMethod;

namespace {

const PartitionMethod kAll[] = {PartitionMethod::EqualSlabs, PartitionMethod::ContiguousBalanced,
                                PartitionMethod::Metis};

int mpi_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

std::vector<int> block_sizes(const std::vector<int>& owner, int R) {
  std::vector<int> n(static_cast<std::size_t>(R), 0);
  for (int o : owner) ++n[static_cast<std::size_t>(o)];
  return n;
}

// A granular bed with a heavy pile (10x the weight) over a few slabs, contacts across each boundary ~ weight.
struct Case {
  std::vector<double> w, cut;
};
Case pile(std::size_t S, std::size_t pile_begin, std::size_t pile_len, double base = 100.0, double heavy = 1000.0) {
  Case c;
  c.w.assign(S, base);
  for (std::size_t s = pile_begin; s < pile_begin + pile_len && s < S; ++s) c.w[s] = heavy;
  for (std::size_t s = 0; s + 1 < S; ++s) c.cut.push_back(0.5 * (c.w[s] + c.w[s + 1]) * 0.1);
  return c;
}
Case random_case(std::mt19937& rng, std::size_t S) {
  Case c;
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t s = 0; s < S; ++s) {
    const double x = u(rng);
    c.w.push_back(x < 0.1 ? 0.0 : (x < 0.2 ? 1000.0 * u(rng) : 10.0 * u(rng)));  // empty, heavy, ordinary slabs
  }
  for (std::size_t s = 0; s + 1 < S; ++s) c.cut.push_back(std::floor(5.0 * u(rng)));
  return c;
}

// The largest block weight of the best contiguous partition, by brute force over all cut positions (small S).
double brute_force_bottleneck(const std::vector<double>& w, int R) {
  const int S = static_cast<int>(w.size());
  double best = std::numeric_limits<double>::infinity();
  std::vector<int> cuts(static_cast<std::size_t>(R - 1));
  std::iota(cuts.begin(), cuts.end(), 1);
  while (true) {
    double worst = 0.0;
    int a = 0;
    for (int r = 0; r < R; ++r) {
      const int b = r < R - 1 ? cuts[static_cast<std::size_t>(r)] : S;
      double sum = 0.0;
      for (int s = a; s < b; ++s) sum += w[static_cast<std::size_t>(s)];
      worst = std::max(worst, sum);
      a = b;
    }
    best = std::min(best, worst);
    // Next combination of R-1 increasing cuts in [1, S-1].
    int i = R - 2;
    while (i >= 0 && cuts[static_cast<std::size_t>(i)] == S - 1 - (R - 2 - i)) --i;
    if (i < 0) break;
    ++cuts[static_cast<std::size_t>(i)];
    for (int k = i + 1; k < R - 1; ++k) cuts[static_cast<std::size_t>(k)] = cuts[static_cast<std::size_t>(k - 1)] + 1;
  }
  return best;
}

}  // namespace

TEST_CASE("uniform weights give equal blocks", "[partition]") {
  for (int S : {8, 12, 100, 256}) {
    for (int R : {1, 2, 3, 4, 7, 8}) {
      if (R > S) continue;
      const std::vector<double> w(static_cast<std::size_t>(S), 3.0), cut(static_cast<std::size_t>(S - 1), 2.0);
      for (PartitionMethod m : kAll) {
        INFO("S=" << S << " R=" << R << " method " << static_cast<int>(m));
        const auto owner = dem::partition_slabs(w, cut, R, m);
        REQUIRE(owner.size() == static_cast<std::size_t>(S));
        CHECK(dem::is_contiguous_partition(owner, R));
        const auto n = block_sizes(owner, R);
        CHECK(*std::max_element(n.begin(), n.end()) - *std::min_element(n.begin(), n.end()) <= 1);
        if (S % R == 0) CHECK(n == std::vector<int>(static_cast<std::size_t>(R), S / R));
      }
      // With equal weights the optimal contiguous split is EqualSlabs' own.
      CHECK(dem::partition_slabs(w, cut, R, PartitionMethod::ContiguousBalanced) ==
            dem::partition_slabs(w, cut, R, PartitionMethod::EqualSlabs));
    }
  }
  // All-zero weights are legal and also give equal blocks.
  const auto owner = dem::partition_slabs(std::vector<double>(12, 0.0), std::vector<double>(11, 0.0), 4,
                                          PartitionMethod::ContiguousBalanced);
  CHECK(block_sizes(owner, 4) == std::vector<int>{3, 3, 3, 3});
}

TEST_CASE("a heavy pile is balanced better by Metis and ContiguousBalanced than by EqualSlabs", "[partition]") {
  struct Setup {
    std::size_t S, begin, len;
    int R;
  };
  for (const Setup& st : {Setup{64, 10, 6, 2}, Setup{64, 40, 4, 4}, Setup{200, 20, 15, 8}, Setup{1000, 300, 50, 16},
                          Setup{1000, 100, 20, 64}}) {
    const Case c = pile(st.S, st.begin, st.len);
    const auto eq = dem::evaluate_partition(dem::partition_slabs(c.w, c.cut, st.R, PartitionMethod::EqualSlabs), c.w,
                                            c.cut, st.R);
    const auto cb = dem::evaluate_partition(
        dem::partition_slabs(c.w, c.cut, st.R, PartitionMethod::ContiguousBalanced), c.w, c.cut, st.R);
    dem::PartitionDiagnostics diag;
    const auto metis_owner = dem::partition_slabs(c.w, c.cut, st.R, PartitionMethod::Metis, &diag);
    const auto me = dem::evaluate_partition(metis_owner, c.w, c.cut, st.R);
    if (mpi_rank() == 0)
      std::printf("pile S=%zu R=%d: imbalance equal %.3f  balanced %.3f  metis %.3f%s; cut equal %.0f balanced %.0f metis %.0f\n",
                  st.S, st.R, eq.imbalance, cb.imbalance, me.imbalance, diag.metis_fallback ? " (fallback)" : "",
                  eq.cut_weight, cb.cut_weight, me.cut_weight);
    INFO("S=" << st.S << " R=" << st.R);
    CHECK(cb.imbalance < eq.imbalance);
    CHECK(me.imbalance < eq.imbalance);
    CHECK(cb.imbalance <= me.imbalance + 1e-12);  // ContiguousBalanced is optimal
    CHECK(dem::is_contiguous_partition(metis_owner, st.R));
  }
}

TEST_CASE("ContiguousBalanced is optimal (brute force on small chains)", "[partition]") {
  std::mt19937 rng(1234u + static_cast<unsigned>(mpi_rank()));  // each rank its own cases
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t S = 2 + rng() % 11;
    const int R = 1 + static_cast<int>(rng() % std::min<std::size_t>(S, 5));
    const Case c = random_case(rng, S);
    const auto owner = dem::partition_slabs(c.w, c.cut, R, PartitionMethod::ContiguousBalanced);
    REQUIRE(dem::is_contiguous_partition(owner, R));
    std::vector<double> part(static_cast<std::size_t>(R), 0.0);
    for (std::size_t s = 0; s < S; ++s) part[static_cast<std::size_t>(owner[s])] += c.w[s];
    INFO("trial " << trial << " S=" << S << " R=" << R);
    CHECK(*std::max_element(part.begin(), part.end()) <= brute_force_bottleneck(c.w, R) * (1 + 1e-12));
  }
}

TEST_CASE("every method gives every rank a contiguous, non-empty block", "[partition]") {
  std::mt19937 rng(99u + static_cast<unsigned>(mpi_rank()));
  for (int trial = 0; trial < 60; ++trial) {
    const std::size_t S = 1 + rng() % 400;
    const int choices[] = {1, 2, 3, 5, 8, 16, 64, 256, static_cast<int>(S)};
    const int R = std::min<int>(choices[rng() % 9], static_cast<int>(S));
    const Case c = random_case(rng, S);
    for (PartitionMethod m : kAll) {
      INFO("trial " << trial << " S=" << S << " R=" << R << " method " << static_cast<int>(m));
      const auto owner = dem::partition_slabs(c.w, c.cut, R, m);
      REQUIRE(owner.size() == S);
      CHECK(dem::is_contiguous_partition(owner, R));
      const auto n = block_sizes(owner, R);
      CHECK(*std::min_element(n.begin(), n.end()) >= 1);
    }
  }
  // Metis with 2..256 parts on a long chain.
  const Case big = pile(2000, 700, 80);
  for (int R = 2; R <= 256; R *= 2) {
    dem::PartitionDiagnostics diag;
    const auto owner = dem::partition_slabs(big.w, big.cut, R, PartitionMethod::Metis, &diag);
    INFO("R=" << R);
    CHECK(diag.metis_status == 1);  // METIS_OK
    CHECK(dem::is_contiguous_partition(owner, R));
  }
}

TEST_CASE("bad arguments are refused", "[partition]") {
  const std::vector<double> w(5, 1.0), cut(4, 1.0);
  for (PartitionMethod m : kAll) {
    CHECK_THROWS_WITH(dem::partition_slabs(w, cut, 6, m), Catch::Contains("nranks = 6") && Catch::Contains("S = 5"));
    CHECK_THROWS_AS(dem::partition_slabs(w, cut, 0, m), std::invalid_argument);
    CHECK_THROWS_AS(dem::partition_slabs(w, std::vector<double>(5, 1.0), 2, m), std::invalid_argument);
    CHECK_THROWS_AS(dem::partition_slabs({1.0, -1.0, 1.0}, {1.0, 1.0}, 2, m), std::invalid_argument);
    CHECK_THROWS_AS(dem::partition_slabs({}, {}, 1, m), std::invalid_argument);
    CHECK_NOTHROW(dem::partition_slabs(w, cut, 5, m));
    CHECK(dem::partition_slabs({7.0}, {}, 1, m) == std::vector<int>{0});
  }
  CHECK_THROWS_AS(dem::evaluate_partition({0, 0, 2, 1, 1}, w, cut, 2), std::invalid_argument);
}

TEST_CASE("evaluate_partition", "[partition]") {
  const std::vector<double> w = {1, 2, 3, 4}, cut = {10, 20, 30};
  const auto q = dem::evaluate_partition({0, 0, 1, 1}, w, cut, 2);
  CHECK(q.imbalance == Approx(7.0 / 5.0));
  CHECK(q.cut_weight == 20.0);
  CHECK(dem::evaluate_partition({0, 1, 2, 3}, w, cut, 4).cut_weight == 60.0);
  CHECK(dem::evaluate_partition({0, 0, 0, 0}, {0, 0, 0, 0}, cut, 1).imbalance == 1.0);
}

TEST_CASE("partitions are deterministic, within a rank and across ranks", "[partition]") {
  std::mt19937 rng(2024u);  // the same cases on every rank
  for (int trial = 0; trial < 20; ++trial) {
    const std::size_t S = 50 + rng() % 500;
    const int R = 2 + static_cast<int>(rng() % 40);
    const Case c = random_case(rng, S);
    for (PartitionMethod m : kAll) {
      const auto owner = dem::partition_slabs(c.w, c.cut, R, m);
      CHECK(dem::partition_slabs(c.w, c.cut, R, m) == owner);
      std::vector<int> lo(owner.size()), hi(owner.size());
      MPI_Allreduce(owner.data(), lo.data(), static_cast<int>(owner.size()), MPI_INT, MPI_MIN, MPI_COMM_WORLD);
      MPI_Allreduce(owner.data(), hi.data(), static_cast<int>(owner.size()), MPI_INT, MPI_MAX, MPI_COMM_WORLD);
      INFO("trial " << trial << " method " << static_cast<int>(m));
      CHECK(lo == owner);
      CHECK(hi == owner);
    }
  }
}

int main(int argc, char* argv[]) {
  MPI_Init(&argc, &argv);
  const int failed = Catch::Session().run(argc, argv);
  int any = 0;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any != 0 ? 1 : 0;
}
