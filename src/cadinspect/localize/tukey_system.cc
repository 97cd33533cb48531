#include "cadinspect/localize/tukey_system.h"

#include <algorithm>
#include <cmath>

#include "cadinspect/util/check.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {

TukeySystem BuildTukeySystem(const std::vector<double>& residuals, const std::vector<Eigen::Matrix<double, 1, 6>>& rows,
                             double min_scale) {
  CADINSPECT_CHECK(residuals.size() == rows.size()) << "one Jacobian row per residual";
  TukeySystem system;
  if (residuals.empty()) return system;
  std::vector<double> absolute(residuals.size());
  for (std::size_t i = 0; i < residuals.size(); ++i) absolute[i] = std::abs(residuals[i]);
  system.median_abs = Median(absolute);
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
