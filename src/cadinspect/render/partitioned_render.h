// Reference rendering split into sub-images (paper 003 §4.3.1): the image is cut into
// tiles, each rendered as its own small camera (the same intrinsics, the principal point
// shifted), and the tiles are shared among workers. Two schedules:
// - greedy (the paper's): a latency model fitted offline predicts each tile's render
//   time from the captured image's tile (contrast, brightness, edge count; a quadratic
//   polynomial), and the longest-predicted tile goes to the least-loaded worker (LPT);
//   each worker then renders its tiles in order on one thread;
// - work stealing: oneTBB hands tiles to idle threads as they go.
// Both write the same buffers as one whole-image Render() (tested).
#pragma once

#include <opencv2/core.hpp>

#include <array>
#include <vector>

#include "cadinspect/render/renderer.h"

namespace cadinspect {

// Tiles of at most tile x tile pixels covering the image, row-major.
std::vector<cv::Rect> SplitImage(cv::Size size, int tile);

// The camera of a sub-image: the same optics, the principal point moved.
Camera CropCamera(const Camera& camera, const cv::Rect& rect);

struct SubImageFeatures {
  double contrast = 0;    // standard deviation of the grey values (0..255)
  double brightness = 0;  // mean grey (0..255)
  double edges = 0;       // Canny edge pixels per 1000 pixels
  std::array<double, 3> AsArray() const { return {contrast, brightness, edges}; }
};
SubImageFeatures ComputeSubImageFeatures(const cv::Mat& grey_u8);

// latency = c · [1, f1, f2, f3, f1², f2², f3², f1 f2, f1 f3, f2 f3] (seconds).
class RenderLatencyModel {
 public:
  // Least squares over training tiles; at least 10 samples.
  static RenderLatencyModel Fit(const std::vector<SubImageFeatures>& features, const std::vector<double>& seconds);
  double Predict(const SubImageFeatures& features) const;
  const std::array<double, 10>& coefficients() const { return c_; }

 private:
  std::array<double, 10> c_{};
};

// Longest processing time first: tile indices per worker, deterministic (ties to the
// lower worker and tile index).
std::vector<std::vector<int>> GreedyAssign(const std::vector<double>& predicted_seconds, int workers);

// Renders the tiles into full-size buffers: each worker (a std::thread) renders its
// assigned tiles one after another with a single thread.
RenderBuffers RenderAssigned(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                             const std::vector<cv::Rect>& tiles, const std::vector<std::vector<int>>& assignment,
                             const RenderOptions& options = {});
// The same tiles scheduled by oneTBB work stealing.
RenderBuffers RenderTilesStealing(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                                  const std::vector<cv::Rect>& tiles, const RenderOptions& options = {});

// One tile alone on the calling thread (for fitting the latency model).
RenderBuffers RenderTile(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                         const cv::Rect& tile, const RenderOptions& options = {});

}  // namespace cadinspect
