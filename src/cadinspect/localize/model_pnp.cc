#include "cadinspect/localize/model_pnp.h"


#include "cadinspect/localize/image_features.h"
#include "cadinspect/localize/opencv_pose.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <optional>
#include <sstream>
#include <vector>

#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {

void AkazeOptions::Check() const {
  if (!(threshold > 0 && std::isfinite(threshold)))
    throw InputError("<options>", "akaze.threshold", "expected > 0");
  if (octaves < 1 || octaves > 8) throw InputError("<options>", "akaze.octaves", "expected 1..8");
  if (octave_layers < 1 || octave_layers > 8)
    throw InputError("<options>", "akaze.octave_layers", "expected 1..8");
  if (max_features < 0) throw InputError("<options>", "akaze.max_features", "expected >= 0");
}

void ModelPnpOptions::Check() const {
  akaze.Check();
  if (!(ratio > 0 && ratio <= 1)) throw InputError("<options>", "ratio", "expected 0 < ratio <= 1");
  if (!(max_displacement_px >= 0)) throw InputError("<options>", "max_displacement_px", "expected >= 0");
  if (!(max_relative_depth_step >= 0))
    throw InputError("<options>", "max_relative_depth_step", "expected >= 0");
  if (refine_patch_radius_px < 0 || refine_patch_radius_px > 50)
    throw InputError("<options>", "refine_patch_radius_px", "expected 0..50");
  if (!(refine_smoothing_px >= 0)) throw InputError("<options>", "refine_smoothing_px", "expected >= 0");
  if (refine_max_iterations < 1) throw InputError("<options>", "refine_max_iterations", "expected >= 1");
  if (!(refine_max_shift_px > 0)) throw InputError("<options>", "refine_max_shift_px", "expected > 0");
  if (!(refine_min_ncc >= -1 && refine_min_ncc <= 1))
    throw InputError("<options>", "refine_min_ncc", "expected -1..1");
  if (min_matches < 6) throw InputError("<options>", "min_matches", "expected >= 6 (PnP needs six points)");
  if (ransac_iterations < 1) throw InputError("<options>", "ransac_iterations", "expected >= 1");
  if (!(ransac_reprojection_px > 0))
    throw InputError("<options>", "ransac_reprojection_px", "expected > 0");
  if (!(ransac_confidence > 0 && ransac_confidence < 1))
    throw InputError("<options>", "ransac_confidence", "expected 0 < confidence < 1");
  if (min_inliers < 6) throw InputError("<options>", "min_inliers", "expected >= 6");
  if (!(final_inlier_px >= 0)) throw InputError("<options>", "final_inlier_px", "expected >= 0");
  if (rounds < 1) throw InputError("<options>", "rounds", "expected >= 1");
  if (!(converged_mm >= 0)) throw InputError("<options>", "converged_mm", "expected >= 0");
  if (!(converged_deg >= 0)) throw InputError("<options>", "converged_deg", "expected >= 0");
  if (!(max_translation_mm > 0)) throw InputError("<options>", "max_translation_mm", "expected > 0");
  if (!(max_rotation_deg > 0 && max_rotation_deg <= 180))
    throw InputError("<options>", "max_rotation_deg", "expected 0 < deg <= 180");
  shading.Check();
}

std::string ToString(ModelPnpStop stop) {
  switch (stop) {
    case ModelPnpStop::kConverged: return "converged";
    case ModelPnpStop::kMaxRounds: return "max_rounds";
    case ModelPnpStop::kUnsupportedCamera: return "unsupported_camera";
    case ModelPnpStop::kEmptyRender: return "empty_render";
    case ModelPnpStop::kTooFewFeatures: return "too_few_features";
    case ModelPnpStop::kTooFewMatches: return "too_few_matches";
    case ModelPnpStop::kRansacFailed: return "ransac_failed";
    case ModelPnpStop::kTooFewInliers: return "too_few_inliers";
    case ModelPnpStop::kDiverged: return "diverged";
  }
  return "unknown";
}

namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

using Features = ImageFeatures;

// AKAZE keypoints and MLDB descriptors, the strongest max_features in a fixed order.
Features DetectAkaze(const cv::Mat& grey8, const AkazeOptions& options) {
  cv::Ptr<cv::AKAZE> akaze = cv::AKAZE::create(cv::AKAZE::DESCRIPTOR_MLDB, 0, 3, options.threshold,
                                               options.octaves, options.octave_layers);
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  akaze->detectAndCompute(grey8, cv::noArray(), keypoints, descriptors);
  return OrderedFeatures(keypoints, descriptors, options.max_features);
}

// (render index, capture index) pairs: ratio test on render -> capture, optionally
// mutual nearest neighbours, and not farther apart than max_displacement_px.
std::vector<std::pair<int, int>> MatchFeatures(const Features& render, const Features& capture,
                                               const ModelPnpOptions& options) {
  std::vector<std::pair<int, int>> pairs = RatioMatches(render, capture, cv::NORM_HAMMING, options.ratio, options.mutual);
  if (options.max_displacement_px > 0)
    pairs.erase(std::remove_if(pairs.begin(), pairs.end(),
                               [&](const std::pair<int, int>& m) {
                                 const cv::Point2f d = render.keypoints[static_cast<std::size_t>(m.first)].pt -
                                                       capture.keypoints[static_cast<std::size_t>(m.second)].pt;
                                 return std::hypot(d.x, d.y) > options.max_displacement_px;
                               }),
                pairs.end());
  return pairs;
}

// True when the depth around `pt` is hit everywhere and smooth (no depth step).
bool DepthIsSmooth(const cv::Mat& depth, const cv::Point2f& pt, double max_relative_step) {
  const int cx = static_cast<int>(std::lround(pt.x));
  const int cy = static_cast<int>(std::lround(pt.y));
  constexpr int kHalf = 2;
  if (cx < kHalf || cy < kHalf || cx >= depth.cols - kHalf || cy >= depth.rows - kHalf) return false;
  float low = std::numeric_limits<float>::infinity(), high = 0;
  for (int y = cy - kHalf; y <= cy + kHalf; ++y) {
    const float* row = depth.ptr<float>(y);
    for (int x = cx - kHalf; x <= cx + kHalf; ++x) {
      if (!(row[x] > 0)) return false;
      low = std::min(low, row[x]);
      high = std::max(high, row[x]);
    }
  }
  if (max_relative_step <= 0) return true;
  return high - low <= max_relative_step * depth.at<float>(cy, cx);
}

// Float copy (0..1) of a grey image, smoothed by a Gaussian of `sigma` pixels (0: none).
cv::Mat SmoothedFloat(const cv::Mat& grey, double sigma) {
  cv::Mat out;
  grey.convertTo(out, CV_32F, grey.depth() == CV_8U ? 1.0 / 255.0 : 1.0);
  if (sigma > 0) cv::GaussianBlur(out, out, cv::Size(0, 0), sigma, sigma, cv::BORDER_REPLICATE);
  return out;
}

// Lucas-Kanade alignment (translation, zero-mean patches, inverse compositional) of
// the render's patch around a keypoint in the capture, from an initial position.
class PatchAligner {
 public:
  PatchAligner(const cv::Mat& render_smoothed, const cv::Mat& capture_smoothed, const ModelPnpOptions& options)
      : render_(render_smoothed), capture_(capture_smoothed), options_(options) {
    cv::Sobel(render_, gx_, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
    cv::Sobel(render_, gy_, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
  }

  // The capture position of the render's point `render_pt`, starting at `initial`.
  bool Align(const cv::Point2f& render_pt, const cv::Point2f& initial, cv::Point2f* aligned) const {
    const int r = options_.refine_patch_radius_px;
    const cv::Size size(2 * r + 1, 2 * r + 1);
    auto inside = [r](const cv::Mat& image, const cv::Point2f& p) {
      return p.x >= r + 1 && p.y >= r + 1 && p.x <= image.cols - r - 2 && p.y <= image.rows - r - 2;
    };
    if (!inside(render_, render_pt) || !inside(capture_, initial)) return false;
    cv::Mat t, gx, gy;
    cv::getRectSubPix(render_, size, render_pt, t, CV_32F);
    cv::getRectSubPix(gx_, size, render_pt, gx, CV_32F);
    cv::getRectSubPix(gy_, size, render_pt, gy, CV_32F);
    t -= cv::mean(t)[0];
    const double hxx = gx.dot(gx), hxy = gx.dot(gy), hyy = gy.dot(gy);
    const double det = hxx * hyy - hxy * hxy;
    const double trace = hxx + hyy;
    const double min_eigen = 0.5 * (trace - std::sqrt(std::max(0.0, trace * trace - 4 * det)));
    if (!(min_eigen > 1e-3)) return false;  // flat or a straight edge: no 2D position
    cv::Point2d p(initial.x, initial.y);
    cv::Mat patch;
    for (int iteration = 0; iteration < options_.refine_max_iterations; ++iteration) {
      if (!inside(capture_, cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)))) return false;
      cv::getRectSubPix(capture_, size, cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)), patch, CV_32F);
      patch -= cv::mean(patch)[0];
      const cv::Mat error = patch - t;
      const double bx = gx.dot(error), by = gy.dot(error);
      const double dx = (hyy * bx - hxy * by) / det;
      const double dy = (hxx * by - hxy * bx) / det;
      p.x -= dx;
      p.y -= dy;
      if (dx * dx + dy * dy < 1e-6) break;
    }
    const cv::Point2f result(static_cast<float>(p.x), static_cast<float>(p.y));
    const cv::Point2f shift = result - initial;
    if (std::hypot(shift.x, shift.y) > options_.refine_max_shift_px || !inside(capture_, result)) return false;
    cv::getRectSubPix(capture_, size, result, patch, CV_32F);
    patch -= cv::mean(patch)[0];
    const double ncc = patch.dot(t) / std::sqrt(std::max(1e-20, patch.dot(patch) * t.dot(t)));
    if (ncc < options_.refine_min_ncc) return false;
    *aligned = result;
    return true;
  }

 private:
  cv::Mat render_, capture_, gx_, gy_;
  const ModelPnpOptions& options_;
};

Eigen::Vector3d CameraCentre(const Rigid3& cam_from_world) {
  return -(cam_from_world.rotation().transpose() * cam_from_world.translation());
}

struct RoundOutcome {
  ModelPnpStop stop = ModelPnpStop::kTooFewMatches;
  bool ok = false;
  std::string message;
  Rigid3 cam_from_world;
  int render_keypoints = 0, captured_keypoints = 0, matches = 0, refined = 0, inliers = 0;
  double rms_px = 0;
};

RoundOutcome RunRound(const cv::Mat& captured_smoothed, const Features& captured, const Camera& camera,
                      const Rigid3& render_cam_from_world, const Raycaster& raycaster,
                      const ModelPnpOptions& options, const ReferenceImageFn& render_reference) {
  RoundOutcome out;
  out.captured_keypoints = static_cast<int>(captured.keypoints.size());
  RenderOptions render_options;
  render_options.triangle_id = false;
  render_options.normal = false;
  render_options.part_id = false;
  render_options.shaded = !render_reference;
  render_options.shading = options.shading;
  const RenderBuffers buffers = Render(raycaster, camera, render_cam_from_world, render_options);
  if (cv::countNonZero(buffers.depth > 0) == 0) {
    out.stop = ModelPnpStop::kEmptyRender;
    out.message = "the CAD is not in view at the rendered pose";
    return out;
  }
  const cv::Mat reference = render_reference ? render_reference(render_cam_from_world) : buffers.shaded;
  CADINSPECT_CHECK(reference.rows == camera.height() && reference.cols == camera.width())
      << "the reference renderer must give the camera's size";
  const Features render = DetectAkaze(ToGrey8(reference), options.akaze);
  out.render_keypoints = static_cast<int>(render.keypoints.size());
  if (out.render_keypoints < options.min_matches || out.captured_keypoints < options.min_matches) {
    out.stop = ModelPnpStop::kTooFewFeatures;
    std::ostringstream message;
    message << out.render_keypoints << " keypoints on the render, " << out.captured_keypoints
            << " on the capture (" << options.min_matches << " needed)";
    out.message = message.str();
    return out;
  }
  const std::vector<std::pair<int, int>> pairs = MatchFeatures(render, captured, options);

  // 3D points: the exact rays through the render keypoints, cast into the CAD.
  const Rigid3 world_from_cam = render_cam_from_world.Inverse();
  std::vector<Ray3> rays;
  std::vector<int> ray_pair;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const cv::Point2f& pt = render.keypoints[pairs[i].first].pt;
    if (!DepthIsSmooth(buffers.depth, pt, options.max_relative_depth_step)) continue;
    const Ray3 ray_in_cam = camera.Unproject(Eigen::Vector2d(pt.x, pt.y));
    rays.push_back({world_from_cam * ray_in_cam.origin, world_from_cam.Rotate(ray_in_cam.direction).normalized()});
    ray_pair.push_back(static_cast<int>(i));
  }
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  std::vector<cv::Point3d> object_points;
  std::vector<cv::Point2d> image_points;
  const bool refine = options.refine_patch_radius_px > 0;
  std::optional<PatchAligner> aligner;
  if (refine) aligner.emplace(SmoothedFloat(reference, options.refine_smoothing_px), captured_smoothed, options);
  for (std::size_t r = 0; r < rays.size(); ++r) {
    if (!hits[r].hit()) continue;
    const Eigen::Vector3d point = rays[r].origin + static_cast<double>(hits[r].distance) * rays[r].direction;
    cv::Point2f pt = captured.keypoints[pairs[ray_pair[r]].second].pt;
    if (refine) {
      if (!aligner->Align(render.keypoints[pairs[ray_pair[r]].first].pt, pt, &pt)) continue;
      ++out.refined;
    }
    object_points.emplace_back(point.x(), point.y(), point.z());
    image_points.emplace_back(pt.x, pt.y);
  }
  out.matches = static_cast<int>(object_points.size());
  if (out.matches < options.min_matches) {
    out.stop = ModelPnpStop::kTooFewMatches;
    std::ostringstream message;
    message << pairs.size() << " feature matches, " << out.matches << " with a 3D point"
            << (refine ? " and a patch alignment" : "") << " ("
            << options.min_matches << " needed)";
    out.message = message.str();
    return out;
  }

  const cv::Mat k = CameraMatrix(camera);
  const cv::Mat dist = DistortionCoefficients(camera);
  cv::Mat rvec, tvec;
  ToRvecTvec(render_cam_from_world, &rvec, &tvec);
  std::vector<int> inliers;
  cv::setRNGSeed(static_cast<int>(options.seed & 0x7fffffff));
  const bool found = cv::solvePnPRansac(object_points, image_points, k, dist, rvec, tvec, true,
                                        options.ransac_iterations, static_cast<float>(options.ransac_reprojection_px),
                                        options.ransac_confidence, inliers, cv::SOLVEPNP_ITERATIVE);
  if (!found) {
    out.stop = ModelPnpStop::kRansacFailed;
    out.message = "cv::solvePnPRansac found no pose from " + std::to_string(out.matches) + " matches";
    return out;
  }
  out.inliers = static_cast<int>(inliers.size());
  if (out.inliers < options.min_inliers) {
    out.stop = ModelPnpStop::kTooFewInliers;
    out.message = std::to_string(out.inliers) + " RANSAC inliers of " + std::to_string(out.matches) + " (" +
                  std::to_string(options.min_inliers) + " needed)";
    return out;
  }
  std::vector<cv::Point3d> inlier_object;
  std::vector<cv::Point2d> inlier_image;
  for (int i : inliers) {
    inlier_object.push_back(object_points[i]);
    inlier_image.push_back(image_points[i]);
  }
  if (options.refine_lm) cv::solvePnPRefineLM(inlier_object, inlier_image, k, dist, rvec, tvec);
  if (options.final_inlier_px > 0) {
    std::vector<cv::Point2d> all_projected;
    cv::projectPoints(object_points, rvec, tvec, k, dist, all_projected);
    std::vector<cv::Point3d> tight_object;
    std::vector<cv::Point2d> tight_image;
    for (std::size_t i = 0; i < all_projected.size(); ++i) {
      const cv::Point2d e = all_projected[i] - image_points[i];
      if (e.dot(e) > options.final_inlier_px * options.final_inlier_px) continue;
      tight_object.push_back(object_points[i]);
      tight_image.push_back(image_points[i]);
    }
    if (static_cast<int>(tight_object.size()) >= options.min_inliers) {
      cv::solvePnPRefineLM(tight_object, tight_image, k, dist, rvec, tvec);
      inlier_object = std::move(tight_object);
      inlier_image = std::move(tight_image);
      out.inliers = static_cast<int>(inlier_object.size());
    }
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(inlier_object, rvec, tvec, k, dist, projected);
  double sum = 0;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    const cv::Point2d e = projected[i] - inlier_image[i];
    sum += e.dot(e);
  }
  out.rms_px = std::sqrt(sum / static_cast<double>(projected.size()));
  out.cam_from_world = FromRvecTvec(rvec, tvec);
  out.ok = true;
  return out;
}

}  // namespace

ModelPnpResult EstimatePoseModelPnp(const cv::Mat& captured, const Camera& camera,
                                    const Rigid3& planned_cam_from_world, const Raycaster& raycaster,
                                    const ModelPnpOptions& options, const ReferenceImageFn& render_reference) {
  options.Check();
  CADINSPECT_CHECK(camera.valid());
  ModelPnpResult result;
  result.cam_from_world = planned_cam_from_world;
  if (camera.model() != CameraModel::kPinhole || captured.empty() || captured.rows != camera.height() ||
      captured.cols != camera.width() || captured.channels() != 1) {
    result.stop = ModelPnpStop::kUnsupportedCamera;
    result.message = camera.model() != CameraModel::kPinhole
                         ? "model-based PnP needs a pinhole camera"
                         : "the captured image is not one channel of the camera's size";
    return result;
  }
  const cv::Mat captured8 = ToGrey8(captured);
  const Features captured_features = DetectAkaze(captured8, options.akaze);
  const cv::Mat captured_smoothed =
      options.refine_patch_radius_px > 0 ? SmoothedFloat(captured, options.refine_smoothing_px) : cv::Mat();

  Rigid3 current = planned_cam_from_world;
  bool have_estimate = false;
  for (int round = 0; round < options.rounds; ++round) {
    const RoundOutcome outcome =
        RunRound(captured_smoothed, captured_features, camera, current, raycaster, options, render_reference);
    if (!outcome.ok) {
      if (!have_estimate) {
        result.stop = outcome.stop;
        result.message = outcome.message;
        result.render_keypoints = outcome.render_keypoints;
        result.captured_keypoints = outcome.captured_keypoints;
        result.matches = outcome.matches;
        result.inliers = outcome.inliers;
        result.rounds = round + 1;
      } else {
        result.stop = ModelPnpStop::kMaxRounds;
        result.message = "round " + std::to_string(round + 1) + " failed (" + ToString(outcome.stop) + ": " +
                         outcome.message + "); kept the estimate of round " + std::to_string(round);
      }
      break;
    }
    const double moved_mm = (CameraCentre(outcome.cam_from_world) - CameraCentre(current)).norm();
    const double turned_deg = outcome.cam_from_world.RotationAngleTo(current) * kRadToDeg;
    const double from_planned_mm =
        (CameraCentre(outcome.cam_from_world) - CameraCentre(planned_cam_from_world)).norm();
    const double from_planned_deg = outcome.cam_from_world.RotationAngleTo(planned_cam_from_world) * kRadToDeg;
    if (from_planned_mm > options.max_translation_mm || from_planned_deg > options.max_rotation_deg) {
      std::ostringstream message;
      message << "round " << round + 1 << " estimate is " << from_planned_mm << " mm, " << from_planned_deg
              << " deg from the planned pose";
      if (!have_estimate) {
        result.stop = ModelPnpStop::kDiverged;
        result.message = message.str();
        result.rounds = round + 1;
      } else {
        result.stop = ModelPnpStop::kMaxRounds;
        result.message = message.str() + "; kept the estimate of round " + std::to_string(round);
      }
      break;
    }
    current = outcome.cam_from_world;
    have_estimate = true;
    result.success = true;
    result.cam_from_world = current;
    result.rounds = round + 1;
    result.render_keypoints = outcome.render_keypoints;
    result.captured_keypoints = outcome.captured_keypoints;
    result.matches = outcome.matches;
    result.refined = outcome.refined;
    result.inliers = outcome.inliers;
    result.rms_reprojection_px = outcome.rms_px;
    result.translation_from_planned_mm = from_planned_mm;
    result.rotation_from_planned_deg = from_planned_deg;
    if (moved_mm <= options.converged_mm && turned_deg <= options.converged_deg) {
      result.stop = ModelPnpStop::kConverged;
      std::ostringstream message;
      message << "converged after " << round + 1 << " rounds (last step " << moved_mm << " mm, " << turned_deg
              << " deg)";
      result.message = message.str();
      break;
    }
    result.stop = ModelPnpStop::kMaxRounds;
    std::ostringstream message;
    message << options.rounds << " rounds (last step " << moved_mm << " mm, " << turned_deg << " deg)";
    result.message = message.str();
  }
  Log().debug("model-based PnP: {} ({}), {} inliers of {} matches, {:.3f} px", ToString(result.stop),
               result.message, result.inliers, result.matches, result.rms_reprojection_px);
  return result;
}

Rigid3 RectifiedTarget(const Rigid3& planned_world_from_cam, const Rigid3& reached_world_from_cam) {
  return planned_world_from_cam * reached_world_from_cam.Inverse() * planned_world_from_cam;
}

MaskError PartMaskError(const cv::Mat& part_id_a, const cv::Mat& part_id_b) {
  CADINSPECT_CHECK(part_id_a.type() == CV_32S && part_id_b.type() == CV_32S) << "part-id masks are CV_32S";
  CADINSPECT_CHECK(part_id_a.size() == part_id_b.size()) << "masks of different sizes";
  MaskError error;
  for (int y = 0; y < part_id_a.rows; ++y) {
    const int* a = part_id_a.ptr<int>(y);
    const int* b = part_id_b.ptr<int>(y);
    for (int x = 0; x < part_id_a.cols; ++x) {
      if (a[x] < 0 && b[x] < 0) continue;
      ++error.denominator;
      if (a[x] != b[x]) ++error.unmatched;
    }
  }
  error.error = error.denominator > 0 ? static_cast<double>(error.unmatched) / error.denominator : 0.0;
  return error;
}

MaskError PartMaskErrorAtPose(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_world,
                              const cv::Mat& reference_part_id) {
  RenderOptions options;
  options.depth = false;
  options.triangle_id = false;
  options.normal = false;
  options.shaded = false;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
  return PartMaskError(buffers.part_id, reference_part_id);
}

MaskError GreyMaskError(const cv::Mat& captured, const cv::Mat& rendered, double threshold) {
  CADINSPECT_CHECK(captured.size() == rendered.size()) << "images of different sizes";
  CADINSPECT_CHECK(threshold >= 0);
  auto to_float255 = [](const cv::Mat& image) {
    CADINSPECT_CHECK(image.channels() == 1) << "grey images only";
    cv::Mat out;
    image.convertTo(out, CV_32F, image.depth() == CV_8U ? 1.0 : 255.0);
    return out;
  };
  cv::Mat difference;
  cv::absdiff(to_float255(captured), to_float255(rendered), difference);
  MaskError error;
  error.denominator = static_cast<long long>(captured.total());
  error.unmatched = cv::countNonZero(difference > threshold);
  error.error = error.denominator > 0 ? static_cast<double>(error.unmatched) / error.denominator : 0.0;
  return error;
}

}  // namespace cadinspect
