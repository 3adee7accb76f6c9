#include "core/fixed_sum.hpp"

#include <fmt/format.h>

namespace dem {

void fixed_sum_overflow(double term) {
  throw FixedSumOverflow(fmt::format("an exact sum (FixedSum) passed its range of +-2.1e9 (adding {:.6g}): a force, "
                                     "stiffness or energy total this large is outside what the run's sums hold", term));
}

}  // namespace dem
