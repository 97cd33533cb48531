#include "cadinspect/localize/top_view_refinement.h"

#include "cadinspect/localize/image_features.h"

#include <Eigen/Cholesky>

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>
#include <utility>
#include <vector>

#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {

Rigid3 DownwardCameraFromTable(double x_mm, double y_mm, double height_mm, double yaw_rad) {
  const double c = std::cos(yaw_rad), s = std::sin(yaw_rad);
  Eigen::Matrix3d table_from_cam_rotation;
  // Columns: the camera's x (image right), y (image down) and z (optical axis) in the table.
  table_from_cam_rotation.col(0) = Eigen::Vector3d(c, s, 0);
  table_from_cam_rotation.col(1) = Eigen::Vector3d(s, -c, 0);
  table_from_cam_rotation.col(2) = Eigen::Vector3d(0, 0, -1);
  return Rigid3(table_from_cam_rotation, Eigen::Vector3d(x_mm, y_mm, height_mm)).Inverse();
}

void TopViewReferenceOptions::Check() const {
  if (!(camera_height_mm > 0 && std::isfinite(camera_height_mm)))
    throw InputError("<options>", "camera_height_mm", "expected > 0");
  if (!std::isfinite(top_height_mm))
    throw InputError("<options>", "top_height_mm",
                     "expected a finite height (< 0: the part's top)");
  if (margin_px < 0 || margin_px > 1000)
    throw InputError("<options>", "margin_px", "expected 0..1000");
  shading.Check();
}

void TopViewOptions::Check() const {
  if (sift_features < 0) throw InputError("<options>", "sift_features", "expected >= 0 (0: all)");
  if (!(sift_contrast_threshold > 0 && sift_contrast_threshold < 1))
    throw InputError("<options>", "sift_contrast_threshold", "expected 0 < threshold < 1");
  if (!(ratio > 0 && ratio < 1)) throw InputError("<options>", "ratio", "expected 0 < ratio < 1");
  if (!(ransac_reprojection_px > 0 && std::isfinite(ransac_reprojection_px)))
    throw InputError("<options>", "ransac_reprojection_px", "expected > 0");
  if (ransac_iterations < 1) throw InputError("<options>", "ransac_iterations", "expected >= 1");
  if (!(ransac_confidence > 0 && ransac_confidence < 1))
    throw InputError("<options>", "ransac_confidence", "expected 0 < confidence < 1");
  if (!(final_inlier_px >= 0 && std::isfinite(final_inlier_px)))
    throw InputError("<options>", "final_inlier_px", "expected >= 0 (0: keep RANSAC's inliers)");
  if (dense_iterations < 0 || dense_iterations > 1000)
    throw InputError("<options>", "dense_iterations", "expected 0..1000 (0: SIFT homography only)");
  if (!(dense_smoothing_px >= 0 && dense_smoothing_px <= 10))
    throw InputError("<options>", "dense_smoothing_px", "expected 0..10 px");
  if (dense_mask_erode_px < 0 || dense_mask_erode_px > 50)
    throw InputError("<options>", "dense_mask_erode_px", "expected 0..50 px");
  if (!(dense_max_shift_px > 0))
    throw InputError("<options>", "dense_max_shift_px", "expected > 0");
  if (min_inliers < 4)
    throw InputError("<options>", "min_inliers", "expected >= 4 (a homography needs four points)");
  if (!(max_scale_change > 0 && max_scale_change < 1))
    throw InputError("<options>", "max_scale_change", "expected 0 < change < 1");
  if (!(angle_step_px > 0 && std::isfinite(angle_step_px)))
    throw InputError("<options>", "angle_step_px", "expected > 0");
}

std::string ToString(TopViewStop stop) {
  switch (stop) {
    case TopViewStop::kEstimated:
      return "estimated";
    case TopViewStop::kBadImage:
      return "bad_image";
    case TopViewStop::kTooFewFeatures:
      return "too_few_features";
    case TopViewStop::kTooFewMatches:
      return "too_few_matches";
    case TopViewStop::kNoHomography:
      return "no_homography";
    case TopViewStop::kTooFewInliers:
      return "too_few_inliers";
    case TopViewStop::kDegenerate:
      return "degenerate";
  }
  return "unknown";
}

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr float kSiftUpscaleOffsetPx = 0.25f;

using Features = ImageFeatures;

// SIFT keypoints and descriptors, the strongest sift_features in a fixed order.
Features DetectSift(const cv::Mat& grey8, const TopViewOptions& options) {
  cv::Ptr<cv::SIFT> sift = cv::SIFT::create(0, 3, options.sift_contrast_threshold);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift->detectAndCompute(grey8, cv::noArray(), keypoints, descriptors);
  Features features = OrderedFeatures(keypoints, descriptors, options.sift_features);
  // OpenCV's SIFT doubles the image (first octave -1) with a pixel-centre resize but
  // reports positions as upsampled coordinates / 2, which puts every keypoint 0.25 px
  // right of and below where it is (checked on an image and its 180-degree flip).
  // A constant offset in both images is not a homography between them once they are
  // turned against each other: (I - R) 0.35 px, up to 0.7 px at 180 degrees.
  for (cv::KeyPoint& keypoint : features.keypoints)
    keypoint.pt -= cv::Point2f(kSiftUpscaleOffsetPx, kSiftUpscaleOffsetPx);
  return features;
}

// (reference index, capture index) pairs: Lowe's ratio test on reference -> capture,
// optionally mutual nearest neighbours.
std::vector<std::pair<int, int>> MatchFeatures(const Features& reference, const Features& capture,
                                               const TopViewOptions& options) {
  return RatioMatches(reference, capture, cv::NORM_L2, options.ratio, options.mutual);
}

// The pixel a camera without distortion (same intrinsics) would see: the coordinates the
// homography relates.
Eigen::Vector2d UndistortedPixel(const Camera& camera, const Eigen::Vector2d& pixel) {
  if (!camera.HasDistortion()) return pixel;
  const Eigen::Vector2d normalised = camera.Undistort(
      {(pixel.x() - camera.cx()) / camera.fx(), (pixel.y() - camera.cy()) / camera.fy()});
  return {camera.fx() * normalised.x() + camera.cx(), camera.fy() * normalised.y() + camera.cy()};
}

// The ray (camera frame) through an undistorted pixel.
Ray3 RayThroughUndistortedPixel(const Camera& camera, const Eigen::Vector2d& undistorted) {
  if (camera.model() == CameraModel::kTelecentric || !camera.HasDistortion())
    return camera.Unproject(undistorted);
  const Eigen::Vector3d direction((undistorted.x() - camera.cx()) / camera.fx(),
                                  (undistorted.y() - camera.cy()) / camera.fy(), 1.0);
  return {Eigen::Vector3d::Zero(), direction.normalized()};
}

// Where the ray of an undistorted pixel meets the plane z = height of the table frame;
// nullopt when it is parallel to the plane or meets it behind the camera.
std::optional<Eigen::Vector3d> OnTablePlane(const Camera& camera, const Rigid3& cam_from_table,
                                            const Eigen::Vector2d& undistorted, double height) {
  const Ray3 ray_in_cam = RayThroughUndistortedPixel(camera, undistorted);
  const Rigid3 table_from_cam = cam_from_table.Inverse();
  const Eigen::Vector3d origin = table_from_cam * ray_in_cam.origin;
  const Eigen::Vector3d direction = table_from_cam.Rotate(ray_in_cam.direction);
  if (std::abs(direction.z()) < 1e-12) return std::nullopt;
  const double t = (height - origin.z()) / direction.z();
  // A telecentric ray starts on the camera plane and may extend both ways; a pinhole
  // ray only forwards.
  if (camera.model() == CameraModel::kPinhole && !(t > 0)) return std::nullopt;
  return origin + t * direction;
}

// H applied to a point; nullopt when it goes to infinity or flips sign (behind).
std::optional<Eigen::Vector2d> ApplyHomography(const cv::Mat& h, const Eigen::Vector2d& p) {
  const double x = h.at<double>(0, 0) * p.x() + h.at<double>(0, 1) * p.y() + h.at<double>(0, 2);
  const double y = h.at<double>(1, 0) * p.x() + h.at<double>(1, 1) * p.y() + h.at<double>(1, 2);
  const double w = h.at<double>(2, 0) * p.x() + h.at<double>(2, 1) * p.y() + h.at<double>(2, 2);
  if (!(w > 1e-12)) return std::nullopt;  // OpenCV normalises h(2,2) to 1, so w > 0 near the image
  return Eigen::Vector2d(x / w, y / w);
}

// The reference camera: `camera` cropped to `rect` (the principal point shifted).
Camera Cropped(const Camera& camera, const cv::Rect& rect) {
  const double cx = camera.cx() - rect.x, cy = camera.cy() - rect.y;
  if (camera.model() == CameraModel::kTelecentric)
    return Camera::Telecentric(rect.width, rect.height, camera.fx(), camera.fy(), cx, cy);
  return Camera::Pinhole(rect.width, rect.height, camera.fx(), camera.fy(), cx, cy,
                         camera.distortion());
}

// Bilinear value of a CV_32F image at (x, y); false when the 2 x 2 neighbourhood leaves it.
bool SampleBilinear(const cv::Mat& image, double x, double y, float* value) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows) return false;
  const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
  const float* r0 = image.ptr<float>(y0) + x0;
  const float* r1 = image.ptr<float>(y0 + 1) + x0;
  *value = (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
  return true;
}

Eigen::Matrix3d ToEigen(const cv::Mat& h) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) m(i, j) = h.at<double>(i, j);
  return m;
}

cv::Mat ToCv(const Eigen::Matrix3d& m) {
  cv::Mat h(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) h.at<double>(i, j) = m(i, j) / m(2, 2);
  return h;
}

// The largest distance between where two homographies send the corners.
double MaxCornerShift(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b,
                      const std::vector<cv::Point2f>& corners) {
  double shift = 0;
  for (const cv::Point2f& c : corners) {
    const Eigen::Vector3d pa = a * Eigen::Vector3d(c.x, c.y, 1),
                          pb = b * Eigen::Vector3d(c.x, c.y, 1);
    shift = std::max(shift, (pa.head<2>() / pa.z() - pb.head<2>() / pb.z()).norm());
  }
  return shift;
}

struct DenseOutcome {
  bool ok = false;
  std::string why;  // when !ok
  int pixels = 0;   // reference pixels used (last iteration)
  int iterations = 0;
  double rms_grey = 0;  // robust residual scale at the end, grey levels 0..255
  cv::Mat homography;   // when ok
};

// Dense refinement of a homography (reference pixels -> capture pixels, cameras without
// distortion): Gauss-Newton on the grey values of the reference's part pixels,
//   I(H x) = gain T(x) + bias,
// with T the reference and I the capture, both smoothed; gain and bias are solved in
// closed form before each geometric step, residuals are Huber-weighted (threshold
// 1.5 robust sigmas), the normal equations Jacobi-scaled. Starts from the SIFT homography,
// which is within a pixel of the optimum.
DenseOutcome RefineHomographyDensely(const cv::Mat& reference8, const cv::Mat& reference_mask,
                                     const cv::Mat& captured8, const cv::Mat& sift_homography,
                                     const TopViewOptions& options) {
  DenseOutcome out;
  const cv::Mat t = SmoothedFloat(reference8, options.dense_smoothing_px);
  cv::Mat mask;
  const int erode = options.dense_mask_erode_px;
  if (erode > 0) {
    cv::erode(reference_mask, mask,
              cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * erode + 1, 2 * erode + 1)));
  } else {
    mask = reference_mask;
  }
  struct Pixel {
    float u, v, grey;
  };
  std::vector<Pixel> pixels;
  for (int v = 0; v < t.rows; ++v) {
    const std::uint8_t* m = mask.ptr<std::uint8_t>(v);
    const float* tv = t.ptr<float>(v);
    for (int u = 0; u < t.cols; ++u)
      if (m[u]) pixels.push_back({static_cast<float>(u), static_cast<float>(v), tv[u]});
  }
  if (pixels.size() < 100) {
    out.why = "too few reference pixels on the part (" + std::to_string(pixels.size()) + ")";
    return out;
  }

  // The part of the capture the reference maps to, with a margin for the smoothing.
  Eigen::Matrix3d h = ToEigen(sift_homography);
  const std::vector<cv::Point2f> corners = {
      {0, 0},
      {static_cast<float>(t.cols - 1), 0},
      {static_cast<float>(t.cols - 1), static_cast<float>(t.rows - 1)},
      {0, static_cast<float>(t.rows - 1)}};
  std::vector<cv::Point2f> mapped;
  cv::perspectiveTransform(corners, mapped, sift_homography);
  const int margin = 8 + static_cast<int>(std::ceil(3 * options.dense_smoothing_px));
  const cv::Rect roi =
      (cv::boundingRect(mapped) + cv::Size(2 * margin, 2 * margin) - cv::Point(margin, margin)) &
      cv::Rect(0, 0, captured8.cols, captured8.rows);
  if (roi.width < 4 || roi.height < 4) {
    out.why = "the reference maps outside the capture";
    return out;
  }
  const cv::Mat image = SmoothedFloat(captured8(roi), options.dense_smoothing_px);
  cv::Mat gx, gy;
  cv::Sobel(image, gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  cv::Sobel(image, gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  // The capture ROI's coordinates: x_roi = H x - offset.
  const Eigen::Vector2d offset(roi.x, roi.y);

  using Vector8 = Eigen::Matrix<double, 8, 1>;
  using Matrix8 = Eigen::Matrix<double, 8, 8>;
  std::vector<float> warped(pixels.size()), wgx(pixels.size()), wgy(pixels.size());
  std::vector<Eigen::Vector2d> where(pixels.size());  // H x in the capture
  std::vector<double> depth(pixels.size());           // its homogeneous coordinate
  std::vector<std::uint8_t> valid(pixels.size());
  std::vector<double> residuals;
  residuals.reserve(pixels.size());
  for (int iteration = 0; iteration < options.dense_iterations; ++iteration) {
    out.iterations = iteration + 1;
    // Sample the capture at H x.
    int count = 0;
    double st = 0, si = 0, stt = 0, sti = 0;
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      const Eigen::Vector3d q = h * Eigen::Vector3d(pixels[k].u, pixels[k].v, 1.0);
      valid[k] = 0;
      if (!(q.z() > 1e-12)) continue;
      depth[k] = q.z();
      where[k] = q.head<2>() / q.z();
      const Eigen::Vector2d in_roi = where[k] - offset;
      if (!SampleBilinear(image, in_roi.x(), in_roi.y(), &warped[k]) ||
          !SampleBilinear(gx, in_roi.x(), in_roi.y(), &wgx[k]) ||
          !SampleBilinear(gy, in_roi.x(), in_roi.y(), &wgy[k]))
        continue;
      valid[k] = 1;
      ++count;
      st += pixels[k].grey;
      si += warped[k];
      stt += static_cast<double>(pixels[k].grey) * pixels[k].grey;
      sti += static_cast<double>(pixels[k].grey) * warped[k];
    }
    out.pixels = count;
    if (count < static_cast<int>(pixels.size()) / 2) {
      out.why = "the reference's part pixels leave the capture (" + std::to_string(count) + " of " +
                std::to_string(pixels.size()) + " inside)";
      return out;
    }
    // Gain and bias by least squares, then the robust scale of the residuals.
    const double n = count;
    const double variance_t = stt / n - (st / n) * (st / n);
    if (!(variance_t > 1e-10)) {
      out.why = "the reference's part pixels have no contrast";
      return out;
    }
    const double gain = (sti / n - (st / n) * (si / n)) / variance_t;
    const double bias = si / n - gain * st / n;
    residuals.clear();
    for (std::size_t k = 0; k < pixels.size(); ++k)
      if (valid[k]) residuals.push_back(std::abs(warped[k] - (gain * pixels[k].grey + bias)));
    std::nth_element(residuals.begin(), residuals.begin() + residuals.size() / 2, residuals.end());
    const double sigma = std::max(1e-4, 1.4826 * residuals[residuals.size() / 2]);
    out.rms_grey = sigma * 255.0;
    const double huber = 1.5 * sigma;

    Matrix8 a = Matrix8::Zero();
    Vector8 g = Vector8::Zero();
    for (std::size_t k = 0; k < pixels.size(); ++k) {
      if (!valid[k]) continue;
      const double r = warped[k] - (gain * pixels[k].grey + bias);
      const double weight = std::abs(r) <= huber ? 1.0 : huber / std::abs(r);
      const double u = pixels[k].u, v = pixels[k].v;
      const double w = depth[k], x = where[k].x(), y = where[k].y();
      // d(H x)/d(h11 h12 h13 h21 h22 h23 h31 h32), h33 = 1.
      const double ix = wgx[k], iy = wgy[k];
      Vector8 j;
      j << ix * u / w, ix * v / w, ix / w, iy * u / w, iy * v / w, iy / w,
          -(ix * x + iy * y) * u / w, -(ix * x + iy * y) * v / w;
      a.selfadjointView<Eigen::Lower>().rankUpdate(j, weight);
      g += weight * r * j;
    }
    a = a.selfadjointView<Eigen::Lower>();
    const Vector8 scale = a.diagonal().cwiseMax(1e-30).cwiseSqrt().cwiseInverse();
    const Matrix8 scaled = scale.asDiagonal() * a * scale.asDiagonal();
    const Eigen::LDLT<Matrix8> ldlt(scaled);
    if (ldlt.info() != Eigen::Success) {
      out.why = "singular normal equations";
      return out;
    }
    const Vector8 step = -(scale.asDiagonal() * ldlt.solve(scale.asDiagonal() * g));
    if (!step.allFinite()) {
      out.why = "the Gauss-Newton step is not finite";
      return out;
    }
    Eigen::Matrix3d next = h;
    next(0, 0) += step[0];
    next(0, 1) += step[1];
    next(0, 2) += step[2];
    next(1, 0) += step[3];
    next(1, 1) += step[4];
    next(1, 2) += step[5];
    next(2, 0) += step[6];
    next(2, 1) += step[7];
    // Converged when no reference corner moves by more than 1e-3 px.
    const double step_px = MaxCornerShift(h, next, corners);
    h = next;
    if (step_px < 1e-3) break;
  }
  // Sanity: the refinement corrects SIFT by a fraction of a pixel; a large move is a failure.
  const double moved = MaxCornerShift(ToEigen(sift_homography), h, corners);
  if (!(moved <= options.dense_max_shift_px)) {
    std::ostringstream why;
    why << "moved the reference's corners " << moved << " px from the SIFT homography (at most "
        << options.dense_max_shift_px << ")";
    out.why = why.str();
    return out;
  }
  out.ok = true;
  out.homography = ToCv(h);
  return out;
}

// Eq. 5-6 on the top plane (see the header).
struct TablePose {
  Eigen::Vector2d position;
  double angle_rad = 0;
  Eigen::Vector3d p0_in_table;  // P0
  double scale = 1;             // |P1 - P0| / |R1 - R0|
};

std::optional<TablePose> TablePoseFromHomography(const cv::Mat& h, const Camera& camera,
                                                 const Rigid3& cam_from_table,
                                                 const TopViewReference& reference,
                                                 const TopViewOptions& options, std::string* why) {
  const double top = reference.top_height_mm;
  const Eigen::Vector2d origin = UndistortedPixel(reference.camera, reference.origin_px);
  // The reference origin, a step along the reference's x axis (eq. 5) and one along its y
  // axis (only to check that the homography does not mirror the part).
  const std::array<Eigen::Vector2d, 3> in_reference = {
      origin, origin + Eigen::Vector2d(options.angle_step_px, 0),
      origin + Eigen::Vector2d(0, options.angle_step_px)};
  std::array<Eigen::Vector3d, 3> on_capture_plane, on_reference_plane;
  for (std::size_t i = 0; i < in_reference.size(); ++i) {
    const std::optional<Eigen::Vector2d> p = ApplyHomography(h, in_reference[i]);
    if (!p) {
      *why = "the homography sends the reference's origin to infinity";
      return std::nullopt;
    }
    const std::optional<Eigen::Vector3d> big_p = OnTablePlane(camera, cam_from_table, *p, top);
    const std::optional<Eigen::Vector3d> big_r =
        OnTablePlane(reference.camera, reference.cam_from_table, in_reference[i], top);
    if (!big_p || !big_r) {
      *why = "a ray of eq. 5-6 misses the top plane in front of the camera";
      return std::nullopt;
    }
    on_capture_plane[i] = *big_p;
    on_reference_plane[i] = *big_r;
  }
  const Eigen::Vector2d v =
      (on_capture_plane[1] - on_capture_plane[0]).head<2>();  // eq. 5, table frame
  const Eigen::Vector2d v_reference = (on_reference_plane[1] - on_reference_plane[0]).head<2>();
  const Eigen::Vector2d w = (on_capture_plane[2] - on_capture_plane[0]).head<2>();
  const Eigen::Vector2d w_reference = (on_reference_plane[2] - on_reference_plane[0]).head<2>();
  if (v.norm() < 1e-9 || v_reference.norm() < 1e-9) {
    *why = "the homography collapses the reference's x axis";
    return std::nullopt;
  }
  const auto cross = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() * b.y() - a.y() * b.x();
  };
  if (cross(v, w) * cross(v_reference, w_reference) <= 0) {
    *why = "the homography mirrors the part (a part lying on the table cannot be)";
    return std::nullopt;
  }
  TablePose pose;
  // The part moves rigidly on the table: the step keeps its length on the top plane.
  pose.scale = v.norm() / v_reference.norm();
  if (!(std::abs(pose.scale - 1) <= options.max_scale_change)) {
    std::ostringstream message;
    message << "the homography scales the part by " << pose.scale
            << " on its top plane (a rigid motion keeps 1; at most " << options.max_scale_change
            << " off allowed)";
    *why = message.str();
    return std::nullopt;
  }
  pose.angle_rad =
      std::remainder(std::atan2(v.y(), v.x()) - std::atan2(v_reference.y(), v_reference.x()),
                     2 * std::numbers::pi);  // eq. 6
  pose.position = on_capture_plane[0].head<2>() -
                  Eigen::Rotation2Dd(pose.angle_rad) * on_reference_plane[0].head<2>();
  pose.p0_in_table = on_capture_plane[0];
  return pose;
}

}  // namespace

TopViewReference RenderTopViewReference(const Assembly& part, const Camera& camera,
                                        const TopViewReferenceOptions& options) {
  options.Check();
  CADINSPECT_CHECK(camera.valid());
  const Eigen::AlignedBox3d bounds = part.WorldBoundingBox();
  if (bounds.isEmpty()) throw InputError("<part>", "", "expected a part with a mesh");
  const double part_top = bounds.max().z();
  if (!(options.camera_height_mm > part_top)) {
    std::ostringstream expected;
    expected << "expected above the part's top (" << part_top << " mm)";
    throw InputError("<options>", "camera_height_mm", expected.str());
  }
  const double top_height = options.top_height_mm < 0 ? part_top : options.top_height_mm;
  if (!(top_height < options.camera_height_mm))
    throw InputError("<options>", "top_height_mm", "expected below the camera");

  const Raycaster raycaster(part);
  const Rigid3 cam_from_table = DownwardCameraFromTable(0, 0, options.camera_height_mm);
  RenderOptions render;
  render.triangle_id = false;
  render.normal = false;
  render.depth = false;
  render.shading = options.shading;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_table, render);
  std::vector<cv::Point> hit;
  cv::findNonZero(buffers.part_id >= 0, hit);
  if (hit.empty())
    throw InputError("<options>", "camera_height_mm",
                     "the part is not in view of the reference camera above its origin");
  const cv::Rect silhouette = cv::boundingRect(hit);
  const cv::Rect crop = cv::Rect(silhouette.x - options.margin_px, silhouette.y - options.margin_px,
                                 silhouette.width + 2 * options.margin_px,
                                 silhouette.height + 2 * options.margin_px) &
                        cv::Rect(0, 0, camera.width(), camera.height());
  if (crop != cv::Rect(silhouette.x - options.margin_px, silhouette.y - options.margin_px,
                       silhouette.width + 2 * options.margin_px,
                       silhouette.height + 2 * options.margin_px))
    Log().warn(
        "top-view reference: the part (and margin) does not fit the camera's image; cropped");

  TopViewReference reference;
  reference.image = ToGrey8(buffers.shaded(crop)).clone();
  reference.mask = cv::Mat(buffers.part_id(crop) >= 0).clone();
  reference.camera = Cropped(camera, crop);
  reference.cam_from_table = cam_from_table;
  reference.camera_height_mm = options.camera_height_mm;
  reference.top_height_mm = top_height;
  const bool in_front = reference.camera.Project(cam_from_table * Eigen::Vector3d(0, 0, top_height),
                                                 &reference.origin_px);
  CADINSPECT_CHECK(in_front) << "the top plane is below the camera";
  return reference;
}

TopViewResult EstimateTopView(const cv::Mat& captured, const Camera& camera,
                              const Rigid3& cam_from_table, const TopViewReference& reference,
                              const TopViewOptions& options) {
  options.Check();
  CADINSPECT_CHECK(camera.valid());
  CADINSPECT_CHECK(!reference.image.empty() && reference.camera.valid()) << "an empty reference";
  TopViewResult result;
  auto fail = [&](TopViewStop stop, std::string message) {
    result.success = false;
    result.stop = stop;
    result.message = std::move(message);
    Log().debug("top view: {} ({})", ToString(stop), result.message);
    return result;
  };
  if (captured.empty() || captured.channels() != 1 || captured.rows != camera.height() ||
      captured.cols != camera.width() ||
      !(captured.depth() == CV_8U || captured.depth() == CV_32F || captured.depth() == CV_64F))
    return fail(TopViewStop::kBadImage,
                "the captured image is not one grey channel of the camera's size");

  const Features ref = DetectSift(ToGrey8(reference.image), options);
  const Features cap = DetectSift(ToGrey8(captured), options);
  result.reference_keypoints = static_cast<int>(ref.keypoints.size());
  result.captured_keypoints = static_cast<int>(cap.keypoints.size());
  if (result.reference_keypoints < options.min_inliers ||
      result.captured_keypoints < options.min_inliers) {
    std::ostringstream message;
    message << result.reference_keypoints << " SIFT keypoints in the reference, "
            << result.captured_keypoints << " in the capture (" << options.min_inliers
            << " needed)";
    return fail(TopViewStop::kTooFewFeatures, message.str());
  }

  const std::vector<std::pair<int, int>> pairs = MatchFeatures(ref, cap, options);
  result.matches = static_cast<int>(pairs.size());
  if (result.matches < options.min_inliers) {
    std::ostringstream message;
    message << result.matches << " SIFT matches between " << result.reference_keypoints
            << " reference and " << result.captured_keypoints << " captured keypoints ("
            << options.min_inliers << " needed)";
    return fail(TopViewStop::kTooFewMatches, message.str());
  }
  std::vector<cv::Point2d> ref_points, cap_points;
  ref_points.reserve(pairs.size());
  cap_points.reserve(pairs.size());
  for (const auto& [r, c] : pairs) {
    const cv::Point2f& pr = ref.keypoints[r].pt;
    const cv::Point2f& pc = cap.keypoints[c].pt;
    const Eigen::Vector2d ur = UndistortedPixel(reference.camera, {pr.x, pr.y});
    const Eigen::Vector2d uc = UndistortedPixel(camera, {pc.x, pc.y});
    ref_points.emplace_back(ur.x(), ur.y());
    cap_points.emplace_back(uc.x(), uc.y());
  }

  // OpenCV's RANSAC seeds its own generator with a constant: deterministic for given points.
  cv::Mat inlier_mask;
  cv::Mat h = cv::findHomography(ref_points, cap_points, cv::RANSAC, options.ransac_reprojection_px,
                                 inlier_mask, options.ransac_iterations, options.ransac_confidence);
  if (h.empty() || h.rows != 3 || h.cols != 3) {
    return fail(TopViewStop::kNoHomography, "cv::findHomography found no homography from " +
                                                std::to_string(result.matches) + " matches");
  }
  std::vector<int> inliers;
  for (int i = 0; i < static_cast<int>(ref_points.size()); ++i)
    if (inlier_mask.at<std::uint8_t>(i)) inliers.push_back(i);
  result.inliers = static_cast<int>(inliers.size());
  if (result.inliers < options.min_inliers) {
    result.homography = h.clone();
    std::ostringstream message;
    message << result.inliers << " homography inliers of " << result.matches << " SIFT matches ("
            << options.min_inliers << " needed)";
    return fail(TopViewStop::kTooFewInliers, message.str());
  }
  auto transfer_error = [&](const cv::Mat& homography, int i) {
    const std::optional<Eigen::Vector2d> mapped =
        ApplyHomography(homography, {ref_points[i].x, ref_points[i].y});
    if (!mapped) return std::numeric_limits<double>::infinity();
    return (*mapped - Eigen::Vector2d(cap_points[i].x, cap_points[i].y)).norm();
  };
  if (options.final_inlier_px > 0) {
    std::vector<int> tight;
    std::vector<cv::Point2d> tight_ref, tight_cap;
    for (int i = 0; i < static_cast<int>(ref_points.size()); ++i) {
      if (!(transfer_error(h, i) <= options.final_inlier_px)) continue;
      tight.push_back(i);
      tight_ref.push_back(ref_points[i]);
      tight_cap.push_back(cap_points[i]);
    }
    if (static_cast<int>(tight.size()) >= options.min_inliers) {
      const cv::Mat refit = cv::findHomography(tight_ref, tight_cap, 0);  // least squares + LM
      if (!refit.empty()) {
        h = refit;
        inliers = std::move(tight);
        result.inliers = static_cast<int>(inliers.size());
      }
    }
  }
  result.sift_homography = h.clone();
  if (options.dense_iterations > 0) {
    if (camera.HasDistortion() || reference.camera.HasDistortion() || reference.mask.empty()) {
      result.dense_message = "skipped: a camera with distortion or a reference without a mask";
    } else {
      const DenseOutcome dense = RefineHomographyDensely(ToGrey8(reference.image), reference.mask,
                                                         ToGrey8(captured), h, options);
      result.dense_pixels = dense.pixels;
      result.dense_iterations = dense.iterations;
      result.dense_rms_grey = dense.rms_grey;
      if (dense.ok) {
        h = dense.homography;
        result.dense_refined = true;
        std::ostringstream message;
        message << dense.iterations << " iterations on " << dense.pixels
                << " pixels, robust residual " << dense.rms_grey << " grey levels";
        result.dense_message = message.str();
      } else {
        result.dense_message = "not used: " + dense.why;
        Log().debug("top view: dense refinement {}", result.dense_message);
      }
    }
  }
  result.homography = h.clone();
  double sum_squared = 0;
  for (int i : inliers) {
    const double e = transfer_error(h, i);
    if (std::isfinite(e)) sum_squared += e * e;
  }
  result.rms_inlier_px = std::sqrt(sum_squared / static_cast<double>(inliers.size()));

  // Eq. 5-6 on the table's top plane (see the header), on the final homography and, for
  // the record, on the SIFT one.
  std::string why;
  const std::optional<TablePose> pose =
      TablePoseFromHomography(h, camera, cam_from_table, reference, options, &why);
  if (!pose) {
    return fail(TopViewStop::kDegenerate, why + " (" + std::to_string(result.inliers) +
                                              " inliers of " + std::to_string(result.matches) +
                                              " SIFT matches)");
  }
  if (result.dense_refined) {
    const std::optional<TablePose> sift_pose = TablePoseFromHomography(
        result.sift_homography, camera, cam_from_table, reference, options, &why);
    if (sift_pose) {
      result.sift_x_mm = sift_pose->position.x();
      result.sift_y_mm = sift_pose->position.y();
      result.sift_angle_rad = sift_pose->angle_rad;
    }
  } else {
    result.sift_x_mm = pose->position.x();
    result.sift_y_mm = pose->position.y();
    result.sift_angle_rad = pose->angle_rad;
  }
  const Eigen::Vector2d position = pose->position;
  const double angle = pose->angle_rad;
  result.scale = pose->scale;

  result.success = true;
  result.stop = TopViewStop::kEstimated;
  result.x_mm = position.x();
  result.y_mm = position.y();
  result.angle_rad = angle;
  result.table_from_part =
      Rigid3(Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix(),
             Eigen::Vector3d(position.x(), position.y(), 0));
  Eigen::Vector2d origin_in_capture;
  if (camera.Project(cam_from_table * pose->p0_in_table, &origin_in_capture))
    result.origin_in_capture_px = origin_in_capture;
  std::ostringstream message;
  message << "(" << result.x_mm << ", " << result.y_mm << ") mm, " << angle * kRadToDeg
          << " deg from " << result.inliers << " inliers of " << result.matches
          << " SIFT matches, rms " << result.rms_inlier_px << " px";
  result.message = message.str();
  Log().debug("top view: {}", result.message);
  return result;
}

}  // namespace cadinspect
