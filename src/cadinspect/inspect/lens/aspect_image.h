// Stripe lighting and the aspect image (paper 004, §3.2-3.3.1, table 1).
//
// The TFT back-light shows a square wave P(x) of period T (monitor pixels) whose white
// stripe is T_B wide (duty cycle alpha = T_B / T). Between consecutive images it moves
// by Delta = alpha T / s (eq. 10, s a natural number, 1 <= s <= alpha T). The aspect
// image is the mean of the sequence (eq. 9), M(x) = 1/N sum_{n=0}^{N-1} P(x - n Delta).
// Its background is homogeneous (M = alpha everywhere) exactly when the white stripe
// has visited every position of the period once, N Delta = T: so N = T / Delta and
// Delta must divide T. The paper's table 1: T_B = 6, T = 18, Delta = 1 (s = 6), N = 18.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace cadinspect {

struct StripeOptions {
  int white_px = 6;     // T_B
  int period_px = 18;   // T
  int shift_px = 1;     // Delta

  // InputError("<stripes>", field, ...): T_B in [1, T), Delta by eq. 10 (alpha T / Delta
  // a natural number) and T / Delta a natural number.
  void Check() const;
  int Frames() const { return period_px / shift_px; }  // N
  double DutyCycle() const { return static_cast<double>(white_px) / period_px; }
};

// P(x - n Delta) in {0, 1} at monitor coordinate x (monitor pixels, any real): white on
// [k T + n Delta, k T + n Delta + T_B).
double StripeValue(const StripeOptions& stripes, double x_px, int frame);
// The fraction of [x0, x1) (x1 > x0) that is white in frame n (the box-filtered pattern).
double StripeCoverage(const StripeOptions& stripes, double x0_px, double x1_px, int frame);
// Eq. 9 on the 1-D pattern: M(x).
double AspectValue(const StripeOptions& stripes, double x_px);

// Eq. 9 on images: the per-pixel mean of the frames (all CV_8UC1 of one size, at least
// one), rounded to CV_8UC1. InputError("<aspect image>", "frames[i]", ...) otherwise.
cv::Mat AspectImage(const std::vector<cv::Mat>& frames);

}  // namespace cadinspect
