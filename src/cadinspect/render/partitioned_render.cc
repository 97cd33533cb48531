#include "cadinspect/render/partitioned_render.h"

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <numeric>
#include <thread>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

std::array<double, 10> Terms(const SubImageFeatures& f) {
  const double a = f.contrast / 100, b = f.brightness / 100, c = f.edges / 100;  // O(1) scales
  return {1, a, b, c, a * a, b * b, c * c, a * b, a * c, b * c};
}

void Allocate(const RenderOptions& options, cv::Size size, RenderBuffers* out) {
  if (options.depth) out->depth.create(size, CV_32F);
  if (options.part_id) out->part_id.create(size, CV_32S);
  if (options.triangle_id) out->triangle_id.create(size, CV_32S);
  if (options.normal) out->normal.create(size, CV_32FC3);
  if (options.shaded) out->shaded.create(size, CV_32F);
}

void Paste(const RenderBuffers& tile, const cv::Rect& rect, RenderBuffers* out) {
  auto copy = [&](const cv::Mat& from, cv::Mat& to) {
    if (!from.empty()) from.copyTo(to(rect));
  };
  copy(tile.depth, out->depth);
  copy(tile.part_id, out->part_id);
  copy(tile.triangle_id, out->triangle_id);
  copy(tile.normal, out->normal);
  copy(tile.shaded, out->shaded);
}

}  // namespace

std::vector<cv::Rect> SplitImage(cv::Size size, int tile) {
  CADINSPECT_CHECK(tile > 0 && size.width > 0 && size.height > 0) << "SplitImage";
  std::vector<cv::Rect> out;
  for (int y = 0; y < size.height; y += tile)
    for (int x = 0; x < size.width; x += tile)
      out.emplace_back(x, y, std::min(tile, size.width - x), std::min(tile, size.height - y));
  return out;
}

Camera CropCamera(const Camera& camera, const cv::Rect& rect) {
  CADINSPECT_CHECK(rect.x >= 0 && rect.y >= 0 && rect.width > 0 && rect.height > 0 &&
                   rect.x + rect.width <= camera.width() && rect.y + rect.height <= camera.height())
      << "CropCamera: rect outside the image";
  if (camera.model() == CameraModel::kTelecentric)
    return Camera::Telecentric(rect.width, rect.height, camera.fx(), camera.fy(), camera.cx() - rect.x,
                               camera.cy() - rect.y);
  return Camera::Pinhole(rect.width, rect.height, camera.fx(), camera.fy(), camera.cx() - rect.x, camera.cy() - rect.y,
                         camera.distortion());
}

SubImageFeatures ComputeSubImageFeatures(const cv::Mat& grey) {
  CADINSPECT_CHECK(grey.type() == CV_8UC1 && !grey.empty()) << "ComputeSubImageFeatures needs an 8-bit grey image";
  cv::Scalar mean, stddev;
  cv::meanStdDev(grey, mean, stddev);
  cv::Mat edges;
  cv::Canny(grey, edges, 50, 150);
  SubImageFeatures f;
  f.brightness = mean[0];
  f.contrast = stddev[0];
  f.edges = 1000.0 * cv::countNonZero(edges) / static_cast<double>(grey.total());
  return f;
}

RenderLatencyModel RenderLatencyModel::Fit(const std::vector<SubImageFeatures>& features,
                                           const std::vector<double>& seconds) {
  if (features.size() != seconds.size() || features.size() < 10)
    throw InputError("<training>", "samples", "expected at least 10 tiles with one time each");
  Eigen::MatrixXd a(static_cast<Eigen::Index>(features.size()), 10);
  Eigen::VectorXd b(static_cast<Eigen::Index>(features.size()));
  for (std::size_t i = 0; i < features.size(); ++i) {
    const auto t = Terms(features[i]);
    for (int k = 0; k < 10; ++k) a(static_cast<Eigen::Index>(i), k) = t[static_cast<std::size_t>(k)];
    b(static_cast<Eigen::Index>(i)) = seconds[i];
  }
  const Eigen::VectorXd c = a.completeOrthogonalDecomposition().solve(b);
  RenderLatencyModel model;
  for (int k = 0; k < 10; ++k) model.c_[static_cast<std::size_t>(k)] = c(k);
  return model;
}

double RenderLatencyModel::Predict(const SubImageFeatures& features) const {
  const auto t = Terms(features);
  double sum = 0;
  for (std::size_t k = 0; k < 10; ++k) sum += c_[k] * t[k];
  return std::max(0.0, sum);
}

std::vector<std::vector<int>> GreedyAssign(const std::vector<double>& predicted, int workers) {
  CADINSPECT_CHECK(workers >= 1) << "GreedyAssign: workers " << workers;
  std::vector<int> order(predicted.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return predicted[static_cast<std::size_t>(a)] > predicted[static_cast<std::size_t>(b)]; });
  std::vector<std::vector<int>> out(static_cast<std::size_t>(workers));
  std::vector<double> load(static_cast<std::size_t>(workers), 0.0);
  for (int tile : order) {
    const auto w = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    out[w].push_back(tile);
    load[w] += predicted[static_cast<std::size_t>(tile)];
  }
  return out;
}

RenderBuffers RenderTile(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                         const cv::Rect& tile, const RenderOptions& options) {
  tbb::task_arena one(1);
  RenderBuffers out;
  one.execute([&] { out = Render(raycaster, CropCamera(camera, tile), cam_from_world, options); });
  return out;
}

RenderBuffers RenderAssigned(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                             const std::vector<cv::Rect>& tiles, const std::vector<std::vector<int>>& assignment,
                             const RenderOptions& options) {
  RenderBuffers out;
  Allocate(options, cv::Size(camera.width(), camera.height()), &out);
  std::vector<std::thread> threads;
  for (const auto& mine : assignment)
    threads.emplace_back([&, mine] {
      for (int t : mine) {
        CADINSPECT_CHECK(t >= 0 && t < static_cast<int>(tiles.size())) << "tile " << t;
        Paste(RenderTile(raycaster, camera, cam_from_world, tiles[static_cast<std::size_t>(t)], options),
              tiles[static_cast<std::size_t>(t)], &out);
      }
    });
  for (auto& t : threads) t.join();
  return out;
}

RenderBuffers RenderTilesStealing(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                                  const std::vector<cv::Rect>& tiles, const RenderOptions& options) {
  RenderBuffers out;
  Allocate(options, cv::Size(camera.width(), camera.height()), &out);
  tbb::parallel_for(std::size_t{0}, tiles.size(), [&](std::size_t t) {
    Paste(Render(raycaster, CropCamera(camera, tiles[t]), cam_from_world, options), tiles[t], &out);
  });
  return out;
}

}  // namespace cadinspect
