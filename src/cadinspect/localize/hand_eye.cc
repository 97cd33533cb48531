#include "cadinspect/localize/hand_eye.h"


#include <tbb/parallel_for.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "cadinspect/localize/opencv_pose.h"
#include "cadinspect/sim/random.h"  // header only: seeded, platform-independent numbers
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

cv::Mat ToCvMatrix(const Eigen::Matrix3d& m) {
  cv::Mat out(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out.at<double>(i, j) = m(i, j);
  return out;
}

cv::Mat ToCvVector(const Eigen::Vector3d& v) { return (cv::Mat_<double>(3, 1) << v.x(), v.y(), v.z()); }

Rigid3 FromCv(const cv::Mat& rotation, const cv::Mat& translation) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = rotation.at<double>(i, j);
  return Rigid3::FromNoisyRotation(
      r, Eigen::Vector3d(translation.at<double>(0), translation.at<double>(1), translation.at<double>(2)));
}

// Board-frame corners, row-major (corner (i, j) at j * nx + i).
std::vector<cv::Point3d> BoardCorners(const CheckerboardOptions& board) {
  std::vector<cv::Point3d> corners;
  for (int j = 0; j < board.inner_corners_y; ++j)
    for (int i = 0; i < board.inner_corners_x; ++i)
      corners.emplace_back(i * board.square_mm, j * board.square_mm, 0.0);
  return corners;
}

// Grey of the board at board-frame (x, y): squares (a, b) with a in -1..nx-1 and b in
// -1..ny-1 are black when a + b is even (so the square diagonally before corner (0, 0)
// is black), then a white margin; -1 outside the board.
float BoardGrey(double x, double y, const CheckerboardOptions& board) {
  const double s = board.square_mm;
  const double m = board.margin_squares * s;
  if (x < -s - m || y < -s - m || x >= board.inner_corners_x * s + m || y >= board.inner_corners_y * s + m)
    return -1.0f;
  const long a = static_cast<long>(std::floor(x / s));
  const long b = static_cast<long>(std::floor(y / s));
  if (a < -1 || b < -1 || a > board.inner_corners_x - 1 || b > board.inner_corners_y - 1) return 0.9f;
  return ((a + b) % 2 == 0) ? 0.1f : 0.9f;
}

// Mean grey around `pt` (3x3), bilinear-free: nearest pixels.
double MeanGrey(const cv::Mat& grey8, const cv::Point2f& pt) {
  const int cx = static_cast<int>(std::lround(pt.x)), cy = static_cast<int>(std::lround(pt.y));
  double sum = 0;
  int count = 0;
  for (int y = cy - 1; y <= cy + 1; ++y)
    for (int x = cx - 1; x <= cx + 1; ++x) {
      if (x < 0 || y < 0 || x >= grey8.cols || y >= grey8.rows) continue;
      sum += grey8.at<std::uint8_t>(y, x);
      ++count;
    }
  return count > 0 ? sum / count : -1.0;
}

}  // namespace

void CheckerboardOptions::Check() const {
  if (inner_corners_x < 3) throw InputError("<options>", "board.inner_corners_x", "expected >= 3");
  if (inner_corners_y < 3) throw InputError("<options>", "board.inner_corners_y", "expected >= 3");
  if (inner_corners_x == inner_corners_y)
    throw InputError("<options>", "board.inner_corners_y", "expected != inner_corners_x (a square pattern is ambiguous)");
  if (!(square_mm > 0)) throw InputError("<options>", "board.square_mm", "expected > 0");
  if (margin_squares < 1) throw InputError("<options>", "board.margin_squares", "expected >= 1");
}

void CornerDetectionOptions::Check() const {
  if (subpix_window < 1) throw InputError("<options>", "corners.subpix_window", "expected >= 1");
  if (subpix_iterations < 1) throw InputError("<options>", "corners.subpix_iterations", "expected >= 1");
  if (!(subpix_epsilon > 0)) throw InputError("<options>", "corners.subpix_epsilon", "expected > 0");
}

std::string ToString(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::kTsai: return "tsai";
    case HandEyeMethod::kPark: return "park";
    case HandEyeMethod::kHoraud: return "horaud";
    case HandEyeMethod::kAndreff: return "andreff";
    case HandEyeMethod::kDaniilidis: return "daniilidis";
  }
  return "unknown";
}

void HandEyeOptions::Check() const {
  board.Check();
  corners.Check();
  if (min_views < 3) throw InputError("<options>", "min_views", "expected >= 3 (AX = XB needs two motions)");
  if (!(max_view_rms_px > 0)) throw InputError("<options>", "max_view_rms_px", "expected > 0");
}

void HandEyeSimulationOptions::Check() const {
  board.Check();
  if (views < 3) throw InputError("<options>", "views", "expected >= 3");
  if (!(distance_mm > 0)) throw InputError("<options>", "distance_mm", "expected > 0");
  if (!(tilt_deg >= 0 && tilt_deg < 80)) throw InputError("<options>", "tilt_deg", "expected 0..80");
  if (!(roll_deg >= 0 && roll_deg <= 180)) throw InputError("<options>", "roll_deg", "expected 0..180");
  if (!(position_jitter_mm >= 0)) throw InputError("<options>", "position_jitter_mm", "expected >= 0");
  if (!(aim_jitter_mm >= 0)) throw InputError("<options>", "aim_jitter_mm", "expected >= 0");
  if (!(noise_sigma >= 0)) throw InputError("<options>", "noise_sigma", "expected >= 0");
  if (supersampling < 1 || supersampling > 16) throw InputError("<options>", "supersampling", "expected 1..16");
  if (max_tries < views) throw InputError("<options>", "max_tries", "expected >= views");
}

CheckerboardDetection DetectCheckerboard(const cv::Mat& image, const Camera& camera,
                                         const CheckerboardOptions& board, const CornerDetectionOptions& options) {
  board.Check();
  options.Check();
  CADINSPECT_CHECK(image.type() == CV_8U) << "CV_8U grey images";
  CADINSPECT_CHECK(camera.model() == CameraModel::kPinhole) << "checkerboard PnP needs a pinhole camera";
  CheckerboardDetection detection;
  const int nx = board.inner_corners_x, ny = board.inner_corners_y;
  std::vector<cv::Point2f> corners;
  const bool found = cv::findChessboardCorners(
      image, cv::Size(nx, ny), corners,
      cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FILTER_QUADS);
  if (!found || static_cast<int>(corners.size()) != nx * ny) return detection;
  cv::cornerSubPix(image, corners, cv::Size(options.subpix_window, options.subpix_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options.subpix_iterations,
                                    options.subpix_epsilon));

  // The detector may return the grid in any of its symmetric orders. Keep the one whose
  // square diagonally before corner (0, 0) is black and that puts the camera on the
  // board's +z side (a mirrored order would put it behind the board).
  const cv::Mat k = CameraMatrix(camera);
  const cv::Mat dist = DistortionCoefficients(camera);
  const std::vector<cv::Point3d> object = BoardCorners(board);
  for (int flip = 0; flip < 4; ++flip) {
    const bool flip_i = flip & 1, flip_j = flip & 2;
    std::vector<cv::Point2f> ordered(corners.size());
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const int si = flip_i ? nx - 1 - i : i, sj = flip_j ? ny - 1 - j : j;
        ordered[j * nx + i] = corners[sj * nx + si];
      }
    const cv::Point2f outside = ordered[0] + 0.5f * (ordered[0] - ordered[nx + 1]);
    const double grey_outside = MeanGrey(image, outside);
    const double grey_inside = MeanGrey(image, ordered[0] + 0.5f * (ordered[nx + 1] - ordered[0]));
    const double grey_side = MeanGrey(image, ordered[0] + 0.5f * (ordered[1] - ordered[nx]));
    // Black before corner 0 (as the square after it), white beside it.
    if (!(grey_outside >= 0 && grey_outside < grey_side && grey_inside < grey_side)) continue;
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object, ordered, k, dist, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE)) continue;
    cv::Mat rotation;
    cv::Rodrigues(rvec, rotation);
    const Rigid3 cam_from_board = FromCv(rotation, tvec);
    const Eigen::Vector3d camera_in_board = cam_from_board.Inverse().translation();
    if (camera_in_board.z() <= 0) continue;
    std::vector<cv::Point2d> projected;
    cv::projectPoints(object, rvec, tvec, k, dist, projected);
    double sum = 0;
    for (std::size_t c = 0; c < projected.size(); ++c) {
      const cv::Point2d e = projected[c] - cv::Point2d(ordered[c]);
      sum += e.dot(e);
    }
    detection.found = true;
    detection.corners = std::move(ordered);
    detection.cam_from_board = cam_from_board;
    detection.rms_px = std::sqrt(sum / static_cast<double>(projected.size()));
    return detection;
  }
  return detection;
}

HandEyeResult CalibrateHandEye(const std::vector<HandEyeView>& views, const Camera& camera,
                               const HandEyeOptions& options) {
  options.Check();
  HandEyeResult result;
  std::vector<cv::Mat> r_gripper2base, t_gripper2base, r_target2cam, t_target2cam;
  std::vector<Rigid3> world_from_gripper;
  for (std::size_t v = 0; v < views.size(); ++v) {
    const CheckerboardDetection detection = DetectCheckerboard(views[v].image, camera, options.board, options.corners);
    if (!detection.found || detection.rms_px > options.max_view_rms_px) {
      result.rejected_views.push_back(static_cast<int>(v));
      continue;
    }
    // OpenCV's names: gripper2base maps gripper points to the base (world_from_gripper),
    // target2cam maps board points to the camera (cam_from_board).
    r_gripper2base.push_back(ToCvMatrix(views[v].world_from_gripper.rotation()));
    t_gripper2base.push_back(ToCvVector(views[v].world_from_gripper.translation()));
    r_target2cam.push_back(ToCvMatrix(detection.cam_from_board.rotation()));
    t_target2cam.push_back(ToCvVector(detection.cam_from_board.translation()));
    world_from_gripper.push_back(views[v].world_from_gripper);
    result.cam_from_board.push_back(detection.cam_from_board);
  }
  result.views_used = static_cast<int>(result.cam_from_board.size());
  if (result.views_used < options.min_views) {
    result.stop_reason = "the board was found in " + std::to_string(result.views_used) + " views (" +
                         std::to_string(options.min_views) + " needed)";
    return result;
  }
  int method = cv::CALIB_HAND_EYE_TSAI;
  switch (options.method) {
    case HandEyeMethod::kTsai: method = cv::CALIB_HAND_EYE_TSAI; break;
    case HandEyeMethod::kPark: method = cv::CALIB_HAND_EYE_PARK; break;
    case HandEyeMethod::kHoraud: method = cv::CALIB_HAND_EYE_HORAUD; break;
    case HandEyeMethod::kAndreff: method = cv::CALIB_HAND_EYE_ANDREFF; break;
    case HandEyeMethod::kDaniilidis: method = cv::CALIB_HAND_EYE_DANIILIDIS; break;
  }
  cv::Mat r_cam2gripper, t_cam2gripper;
  cv::calibrateHandEye(r_gripper2base, t_gripper2base, r_target2cam, t_target2cam, r_cam2gripper, t_cam2gripper,
                       static_cast<cv::HandEyeCalibrationMethod>(method));
  if (r_cam2gripper.empty() || !cv::checkRange(r_cam2gripper) || !cv::checkRange(t_cam2gripper)) {
    result.stop_reason = "cv::calibrateHandEye (" + ToString(options.method) + ") gave no solution";
    return result;
  }
  result.gripper_from_cam = FromCv(r_cam2gripper, t_cam2gripper);

  // The board's pose in the world as each view sees it: one pose if X is right.
  std::vector<Rigid3> boards;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t v = 0; v < world_from_gripper.size(); ++v) {
    boards.push_back(world_from_gripper[v] * result.gripper_from_cam * result.cam_from_board[v]);
    mean += boards.back().translation();
  }
  mean /= static_cast<double>(boards.size());
  double sum_mm = 0, sum_rad = 0;
  for (const Rigid3& board : boards) {
    sum_mm += (board.translation() - mean).squaredNorm();
    const double angle = board.RotationAngleTo(boards.front());
    sum_rad += angle * angle;
  }
  result.world_from_board = boards.front();
  result.board_spread_mm = std::sqrt(sum_mm / boards.size());
  result.board_spread_deg = std::sqrt(sum_rad / boards.size()) / kDegToRad;
  result.success = true;
  result.stop_reason = "ok";
  return result;
}

cv::Mat RenderCheckerboard(const Camera& camera, const Rigid3& cam_from_board, const CheckerboardOptions& board,
                           int supersampling, double background) {
  board.Check();
  CADINSPECT_CHECK(camera.valid());
  CADINSPECT_CHECK(supersampling >= 1 && supersampling <= 16);
  const Rigid3 board_from_cam = cam_from_board.Inverse();
  cv::Mat image(camera.height(), camera.width(), CV_32F);
  const int s = supersampling;
  const bool direct = camera.model() == CameraModel::kPinhole && !camera.HasDistortion();
  tbb::parallel_for(0, camera.height(), [&](int y) {
    float* row = image.ptr<float>(y);
    for (int x = 0; x < camera.width(); ++x) {
      double sum = 0;
      for (int sy = 0; sy < s; ++sy)
        for (int sx = 0; sx < s; ++sx) {
          const Eigen::Vector2d pixel(x - 0.5 + (sx + 0.5) / s, y - 0.5 + (sy + 0.5) / s);
          Eigen::Vector3d origin_in_cam = Eigen::Vector3d::Zero(), direction_in_cam;
          if (direct) {  // undistorted pinhole: the ray through the normalised point
            direction_in_cam = Eigen::Vector3d((pixel.x() - camera.cx()) / camera.fx(),
                                               (pixel.y() - camera.cy()) / camera.fy(), 1.0);
          } else {
            const Ray3 ray_in_cam = camera.Unproject(pixel);
            origin_in_cam = ray_in_cam.origin;
            direction_in_cam = ray_in_cam.direction;
          }
          const Eigen::Vector3d origin = board_from_cam * origin_in_cam;
          const Eigen::Vector3d direction = board_from_cam.Rotate(direction_in_cam);
          double grey = background;
          if (std::abs(direction.z()) > 1e-12) {
            const double t = -origin.z() / direction.z();
            if (t > 0) {
              const Eigen::Vector3d point = origin + t * direction;
              const float value = BoardGrey(point.x(), point.y(), board);
              if (value >= 0) grey = value;
            }
          }
          sum += grey;
        }
      row[x] = static_cast<float>(sum / (s * s));
    }
  });
  return image;
}

HandEyeSimulation SimulateHandEyeViews(const Camera& camera, const HandEyeSimulationOptions& options) {
  options.Check();
  CADINSPECT_CHECK(camera.valid());
  const CheckerboardOptions& board = options.board;
  const double s = board.square_mm, m = board.margin_squares * s;
  const Eigen::Vector3d centre_in_board((board.inner_corners_x - 1) * s / 2, (board.inner_corners_y - 1) * s / 2, 0);
  const Eigen::Vector3d centre = options.world_from_board * centre_in_board;
  const Eigen::Vector3d normal = options.world_from_board.Rotate(Eigen::Vector3d::UnitZ());
  // Two directions in the board plane and the board's outline (squares and margin).
  const Eigen::Vector3d in_plane_a = options.world_from_board.Rotate(Eigen::Vector3d::UnitX());
  const Eigen::Vector3d in_plane_b = options.world_from_board.Rotate(Eigen::Vector3d::UnitY());
  const double x0 = -s - m, y0 = -s - m, x1 = board.inner_corners_x * s + m, y1 = board.inner_corners_y * s + m;
  const std::vector<Eigen::Vector3d> outline = {{x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0}};
  const Rigid3 cam_from_gripper = options.gripper_from_cam.Inverse();

  HandEyeSimulation simulation;
  Random random(options.seed);
  for (int attempt = 0; attempt < options.max_tries && static_cast<int>(simulation.views.size()) < options.views;
       ++attempt) {
    // Viewing direction: the board normal tilted by up to tilt_deg about a random in-plane axis.
    const double azimuth = random.Uniform(0, 2 * std::numbers::pi);
    const double tilt = random.Uniform(0, options.tilt_deg) * kDegToRad;
    const Eigen::Vector3d axis = std::cos(azimuth) * in_plane_a + std::sin(azimuth) * in_plane_b;
    const Eigen::Vector3d direction = Eigen::AngleAxisd(tilt, axis) * normal;
    Eigen::Vector3d eye = centre + options.distance_mm * direction;
    Eigen::Vector3d target = centre;
    for (int i = 0; i < 3; ++i) {
      eye(i) += random.Uniform(-options.position_jitter_mm, options.position_jitter_mm);
      target(i) += random.Uniform(-options.aim_jitter_mm, options.aim_jitter_mm);
    }
    const double roll = random.Uniform(-options.roll_deg, options.roll_deg) * kDegToRad;
    const Rigid3 look = Rigid3::LookAt(eye, target, in_plane_b);
    const Rigid3 cam_from_world = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), roll) * look;
    const Rigid3 cam_from_board = cam_from_world * options.world_from_board;
    bool visible = true;
    for (const Eigen::Vector3d& corner : outline) {
      Eigen::Vector2d pixel;
      if (!camera.Project(cam_from_board * corner, &pixel) || !camera.IsInside(pixel, 8.0)) {
        visible = false;
        break;
      }
    }
    if (!visible) continue;
    const int index = static_cast<int>(simulation.views.size());
    cv::Mat clean = RenderCheckerboard(camera, cam_from_board, board, options.supersampling);
    Random noise = Random::Stream(options.seed ^ 0xC0FFEEull, static_cast<std::uint64_t>(index));
    cv::Mat image(clean.size(), CV_8U);
    for (int y = 0; y < clean.rows; ++y) {
      const float* in = clean.ptr<float>(y);
      std::uint8_t* out = image.ptr<std::uint8_t>(y);
      for (int x = 0; x < clean.cols; ++x) {
        const double grey = in[x] + (options.noise_sigma > 0 ? noise.Normal(0, options.noise_sigma) : 0.0);
        out[x] = static_cast<std::uint8_t>(std::clamp(std::lround(grey * 255.0), 0L, 255L));
      }
    }
    HandEyeView view;
    view.image = image;
    view.world_from_gripper = cam_from_world.Inverse() * cam_from_gripper;
    simulation.views.push_back(std::move(view));
    simulation.true_cam_from_world.push_back(cam_from_world);
  }
  if (static_cast<int>(simulation.views.size()) < options.views)
    throw InputError("<options>", "max_tries",
                     "found only " + std::to_string(simulation.views.size()) + " poses seeing the whole board");
  return simulation;
}

}  // namespace cadinspect
