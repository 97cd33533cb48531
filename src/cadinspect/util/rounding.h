// Rounding to the nearest integer, halves away from zero: std::lround's answer without
// its library call (glibc's lround is not inlined without -ffast-math, and the evidence
// tests round a pixel position for every step along every search line).
#pragma once

namespace cadinspect {

// |v| < 2^52 (pixel and bin indices).
inline long RoundHalfAway(double v) {
  const long t = static_cast<long>(v);  // towards zero
  const double fraction = v - static_cast<double>(t);  // exact for |v| < 2^52
  return fraction >= 0.5 ? t + 1 : fraction <= -0.5 ? t - 1 : t;
}

}  // namespace cadinspect
