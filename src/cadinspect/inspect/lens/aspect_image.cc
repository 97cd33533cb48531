#include "cadinspect/inspect/lens/aspect_image.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kStripes[] = "<stripes>";
constexpr char kAspect[] = "<aspect image>";

// The white length of frame n's pattern on (-inf, x) measured from the stripe that
// starts at n Delta: W(y) = floor(y / T) T_B + min(y mod T, T_B), y = x - n Delta. It
// is continuous and piecewise linear, so the box filter is a difference of two values
// (exact for any real coordinates, negative ones included).
double WhiteBefore(const StripeOptions& stripes, double x_px, int frame) {
  const double period = stripes.period_px;
  const double y = x_px - static_cast<double>(frame) * stripes.shift_px;
  const double cycles = std::floor(y / period);
  const double in_period = std::min(std::max(y - cycles * period, 0.0), period);
  return cycles * stripes.white_px + std::min(in_period, static_cast<double>(stripes.white_px));
}

}  // namespace

void StripeOptions::Check() const {
  if (period_px < 2) throw InputError(kStripes, "period_px", "expected T >= 2 monitor pixels");
  if (white_px < 1 || white_px >= period_px)
    throw InputError(kStripes, "white_px", "expected 1 <= T_B < T (T = " + std::to_string(period_px) + ")");
  if (shift_px < 1) throw InputError(kStripes, "shift_px", "expected Delta >= 1 monitor pixel");
  // Eq. 10: Delta = alpha T / s with s natural, i.e. Delta divides T_B (= alpha T).
  if (white_px % shift_px != 0)
    throw InputError(kStripes, "shift_px",
                     "expected Delta dividing T_B (eq. 10: Delta = alpha T / s, s natural), got " +
                         std::to_string(shift_px) + " for T_B = " + std::to_string(white_px));
  // N Delta = T: the stripe visits every position of the period exactly once.
  if (period_px % shift_px != 0)
    throw InputError(kStripes, "shift_px",
                     "expected Delta dividing T (N = T / Delta frames), got " +
                         std::to_string(shift_px) + " for T = " + std::to_string(period_px));
}

double StripeValue(const StripeOptions& stripes, double x_px, int frame) {
  const double period = stripes.period_px;
  const double y = x_px - static_cast<double>(frame) * stripes.shift_px;
  const double in_period = y - std::floor(y / period) * period;
  return in_period < stripes.white_px ? 1.0 : 0.0;
}

double StripeCoverage(const StripeOptions& stripes, double x0_px, double x1_px, int frame) {
  CADINSPECT_CHECK(std::isfinite(x0_px) && std::isfinite(x1_px));
  // A zero-width window is the point value (a caller's limit, not an error).
  if (!(x1_px > x0_px)) return StripeValue(stripes, x0_px, frame);
  const double white = WhiteBefore(stripes, x1_px, frame) - WhiteBefore(stripes, x0_px, frame);
  return std::min(1.0, std::max(0.0, white / (x1_px - x0_px)));
}

double AspectValue(const StripeOptions& stripes, double x_px) {
  const int frames = stripes.Frames();
  double sum = 0;
  for (int n = 0; n < frames; ++n) sum += StripeValue(stripes, x_px, n);
  return sum / frames;
}

cv::Mat AspectImage(const std::vector<cv::Mat>& frames) {
  if (frames.empty()) throw InputError(kAspect, "frames", "expected at least one frame");
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string key = "frames[" + std::to_string(i) + "]";
    if (frames[i].empty()) throw InputError(kAspect, key, "expected a non-empty image");
    if (frames[i].type() != CV_8UC1) throw InputError(kAspect, key, "expected a CV_8UC1 image");
    if (frames[i].size() != frames[0].size())
      throw InputError(kAspect, key,
                       "expected the size of frames[0] (" + std::to_string(frames[0].cols) + " x " +
                           std::to_string(frames[0].rows) + ")");
  }
  // Integer sums, then round half up: exact and independent of summation order.
  const int rows = frames[0].rows, cols = frames[0].cols;
  const std::int64_t n = static_cast<std::int64_t>(frames.size());
  cv::Mat aspect(rows, cols, CV_8UC1);
  std::vector<std::int64_t> sum(cols);
  for (int y = 0; y < rows; ++y) {
    std::fill(sum.begin(), sum.end(), 0);
    for (const cv::Mat& frame : frames) {
      const std::uint8_t* row = frame.ptr<std::uint8_t>(y);
      for (int x = 0; x < cols; ++x) sum[x] += row[x];
    }
    std::uint8_t* out = aspect.ptr<std::uint8_t>(y);
    for (int x = 0; x < cols; ++x) out[x] = static_cast<std::uint8_t>((2 * sum[x] + n) / (2 * n));
  }
  return aspect;
}

}  // namespace cadinspect
