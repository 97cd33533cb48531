#include "cadinspect/inspect/surface/turntable_calibration.h"

#include <tbb/parallel_for.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kTurntableDegToRad = std::numbers::pi / 180.0;

double SquaredDistance(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b) {
  double sum = 0;
  for (std::size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return sum;
}

// The order closer to `previous`: as found, or turned by 180 degrees (reversed).
void OrderLike(const std::vector<Eigen::Vector2d>& previous, std::vector<Eigen::Vector2d>* corners) {
  if (previous.size() != corners->size() || corners->empty()) return;
  std::vector<Eigen::Vector2d> reversed(corners->rbegin(), corners->rend());
  if (SquaredDistance(reversed, previous) < SquaredDistance(*corners, previous)) *corners = std::move(reversed);
}

}  // namespace

std::vector<Eigen::Vector3d> CheckerboardSpec::Corners() const {
  std::vector<Eigen::Vector3d> corners;
  for (int j = 0; j < inner_y; ++j) {
    for (int i = 0; i < inner_x; ++i) corners.emplace_back(i * square_mm, j * square_mm, 0.0);
  }
  return corners;
}

void CheckerboardSpec::Check() const {
  if (inner_x < 3 || inner_y < 3) throw InputError("<options>", "inner_x", "expected at least 3 x 3 inner corners");
  if ((inner_x + inner_y) % 2 == 0) {
    throw InputError("<options>", "inner_y",
                     "expected inner corner counts of which one is even and one odd (a board that a half turn "
                     "does not map onto itself, so its first corner can be told)");
  }
  if (!(std::isfinite(square_mm) && square_mm > 0)) throw InputError("<options>", "square_mm", "expected a number > 0");
}

std::vector<Eigen::Vector2d> DetectCheckerboard(const cv::Mat& image, const CheckerboardSpec& board,
                                                const std::vector<Eigen::Vector2d>& previous) {
  board.Check();
  if (image.empty() || image.type() != CV_8U) {
    throw InputError("<image>", "", "expected an 8-bit grey image (got type " + std::to_string(image.type()) + ")");
  }
  // OpenCV's classic detector, then sub-pixel corners in a window of about a third of a
  // square.
  // The search on a lightly blurred copy (sensor noise makes many small contours, which
  // the quad search is slow on), first with a global threshold, then adaptive ones.
  std::vector<cv::Point2f> found;
  const cv::Size size(board.inner_x, board.inner_y);
  cv::Mat blurred;
  cv::GaussianBlur(image, blurred, cv::Size(), 1.0);
  const bool detected =
      cv::findChessboardCorners(blurred, size, found, cv::CALIB_CB_FAST_CHECK) ||
      cv::findChessboardCorners(blurred, size, found,
                                cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
  if (detected && static_cast<int>(found.size()) == board.inner_x * board.inner_y) {
    double spacing = 1e9;  // the shortest distance between neighbouring corners
    for (int j = 0; j < board.inner_y; ++j) {
      for (int i = 0; i + 1 < board.inner_x; ++i) {
        spacing = std::min(spacing, cv::norm(found[j * board.inner_x + i + 1] - found[j * board.inner_x + i]));
      }
    }
    const int half = std::clamp(static_cast<int>(spacing / 3), 2, 15);
    cv::cornerSubPix(image, found, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  } else {
    return {};
  }
  std::vector<Eigen::Vector2d> corners;
  corners.reserve(found.size());
  for (const cv::Point2f& p : found) corners.emplace_back(p.x, p.y);
  // A right-handed board frame seen from its +z side turns from x to y counter-clockwise
  // as the image is viewed (u right, v down); numbered the other way (mirrored), each
  // row is reversed.
  const Eigen::Vector2d along = corners[1] - corners[0], across = corners[board.inner_x] - corners[0];
  if (along.x() * across.y() - along.y() * across.x() > 0) {
    for (int j = 0; j < board.inner_y; ++j) {
      std::reverse(corners.begin() + j * board.inner_x, corners.begin() + (j + 1) * board.inner_x);
    }
  }
  // The square outside the first corner is black: compare its grey with the square
  // beside it (diagonal neighbours share a colour, side neighbours do not); a brighter
  // one means the board was numbered from its far end.
  const auto grey_at = [&](const Eigen::Vector2d& p) {
    const int u = std::clamp(static_cast<int>(std::lround(p.x())), 0, image.cols - 1);
    const int v = std::clamp(static_cast<int>(std::lround(p.y())), 0, image.rows - 1);
    return static_cast<double>(image.at<std::uint8_t>(v, u));
  };
  const Eigen::Vector2d step = corners[1] - corners[0], next_row = corners[board.inner_x] - corners[0];
  const double outside = grey_at(corners[0] - 0.5 * (step + next_row));
  const double beside = grey_at(corners[0] + 0.5 * (step - next_row));
  if (outside > beside) std::reverse(corners.begin(), corners.end());
  if (!previous.empty()) OrderLike(previous, &corners);
  return corners;
}

void TurntableCalibrationOptions::Check() const {
  camera.Check();
  centre.Check();
  if (!camera.square_pixels) {
    throw InputError("<options>", "square_pixels",
                     "expected true: a board turning on a table keeps its normal, so fx and fy cannot be told apart");
  }
  if (calibration_views < 0 || calibration_views == 1) {
    throw InputError("<options>", "calibration_views", "expected 0 (all) or at least 2");
  }
  if (!(max_turn_rms_px > 0)) throw InputError("<options>", "max_turn_rms_px", "expected a number > 0");
}

std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboardTurn(const std::vector<cv::Mat>& images,
                                                                  const CheckerboardSpec& board) {
  board.Check();
  for (std::size_t k = 0; k < images.size(); ++k) {
    if (images[k].empty() || images[k].type() != CV_8U) {
      throw InputError("<calibration>", "images[" + std::to_string(k) + "]", "expected an 8-bit grey image");
    }
  }
  // Detection in parallel, then one order along the turn.
  std::vector<std::vector<Eigen::Vector2d>> corners(images.size());
  tbb::parallel_for(std::size_t{0}, images.size(),
                    [&](std::size_t k) { corners[k] = DetectCheckerboard(images[k], board); });
  const std::vector<Eigen::Vector2d>* previous = nullptr;
  for (std::vector<Eigen::Vector2d>& found : corners) {
    if (found.empty()) continue;
    if (previous != nullptr) OrderLike(*previous, &found);
    previous = &found;
  }
  return corners;
}

TurntableCalibrationResult CalibrateTurntable(const std::vector<cv::Mat>& images,
                                              const std::vector<double>& angles_deg,
                                              const CheckerboardSpec& board,
                                              const TurntableCalibrationOptions& options) {
  options.Check();
  if (images.size() != angles_deg.size()) {
    throw InputError("<calibration>", "angles_deg", "expected one angle per image (" + std::to_string(images.size()) +
                                                        " images, " + std::to_string(angles_deg.size()) + " angles)");
  }
  if (images.empty()) throw InputError("<calibration>", "images", "expected at least one board image");
  return CalibrateTurntableFromCorners(DetectCheckerboardTurn(images, board), angles_deg, board,
                                       images.front().cols, images.front().rows, options);
}

TurntableCalibrationResult CalibrateTurntableFromCorners(const std::vector<std::vector<Eigen::Vector2d>>& corners,
                                                         const std::vector<double>& angles_deg,
                                                         const CheckerboardSpec& board, int width, int height,
                                                         const TurntableCalibrationOptions& options) {
  options.Check();
  board.Check();
  if (corners.size() != angles_deg.size()) {
    throw InputError("<calibration>", "angles_deg", "expected one angle per image (" + std::to_string(corners.size()) +
                                                        " images, " + std::to_string(angles_deg.size()) + " angles)");
  }
  const std::size_t per_board = static_cast<std::size_t>(board.inner_x) * board.inner_y;
  for (std::size_t k = 0; k < corners.size(); ++k) {
    if (!std::isfinite(angles_deg[k])) {
      throw InputError("<calibration>", "angles_deg[" + std::to_string(k) + "]", "expected a finite angle");
    }
    if (!corners[k].empty() && corners[k].size() != per_board) {
      throw InputError("<calibration>", "corners[" + std::to_string(k) + "]",
                       "expected " + std::to_string(per_board) + " corners or none");
    }
  }
  TurntableCalibrationResult result;
  result.images = static_cast<int>(corners.size());
  std::vector<int> detected;
  for (std::size_t k = 0; k < corners.size(); ++k) {
    if (!corners[k].empty()) detected.push_back(static_cast<int>(k));
  }
  result.detected = static_cast<int>(detected.size());
  const int needed = std::max(options.calibration_views, 5);
  if (result.detected < needed) {
    result.message = "the board was found in " + std::to_string(result.detected) + " of " +
                     std::to_string(result.images) + " images; at least " + std::to_string(needed) + " are needed";
    return result;
  }
  const int views = options.calibration_views > 0 ? options.calibration_views : result.detected;
  // The camera from views spread over the turn, the first detected image among them.
  const std::vector<Eigen::Vector3d> board_points = board.Corners();
  std::vector<std::vector<Eigen::Vector3d>> view_points;
  std::vector<std::vector<Eigen::Vector2d>> view_pixels;
  for (int v = 0; v < views; ++v) {
    const int k = detected[static_cast<std::size_t>(v) * detected.size() / views];
    view_points.push_back(board_points);
    view_pixels.push_back(corners[k]);
  }
  result.calibration = CalibrateTelecentric(view_points, view_pixels, width, height, options.camera);
  result.camera = result.calibration.camera;
  // The axis: one ellipse per corner over every detected image.
  std::vector<std::vector<Eigen::Vector2d>> tracks(board_points.size());
  for (int k : detected) {
    for (std::size_t c = 0; c < board_points.size(); ++c) tracks[c].push_back(corners[k][c]);
  }
  result.centre = FitTableCentre(tracks, options.centre);
  if (!result.centre.found) {
    result.message = "no table centre: " + result.centre.message;
    return result;
  }
  result.centre_px = result.centre.centre_px;
  // The table frame from the first calibration view's board.
  const Rigid3 cam_from_board = result.calibration.cam_from_board.front();
  if ((cam_from_board.rotation() * Eigen::Vector3d::UnitZ()).z() > 0) {
    result.message = "the board is seen from below (its normal points away from the camera)";
    return result;
  }
  const Eigen::Vector3d centre_on_board = TableCentreOnPlane(result.camera, cam_from_board, result.centre_px);
  const double first_angle = angles_deg[detected.front()];
  result.cam_from_table = cam_from_board * Rigid3::Translation(centre_on_board) *
                          Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), -first_angle * kTurntableDegToRad);
  // Every detected corner against where the calibration puts it at its table angle:
  // the first view's board turned about the axis by the angle since.
  const Rigid3 table_from_first_board = result.cam_from_table.Inverse() * result.calibration.cam_from_board.front();
  double sum = 0;
  int count = 0;
  for (int k : detected) {
    const Rigid3 cam_from_board_k =
        result.cam_from_table *
        Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), (angles_deg[k] - first_angle) * kTurntableDegToRad) *
        table_from_first_board;
    for (std::size_t c = 0; c < board_points.size(); ++c) {
      Eigen::Vector2d pixel;
      result.camera.Project(cam_from_board_k * board_points[c], &pixel);
      const double d = (pixel - corners[k][c]).norm();
      sum += d * d;
      result.turn_max_px = std::max(result.turn_max_px, d);
      ++count;
    }
  }
  result.turn_rms_px = std::sqrt(sum / std::max(count, 1));
  if (result.turn_rms_px > options.max_turn_rms_px) {
    result.message = "the board's corners do not follow the turn (RMS " + std::to_string(result.turn_rms_px) +
                     " px against the calibration): wrong angles or turning direction, or a wobbling table";
    return result;
  }
  result.ok = true;
  return result;
}

}  // namespace cadinspect
