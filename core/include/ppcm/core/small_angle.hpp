// sin and 1 - cos of the small angles of a strip's joints, without libm.
#pragma once

#include <cmath>

namespace ppcm {

// sin a and 1 - cos a. A strip's joints bend by a few hundredths of a
// radian each, so most angles take the Taylor series (|a| <= 0.5: the first
// omitted terms, a^17/17! and a^18/18!, are below 5e-20 relative, under half an ulp);
// it is cheaper than libm's sincos and gives 1 - cos a with no
// cancellation. Larger angles (the revolute input) go to libm.
// The polynomials in a^2 are evaluated in Estrin's form (pairs, then pairs
// of pairs), three multiply-adds deep instead of Horner's eight: in the
// chart's shots each joint's angle depends on the one before, so the
// latency of this evaluation is on the critical path (perf).
//
// The joints of a strip at n >= 20 mostly bend by less than 1/8 rad; there
// the series stops at a^9 and a^10 (the first omitted terms, a^11/11! and
// a^12/12!, are below 2.4e-17 relative, a tenth of 2^-52): 10 of the 16
// terms, a sixth of the forward kinematics' arithmetic per joint.
inline void small_angle_sin_omc(double a, double* sin_a, double* one_minus_cos_a) {
  if (std::abs(a) <= 0.125) {
    const double x2 = a * a, x4 = x2 * x2, x8 = x4 * x4;
    const double s = (1.0 - x2 * (1.0 / 6)) + x4 * (1.0 / 120 - x2 * (1.0 / 5040)) + x8 * (1.0 / 362880);
    const double c = (0.5 - x2 * (1.0 / 24)) + x4 * (1.0 / 720 - x2 * (1.0 / 40320)) + x8 * (1.0 / 3628800);
    *sin_a = a * s;
    *one_minus_cos_a = x2 * c;
    return;
  }
  if (std::abs(a) <= 0.5) {
    const double x2 = a * a, x4 = x2 * x2, x8 = x4 * x4;
    const double s = (1.0 - x2 * (1.0 / 6)) + x4 * (1.0 / 120 - x2 * (1.0 / 5040)) +
                     x8 * ((1.0 / 362880 - x2 * (1.0 / 39916800)) +
                           x4 * (1.0 / 6227020800.0 - x2 * (1.0 / 1307674368000.0)));
    const double c = (0.5 - x2 * (1.0 / 24)) + x4 * (1.0 / 720 - x2 * (1.0 / 40320)) +
                     x8 * ((1.0 / 3628800 - x2 * (1.0 / 479001600.0)) +
                           x4 * (1.0 / 87178291200.0 - x2 * (1.0 / 20922789888000.0)));
    *sin_a = a * s;
    *one_minus_cos_a = x2 * c;
    return;
  }
  const double s = std::sin(a), c = std::cos(a);
  *sin_a = s;
  *one_minus_cos_a = c > 0.0 ? s * s / (1.0 + c) : 1.0 - c;
}

}  // namespace ppcm
