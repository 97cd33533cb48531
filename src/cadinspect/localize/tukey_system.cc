#include "cadinspect/localize/tukey_system.h"

#include <algorithm>
#include <cmath>

#include "cadinspect/util/check.h"

namespace cadinspect {

std::vector<double> TukeyWeights(const std::vector<double>& residuals, double min_scale, double* scale,
                                 double* median_abs) {
  std::vector<double> weights(residuals.size(), 0.0);
  double median = 0;
  if (!residuals.empty()) {
    std::vector<double> absolute(residuals.size());
    for (std::size_t i = 0; i < residuals.size(); ++i) absolute[i] = std::abs(residuals[i]);
    // The upper middle value for an even count (the camera refinement's figures were
    // measured so).
    const auto mid = absolute.begin() + static_cast<std::ptrdiff_t>(absolute.size() / 2);
    std::nth_element(absolute.begin(), mid, absolute.end());
    median = *mid;
  }
  const double s = std::max(min_scale, 1.4826 * median);
  const double c = 4.685 * s;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const double r = residuals[i];
    if (std::abs(r) >= c) continue;
    const double t = 1 - (r / c) * (r / c);
    weights[i] = t * t;
  }
  if (scale != nullptr) *scale = s;
  if (median_abs != nullptr) *median_abs = median;
  return weights;
}

TukeySystem BuildTukeySystem(const std::vector<double>& residuals, const std::vector<Eigen::Matrix<double, 1, 6>>& rows,
                             double min_scale) {
  CADINSPECT_CHECK(residuals.size() == rows.size()) << "one Jacobian row per residual";
  TukeySystem system;
  if (residuals.empty()) return system;
  const std::vector<double> weights = TukeyWeights(residuals, min_scale, &system.scale, &system.median_abs);
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const double w = weights[i];
    if (w <= 0) continue;
    system.h += w * rows[i].transpose() * rows[i];
    system.g += w * rows[i].transpose() * residuals[i];
    ++system.inliers;
  }
  return system;
}

}  // namespace cadinspect
