#pragma once
// Order-independent summation. Each term is rounded to a multiple of 2^-64 and added as a 96-bit fixed-point
// integer (hi: units of 2^-32, lo: units of 2^-64, kept in [0, 2^32)), so the total has the same bits whatever
// the order of the terms and however they are split over ranks — the parallel layer promises bitwise-identical
// reduced totals on any number of ranks. Resolution 5.4e-20 (J, N or N m) per term, range +-2.1e9: a 1 mm
// glass bead's gravity work per step (1e-14 J) still counts to 1e-6 relative.
// A term or a total outside the range (or a term that is not finite) throws FixedSumOverflow: a sum that wrapped
// round gave no sign before, and a servo read its lid's stiffness as a wrong number (178d66c).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <stdexcept>

#include "core/vec3.hpp"

namespace dem {

struct FixedSumOverflow : std::overflow_error {
  using std::overflow_error::overflow_error;
};

// Throws FixedSumOverflow naming the term (fixed_sum.cpp): out of line, so the adds stay small.
[[noreturn, gnu::cold]] void fixed_sum_overflow(double term);

struct FixedSum {
  std::int64_t hi = 0;  // multiples of 2^-32
  std::int64_t lo = 0;  // multiples of 2^-64, in [0, 2^32) after every operation

  // Round to nearest by the 1.5 * 2^52 shift: one add and one subtract, no libm call on baseline x86-64.
  // Exact for |y| < 2^51. IEEE semantics (no -ffast-math) keep (y + c) - c from being folded to y.
  static double round_small(double y) { return (y + 0x1.8p52) - 0x1.8p52; }

  void add(double x) {
    add_lazy(x);
    normalize();
  }
  // add() without the carry, for a loop's running sum that is normalised once when the loop ends (normalize(), or
  // operator+= into another sum). The total is the same integer, so the same bits, as long as fewer than 2^30
  // terms come between two normalisations; the carry is what made add() a chain of dependent steps.
  void add_lazy(double x) {
    const double y = x * 0x1p32;                         // exact: a power-of-two scale
    if (!(std::abs(y) < 0x1p63)) [[unlikely]] fixed_sum_overflow(x);  // also NaN: the cast below needs |y| < 2^63
    const double whole = std::trunc(y);
    const double frac = round_small((y - whole) * 0x1p32);  // y - whole is exact, in (-1, 1)
    if (__builtin_add_overflow(hi, static_cast<std::int64_t>(whole), &hi)) [[unlikely]] fixed_sum_overflow(x);
    lo += static_cast<std::int64_t>(frac);
  }
  void normalize() {
    const std::int64_t carry = lo >> 32;  // arithmetic shift: floor(lo / 2^32)
    if (__builtin_add_overflow(hi, carry, &hi)) [[unlikely]] fixed_sum_overflow(value());
    lo -= carry * (std::int64_t{1} << 32);
  }
  double value() const { return static_cast<double>(hi) * 0x1p-32 + static_cast<double>(lo) * 0x1p-64; }
  FixedSum& operator+=(const FixedSum& o) {
    if (__builtin_add_overflow(hi, o.hi, &hi)) [[unlikely]] fixed_sum_overflow(o.value());
    lo += o.lo;
    normalize();
    return *this;
  }
};

// sum += every term of terms[0, n), each as add() would take it: the same integer, so the same bits. A vector loop
// for terms below 2^19 in magnitude (the 1.5 * 2^52 shift then gives the integers directly); a block with a larger,
// out-of-range or non-finite term goes through add(), which throws as it does.
void add_exact(FixedSum& sum, const double* terms, std::size_t n);

struct FixedVec3 {
  FixedSum x, y, z;
  void add(const Vec3& v) { x.add(v.x); y.add(v.y); z.add(v.z); }
  void add_lazy(const Vec3& v) { x.add_lazy(v.x); y.add_lazy(v.y); z.add_lazy(v.z); }  // see FixedSum::add_lazy
  void normalize() { x.normalize(); y.normalize(); z.normalize(); }
  Vec3 value() const { return {x.value(), y.value(), z.value()}; }
};

}  // namespace dem
