// The exact, order-independent sum (core/fixed_sum.hpp): its bits, and its range guard.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "core/fixed_sum.hpp"

using dem::FixedSum;
using dem::FixedSumOverflow;

TEST_CASE("fixed sum: the same bits in any order, and exact for dyadic terms") {
  const double terms[] = {1.0e9, -3.25e-7, 0.1, 2.5e-15, -0.7, 123.456, -1.0e9, 0x1p-40};
  FixedSum forward, backward, lazy;
  for (double t : terms) forward.add(t);
  for (int k = 7; k >= 0; --k) backward.add(terms[k]);
  for (double t : terms) lazy.add_lazy(t);
  lazy.normalize();
  CHECK(forward.hi == backward.hi);
  CHECK(forward.lo == backward.lo);
  CHECK(lazy.hi == forward.hi);
  CHECK(lazy.lo == forward.lo);
  FixedSum dyadic;
  for (int k = 0; k < 1000; ++k) dyadic.add(0x1p-20 * k);  // every term a multiple of 2^-64: no rounding at all
  CHECK(dyadic.value() == 0x1p-20 * (999.0 * 1000.0 / 2.0));
}

TEST_CASE("fixed sum: a term or a total outside +-2.1e9, or a term that is not finite, throws") {
  FixedSum s;
  s.add(2.0e9);  // inside the range
  CHECK(s.value() == 2.0e9);
  CHECK_THROWS_AS(s.add(2.0e9), FixedSumOverflow);  // the total 4e9 would wrap round to a negative number
  FixedSum big;
  CHECK_THROWS_AS(big.add(3.0e9), FixedSumOverflow);  // one term past the range
  CHECK_THROWS_AS(big.add(-3.0e9), FixedSumOverflow);
  CHECK_THROWS_AS(big.add(std::numeric_limits<double>::quiet_NaN()), FixedSumOverflow);
  CHECK_THROWS_AS(big.add(std::numeric_limits<double>::infinity()), FixedSumOverflow);
  FixedSum lazy;
  lazy.add_lazy(1.5e9);
  CHECK_THROWS_AS(lazy.add_lazy(1.5e9), FixedSumOverflow);
  FixedSum a, b;
  a.add(-1.5e9);
  b.add(-1.5e9);
  CHECK_THROWS_AS(a += b, FixedSumOverflow);
  FixedSum c, d;
  c.add(1.5e9);
  d.add(-1.5e9);
  c += d;  // totals that cancel stay in range
  CHECK(c.value() == 0.0);
}

TEST_CASE("fixed sum: add_exact gives the integer of add() for each term, and throws as add() does") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Ties of the 2^-64 rounding (odd and even neighbours), the smallest and largest terms of the vector path, zeros
  // of both signs and subnormals come first, in the vector path's first block; the last block holds terms past it
  // (2^19 and more), which go through add().
  std::vector<double> terms = {0x1.8p-64, 0x1.4p-63, -0x1.8p-64, -0x1.4p-63, 0x1p-65, 0x1p-1074, -0.0, 0.0,
                               0x1.fffffffffffffp18, -0x1.fffffffffffffp18, 0x1.0000000000001p-64, 0x1.8p-33};
  for (int k = 0; k < 3000; ++k) terms.push_back(u(rng) * std::pow(10.0, -12.0 + 17.0 * (0.5 + 0.5 * u(rng))));
  for (double t : {0x1p19, -0x1p19, 1.0e9}) terms.push_back(t);
  FixedSum one_by_one, exact;
  for (double t : terms) one_by_one.add(t);
  dem::add_exact(exact, terms.data(), terms.size());
  CHECK(exact.hi == one_by_one.hi);
  CHECK(exact.lo == one_by_one.lo);
  // Only the vector path: every term below 2^19.
  std::vector<double> small(terms.begin(), terms.begin() + 2500);
  for (double& t : small) t = std::fmod(t, 0x1p18);
  FixedSum a, b;
  for (double t : small) a.add(t);
  dem::add_exact(b, small.data(), small.size());
  CHECK(b.hi == a.hi);
  CHECK(b.lo == a.lo);
  CHECK(b.value() != 0.0);
  // Out of range or not finite: the block falls back to add(), which throws.
  std::vector<double> bad(10, 1.0);
  bad[4] = 3.0e9;
  FixedSum c;
  CHECK_THROWS_AS(dem::add_exact(c, bad.data(), bad.size()), FixedSumOverflow);
  bad[4] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_AS(dem::add_exact(c, bad.data(), bad.size()), FixedSumOverflow);
  FixedSum d;
  d.add(2.0e9);
  std::vector<double> push(1024, 5.0e5);  // each in the vector path's range; the total passes 2.1e9
  CHECK_THROWS_AS(dem::add_exact(d, push.data(), push.size()), FixedSumOverflow);
}
