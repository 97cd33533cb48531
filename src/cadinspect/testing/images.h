// Image helpers for tests.
#pragma once

#include <opencv2/core.hpp>

#include <cstring>

namespace cadinspect::testing {

// Same size, type and bytes (NaNs compare by their bits).
inline bool BitEqual(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int r = 0; r < a.rows; ++r)
    if (std::memcmp(a.ptr(r), b.ptr(r), static_cast<std::size_t>(a.cols) * a.elemSize()) != 0) return false;
  return true;
}

}  // namespace cadinspect::testing
