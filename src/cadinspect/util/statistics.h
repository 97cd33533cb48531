// Robust statistics shared by the calibration, the discrimination and the turntable
// chain: the median (the mean of the two middle values for an even count) and the
// median absolute deviation.
#pragma once

#include <vector>

namespace cadinspect {

// NaN when empty. Takes a copy (nth_element reorders it).
double Median(std::vector<double> values);
// median(|x - median(x)|), unscaled (times 1.4826 for a Gaussian's sigma); NaN when empty.
double MedianAbsoluteDeviation(const std::vector<double>& values);

}  // namespace cadinspect
