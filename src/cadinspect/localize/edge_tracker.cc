#include "cadinspect/localize/edge_tracker.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <limits>
#include <numbers>

#include "cadinspect/localize/opencv_pose.h"

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

PoseRefinementOptions TrackerOptions::DefaultRefinement() {
  PoseRefinementOptions refine;
  refine.pyramid_levels = 2;      // a hand-held camera moves several pixels a frame
  refine.max_rotation_deg = 10;   // a frame's correction of the prediction
  refine.max_translation_mm = 30;
  return refine;
}

void TrackerOptions::Check() const {
  refine.Check();
  evidence.Check();
  view_edgelets.Check();
  filter.Check();
  photometric.Check();
  if (recovery_pyramid_levels < 1 || recovery_pyramid_levels > 6)
    throw InputError("<options>", "recovery_pyramid_levels", "expected 1..6");
  if (!(min_inlier_share >= 0 && min_inlier_share <= 1)) throw InputError("<options>", "min_inlier_share", "expected 0..1");
  if (!(max_median_px > 0)) throw InputError("<options>", "max_median_px", "expected > 0 px");
  if (recovery_after_lost < 1) throw InputError("<options>", "recovery_after_lost", "expected >= 1 frame");
  if (recovery_poses_per_frame < 1) throw InputError("<options>", "recovery_poses_per_frame", "expected >= 1");
  if (max_points < 0) throw InputError("<options>", "max_points", "expected >= 0");
  if (point_redetect_frames < 1) throw InputError("<options>", "point_redetect_frames", "expected >= 1");
  if (!(point_apart_px >= 0)) throw InputError("<options>", "point_apart_px", "expected >= 0 px");
  if (min_points < 6) throw InputError("<options>", "min_points", "expected >= 6 (a pose from points needs six)");
  if (!(point_ransac_px > 0)) throw InputError("<options>", "point_ransac_px", "expected > 0 px");
  if (point_max_width_px < 64) throw InputError("<options>", "point_max_width_px", "expected >= 64 px");
  if (!(min_support_share >= 0 && min_support_share <= 1))
    throw InputError("<options>", "min_support_share", "expected 0..1");
  if (quality_max_edgelets < 0) throw InputError("<options>", "quality_max_edgelets", "expected >= 0 (0: all)");
}

std::string ToString(TrackState state) { return state == TrackState::kTracked ? "tracked" : "lost"; }

EdgeTracker::EdgeTracker(const Assembly& assembly, const Camera& camera, const Rigid3& first_cam_from_world,
                         const TrackerOptions& options)
    : assembly_(assembly), camera_(camera), options_(options), raycaster_(std::make_unique<Raycaster>(assembly)) {
  options_.Check();
  models_ = ComputeEdgeletModels(assembly_);
  last_ = before_last_ = first_cam_from_world;
  world_box_ = assembly_.WorldBoundingBox();
  for (int c = 0; c < 8; ++c) box_corners_[c] = world_box_.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c));
  for (int width = camera_.width(); width > options_.point_max_width_px; width = (width + 1) / 2) ++point_level_;
}

EdgeTracker::~EdgeTracker() = default;

TrackedFrame EdgeTracker::Track(const cv::Mat& grey, int index) {
  CADINSPECT_CHECK(grey.type() == CV_8UC1 && grey.cols == camera_.width() && grey.rows == camera_.height())
      << "an 8-bit grey frame of the camera's size";
  TrackedFrame frame;
  frame.index = index;
  // Constant velocity: the last motion once more (none while recovering or at the start).
  const bool velocity = options_.constant_velocity && good_ >= 2 && !lost_;
  Rigid3 predicted = velocity ? last_ * before_last_.Inverse() * last_ : last_;
  frame.prediction = velocity ? "constant velocity" : "last pose";
  // Points from the last frame, when it was tracked.
  int point_inliers = 0;
  Rigid3 from_points;
  PoseRefinementOptions refine = options_.refine;
  // While recovering, the last good pose may be several frames' motion off: a deeper
  // pyramid reaches farther. (Also for the first two frames, before a velocity is
  // known, it was tried: worse, 1.5 px instead of 0.7 px at worst on the simulated test.)
  if (lost_) refine.pyramid_levels = std::max(refine.pyramid_levels, options_.recovery_pyramid_levels);
  // The frame's pyramid, for the edges and for the points (their level at most
  // point_max_width_px wide).
  const int point_level = options_.point_prediction ? point_level_ : -1;
  const bool dense = options_.photometric.weight > 0;
  const std::vector<cv::Mat> images = HalvingPyramid(grey, std::max(refine.pyramid_levels, point_level + 1));
  PointTracks followed;
  const cv::Mat point_image = point_level >= 0 ? images[static_cast<std::size_t>(point_level)] : cv::Mat();
  const bool have_points = options_.point_prediction && !lost_ && good_ >= 1 && !previous_.empty() &&
                           PredictFromPoints(point_image, predicted, &from_points, &point_inliers, index, &followed);
  // The edge pyramid of the frame.
  std::vector<GradientEvidence> levels;
  for (int l = 0; l < refine.pyramid_levels; ++l)
    levels.push_back(ComputeGradientEvidence(images[static_cast<std::size_t>(l)], options_.evidence));
  std::vector<ImageEdges> edges;
  for (const GradientEvidence& e : levels) edges.push_back(e.AsImageEdges());
  std::vector<const ImageEdges*> pyramid;
  for (const ImageEdges& e : edges) pyramid.push_back(&e);

  // One refinement from a start, and the outline's support at its pose.
  struct Attempt {
    std::vector<std::vector<Edgelet>> part_edgelets;
    PoseRefinementResult result;
    double quality = 0;
    double context_quality = -1;  // the same for the context's parts alone (-1: too little context)
    std::vector<OutlinePoint> outline;
    int stride = 1;
    double keyframe_visible = -1;  // the photometric keyframe's share visible from the start (-1: no term)
  };
  auto attempt = [&](const Rigid3& start) {
    Attempt a;
    a.part_edgelets.resize(assembly_.parts.size());
    for (std::size_t p = 0; p < assembly_.parts.size(); ++p) {
      const Part& part = assembly_.parts[p];
      a.part_edgelets[p] = SelectViewEdgelets(*models_[p], *part.mesh, part.world_from_part, camera_, start,
                                              options_.view_edgelets);
    }
    std::unique_ptr<PhotometricTerm> term;
    if (dense && !keyframe_.empty()) {
      term = std::make_unique<PhotometricTerm>(keyframe_, images, assembly_, camera_, start, *raycaster_,
                                               options_.photometric);
      a.keyframe_visible = term->visible_share();
    }
    a.result = RefinePoseOnEdges(pyramid, camera_, start, assembly_, *raycaster_, a.part_edgelets, refine,
                                 options_.filter, term.get());
    if (!a.result.refined) return a;
    // The outline's support at the refined pose, every part's visible edgelets pooled,
    // thinned evenly: a share needs no more (and each costs a ray and 1 + 2 x shifts +
    // turns searches).
    std::size_t total = 0;
    for (const auto& e : a.part_edgelets) total += e.size();
    if (options_.quality_max_edgelets > 0 && total > static_cast<std::size_t>(options_.quality_max_edgelets))
      a.stride = static_cast<int>((total + options_.quality_max_edgelets - 1) / options_.quality_max_edgelets);
    int tested = 0, supported = 0, context_tested = 0, context_supported = 0;
    double chance = 0, context_chance = 0;
    std::vector<Edgelet> thinned;
    for (std::size_t p = 0; p < assembly_.parts.size(); ++p) {
      const Part& part = assembly_.parts[p];
      thinned.clear();
      for (std::size_t i = 0; i < a.part_edgelets[p].size(); i += static_cast<std::size_t>(a.stride))
        thinned.push_back(a.part_edgelets[p][i]);
      const auto projected = ProjectEdgelets(thinned, part.world_from_part, camera_, a.result.cam_from_world,
                                             options_.filter);
      const auto status = FilterEdgelets(*raycaster_, camera_, a.result.cam_from_world, static_cast<int>(p),
                                         projected, 0.0, options_.filter);
      std::vector<std::uint8_t> use(projected.size());
      for (std::size_t i = 0; i < use.size(); ++i) {
        use[i] = status[i] == EdgeletStatus::kConsidered;
        if (use[i])
          a.outline.push_back({static_cast<int>(p), projected[i].pixel.cast<float>(), projected[i].normal.cast<float>()});
      }
      const SupportCount count = CountSupport(levels.front(), projected, use, options_.evidence);
      tested += count.tested;
      supported += count.supported;
      chance += count.chance * count.tested;
      if (!part.inspect) {
        context_tested += count.tested;
        context_supported += count.supported;
        context_chance += count.chance * count.tested;
      }
    }
    a.quality = tested > 0 ? ShareBeyondChance(tested, supported, chance / tested) : 0.0;
    if (context_tested * a.stride >= refine.min_edgelets)
      a.context_quality = ShareBeyondChance(context_tested, context_supported, context_chance / context_tested);
    return a;
  };
  // Whether a refinement's result counts as tracked (else the frame is lost).
  auto passes = [&](const Attempt& a) {
    return a.result.refined && a.result.inliers >= options_.min_inlier_share * std::max(1, a.result.edgelets) &&
           a.result.final_median_px <= options_.max_median_px && a.quality >= options_.min_support_share;
  };
  Attempt best = attempt(predicted);
  bool rescued = false;  // the points' start won where the motion's was lost
  // The points' start too, where it lies point_apart_px from the motion's (at the
  // assembly's box corners) or the motion's was lost: the refinement is local, and the
  // start it ends best from (the context's outline supported most; every part's when
  // the context is too small) wins. Neither start alone holds everywhere: the points'
  // is far better under fast motion, the motion's under slow motion where points on
  // occlusions and moved elements bias the points' pose.
  if (have_points) {
    double apart_px = 0;
    for (const Eigen::Vector3d& corner : box_corners_) {
      Eigen::Vector2d a, b;
      if (camera_.Project(predicted * corner, &a) && camera_.Project(from_points * corner, &b))
        apart_px = std::max(apart_px, (a - b).norm());
      else
        apart_px = std::numeric_limits<double>::infinity();
    }
    const bool motion_good = passes(best);
    if (apart_px > options_.point_apart_px || (!motion_good && apart_px > 1.0)) {
      Attempt other = attempt(from_points);
      // Judged on the context's outline, as the refinement is: a moved element under test
      // must not choose the pose.
      const bool by_context = best.context_quality >= 0 && other.context_quality >= 0;
      // The motion's start keeps the frame unless the points' is clearly better: where
      // both fit about as well (slow motion), switching between them only adds jitter.
      const double margin = options_.point_quality_margin;
      const bool better = by_context ? other.context_quality > best.context_quality + margin
                                     : other.quality > best.quality + margin;
      if (other.result.refined && (!best.result.refined || better)) {
        rescued = !motion_good;
        best = std::move(other);
        predicted = from_points;
        frame.prediction = "points (" + std::to_string(point_inliers) + " inliers)";
      }
    }
  }
  // Lost for a while: restart from the recovery poses too, a few per frame in turn.
  if (lost_ && lost_run_ >= options_.recovery_after_lost && !recovery_poses_.empty() && !passes(best)) {
    const std::size_t tries =
        std::min(recovery_poses_.size(), static_cast<std::size_t>(options_.recovery_poses_per_frame));
    for (std::size_t t = 0; t < tries; ++t) {
      const std::size_t k = next_recovery_++ % recovery_poses_.size();
      Attempt other = attempt(recovery_poses_[k]);
      if (passes(other) && (!passes(best) || other.quality > best.quality)) {
        best = std::move(other);
        predicted = recovery_poses_[k];
        frame.prediction = "recovery pose " + std::to_string(k);
      }
    }
  }
  const PoseRefinementResult& result = best.result;
  frame.edgelets = result.edgelets;
  frame.median_px = result.final_median_px;
  frame.inlier_share = result.edgelets > 0 ? static_cast<double>(result.inliers) / result.edgelets : 0.0;
  frame.note = result.stop_reason;
  frame.quality = best.quality;
  frame.photometric_points = result.extra_inliers;
  const bool good = passes(best);
  outline_ = std::move(best.outline);
  outline_stride_ = best.stride;
  if (!good) {
    if (!result.refined)
      frame.note += "; lost: not refined";
    else if (frame.inlier_share < options_.min_inlier_share)
      frame.note += "; lost: too few inliers";
    else if (frame.median_px > options_.max_median_px)
      frame.note += "; lost: edges too far";
    else
      frame.note += "; lost: outline supported too little";
    frame.cam_from_world = predicted;
    frame.state = TrackState::kLost;
    lost_ = true;
    ++lost_run_;
    previous_.release();
    previous_pyramid_.clear();
    tracks_ = {};
    return frame;
  }
  frame.cam_from_world = result.cam_from_world;
  frame.state = TrackState::kTracked;
  // A new photometric keyframe when the view has moved on from the last one.
  if (dense) {
    const PhotometricOptions& photometric = options_.photometric;
    const bool renew =
        keyframe_.empty() || best.keyframe_visible < photometric.keyframe_visible_share ||
        frame.cam_from_world.RotationAngleTo(keyframe_.cam_from_world) * 180 / std::numbers::pi > photometric.keyframe_deg ||
        (frame.cam_from_world.Inverse().translation() - keyframe_.cam_from_world.Inverse().translation()).norm() >
            photometric.keyframe_mm;
    if (renew) keyframe_ = BuildPhotometricTemplate(images, world_box_, camera_, frame.cam_from_world, *raycaster_, photometric);
  }
  if (options_.point_prediction) {
    // The points for the next frame: the tracks followed into this one, or corners
    // detected afresh in it (at its pose) when too few are left or they are old.
    previous_ = point_level == 0 ? grey.clone() : point_image;
    // This frame's pyramid, when the points were followed into it (it holds its own copy
    // of the image's pixels, so the caller's frame may change).
    previous_pyramid_ = std::move(followed.pyramid);
    tracks_ = std::move(followed);
    ++tracks_.age;
    if (static_cast<int>(tracks_.pixels.size()) < std::max(2 * options_.min_points, tracks_.detected / 2) ||
        tracks_.age >= options_.point_redetect_frames)
      tracks_ = DetectPoints();
  }
  // A frame the motion's start lost and the points' saved broke the constant velocity (a
  // jerk): the velocity is unknown again, as after a lost frame. (Restarting whenever
  // the points' start wins was tried: under fast motion it wins often, and without a
  // velocity the next frames drifted, 6 to 10 px in the median at 40-60 deg/s.)
  const bool restart = lost_ || rescued;
  before_last_ = good_ > 0 && !restart ? last_ : result.cam_from_world;
  last_ = result.cam_from_world;
  good_ = restart ? 1 : good_ + 1;
  lost_ = false;
  lost_run_ = 0;
  return frame;
}

namespace {
const cv::Size kPointWindow(21, 21);  // Lucas-Kanade's window ...
constexpr int kPointLevels = 3;       // ... and pyramid levels above the image

// A pixel of the points' pyramid level in the full-resolution image.
Eigen::Vector2d ToFullResolution(const cv::Point2f& pixel, double scale) {
  return Eigen::Vector2d((pixel.x + 0.5) * scale - 0.5, (pixel.y + 0.5) * scale - 0.5);
}
}  // namespace

EdgeTracker::PointTracks EdgeTracker::DetectPoints() const {
  PointTracks tracks;
  const double scale = std::pow(2.0, point_level_);  // full-resolution pixels per level pixel
  // Corners only where the assembly can be: its box projected at the last pose (the
  // detector's cost is the area it looks at).
  Eigen::AlignedBox2d seen;
  if (!camera_.ProjectBox(world_box_, last_, &seen))
    seen = Eigen::AlignedBox2d(Eigen::Vector2d(0, 0), Eigen::Vector2d(camera_.width(), camera_.height()));
  const cv::Rect area = cv::Rect(static_cast<int>(std::floor(seen.min().x() / scale)) - 8,
                                 static_cast<int>(std::floor(seen.min().y() / scale)) - 8,
                                 static_cast<int>(std::ceil(seen.sizes().x() / scale)) + 16,
                                 static_cast<int>(std::ceil(seen.sizes().y() / scale)) + 16) &
                        cv::Rect(0, 0, previous_.cols, previous_.rows);
  std::vector<cv::Point2f> corners;
  if (area.width < 8 || area.height < 8) return tracks;
  cv::goodFeaturesToTrack(previous_(area), corners, options_.max_points, 0.01, 7.0);
  for (cv::Point2f& c : corners) c += cv::Point2f(static_cast<float>(area.x), static_cast<float>(area.y));
  std::vector<Ray3> rays;
  rays.reserve(corners.size());
  const Rigid3 world_from_cam = last_.Inverse();
  for (const cv::Point2f& c : corners) {
    const Ray3 ray = camera_.Unproject(ToFullResolution(c, scale));
    rays.push_back({world_from_cam * ray.origin, world_from_cam.Rotate(ray.direction)});
  }
  const std::vector<RayHit> hits = raycaster_->Cast(rays);
  // The points of every part: they only start a refinement, which the context's edges
  // make (and which is kept only if the context's outline is supported better, above).
  for (std::size_t i = 0; i < corners.size(); ++i) {
    if (!hits[i].hit()) continue;
    const Eigen::Vector3d p = rays[i].origin + static_cast<double>(hits[i].distance) * rays[i].direction;
    tracks.pixels.push_back(corners[i]);
    tracks.points.emplace_back(p.x(), p.y(), p.z());
  }
  tracks.detected = static_cast<int>(tracks.pixels.size());
  return tracks;
}

bool EdgeTracker::PredictFromPoints(const cv::Mat& current, const Rigid3& guess, Rigid3* predicted, int* inliers,
                                    int index, PointTracks* followed) const {
  if (current.size() != previous_.size() || static_cast<int>(tracks_.pixels.size()) < options_.min_points) return false;
  const double scale = std::pow(2.0, point_level_);
  // Followed into this frame, and back: a point that does not return within a pixel is
  // dropped (occluded, on a silhouette, or lost in blur).
  std::vector<cv::Point2f> forward, backward;
  std::vector<std::uint8_t> ok_forward, ok_backward;
  std::vector<float> error;
  // Both images' pyramids built once for the two directions.
  std::vector<cv::Mat> built;
  if (previous_pyramid_.empty()) cv::buildOpticalFlowPyramid(previous_, built, kPointWindow, kPointLevels);
  const std::vector<cv::Mat>& before = previous_pyramid_.empty() ? built : previous_pyramid_;
  std::vector<cv::Mat>& now = followed->pyramid;
  cv::buildOpticalFlowPyramid(current, now, kPointWindow, kPointLevels);
  cv::calcOpticalFlowPyrLK(before, now, tracks_.pixels, forward, ok_forward, error, kPointWindow, kPointLevels);
  cv::calcOpticalFlowPyrLK(now, before, forward, backward, ok_backward, error, kPointWindow, kPointLevels);
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
  std::vector<cv::Point2f> level_pixels;
  for (std::size_t i = 0; i < tracks_.pixels.size(); ++i) {
    if (!ok_forward[i] || !ok_backward[i]) continue;
    const cv::Point2f d = backward[i] - tracks_.pixels[i];
    if (d.x * d.x + d.y * d.y > 1.0f) continue;
    object.push_back(tracks_.points[i]);
    const Eigen::Vector2d full = ToFullResolution(forward[i], scale);
    image.emplace_back(full.x(), full.y());
    level_pixels.push_back(forward[i]);
  }
  if (static_cast<int>(object.size()) < options_.min_points) return false;
  cv::Mat rvec, tvec;
  ToRvecTvec(guess, &rvec, &tvec);
  std::vector<int> kept;
  cv::setRNGSeed(index + 1);  // the same answer on every run
  if (!cv::solvePnPRansac(object, image, CameraMatrix(camera_), DistortionCoefficients(camera_), rvec, tvec, true, 100,
                          static_cast<float>(options_.point_ransac_px), 0.99, kept, cv::SOLVEPNP_ITERATIVE))
    return false;
  *inliers = static_cast<int>(kept.size());
  if (*inliers < options_.min_points || 2 * *inliers < static_cast<int>(object.size())) return false;
  // The inliers go on to the next frame.
  followed->age = tracks_.age;
  followed->detected = tracks_.detected;
  for (int k : kept) {
    followed->pixels.push_back(level_pixels[static_cast<std::size_t>(k)]);
    followed->points.push_back(object[static_cast<std::size_t>(k)]);
  }
  const Rigid3 pose = FromRvecTvec(rvec, tvec);
  // A prediction beyond what the refinement would accept as a correction is no prediction.
  const double moved_mm = (pose.Inverse().translation() - guess.Inverse().translation()).norm();
  const double turned_deg = pose.RotationAngleTo(guess) * 180 / std::numbers::pi;
  if (moved_mm > options_.refine.max_translation_mm || turned_deg > options_.refine.max_rotation_deg) return false;
  *predicted = pose;
  return true;
}

}  // namespace cadinspect
