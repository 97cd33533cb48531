#include "cadinspect/camera/camera_calibration.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <regex>

#include "cadinspect/util/error.h"

namespace cadinspect {

ChessboardSpec ChessboardSpec::Parse(const std::string& text, const std::string& option) {
  static const std::regex pattern(R"((\d+)x(\d+):([0-9]*\.?[0-9]+)(mm)?)");
  std::smatch m;
  if (!std::regex_match(text, m, pattern)) {
    throw InputError("<option>", option, "expected inner corners and square size as 9x6:25mm, got '" + text + "'");
  }
  ChessboardSpec spec;
  spec.inner_x = std::stoi(m[1]);
  spec.inner_y = std::stoi(m[2]);
  spec.square_mm = std::stod(m[3]);
  if (spec.inner_x < 2 || spec.inner_y < 2 || spec.inner_x > 100 || spec.inner_y > 100 || !(spec.square_mm > 0)) {
    throw InputError("<option>", option, "expected at least 2 x 2 inner corners and a square > 0 mm, got '" + text + "'");
  }
  return spec;
}

std::vector<cv::Point3f> ChessboardSpec::Corners() const {
  std::vector<cv::Point3f> corners;
  for (int j = 0; j < inner_y; ++j)
    for (int i = 0; i < inner_x; ++i)
      corners.emplace_back(static_cast<float>(i * square_mm), static_cast<float>(j * square_mm), 0.0f);
  return corners;
}

void CameraCalibrationOptions::Check() const {
  if (subpixel_window < 1 || subpixel_window > 30) throw InputError("<options>", "subpixel_window", "expected 1..30 px");
  if (min_images < 1) throw InputError("<options>", "min_images", "expected >= 1");
}

CameraCalibrationResult CalibrateCamera(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                                        const ChessboardSpec& board, const CameraCalibrationOptions& options) {
  options.Check();
  CameraCalibrationResult result;
  if (images.empty()) {
    result.message = "no images";
    return result;
  }
  const cv::Size size = images.front().size();
  const cv::Size pattern(board.inner_x, board.inner_y);
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::size_t> used;
  for (std::size_t k = 0; k < images.size(); ++k) {
    const cv::Mat& image = images[k];
    if (image.size() != size || image.type() != CV_8UC1) {
      throw InputError(k < names.size() ? names[k] : "<images>", "",
                       "expected an 8-bit grey image of " + std::to_string(size.width) + " x " +
                           std::to_string(size.height) + " like the first");
    }
    CalibrationImage info;
    info.name = k < names.size() ? names[k] : std::to_string(k);
    std::vector<cv::Point2f> corners;
    info.found = cv::findChessboardCorners(image, pattern, corners,
                                           cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (info.found) {
      cv::cornerSubPix(image, corners, cv::Size(options.subpixel_window, options.subpixel_window), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
      image_points.push_back(corners);
      object_points.push_back(board.Corners());
      used.push_back(k);
    }
    result.images.push_back(info);
  }
  result.used = static_cast<int>(used.size());
  if (result.used < options.min_images) {
    result.message = "the board (" + std::to_string(board.inner_x) + " x " + std::to_string(board.inner_y) +
                     " inner corners) was found in " + std::to_string(result.used) + " of " +
                     std::to_string(images.size()) + " images; expected at least " + std::to_string(options.min_images);
    return result;
  }
  int flags = 0;
  if (options.fix_k3) flags |= cv::CALIB_FIX_K3;
  if (options.zero_tangential) flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::Mat matrix, distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  result.rms_px = cv::calibrateCamera(object_points, image_points, size, matrix, distortion, rvecs, tvecs, flags);
  Camera::Distortion d{};
  for (int i = 0; i < 5 && i < distortion.cols * distortion.rows; ++i) d[static_cast<std::size_t>(i)] = distortion.at<double>(i);
  result.camera = Camera::Pinhole(size.width, size.height, matrix.at<double>(0, 0), matrix.at<double>(1, 1),
                                  matrix.at<double>(0, 2), matrix.at<double>(1, 2), d);
  for (std::size_t u = 0; u < used.size(); ++u) {
    std::vector<cv::Point2f> projected;
    cv::projectPoints(object_points[u], rvecs[u], tvecs[u], matrix, distortion, projected);
    double sum = 0;
    for (std::size_t i = 0; i < projected.size(); ++i) {
      const cv::Point2f e = projected[i] - image_points[u][i];
      sum += e.dot(e);
    }
    result.images[used[u]].rms_px = std::sqrt(sum / static_cast<double>(projected.size()));
  }
  result.ok = std::isfinite(result.rms_px);
  if (!result.ok) result.message = "calibrateCamera did not converge";
  return result;
}

}  // namespace cadinspect
