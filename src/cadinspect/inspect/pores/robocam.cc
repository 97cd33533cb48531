#include "cadinspect/inspect/pores/robocam.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>

#include "cadinspect/render/renderer.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/log.h"

namespace cadinspect {
namespace {

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

std::string ToString(PoreLoop loop) {
  switch (loop) {
    case PoreLoop::kRoboCam: return "robocam";
    case PoreLoop::kDigitalOnly: return "digital_only";
    case PoreLoop::kExhaustiveGrid: return "exhaustive_grid";
    case PoreLoop::kOfflineBlocks: return "offline_blocks";
  }
  return "robocam";
}

PoreLoop ParsePoreLoop(const std::string& name) {
  for (PoreLoop loop : {PoreLoop::kRoboCam, PoreLoop::kDigitalOnly, PoreLoop::kExhaustiveGrid, PoreLoop::kOfflineBlocks})
    if (ToString(loop) == name) return loop;
  throw InputError("<options>", "--loop", "expected robocam, digital_only, exhaustive_grid or offline_blocks, got \"" + name + "\"");
}

void RoboCamOptions::Check() const {
  coverage.Check();
  grid.Check();
  blocks.Check();
  pnp.Check();
  region.Check();
  extraction.Check();
  area.Check();
  aggregation.Check();
  if (!(gate_diameters > 0 && gate_diameters <= 10)) throw InputError("<options>", "gate_diameters", "expected 0..10");
  if (capture_retries < 0 || capture_retries > 10) throw InputError("<options>", "capture_retries", "expected 0..10");
  if (pnp_rounds_before_rectification < 1)
    throw InputError("<options>", "pnp_rounds_before_rectification", "expected >= 1");
  for (double t : sweep_thresholds)
    if (!(t > 0 && t < 1)) throw InputError("<options>", "sweep_thresholds", "expected grey levels between 0 and 1");
}

double PlannedToEstimatedMm(const RoboCamImage& image) {
  return (image.planned_cam_from_world.Inverse().translation() - image.estimated_cam_from_world.Inverse().translation())
      .norm();
}

RoboCamResult RunRoboCam(const MeshScreenModel& nominal, const Camera& camera, const AcquireFn& acquire,
                         const RoboCamOptions& options) {
  options.Check();
  RoboCamResult out;
  out.loop = options.loop;
  for (const char* stage : {"plan", "capture", "pnp", "render", "inspect", "aggregate"}) out.seconds[stage] = 0;
  const Raycaster raycaster(nominal.assembly);
  out.sweep_thresholds = options.sweep_thresholds;
  std::vector<std::vector<PoreObservation>> sweep(options.sweep_thresholds.size());
  const bool rectify = options.loop != PoreLoop::kDigitalOnly;
  const auto reference_image = [&](const Rigid3& pose) { return RenderBacklit(raycaster, camera, pose, options.light); };
  long long screen_pixels = 0, inspected_pixels = 0;
  double diameter_mm = 0;  // the mean designed pore diameter, for the matching gate
  for (const Pore& p : nominal.pores) diameter_mm += p.diameter_mm;
  diameter_mm /= static_cast<double>(std::max<std::size_t>(1, nominal.pores.size()));
  for (int screen = 0; screen < static_cast<int>(nominal.assembly.parts.size()); ++screen) {
    CoverageScreen target;
    target.part = screen;
    // What there is to inspect: the top face where it holds pores (the solid frame
    // around them has none, and no camera sees pores through the walls or the bottom).
    if (screen < static_cast<int>(nominal.top_triangles.size()) && nominal.top_triangles[static_cast<std::size_t>(screen)])
      for (int t : *nominal.top_triangles[static_cast<std::size_t>(screen)])
        if (nominal.PoreOfTriangle(screen, t) >= 0) target.triangles.push_back(t);
    const PlaneC plane_c = ProjectToPlaneC(raycaster, target, options.coverage.plane_c);
    int iteration = 0;
    const InspectHook hook = [&](const CoveragePose& pose) -> cv::Mat {
      RoboCamImage image;
      image.screen = screen;
      image.iteration = ++iteration;
      image.planned_cam_from_world = pose.cam_from_world;
      image.commanded_cam_from_world = pose.cam_from_world;
      // Capture, estimate where the camera was; rectify physically and capture again.
      auto t = Clock::now();
      cv::Mat captured = acquire(pose.cam_from_world);
      ++out.captures;
      out.seconds["capture"] += Since(t);
      // Model-based PnP; when it fails (repetitive pores can defeat the matching), once
      // more with looser matching before giving the image up.
      ModelPnpOptions relaxed = options.pnp;
      relaxed.ratio = std::max(options.pnp.ratio, 0.9);
      relaxed.ransac_reprojection_px = 2 * options.pnp.ransac_reprojection_px;
      relaxed.ransac_iterations = 4 * options.pnp.ransac_iterations;
      // The keyframes at the planned pose (and at the poses aside) serve every estimate
      // of this window: the first, the relaxed one, the rectified capture's.
      ModelPnpCache cache;
      const auto estimate_pose = [&](const cv::Mat& image_in, const Rigid3& start, int rounds) {
        ModelPnpOptions strict = options.pnp, loose = relaxed;
        strict.rounds = loose.rounds = std::min(rounds, options.pnp.rounds);
        ModelPnpResult r = EstimatePoseModelPnp(image_in, camera, start, raycaster, strict, reference_image, &cache);
        if (!r.success) r = EstimatePoseModelPnp(image_in, camera, start, raycaster, loose, reference_image, &cache);
        return r;
      };
      // Before a physical rectification the estimate only tells the arm where to go, and
      // the arm's own error there is far larger than a polished estimate's gain.
      const int first_rounds = rectify ? options.pnp_rounds_before_rectification : options.pnp.rounds;
      t = Clock::now();
      ModelPnpResult estimate = estimate_pose(captured, pose.cam_from_world, first_rounds);
      image.pnp_seconds += Since(t);
      Rigid3 commanded_for_estimate = pose.cam_from_world;  // what the arm was told for that image
      // Still unknown: command the arm a little aside (5 mm, then 10 mm along the image's
      // x axis; its error there differs a little) and, last, back along the axis by a
      // quarter of d_co (more of the screen's outline in view, which the matching needs
      // most when the arm also turned the camera) and try that image; the rectification
      // below brings the camera back to P_k either way.
      for (int retry = 1; retry <= options.capture_retries && !estimate.success; ++retry) {
        const bool back_off = retry == options.capture_retries && retry > 1;
        const Eigen::Vector3d shift =
            back_off ? Eigen::Vector3d(0, 0, 0.25 * options.coverage.camera_distance_mm) : Eigen::Vector3d(-5.0 * retry, 0, 0);
        const Rigid3 aside = Rigid3(Eigen::Matrix3d::Identity(), shift) * pose.cam_from_world;
        auto t2 = Clock::now();
        captured = acquire(aside);
        ++out.captures;
        out.seconds["capture"] += Since(t2);
        t2 = Clock::now();
        estimate = estimate_pose(captured, aside, first_rounds);
        image.pnp_seconds += Since(t2);
        commanded_for_estimate = aside;
        ++image.retries;
      }
      if (rectify && estimate.success) {
        // The arm's error where it was sent (A) is taken as locally constant in the camera
        // frame: reached P̂ = A E, so P_r = P_k E⁻¹ = P_k P̂⁻¹ A (RectifiedTarget when A = P_k).
        const Rigid3 planned_world_from_cam = pose.cam_from_world.Inverse();
        const Rigid3 commanded =
            commanded_for_estimate.matrix() == pose.cam_from_world.matrix()
                ? RectifiedTarget(planned_world_from_cam, estimate.cam_from_world.Inverse()).Inverse()
                : (planned_world_from_cam * estimate.cam_from_world * commanded_for_estimate.Inverse()).Inverse();
        image.commanded_cam_from_world = commanded;
        image.rectification_mm =
            (commanded.Inverse().translation() - pose.cam_from_world.Inverse().translation()).norm();
        t = Clock::now();
        captured = acquire(commanded);
        ++out.captures;
        out.seconds["capture"] += Since(t);
        t = Clock::now();
        estimate = estimate_pose(captured, pose.cam_from_world, options.pnp.rounds);
        image.pnp_seconds += Since(t);
      }
      out.seconds["pnp"] += image.pnp_seconds;
      image.pnp_ok = estimate.success;
      image.pnp_message = estimate.message;
      image.estimated_cam_from_world = estimate.cam_from_world;
      const Rigid3& believed = estimate.cam_from_world;
      if (!estimate.success) {
        // Where the image was taken is unknown: a reference at the planned pose would be
        // 1-2 cm off and call open pores clogged. Nothing is inspected from this image.
        out.images.push_back(image);
        return cv::Mat();  // the planner gives this window up and goes on
      }
      // The reference at the believed pose.
      t = Clock::now();
      RenderOptions render;
      render.shaded = false;
      const RenderBuffers buffers = Render(raycaster, camera, believed, render);
      const cv::Mat reference = BacklitFromBuffers(buffers.part_id, buffers.normal, options.light);
      image.render_seconds = Since(t);
      image.mask_error = GreyMaskError(captured, reference).error;  // the pose-quality figure
      out.seconds["render"] += image.render_seconds;
      // Inspect the rectangle.
      t = Clock::now();
      InspectableRegionOptions region = options.region;
      region.part = screen;
      const InspectableRegion inspectable = FindInspectableRegion(buffers, region);
      cv::Mat image_mask = cv::Mat::zeros(camera.height(), camera.width(), CV_8U);
      if (!inspectable.empty()) {
        // The gate: one pore diameter in pixels at the rectangle's depth.
        std::vector<float> depths;
        const cv::Mat depth = buffers.depth(inspectable.rectangle);
        for (int y = 0; y < depth.rows; y += 4)
          for (int x = 0; x < depth.cols; x += 4)
            if (depth.at<float>(y, x) > 0) depths.push_back(depth.at<float>(y, x));
        double diameter_px = 0;
        if (!depths.empty()) {
          std::nth_element(depths.begin(), depths.begin() + static_cast<long>(depths.size() / 2), depths.end());
          diameter_px = diameter_mm * camera.fx() / depths[depths.size() / 2];
          image.gate_px = options.gate_diameters * diameter_px;
        }
        // Designed pores are taken from the rectangle less a margin (the gate and a pore),
        // captured ones from the whole rectangle: a designed pore near the border keeps
        // its captured partner even when that one lies a little further out. Without the
        // margin a partner that touches the border is dropped and an open pore looks clogged.
        const int margin = static_cast<int>(std::ceil(image.gate_px + diameter_px));
        cv::Rect inner = inspectable.rectangle;
        inner.x += margin;
        inner.y += margin;
        inner.width -= 2 * margin;
        inner.height -= 2 * margin;
        if (inner.width <= 0 || inner.height <= 0) inner = cv::Rect();
        image.rectangle = inner;
        if (inner.area() > 0) image_mask(inner).setTo(1);
        const PoreExtractionResult designed = inner.area() > 0 ? ExtractPores(reference, inner, options.extraction)
                                                               : PoreExtractionResult{};
        const PoreExtractionResult seen = ExtractPores(captured, inspectable.rectangle, options.extraction);
        const std::vector<ReferencePoreLocation> located =
            LocateReferencePores(designed, buffers, camera, believed, nominal);
        PoreMatchingOptions matching;
        matching.gate_px = std::max(1.0, image.gate_px);
        const PoreMatchingResult matched = MatchPores(Centroids(designed.pores), Centroids(seen.pores), matching);
        std::vector<double> designed_area(designed.pores.size(), 0.0);
        for (std::size_t i = 0; i < designed.pores.size(); ++i)
          if (located[i].pore_id >= 0) designed_area[i] = nominal.pores[static_cast<std::size_t>(located[i].pore_id)].area_mm2;
        const PoreAreaResult areas = MeasurePoreAreas(designed.pores, designed_area, seen.pores, matched, options.area);
        std::vector<double> area_of(designed.pores.size(), std::numeric_limits<double>::quiet_NaN());
        for (const PoreAreaMeasurement& m : areas.pores)
          if (m.designed >= 0) area_of[static_cast<std::size_t>(m.designed)] = m.measured_area_mm2;
        image.reference_pores = static_cast<int>(designed.pores.size());
        image.captured_pores = static_cast<int>(seen.pores.size());
        const int image_index = static_cast<int>(out.images.size());
        for (std::size_t i = 0; i < designed.pores.size(); ++i) {
          if (located[i].pore_id < 0) continue;
          PoreObservation o;
          o.image = image_index;
          o.pore_id = located[i].pore_id;
          o.position_in_world = located[i].has_position ? located[i].position_in_world
                                                        : nominal.pores[static_cast<std::size_t>(o.pore_id)].centre_in_world;
          o.clogged = matched.captured_of_designed[i] < 0;
          o.measured_area_mm2 = area_of[i];
          image.clogged += o.clogged;
          out.observations.push_back(o);
        }
        // The same designed pores against the capture thresholded at each sweep level.
        for (std::size_t k = 0; k < options.sweep_thresholds.size(); ++k) {
          PoreExtractionOptions fixed = options.extraction;
          fixed.method = PoreExtractionOptions::Threshold::kFixed;
          fixed.threshold = options.sweep_thresholds[k];
          const PoreExtractionResult seen_k = ExtractPores(captured, inspectable.rectangle, fixed);
          const PoreMatchingResult matched_k = MatchPores(Centroids(designed.pores), Centroids(seen_k.pores), matching);
          for (std::size_t i = 0; i < designed.pores.size(); ++i) {
            if (located[i].pore_id < 0) continue;
            PoreObservation o;
            o.image = image_index;
            o.pore_id = located[i].pore_id;
            o.clogged = matched_k.captured_of_designed[i] < 0;
            sweep[k].push_back(o);
          }
        }
      }
      image.inspect_seconds = Since(t);
      out.seconds["inspect"] += image.inspect_seconds;
      out.images.push_back(image);
      // What this image inspected, on plane C (as the loop believes: at its PnP pose).
      return PlaneCPixelsInImageMask(plane_c, raycaster, camera, believed, image_mask, options.coverage.inspectable);
    };
    CoveragePlan plan;
    switch (options.loop) {
      case PoreLoop::kRoboCam:
      case PoreLoop::kDigitalOnly: plan = PlanCoverage(plane_c, raycaster, camera, options.coverage, hook); break;
      case PoreLoop::kExhaustiveGrid:
        plan = PlanExhaustiveGrid(plane_c, raycaster, camera, options.coverage, options.grid, hook);
        break;
      case PoreLoop::kOfflineBlocks:
        plan = PlanOfflineBlocks(plane_c, raycaster, camera, options.coverage, options.blocks, hook);
        break;
    }
    out.seconds["plan"] += plan.plan_seconds;
    out.iterations += static_cast<int>(plan.poses.size());
    screen_pixels += plan.screen_pixels;
    inspected_pixels += plan.inspected_pixels;
    Log().info("pores: screen {} ({}): {} poses, coverage {:.4f} ({})", screen,
               nominal.assembly.parts[static_cast<std::size_t>(screen)].name, plan.poses.size(), plan.final_coverage,
               ToString(plan.stop));
    out.screens.push_back(std::move(plan));
  }
  out.coverage = screen_pixels > 0 ? static_cast<double>(inspected_pixels) / static_cast<double>(screen_pixels) : 0;
  const auto t = Clock::now();
  out.by_id = AggregateByPoreId(out.observations, options.aggregation);
  out.by_distance = AggregateByDistance(out.observations, options.aggregation);
  out.union_all = AggregateUnion(out.observations);
  for (const auto& observations : sweep) out.sweep_by_id.push_back(AggregateByPoreId(observations, options.aggregation));
  out.pores.resize(nominal.pores.size());
  for (std::size_t i = 0; i < nominal.pores.size(); ++i) {
    out.pores[i].id = static_cast<int>(i);
    out.pores[i].position_in_world = nominal.pores[i].centre_in_world;
  }
  int inspected = 0;
  for (const AggregatedPore& a : out.by_id.pores) {
    if (a.pore_id < 0 || a.pore_id >= static_cast<int>(out.pores.size())) continue;
    PoreDecision& d = out.pores[static_cast<std::size_t>(a.pore_id)];
    d.inspected = true;
    d.clogged = a.clogged;
    d.observations = a.observations;
    d.clogged_votes = a.clogged_votes;
    d.measured_area_mm2 = a.measured_area_mm2;
    ++inspected;
  }
  out.pore_coverage = out.pores.empty() ? 0 : static_cast<double>(inspected) / static_cast<double>(out.pores.size());
  out.seconds["aggregate"] += Since(t);
  return out;
}

namespace {
PoreScore Finish(PoreScore s) {
  s.precision = s.tp + s.fp > 0 ? static_cast<double>(s.tp) / (s.tp + s.fp) : 1.0;
  s.recall = s.tp + s.fn > 0 ? static_cast<double>(s.tp) / (s.tp + s.fn) : 1.0;
  return s;
}
}  // namespace

PoreScore ScoreAgainstTruth(const std::vector<PoreDecision>& pores, const std::set<int>& truth) {
  PoreScore s;
  for (const PoreDecision& p : pores) {
    const bool clogged = truth.count(p.id) > 0;
    if (p.inspected && p.clogged) (clogged ? s.tp : s.fp)++;
    if (clogged && !(p.inspected && p.clogged)) ++s.fn;
  }
  return Finish(s);
}

PoreScore ScoreAggregation(const AggregationResult& aggregation, const std::set<int>& truth) {
  PoreScore s;
  std::set<int> found;
  for (const AggregatedPore& p : aggregation.pores) {
    if (!p.clogged) continue;
    if (p.pore_id >= 0 && truth.count(p.pore_id)) {
      ++s.tp;  // Union counts every repeat
      found.insert(p.pore_id);
    } else {
      ++s.fp;
    }
  }
  s.fn = static_cast<int>(truth.size() - found.size());
  return Finish(s);
}

}  // namespace cadinspect
