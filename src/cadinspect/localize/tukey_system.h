// The normal equations of one robust Gauss-Newton step on six parameters, shared by the
// camera pose refinement and the element pose fit: Tukey's biweight (c = 4.685 scale)
// on residuals whose scale is 1.4826 times their median absolute value, floored.
#pragma once

#include <Eigen/Core>

#include <vector>

namespace cadinspect {

struct TukeySystem {
  Eigen::Matrix<double, 6, 6> h = Eigen::Matrix<double, 6, 6>::Zero();  // sum of w J^T J
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();  // sum of w J^T r
  int inliers = 0;          // residuals with a non-zero weight
  double median_abs = 0;    // median |residual| (the upper middle one for an even count)
  double scale = 0;         // the robust scale used
};

// Tukey's biweight of each residual, (1 - (r / c)^2)^2 inside c = 4.685 scale and 0
// outside, with the scale 1.4826 times the residuals' median absolute value (the upper
// middle one for an even count), floored at min_scale; the scale and that median go to
// *scale and *median_abs when given.
std::vector<double> TukeyWeights(const std::vector<double>& residuals, double min_scale, double* scale = nullptr,
                                 double* median_abs = nullptr);

// rows[i] = d residual_i / d parameters.
TukeySystem BuildTukeySystem(const std::vector<double>& residuals, const std::vector<Eigen::Matrix<double, 1, 6>>& rows,
                             double min_scale);

}  // namespace cadinspect
