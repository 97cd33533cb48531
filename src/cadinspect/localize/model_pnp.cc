#include "cadinspect/localize/model_pnp.h"


#include "cadinspect/localize/image_features.h"
#include "cadinspect/localize/opencv_pose.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <algorithm>
#include <chrono>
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
  if (method == ModelPnpMethod::kKeyframe && refine_patch_radius_px < 1)
    throw InputError("<options>", "refine_patch_radius_px", "expected >= 1 with the keyframe method (its matches are patch alignments)");
  if (!(akaze_scale > 0.1 && akaze_scale <= 1)) throw InputError("<options>", "akaze_scale", "expected 0.1 < scale <= 1");
  if (track_cell_px < 8 || track_cell_px > 512) throw InputError("<options>", "track_cell_px", "expected 8..512");
  if (track_pyramid_levels < 0 || track_pyramid_levels > 6)
    throw InputError("<options>", "track_pyramid_levels", "expected 0..6");
  if (!(converged_px >= 0)) throw InputError("<options>", "converged_px", "expected >= 0");
  if (!(track_min_inlier_share >= 0 && track_min_inlier_share <= 1))
    throw InputError("<options>", "track_min_inlier_share", "expected 0..1");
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

constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;

using Clock = std::chrono::steady_clock;
using Seconds = std::map<std::string, double>;
// Adds the seconds since `start` to seconds[stage] and restarts the clock.
void Lap(Seconds* seconds, const char* stage, Clock::time_point* start) {
  const Clock::time_point now = Clock::now();
  (*seconds)[stage] += std::chrono::duration<double>(now - *start).count();
  *start = now;
}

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

// Lucas-Kanade alignment (translation, zero-mean patches, inverse compositional) of
// the render's patch around a keypoint in the capture, from an initial position.
class PatchAligner {
 public:
  PatchAligner(const cv::Mat& render_smoothed, const cv::Mat& capture_smoothed, const ModelPnpOptions& options)
      : render_(render_smoothed), capture_(capture_smoothed), options_(options) {
    Gradients(render_, &gx_, &gy_);
  }
  PatchAligner(const cv::Mat& render_smoothed, const cv::Mat& gx, const cv::Mat& gy, const cv::Mat& capture_smoothed,
               const ModelPnpOptions& options)
      : render_(render_smoothed), capture_(capture_smoothed), gx_(gx), gy_(gy), options_(options) {}
  static void Gradients(const cv::Mat& image, cv::Mat* gx, cv::Mat* gy) {
    cv::Sobel(image, *gx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
    cv::Sobel(image, *gy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0, cv::BORDER_REPLICATE);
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
  std::vector<cv::Point3d> inliers_in_world;  // the final inliers' 3D points
};

// solvePnPRansac from a guess, LM on its inliers, then the tighter final_inlier_px
// inliers and LM again; fills out's stop, message, inliers, rms_px, cam_from_world, ok.
void SolvePnp(const std::vector<cv::Point3d>& object_points, const std::vector<cv::Point2d>& image_points,
              const Camera& camera, const Rigid3& guess_cam_from_world, const ModelPnpOptions& options,
              RoundOutcome* out) {
  out->matches = static_cast<int>(object_points.size());
  const cv::Mat k = CameraMatrix(camera);
  const cv::Mat dist = DistortionCoefficients(camera);
  cv::Mat rvec, tvec;
  ToRvecTvec(guess_cam_from_world, &rvec, &tvec);
  std::vector<int> inliers;
  cv::setRNGSeed(static_cast<int>(options.seed & 0x7fffffff));
  const bool found = cv::solvePnPRansac(object_points, image_points, k, dist, rvec, tvec, true,
                                        options.ransac_iterations, static_cast<float>(options.ransac_reprojection_px),
                                        options.ransac_confidence, inliers,
                                        options.ransac_p3p ? cv::SOLVEPNP_AP3P : cv::SOLVEPNP_ITERATIVE);
  if (!found) {
    out->stop = ModelPnpStop::kRansacFailed;
    out->message = "cv::solvePnPRansac found no pose from " + std::to_string(out->matches) + " matches";
    return;
  }
  out->inliers = static_cast<int>(inliers.size());
  if (out->inliers < options.min_inliers) {
    out->stop = ModelPnpStop::kTooFewInliers;
    out->message = std::to_string(out->inliers) + " RANSAC inliers of " + std::to_string(out->matches) + " (" +
                  std::to_string(options.min_inliers) + " needed)";
    return;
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
      // Kept only when it stays within the tight threshold: on a few nearly coplanar
      // points LM can leave for a flipped pose.
      cv::Mat tight_rvec = rvec.clone(), tight_tvec = tvec.clone();
      cv::solvePnPRefineLM(tight_object, tight_image, k, dist, tight_rvec, tight_tvec);
      std::vector<cv::Point2d> tight_projected;
      cv::projectPoints(tight_object, tight_rvec, tight_tvec, k, dist, tight_projected);
      double worst = 0;
      for (std::size_t i = 0; i < tight_projected.size(); ++i) {
        const cv::Point2d e = tight_projected[i] - tight_image[i];
        worst = std::max(worst, e.dot(e));
      }
      if (std::sqrt(worst) <= options.ransac_reprojection_px) {
        rvec = tight_rvec;
        tvec = tight_tvec;
        inlier_object = std::move(tight_object);
        inlier_image = std::move(tight_image);
        out->inliers = static_cast<int>(inlier_object.size());
      }
    }
  }
  std::vector<cv::Point2d> projected;
  cv::projectPoints(inlier_object, rvec, tvec, k, dist, projected);
  double sum = 0;
  for (std::size_t i = 0; i < projected.size(); ++i) {
    const cv::Point2d e = projected[i] - inlier_image[i];
    sum += e.dot(e);
  }
  out->rms_px = std::sqrt(sum / static_cast<double>(projected.size()));
  if (!(out->rms_px <= options.ransac_reprojection_px)) {  // the refinement left RANSAC's basin (e.g. a planar flip)
    out->stop = ModelPnpStop::kRansacFailed;
    std::ostringstream message;
    message << "the refined pose reprojects its " << out->inliers << " inliers " << out->rms_px
            << " px RMS (more than ransac_reprojection_px)";
    out->message = message.str();
    return;
  }
  out->cam_from_world = FromRvecTvec(rvec, tvec);
  out->inliers_in_world = std::move(inlier_object);
  out->ok = true;
}

// kTooFewFeatures with its message when either image has fewer keypoints than
// min_matches; `which` qualifies the render's ("", " with a 3D point").
bool TooFewFeatures(const ModelPnpOptions& options, const char* which, RoundOutcome* out) {
  if (out->render_keypoints >= options.min_matches && out->captured_keypoints >= options.min_matches) return false;
  out->stop = ModelPnpStop::kTooFewFeatures;
  std::ostringstream message;
  message << out->render_keypoints << " keypoints" << which << " on the render, " << out->captured_keypoints
          << " on the capture (" << options.min_matches << " needed)";
  out->message = message.str();
  return true;
}

RoundOutcome RunRound(const cv::Mat& captured_smoothed, const Features& captured, const Camera& camera,
                      const Rigid3& render_cam_from_world, const Raycaster& raycaster,
                      const ModelPnpOptions& options, const ReferenceImageFn& render_reference, Seconds* seconds) {
  RoundOutcome out;
  Clock::time_point clock = Clock::now();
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
  Lap(seconds, "render", &clock);
  const Features render = DetectAkaze(ToGrey8(reference), options.akaze);
  Lap(seconds, "akaze_render", &clock);
  out.render_keypoints = static_cast<int>(render.keypoints.size());
  if (TooFewFeatures(options, "", &out)) return out;
  const std::vector<std::pair<int, int>> pairs = MatchFeatures(render, captured, options);
  Lap(seconds, "match", &clock);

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
  Lap(seconds, "raycast", &clock);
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
  Lap(seconds, "refine", &clock);
  if (out.matches < options.min_matches) {
    out.stop = ModelPnpStop::kTooFewMatches;
    std::ostringstream message;
    message << pairs.size() << " feature matches, " << out.matches << " with a 3D point"
            << (refine ? " and a patch alignment" : "") << " ("
            << options.min_matches << " needed)";
    out.message = message.str();
    return out;
  }

  SolvePnp(object_points, image_points, camera, render_cam_from_world, options, &out);
  Lap(seconds, "solve", &clock);
  return out;
}


// ---- kKeyframe -------------------------------------------------------------------

// The reference at one pose, with what the alignment and the matching need.
struct Keyframe {
  Rigid3 cam_from_world;
  std::string signature;           // the options it was built with (KeyframeSignature)
  cv::Mat reference8;              // the reference as rendered, 8-bit (AKAZE, pyramidal LK)
  cv::Mat smoothed, gx, gy;        // the reference as float 0..1, smoothed, and its gradients
  std::vector<cv::Point2f> points; // textured points whose 3D point lies on a smooth surface
  std::vector<cv::Point3d> xyz;    // their 3D points (world)
  struct ScaledFeatures {
    Features features;             // AKAZE at one scale (positions in full-size pixels), with a 3D point
    std::vector<cv::Point3d> xyz;
  };
  std::map<double, ScaledFeatures> features;  // by scale, computed when first needed
};

std::string KeyframeSignature(const ModelPnpOptions& o) {
  std::ostringstream s;
  s.precision(17);
  s << o.akaze.threshold << ' ' << o.akaze.octaves << ' ' << o.akaze.octave_layers << ' ' << o.akaze.max_features
    << ' ' << o.akaze_scale << ' ' << o.track_cell_px << ' ' << o.refine_smoothing_px << ' '
    << o.refine_patch_radius_px << ' ' << o.max_relative_depth_step;
  return s.str();
}

// 3D points of image positions seen from cam_from_world: the exact ray through each, and
// four rays 2 px away diagonally; a position counts only when all five hit the CAD and
// their distances differ by at most max_relative_step of the centre's (no depth step).
std::vector<std::optional<cv::Point3d>> SmoothSurfacePoints(const std::vector<cv::Point2f>& positions,
                                                            const Camera& camera, const Rigid3& cam_from_world,
                                                            const Raycaster& raycaster, double max_relative_step) {
  constexpr float kOffsets[5][2] = {{0, 0}, {-2, -2}, {2, -2}, {-2, 2}, {2, 2}};
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  std::vector<Ray3> rays;
  rays.reserve(positions.size() * 5);
  for (const cv::Point2f& p : positions)
    for (const auto& o : kOffsets) {
      const Ray3 ray = camera.Unproject(Eigen::Vector2d(p.x + o[0], p.y + o[1]));
      rays.push_back({world_from_cam * ray.origin, world_from_cam.Rotate(ray.direction).normalized()});
    }
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  std::vector<std::optional<cv::Point3d>> out(positions.size());
  for (std::size_t i = 0; i < positions.size(); ++i) {
    float low = std::numeric_limits<float>::infinity(), high = 0;
    bool all = true;
    for (std::size_t k = 0; k < 5; ++k) {
      const RayHit& h = hits[5 * i + k];
      if (!h.hit()) { all = false; break; }
      low = std::min(low, h.distance);
      high = std::max(high, h.distance);
    }
    if (!all) continue;
    if (max_relative_step > 0 && high - low > max_relative_step * hits[5 * i].distance) continue;
    const Ray3& ray = rays[5 * i];
    const Eigen::Vector3d point = ray.origin + static_cast<double>(hits[5 * i].distance) * ray.direction;
    out[i] = cv::Point3d(point.x(), point.y(), point.z());
  }
  return out;
}

// Renders the reference at a pose and picks its textured points: in each cell of
// track_cell_px, the candidates on a 4 px lattice by their structure tensor's smallest
// eigenvalue (patch-sized window), strongest first, the first whose 3D point lies on a
// smooth surface (up to four tries per cell).
Keyframe BuildKeyframe(const Camera& camera, const Rigid3& cam_from_world, const Raycaster& raycaster,
                       const ModelPnpOptions& options, const ReferenceImageFn& render_reference, Seconds* seconds) {
  Clock::time_point clock = Clock::now();
  Keyframe kf;
  kf.cam_from_world = cam_from_world;
  kf.signature = KeyframeSignature(options);
  cv::Mat reference;
  if (render_reference) {
    reference = render_reference(cam_from_world);
  } else {
    RenderOptions render_options;
    render_options.depth = false;
    render_options.triangle_id = false;
    render_options.normal = false;
    render_options.part_id = false;
    render_options.shading = options.shading;
    reference = Render(raycaster, camera, cam_from_world, render_options).shaded;
  }
  CADINSPECT_CHECK(reference.rows == camera.height() && reference.cols == camera.width())
      << "the reference renderer must give the camera's size";
  Lap(seconds, "render", &clock);
  kf.reference8 = ToGrey8(reference);
  kf.smoothed = SmoothedFloat(reference, options.refine_smoothing_px);
  PatchAligner::Gradients(kf.smoothed, &kf.gx, &kf.gy);
  const int r = options.refine_patch_radius_px;
  // The structure tensor on the half-size image (a patch-sized window there), read at
  // the lattice's points: a ranking, so the half size loses nothing that matters.
  cv::Mat half, eigen;
  cv::resize(kf.smoothed, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::cornerMinEigenVal(half, eigen, r | 1, 3, cv::BORDER_REPLICATE);
  double eigen_max = 0;
  cv::minMaxLoc(eigen, nullptr, &eigen_max);
  const float floor = static_cast<float>(0.01 * eigen_max);
  const int cell = options.track_cell_px;
  const int margin = r + 3;
  std::vector<std::vector<cv::Point2f>> candidates;  // per cell, strongest first
  for (int y0 = margin; y0 + cell <= camera.height() - margin; y0 += cell)
    for (int x0 = margin; x0 + cell <= camera.width() - margin; x0 += cell) {
      std::vector<std::pair<float, cv::Point2f>> in_cell;
      for (int y = y0; y < y0 + cell; y += 4) {
        const float* row = eigen.ptr<float>(std::min(y / 2, eigen.rows - 1));
        for (int x = x0; x < x0 + cell; x += 4) {
          const float value = row[std::min(x / 2, eigen.cols - 1)];
          if (value > floor) in_cell.push_back({value, cv::Point2f(static_cast<float>(x), static_cast<float>(y))});
        }
      }
      const std::size_t keep = std::min<std::size_t>(4, in_cell.size());
      std::partial_sort(in_cell.begin(), in_cell.begin() + static_cast<long>(keep), in_cell.end(),
                        [](const auto& a, const auto& b) {
                          return a.first != b.first ? a.first > b.first
                                                    : std::tie(a.second.y, a.second.x) < std::tie(b.second.y, b.second.x);
                        });
      std::vector<cv::Point2f> best;
      for (std::size_t i = 0; i < keep; ++i) best.push_back(in_cell[i].second);
      if (!best.empty()) candidates.push_back(std::move(best));
    }
  Lap(seconds, "select", &clock);
  std::vector<char> resolved(candidates.size(), 0);
  for (std::size_t attempt = 0; attempt < 4; ++attempt) {
    std::vector<cv::Point2f> batch;
    std::vector<std::size_t> batch_cell;
    for (std::size_t c = 0; c < candidates.size(); ++c)
      if (!resolved[c] && attempt < candidates[c].size()) {
        batch.push_back(candidates[c][attempt]);
        batch_cell.push_back(c);
      }
    if (batch.empty()) break;
    const auto points = SmoothSurfacePoints(batch, camera, cam_from_world, raycaster, options.max_relative_depth_step);
    for (std::size_t i = 0; i < batch.size(); ++i)
      if (points[i]) {
        resolved[batch_cell[i]] = 1;
        kf.points.push_back(batch[i]);
        kf.xyz.push_back(*points[i]);
      }
  }
  Lap(seconds, "raycast", &clock);
  return kf;
}

// AKAZE features of an image at `scale`, positions in full-size pixels.
Features DetectAkazeScaled(const cv::Mat& image, double scale, const AkazeOptions& options) {
  const cv::Mat grey8 = ToGrey8(image);
  if (scale == 1.0) return DetectAkaze(grey8, options);
  cv::Mat small;
  cv::resize(grey8, small, cv::Size(), scale, scale, cv::INTER_AREA);
  Features f = DetectAkaze(small, options);
  // INTER_AREA maps pixel centres: full = (small + 0.5) / scale - 0.5.
  for (cv::KeyPoint& k : f.keypoints) {
    k.pt.x = static_cast<float>((k.pt.x + 0.5) / scale - 0.5);
    k.pt.y = static_cast<float>((k.pt.y + 0.5) / scale - 0.5);
    k.size = static_cast<float>(k.size / scale);
  }
  return f;
}

const Keyframe::ScaledFeatures& EnsureFeatures(Keyframe* kf, double scale, const Camera& camera,
                                               const Raycaster& raycaster, const ModelPnpOptions& options,
                                               Seconds* seconds) {
  const auto found = kf->features.find(scale);
  if (found != kf->features.end()) return found->second;
  Keyframe::ScaledFeatures& out = kf->features[scale];
  Clock::time_point clock = Clock::now();
  const Features all = DetectAkazeScaled(kf->reference8, scale, options.akaze);
  Lap(seconds, "akaze_render", &clock);
  std::vector<cv::Point2f> positions;
  for (const cv::KeyPoint& k : all.keypoints) positions.push_back(k.pt);
  const auto points = SmoothSurfacePoints(positions, camera, kf->cam_from_world, raycaster,
                                          options.max_relative_depth_step);
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i]) continue;
    out.features.keypoints.push_back(all.keypoints[i]);
    out.features.descriptors.push_back(all.descriptors.row(static_cast<int>(i)));
    out.xyz.push_back(*points[i]);
  }
  Lap(seconds, "raycast", &clock);
  return out;
}

// Aligns the keyframe's patches at `from` (keyframe pixels) into the capture, starting
// at `initial`; the pairs that align, as 2D-3D matches.
int AlignPatches(const Keyframe& kf, const cv::Mat& captured_smoothed, const std::vector<cv::Point2f>& from,
                 const std::vector<cv::Point2f>& initial, const std::vector<cv::Point3d>& xyz,
                 const ModelPnpOptions& options, std::vector<cv::Point3d>* object_points,
                 std::vector<cv::Point2d>* image_points) {
  const PatchAligner aligner(kf.smoothed, kf.gx, kf.gy, captured_smoothed, options);
  std::vector<cv::Point2f> aligned(from.size());
  std::vector<char> ok(from.size(), 0);
  cv::parallel_for_(cv::Range(0, static_cast<int>(from.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i)
      ok[static_cast<std::size_t>(i)] = aligner.Align(from[static_cast<std::size_t>(i)],
                                                      initial[static_cast<std::size_t>(i)],
                                                      &aligned[static_cast<std::size_t>(i)]);
  });
  int count = 0;
  for (std::size_t i = 0; i < from.size(); ++i) {
    if (!ok[i]) continue;
    object_points->push_back(xyz[i]);
    image_points->emplace_back(aligned[i].x, aligned[i].y);
    ++count;
  }
  return count;
}

// The keyframe's points aligned where they are in the capture, then PnP from its pose.
// With `pyramid` the starting positions come from OpenCV's pyramidal Lucas-Kanade
// (track_pyramid_levels), for captures up to tens of pixels away from the keyframe.
RoundOutcome TrackKeyframe(const Keyframe& kf, const cv::Mat& captured8, const cv::Mat& captured_smoothed,
                           const Camera& camera, const ModelPnpOptions& options, bool pyramid, Seconds* seconds) {
  RoundOutcome out;
  Clock::time_point clock = Clock::now();
  out.render_keypoints = static_cast<int>(kf.points.size());
  std::vector<cv::Point2f> from = kf.points, initial = kf.points;
  std::vector<cv::Point3d> xyz = kf.xyz;
  if (pyramid && options.track_pyramid_levels > 0) {
    std::vector<cv::Point2f> next;
    std::vector<unsigned char> status;
    std::vector<float> error;
    const int window = 2 * options.refine_patch_radius_px + 1;
    cv::calcOpticalFlowPyrLK(kf.reference8, captured8, kf.points, next, status, error, cv::Size(window, window),
                             options.track_pyramid_levels,
                             cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01));
    from.clear();
    initial.clear();
    xyz.clear();
    for (std::size_t i = 0; i < next.size(); ++i)
      if (status[i]) {
        from.push_back(kf.points[i]);
        initial.push_back(next[i]);
        xyz.push_back(kf.xyz[i]);
      }
    Lap(seconds, "pyramid", &clock);
  }
  std::vector<cv::Point3d> object_points;
  std::vector<cv::Point2d> image_points;
  out.refined = AlignPatches(kf, captured_smoothed, from, initial, xyz, options, &object_points, &image_points);
  Lap(seconds, "refine", &clock);
  out.matches = out.refined;
  if (out.matches < options.min_matches) {
    out.stop = ModelPnpStop::kTooFewMatches;
    out.message = std::to_string(kf.points.size()) + " keyframe points, " + std::to_string(out.matches) +
                  " aligned in the capture (" + std::to_string(options.min_matches) + " needed)";
    return out;
  }
  SolvePnp(object_points, image_points, camera, kf.cam_from_world, options, &out);
  Lap(seconds, "solve", &clock);
  return out;
}

// AKAZE features of the keyframe and the capture matched, each match's capture position
// refined by patch alignment, then RANSAC PnP from the keyframe's pose.
RoundOutcome MatchKeyframe(Keyframe* kf, double scale, const Features& captured, const cv::Mat& captured_smoothed,
                           const Camera& camera, const Raycaster& raycaster, const ModelPnpOptions& options,
                           Seconds* seconds) {
  RoundOutcome out;
  const Keyframe::ScaledFeatures& model = EnsureFeatures(kf, scale, camera, raycaster, options, seconds);
  Clock::time_point clock = Clock::now();
  out.render_keypoints = static_cast<int>(model.features.keypoints.size());
  out.captured_keypoints = static_cast<int>(captured.keypoints.size());
  if (TooFewFeatures(options, " with a 3D point", &out)) return out;
  const std::vector<std::pair<int, int>> pairs = MatchFeatures(model.features, captured, options);
  Lap(seconds, "match", &clock);
  std::vector<cv::Point2f> from, initial;
  std::vector<cv::Point3d> xyz;
  for (const auto& [r, c] : pairs) {
    from.push_back(model.features.keypoints[static_cast<std::size_t>(r)].pt);
    initial.push_back(captured.keypoints[static_cast<std::size_t>(c)].pt);
    xyz.push_back(model.xyz[static_cast<std::size_t>(r)]);
  }
  std::vector<cv::Point3d> object_points;
  std::vector<cv::Point2d> image_points;
  out.refined = AlignPatches(*kf, captured_smoothed, from, initial, xyz, options, &object_points, &image_points);
  out.matches = out.refined;
  Lap(seconds, "refine", &clock);
  if (out.matches < options.min_matches) {
    out.stop = ModelPnpStop::kTooFewMatches;
    std::ostringstream message;
    message << pairs.size() << " feature matches, " << out.matches << " with a 3D point and a patch alignment ("
            << options.min_matches << " needed)";
    out.message = message.str();
    return out;
  }
  SolvePnp(object_points, image_points, camera, kf->cam_from_world, options, &out);
  Lap(seconds, "solve", &clock);
  return out;
}

}  // namespace

struct ModelPnpCache::Impl {
  std::vector<Keyframe> keyframes;  // most recent last
};
ModelPnpCache::ModelPnpCache() : impl(std::make_unique<Impl>()) {}
ModelPnpCache::~ModelPnpCache() = default;
int ModelPnpCache::keyframes() const { return static_cast<int>(impl->keyframes.size()); }
void ModelPnpCache::Clear() { impl->keyframes.clear(); }

std::string ToString(ModelPnpMethod method) {
  return method == ModelPnpMethod::kRenderRounds ? "render_rounds" : "keyframe";
}

ModelPnpMethod ParseModelPnpMethod(const std::string& name) {
  if (name == "render_rounds") return ModelPnpMethod::kRenderRounds;
  if (name == "keyframe") return ModelPnpMethod::kKeyframe;
  throw InputError("<options>", "pnp.method", "expected render_rounds or keyframe, got \"" + name + "\"");
}

ModelPnpResult EstimatePoseModelPnp(const cv::Mat& captured, const Camera& camera,
                                    const Rigid3& planned_cam_from_world, const Raycaster& raycaster,
                                    const ModelPnpOptions& options, const ReferenceImageFn& render_reference,
                                    ModelPnpCache* cache) {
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
  const bool keyframe = options.method == ModelPnpMethod::kKeyframe;
  for (const char* stage : {"render", "akaze_render", "akaze_capture", "match", "raycast", "refine", "solve"})
    result.seconds[stage] = 0;
  if (keyframe) result.seconds["select"] = result.seconds["pyramid"] = 0;
  Clock::time_point clock = Clock::now();
  const cv::Mat captured8 = ToGrey8(captured);
  const cv::Mat captured_smoothed =
      options.refine_patch_radius_px > 0 ? SmoothedFloat(captured, options.refine_smoothing_px) : cv::Mat();
  // The capture's features: at once for kRenderRounds, when first needed for kKeyframe.
  std::map<double, Features> captured_features;  // by scale
  const auto capture_features = [&](double scale) -> const Features& {
    auto found = captured_features.find(scale);
    if (found == captured_features.end()) {
      Clock::time_point t = Clock::now();
      found = captured_features.emplace(scale, DetectAkazeScaled(captured8, scale, options.akaze)).first;
      Lap(&result.seconds, "akaze_capture", &t);
    }
    return found->second;
  };
  Lap(&result.seconds, "smooth", &clock);
  if (!keyframe) capture_features(1.0);

  // kKeyframe: the keyframe at the planned pose, from the cache when it has it.
  Keyframe local_keyframe;
  Keyframe* planned_keyframe = nullptr;
  if (keyframe) {
    const std::string signature = KeyframeSignature(options);
    if (cache) {
      auto& kept = cache->impl->keyframes;
      for (Keyframe& k : kept)
        if (k.cam_from_world.matrix() == planned_cam_from_world.matrix() && k.signature == signature) planned_keyframe = &k;
      if (!planned_keyframe) {
        constexpr std::size_t kKeep = 4;
        if (kept.size() >= kKeep) kept.erase(kept.begin());
        kept.push_back(BuildKeyframe(camera, planned_cam_from_world, raycaster, options, render_reference,
                                     &result.seconds));
        planned_keyframe = &kept.back();
      }
    } else {
      local_keyframe = BuildKeyframe(camera, planned_cam_from_world, raycaster, options, render_reference,
                                     &result.seconds);
      planned_keyframe = &local_keyframe;
    }
    if (planned_keyframe->points.empty()) {
      result.stop = ModelPnpStop::kEmptyRender;
      result.message = "the CAD shows no textured point on a smooth surface at the planned pose";
      result.rounds = 1;
      return result;
    }
  }
  const auto run_round = [&](int round, const Rigid3& current) -> RoundOutcome {
    if (!keyframe)
      return RunRound(captured_smoothed, capture_features(1.0), camera, current, raycaster, options, render_reference,
                      &result.seconds);
    if (round > 0) {  // polish: a keyframe at the estimate, aligned where it is
      const Keyframe kf = BuildKeyframe(camera, current, raycaster, options, render_reference, &result.seconds);
      return TrackKeyframe(kf, captured8, captured_smoothed, camera, options, false, &result.seconds);
    }
    RoundOutcome tracked =
        TrackKeyframe(*planned_keyframe, captured8, captured_smoothed, camera, options, true, &result.seconds);
    if (tracked.ok && tracked.inliers >= options.track_min_inlier_share * static_cast<double>(planned_keyframe->points.size()))
      return tracked;
    // Features at akaze_scale; when they do not find the pose (details too fine for
    // the smaller image), at full size.
    RoundOutcome matched = MatchKeyframe(planned_keyframe, options.akaze_scale, capture_features(options.akaze_scale),
                                         captured_smoothed, camera, raycaster, options, &result.seconds);
    if (matched.ok || options.akaze_scale == 1.0) return matched;
    RoundOutcome full = MatchKeyframe(planned_keyframe, 1.0, capture_features(1.0), captured_smoothed, camera,
                                      raycaster, options, &result.seconds);
    if (!full.ok) full.message += " (and at akaze_scale: " + matched.message + ")";
    return full;
  };

  Rigid3 current = planned_cam_from_world;
  bool have_estimate = false;
  for (int round = 0; round < options.rounds; ++round) {
    const RoundOutcome outcome = run_round(round, current);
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
    const double turned_deg = outcome.cam_from_world.RotationAngleTo(current) * kDegreesPerRadian;
    const double from_planned_mm =
        (CameraCentre(outcome.cam_from_world) - CameraCentre(planned_cam_from_world)).norm();
    const double from_planned_deg = outcome.cam_from_world.RotationAngleTo(planned_cam_from_world) * kDegreesPerRadian;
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
    const Rigid3 previous = current;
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
    // kKeyframe also stops when the step no longer moves the inliers in the image: on a
    // nearly flat view a sideways shift and a turn give almost the same image, and the
    // estimate wanders along that direction by more than converged_mm without any gain.
    double image_step_px = std::numeric_limits<double>::infinity();
    if (keyframe && options.converged_px > 0 && !outcome.inliers_in_world.empty()) {
      double sum = 0;
      for (const cv::Point3d& p : outcome.inliers_in_world) {
        Eigen::Vector2d a, b;
        const Eigen::Vector3d w(p.x, p.y, p.z);
        if (camera.Project(previous * w, &a) && camera.Project(current * w, &b)) sum += (a - b).squaredNorm();
      }
      image_step_px = std::sqrt(sum / static_cast<double>(outcome.inliers_in_world.size()));
    }
    if ((moved_mm <= options.converged_mm && turned_deg <= options.converged_deg) ||
        image_step_px <= options.converged_px) {
      result.stop = ModelPnpStop::kConverged;
      std::ostringstream message;
      message << "converged after " << round + 1 << " rounds (last step " << moved_mm << " mm, " << turned_deg
              << " deg";
      if (std::isfinite(image_step_px)) message << ", " << image_step_px << " px RMS in the image";
      message << ")";
      result.message = message.str();
      break;
    }
    result.stop = ModelPnpStop::kMaxRounds;
    std::ostringstream message;
    message << options.rounds << " rounds (last step " << moved_mm << " mm, " << turned_deg << " deg)";
    result.message = message.str();
  }
  if (keyframe) {  // what was detected on the capture, if anything (the rounds' own counts are patch alignments)
    result.captured_keypoints = 0;
    for (const auto& [scale, features] : captured_features)
      result.captured_keypoints = std::max(result.captured_keypoints, static_cast<int>(features.keypoints.size()));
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
