#include "cadinspect/sim/board_images.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cadinspect/sim/random.h"

namespace cadinspect {

cv::Mat RenderBoardImage(const Camera& camera, const Rigid3& cam_from_board, const ChessboardSpec& board,
                         const BoardImageOptions& options, int image_index) {
  const Rigid3 board_from_cam = cam_from_board.Inverse();
  const double sq = board.square_mm;
  // The board: squares from -sq to inner * sq, a white margin one square wide around.
  const double x0 = -2 * sq, x1 = (board.inner_x + 1) * sq, y0 = -2 * sq, y1 = (board.inner_y + 1) * sq;
  const int n = std::max(1, options.samples);
  cv::Mat image(camera.height(), camera.width(), CV_8UC1);
  tbb::parallel_for(0, camera.height(), [&](int v) {
    Random random = Random::Stream(options.seed, static_cast<std::uint64_t>(image_index) * 100003u + v);
    for (int u = 0; u < camera.width(); ++u) {
      double sum = 0;
      for (int a = 0; a < n; ++a) {
        for (int b = 0; b < n; ++b) {
          const Eigen::Vector2d pixel(u - 0.5 + (b + 0.5) / n, v - 0.5 + (a + 0.5) / n);
          const Ray3 ray = camera.Unproject(pixel);
          const Eigen::Vector3d origin = board_from_cam * ray.origin;
          const Eigen::Vector3d direction = board_from_cam.rotation() * ray.direction;
          double grey = options.background;
          if (std::abs(direction.z()) > 1e-12) {
            const double t = -origin.z() / direction.z();
            if (t > 0) {
              const Eigen::Vector3d p = origin + t * direction;
              if (p.x() >= x0 && p.x() < x1 && p.y() >= y0 && p.y() < y1) {
                grey = options.white;
                if (p.x() >= -sq && p.x() < board.inner_x * sq && p.y() >= -sq && p.y() < board.inner_y * sq) {
                  const long i = static_cast<long>(std::floor(p.x() / sq)), j = static_cast<long>(std::floor(p.y() / sq));
                  grey = ((i + j) % 2 == 0) ? options.black : options.white;
                }
              }
            }
          }
          sum += grey;
        }
      }
      const double value = sum / (n * n) + options.noise_sigma * random.Normal();
      image.at<std::uint8_t>(v, u) = static_cast<std::uint8_t>(std::clamp(std::lround(value), 0l, 255l));
    }
  });
  return image;
}

std::vector<Rigid3> BoardCalibrationPoses(const Camera& camera, const ChessboardSpec& board, int count,
                                          double max_tilt_deg, std::uint64_t seed) {
  Random random = Random::Stream(seed, 0xB0A2D);
  const double width_mm = (board.inner_x + 3) * board.square_mm, height_mm = (board.inner_y + 3) * board.square_mm;
  // The distance at which the board (with margin) fills 60 % of the image's width.
  const double distance = camera.fx() * std::max(width_mm / (0.6 * camera.width()), height_mm / (0.6 * camera.height()));
  const Eigen::Vector3d centre_in_board((board.inner_x - 1) * board.square_mm / 2, (board.inner_y - 1) * board.square_mm / 2, 0);
  std::vector<Rigid3> poses;
  while (static_cast<int>(poses.size()) < count) {
    const double tilt = random.Uniform(0.2, 1.0) * max_tilt_deg * std::numbers::pi / 180;
    const double axis_angle = random.Uniform(0, 2 * std::numbers::pi);
    const Eigen::Vector3d axis(std::cos(axis_angle), std::sin(axis_angle), 0);
    const double roll = random.Uniform(-0.4, 0.4);
    const Eigen::Matrix3d cam_from_board_rotation =
        (Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(tilt, axis)).toRotationMatrix();
    // The board's centre in front of the camera, somewhat off the optical axis.
    const double z = distance * random.Uniform(0.9, 1.6);
    const Eigen::Vector3d centre_in_cam(random.Uniform(-0.15, 0.15) * camera.width() * z / camera.fx(),
                                        random.Uniform(-0.15, 0.15) * camera.height() * z / camera.fy(), z);
    const Eigen::Vector3d translation = centre_in_cam - cam_from_board_rotation * centre_in_board;
    const Rigid3 pose(cam_from_board_rotation, translation);
    // Every inner corner, and a square beyond, inside the image.
    bool inside = true;
    for (double x : {-1.0, static_cast<double>(board.inner_x)}) {
      for (double y : {-1.0, static_cast<double>(board.inner_y)}) {
        Eigen::Vector2d pixel;
        inside = inside && camera.Project(pose * Eigen::Vector3d(x * board.square_mm, y * board.square_mm, 0), &pixel) &&
                 camera.IsInside(pixel, 5);
      }
    }
    if (inside) poses.push_back(pose);
  }
  return poses;
}

}  // namespace cadinspect
