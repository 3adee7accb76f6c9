// The exact, order-independent sum (core/fixed_sum.hpp): its bits, and its range guard.
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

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
