// The RoboCam loop (paper 003 §4), end to end, for every screen of a mold:
//   plan a pose (plan/coverage.h: the largest uninspected window of plane C, d_co along
//   the normal) -> command the arm, capture m_k1 -> model-based PnP (localize/model_pnp.h)
//   -> physical rectification: command P_r = RectifiedTarget(P_k, P̂), capture m_k2 ->
//   its PnP pose -> reference render of the nominal CAD there -> inspectable region
//   (normals within T1 of the axis, largest inscribed rectangle) -> pores of the
//   reference and of the capture -> pore-wise Hungarian matching gated at one pore
//   diameter: designed pores left unmatched are clogged -> observations by CAD pore id
//   -> the inspected region mapped back to plane C for the next window.
// After all screens: majority vote per pore id (aggregation.h), with the paper's
// distance-based joining and "Union" computed beside it.
//
// Loops (§5.3.1 baselines): kRoboCam (above), kDigitalOnly (no physical rectification:
// m_k1 with its PnP pose), kExhaustiveGrid (a 1 cm grid of poses, rectified),
// kOfflineBlocks (15 blocks, one pose each, rectified).
//
// Acquisition is a function (a simulated station, sim/pore_station.h, or a real arm):
// it commands the arm to a camera pose and returns the image. The truth, when known,
// only scores the result (ScoreAgainstTruth); the loop never sees it.
#pragma once

#include <functional>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "cadinspect/inspect/pores/aggregation.h"
#include "cadinspect/inspect/pores/inspectable_region.h"
#include "cadinspect/inspect/pores/pore_area.h"
#include "cadinspect/inspect/pores/pore_extraction.h"
#include "cadinspect/inspect/pores/pore_matching.h"
#include "cadinspect/localize/model_pnp.h"
#include "cadinspect/plan/coverage.h"
#include "cadinspect/sim/mesh_screens.h"

namespace cadinspect {

enum class PoreLoop { kRoboCam, kDigitalOnly, kExhaustiveGrid, kOfflineBlocks };
std::string ToString(PoreLoop loop);
PoreLoop ParsePoreLoop(const std::string& name);  // InputError for an unknown name

struct RoboCamOptions {
  PoreLoop loop = PoreLoop::kRoboCam;
  // T1 = 0.2 as the paper defines it (§4.3.2): the Euclidean distance between the
  // reversed face normal and the camera axis, |(-n) - f| <= 0.2, i.e. within 11.5 degrees
  // (1 - cos = T1^2 / 2 = 0.02). Beyond that the sheet's thickness hides much of each
  // pore (0.6 mm deep, 0.6 mm wide): a cosine distance of 0.2 (37 degrees) let open
  // pores vanish in the capture and be called clogged.
  CoverageOptions coverage = [] {
    CoverageOptions c;
    c.max_iterations = 40;
    c.target_coverage = 0.995;
    c.min_gain = 1e-3;
    c.inspectable.t1 = 0.2;
    c.inspectable.metric = InspectableOptions::NormalMetric::kEuclidean;
    return c;
  }();
  GridPlanOptions grid;                // kExhaustiveGrid
  BlockPlanOptions blocks;             // kOfflineBlocks
  ModelPnpOptions pnp = [] {
    ModelPnpOptions p;
    p.max_displacement_px = 0;
    return p;
  }();
  // Model-based PnP rounds (at most pnp.rounds) for the estimate that only commands the
  // physical rectification; the rectified capture's estimate gets pnp.rounds.
  int pnp_rounds_before_rectification = 2;
  InspectableRegionOptions region = [] {
    InspectableRegionOptions r;
    r.max_cosine_distance = 0.02;  // the paper's Euclidean T1 = 0.2 (above)
    return r;
  }();
  PoreExtractionOptions extraction;    // Otsu in the rectangle
  double gate_diameters = 1.0;         // matching gate, in pore diameters
  int capture_retries = 3;             // images taken aside (5, 10 mm; last: backed off d_co/4) when PnP cannot find the pose
  // The precision-recall sweep (§5.3.2, figure 17): the captured pores are extracted
  // again at each of these fixed thresholds (grey 0..1) and matched and joined by id as
  // the main decision is; the report scores each against the truth when it is known.
  std::vector<double> sweep_thresholds = {0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.85, 0.9};
  PoreAreaOptions area;
  AggregationOptions aggregation;
  BacklightOptions light;              // the reference's greys

  void Check() const;
};

// One image the loop used for inspection.
struct RoboCamImage {
  int screen = -1;
  int iteration = 0;
  Rigid3 planned_cam_from_world;    // P_k
  Rigid3 commanded_cam_from_world;  // P_r (== P_k without physical rectification)
  Rigid3 estimated_cam_from_world;  // its model-based PnP pose, used for the reference
  bool pnp_ok = false;       // false: the pose is unknown and the image was not inspected
  std::string pnp_message;
  double rectification_mm = 0;      // |P_r - P_k| (camera centres)
  int retries = 0;                  // images taken aside because PnP failed
  double mask_error = 0;            // §5.2.1: grey pixels differing by > 20 levels between capture and reference
  cv::Rect rectangle;               // the inspectable rectangle (image pixels)
  int reference_pores = 0, captured_pores = 0, clogged = 0;
  double gate_px = 0;
  double pnp_seconds = 0, render_seconds = 0, inspect_seconds = 0;
};

// Figure 12(a): the distance between the planned camera centre and where the image's
// PnP pose puts it, mm.
double PlannedToEstimatedMm(const RoboCamImage& image);

struct PoreDecision {
  int id = -1;
  Eigen::Vector3d position_in_world = Eigen::Vector3d::Zero();
  bool inspected = false;  // seen in at least one inspectable rectangle
  bool clogged = false;    // the majority of its observations
  int observations = 0;
  int clogged_votes = 0;
  double measured_area_mm2 = std::numeric_limits<double>::quiet_NaN();
};

struct RoboCamResult {
  PoreLoop loop = PoreLoop::kRoboCam;
  std::vector<PoreDecision> pores;       // every CAD pore, by id
  std::vector<CoveragePlan> screens;     // per screen: poses and coverage after each
  std::vector<RoboCamImage> images;
  std::vector<PoreObservation> observations;
  AggregationResult by_id, by_distance, union_all;
  std::vector<double> sweep_thresholds;            // RoboCamOptions::sweep_thresholds
  std::vector<AggregationResult> sweep_by_id;      // the by-id vote at each of them
  double coverage = 0;          // plane-C pixels inspected / screen pixels, over all screens
  double pore_coverage = 0;     // pores inspected at least once / all pores
  int iterations = 0;           // poses over all screens
  int captures = 0;             // images taken (two per pose when rectifying)
  std::map<std::string, double> seconds;  // per stage: plan, capture, pnp, render, inspect, aggregate
};

using AcquireFn = std::function<cv::Mat(const Rigid3& commanded_cam_from_world)>;

RoboCamResult RunRoboCam(const MeshScreenModel& nominal, const Camera& camera, const AcquireFn& acquire,
                         const RoboCamOptions& options = {});

// Precision and recall of the clogged decisions against the true clogged pore ids; an
// uninspected clogged pore is a miss. For a set of decisions (by id) or detections with
// CAD ids (Union: every clogged observation counts, repeats included).
struct PoreScore {
  int tp = 0, fp = 0, fn = 0;
  double precision = 0, recall = 0;
};
PoreScore ScoreAgainstTruth(const std::vector<PoreDecision>& pores, const std::set<int>& clogged_truth);
PoreScore ScoreAggregation(const AggregationResult& aggregation, const std::set<int>& clogged_truth);

}  // namespace cadinspect
