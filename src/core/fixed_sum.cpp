#include "core/fixed_sum.hpp"

#include <algorithm>
#include <bit>

#include <fmt/format.h>

namespace dem {

void fixed_sum_overflow(double term) {
  throw FixedSumOverflow(fmt::format("an exact sum (FixedSum) passed its range of +-2.1e9 (adding {:.6g}): a force, "
                                     "stiffness or energy total this large is outside what the run's sums hold", term));
}

namespace {

// One block of at most kBlock terms. A term y = x 2^32 with |y| < 2^51 is split into w = round(y), an integer
// that y + 1.5 * 2^52 holds in its low bits, and the rest (y - w) 2^32, rounded the same way (y - w is exact:
// w is the nearest integer to y). w 2^32 + round((y - w) 2^32) = round(y 2^32), the integer that add_lazy's
// trunc-based split gives too: adding a multiple of 2^32, an even integer, commutes with rounding to even.
constexpr std::size_t kBlock = 1024;  // |sum of w| < 2^61: no overflow inside a block

#if defined(__x86_64__) && !defined(__AVX512F__)
[[gnu::target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")]]
#endif
bool add_block(const double* terms, std::size_t n, std::int64_t& hi, std::int64_t& lo) {
  constexpr double kShift = 0x1.8p52;
  const std::int64_t shift_bits = std::bit_cast<std::int64_t>(kShift);
  std::int64_t h = 0, l = 0, bad = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double y = terms[i] * 0x1p32;  // exact: a power-of-two scale
    bad |= !(std::abs(y) < 0x1p51) ? 1 : 0;
    const double a = y + kShift;
    const double b = (y - (a - kShift)) * 0x1p32 + kShift;
    h += std::bit_cast<std::int64_t>(a) - shift_bits;
    l += std::bit_cast<std::int64_t>(b) - shift_bits;
  }
  hi = h;
  lo = l;
  return bad == 0;
}

}  // namespace

void add_exact(FixedSum& sum, const double* terms, std::size_t n) {
  for (std::size_t i0 = 0; i0 < n; i0 += kBlock) {
    const std::size_t m = std::min(kBlock, n - i0);
    std::int64_t hi = 0, lo = 0;
    if (add_block(terms + i0, m, hi, lo)) {
      if (__builtin_add_overflow(sum.hi, hi, &sum.hi)) [[unlikely]] fixed_sum_overflow(static_cast<double>(hi) * 0x1p-32);
      sum.lo += lo;
      sum.normalize();
    } else {
      for (std::size_t i = i0; i < i0 + m; ++i) sum.add(terms[i]);
    }
  }
}

}  // namespace dem
