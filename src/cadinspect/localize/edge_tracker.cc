#include "cadinspect/localize/edge_tracker.h"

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
  if (recovery_pyramid_levels < 1 || recovery_pyramid_levels > 6)
    throw InputError("<options>", "recovery_pyramid_levels", "expected 1..6");
  if (!(min_inlier_share >= 0 && min_inlier_share <= 1)) throw InputError("<options>", "min_inlier_share", "expected 0..1");
  if (!(max_median_px > 0)) throw InputError("<options>", "max_median_px", "expected > 0 px");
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
}

EdgeTracker::~EdgeTracker() = default;

TrackedFrame EdgeTracker::Track(const cv::Mat& grey, int index) {
  CADINSPECT_CHECK(grey.type() == CV_8UC1 && grey.cols == camera_.width() && grey.rows == camera_.height())
      << "an 8-bit grey frame of the camera's size";
  TrackedFrame frame;
  frame.index = index;
  // Constant velocity: the last motion once more (none while recovering or at the start).
  const Rigid3 predicted =
      options_.constant_velocity && good_ >= 2 && !lost_ ? last_ * before_last_.Inverse() * last_ : last_;
  PoseRefinementOptions refine = options_.refine;
  // While recovering, the last good pose may be several frames' motion off: a deeper
  // pyramid reaches farther. (Also for the first two frames, before a velocity is
  // known, it was tried: worse, 1.5 px instead of 0.7 px at worst on the simulated test.)
  if (lost_) refine.pyramid_levels = std::max(refine.pyramid_levels, options_.recovery_pyramid_levels);
  // The edge pyramid of the frame.
  std::vector<GradientEvidence> levels;
  for (const cv::Mat& level : HalvingPyramid(grey, refine.pyramid_levels))
    levels.push_back(ComputeGradientEvidence(level, options_.evidence));
  std::vector<ImageEdges> edges;
  for (const GradientEvidence& e : levels) edges.push_back(e.AsImageEdges());
  std::vector<const ImageEdges*> pyramid;
  for (const ImageEdges& e : edges) pyramid.push_back(&e);
  std::vector<std::vector<Edgelet>> part_edgelets(assembly_.parts.size());
  for (std::size_t p = 0; p < assembly_.parts.size(); ++p) {
    const Part& part = assembly_.parts[p];
    part_edgelets[p] = SelectViewEdgelets(*models_[p], *part.mesh, part.world_from_part, camera_, predicted,
                                          options_.view_edgelets);
  }
  const PoseRefinementResult result =
      RefinePoseOnEdges(pyramid, camera_, predicted, assembly_, *raycaster_, part_edgelets, refine, options_.filter);
  frame.edgelets = result.edgelets;
  frame.median_px = result.final_median_px;
  frame.inlier_share = result.edgelets > 0 ? static_cast<double>(result.inliers) / result.edgelets : 0.0;
  frame.note = result.stop_reason;
  outline_.clear();
  if (result.refined) {
    // The outline's support at the refined pose, every part's visible edgelets pooled,
    // thinned evenly: a share needs no more (and each costs a ray and 1 + 2 x shifts +
    // turns searches).
    std::size_t total = 0;
    for (const auto& e : part_edgelets) total += e.size();
    outline_stride_ = 1;
    if (options_.quality_max_edgelets > 0 && total > static_cast<std::size_t>(options_.quality_max_edgelets))
      outline_stride_ = static_cast<int>((total + options_.quality_max_edgelets - 1) / options_.quality_max_edgelets);
    int tested = 0, supported = 0;
    double chance = 0;
    std::vector<Edgelet> thinned;
    for (std::size_t p = 0; p < assembly_.parts.size(); ++p) {
      const Part& part = assembly_.parts[p];
      thinned.clear();
      for (std::size_t i = 0; i < part_edgelets[p].size(); i += static_cast<std::size_t>(outline_stride_))
        thinned.push_back(part_edgelets[p][i]);
      const auto projected = ProjectEdgelets(thinned, part.world_from_part, camera_, result.cam_from_world,
                                             options_.filter);
      const auto status = FilterEdgelets(*raycaster_, camera_, result.cam_from_world, static_cast<int>(p), projected,
                                         0.0, options_.filter);
      std::vector<std::uint8_t> use(projected.size());
      for (std::size_t i = 0; i < use.size(); ++i) {
        use[i] = status[i] == EdgeletStatus::kConsidered;
        if (use[i])
          outline_.push_back({static_cast<int>(p), projected[i].pixel.cast<float>(), projected[i].normal.cast<float>()});
      }
      const SupportCount count = CountSupport(levels.front(), projected, use, options_.evidence);
      tested += count.tested;
      supported += count.supported;
      chance += count.chance * count.tested;
    }
    frame.quality = tested > 0 ? ShareBeyondChance(tested, supported, chance / tested) : 0.0;
  }
  const bool good = result.refined && frame.inlier_share >= options_.min_inlier_share &&
                    frame.median_px <= options_.max_median_px && frame.quality >= options_.min_support_share;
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
    return frame;
  }
  frame.cam_from_world = result.cam_from_world;
  frame.state = TrackState::kTracked;
  before_last_ = good_ > 0 && !lost_ ? last_ : result.cam_from_world;
  last_ = result.cam_from_world;
  good_ = lost_ ? 1 : good_ + 1;
  lost_ = false;
  return frame;
}

}  // namespace cadinspect
