#include "cadinspect/localize/tukey_system.h"

#include <algorithm>
#include <cmath>

#include "cadinspect/util/check.h"

namespace cadinspect {

TukeySystem BuildTukeySystem(const std::vector<double>& residuals, const std::vector<Eigen::Matrix<double, 1, 6>>& rows,
                             double min_scale) {
  CADINSPECT_CHECK(residuals.size() == rows.size()) << "one Jacobian row per residual";
  TukeySystem system;
  if (residuals.empty()) return system;
  std::vector<double> absolute(residuals.size());
  for (std::size_t i = 0; i < residuals.size(); ++i) absolute[i] = std::abs(residuals[i]);
  // The upper middle value for an even count (the camera refinement's figures were
  // measured so).
  const auto mid = absolute.begin() + static_cast<std::ptrdiff_t>(absolute.size() / 2);
  std::nth_element(absolute.begin(), mid, absolute.end());
  system.median_abs = *mid;
  system.scale = std::max(min_scale, 1.4826 * system.median_abs);
  const double c = 4.685 * system.scale;
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    const double r = residuals[i];
    if (std::abs(r) >= c) continue;
    const double t = 1 - (r / c) * (r / c);
    const double w = t * t;
    system.h += w * rows[i].transpose() * rows[i];
    system.g += w * rows[i].transpose() * r;
    ++system.inliers;
  }
  return system;
}

}  // namespace cadinspect
