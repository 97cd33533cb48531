#include "cadinspect/report/overlay.h"

#include <opencv2/imgproc.hpp>

namespace cadinspect {

cv::Mat DrawEdgelets(const cv::Mat& grey, const std::vector<const ElementView*>& views, int radius) {
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  const cv::Scalar colours[3] = {cv::Scalar(150, 150, 150), cv::Scalar(40, 40, 230), cv::Scalar(60, 200, 60)};
  // Grey first, then green, then red on top: what failed stays visible.
  for (int state : {0, 2, 1}) {
    for (const ElementView* view : views) {
      for (std::size_t i = 0; i < view->pixels.size(); ++i) {
        if (view->states[i] != state) continue;
        const cv::Point centre(static_cast<int>(std::lround(view->pixels[i].x())),
                               static_cast<int>(std::lround(view->pixels[i].y())));
        cv::circle(colour, centre, radius, colours[state], cv::FILLED, cv::LINE_8);
      }
    }
  }
  return colour;
}

}  // namespace cadinspect
