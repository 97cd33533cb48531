// Turntable surface inspection (paper 002, issue 7): the whole chain on one sequence,
// and its evaluation against a truth.
//
//   calibrate (board images: camera, axis, table frame)
//   -> pose (the first frame's silhouette corners, eq. 2-3)
//   -> grid (0.6 mm points on the part's flat surfaces)
//   -> track (every frame read from disk in turn; max over each point's cell)
//   -> discriminate (per surface, eq. 4-5, over the frames the surface is seen in)
//   -> cluster (abnormal points into defects with position and size on the CAD).
//
// A surface's frames are its window: the longest run of frames (circular) in which at
// least `min_window_fraction` of its most-seen point count is visible; it is periodic
// when that is the whole turn. A point hidden in any frame of its surface's window is
// not judged (uninspected), and says so.
//
// The single-shot baseline of the paper's figure 6, for the evaluation: per defect the
// frame where it shows best (the largest contrast of its points' grey against the rest
// of their surface: an oracle, which favours the baseline), a Laplacian of that image,
// and a threshold delta set from the spread of the |Laplacian| over the part's visible
// points as ours is set from the spread of the distances (median + threshold_mads MADs).
#pragma once

#include <opencv2/core.hpp>

#include <string>
#include <vector>

#include "cadinspect/inspect/surface/discrimination.h"
#include "cadinspect/inspect/surface/surface_tracking.h"
#include "cadinspect/inspect/surface/table_pose.h"
#include "cadinspect/inspect/surface/turntable_calibration.h"
#include "cadinspect/turntable/sequence.h"

namespace cadinspect {

struct SingleShotOptions {
  double blur_sigma_px = 1.0;    // Gaussian blur before the Laplacian (0: none)
  int laplacian_ksize = 3;       // cv::Laplacian aperture (1, 3, 5 or 7)
  double threshold_mads = 10.0;  // delta = median + this * 1.4826 MAD of the points' |L|
  void Check() const;
};

struct TurntableInspectionOptions {
  TurntableCalibrationOptions calibration;
  TablePoseOptions pose;
  // With pose.threshold < 0: binarise above the table's grey, which the image border sees
  // (its median + max(10, 6 noise spreads)), instead of Otsu's threshold, which splits a
  // part with bright tops and dark sides between its faces.
  bool threshold_from_border = true;
  SurfaceGridOptions grid = FullCellMargin();  // 0.6 mm points, a spacing from the edges
  // The part's edge break (a drawing's "break sharp edges" note; issue 21): real edges are
  // rounded or chamfered this far into each face, while the CAD's are sharp. A rounded
  // edge glints at nearly every angle, and blur carries its light into the next cells; the
  // grid keeps its points this much further from the edges. 0: the CAD's sharp edges.
  double edge_break_mm = 0;
  TrackingOptions tracking;
  DiscriminationOptions discrimination;
  double min_window_fraction = 0.5;  // a surface's window (see above), (0, 1]
  int min_defect_points = 3;         // smaller clusters of abnormal points are not defects
  // Hysteresis (issue 21): a cluster of abnormal points is a defect only when one of its
  // points lies this many lambdas from its surface's centroid; its other points join it
  // above lambda alone, so a defect's extent (and its points' recall) is lambda's. Normal
  // transitions that vary smoothly over a face (roughness, light near a concave corner)
  // reach just past lambda in small clusters; defects stand 10 to 1,400 lambdas out
  // (docs/TURNTABLE.md, "Borders"). 1: the paper's rule, every cluster is a defect.
  double defect_peak_lambdas = 4.0;
  SingleShotOptions baseline;
  // Rows of the precision/recall-versus-lambda table: each surface's lambda times these.
  std::vector<double> lambda_factors = {0.5, 0.75, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0};

  // Points a whole spacing from their surface's edges, so that the max over a cell never
  // reaches the next face's pixels (with the pose's and the pixels' own half pixel).
  static SurfaceGridOptions FullCellMargin() {
    SurfaceGridOptions grid;
    grid.edge_margin_mm = grid.spacing_mm;
    return grid;
  }
  void Check() const;  // InputError("<options>", field, ...)
};

struct TurntableSurfaceResult {
  int surface = -1;       // index into SurfaceGrid::surfaces
  int first_frame = 0;    // its window starts here (frames taken circularly)
  int frames = 0;         // window length; 0: never seen
  bool periodic = false;  // the window is the whole turn
  DiscriminationResult discrimination;  // rows: the surface's points in grid order
};

struct TurntableDefectFound {
  int surface = -1;
  std::vector<int> points;  // grid point indices
  Eigen::Vector3d centroid_in_part = Eigen::Vector3d::Zero();
  double area_mm2 = 0;
  double length_mm = 0;
  double peak_ratio = 0;  // largest distance / lambda among its points
};

struct TurntableStageSeconds {
  double calibration = 0, pose = 0, grid = 0, read_images = 0, tracking = 0, discrimination = 0,
         clustering = 0, total = 0;
};

struct TurntableInspectionResult {
  bool ok = false;
  std::string message;  // why not ok (calibration or pose failed)
  TurntableCalibrationResult calibration;
  TablePoseResult pose;
  SurfaceGrid grid;
  cv::Mat transitions;  // CV_32F points x frames (TransitionTracker)
  std::vector<TurntableSurfaceResult> surfaces;
  std::vector<PointStatus> status;    // per grid point
  std::vector<double> distance;       // per grid point; NaN when uninspected
  std::vector<double> lambda;         // per grid point: its surface's lambda
  std::vector<TurntableDefectFound> defects;
  int dropped_clusters = 0;  // abnormal clusters below min_defect_points
  int weak_clusters = 0;     // the others whose peak stays below defect_peak_lambdas
  int inspected = 0, abnormal = 0, uninspected = 0;
  TurntableStageSeconds seconds;
};

// InputError for bad options or unreadable images (naming the file).
TurntableInspectionResult InspectTurntable(const TurntableSequence& sequence,
                                           const TurntableInspectionOptions& options = {});

// cam_from_part of frame k, from the calibration and the pose.
Rigid3 CamFromPart(const TurntableInspectionResult& result, double angle_deg);

// The grid points as CSV, a row each: point, surface, i, j, x_mm, y_mm, z_mm, status
// (normal, abnormal, uninspected), distance, lambda, then the grey value in each frame
// f0, f1, ... (empty where the point was not seen). For looking at transitions outside
// the program (docs/TURNTABLE.md, "Borders").
std::string TransitionsCsv(const TurntableInspectionResult& result);

struct TurntableDefectScore {
  std::string name, kind;
  double area_mm2 = 0;
  int truth_points = 0;  // grid points whose cell touches the defect
  int found_points = 0;  // of them abnormal
  double recall = 0;     // found / truth
  int baseline_frame = -1;  // the frame the baseline uses
  int baseline_found = 0;
  double baseline_recall = 0;
};

struct LambdaRow {
  double factor = 0;  // times each surface's lambda
  std::vector<double> recall;  // per defect, as TurntableDefectScore::recall
  double precision = 0;  // abnormal points on or next to a defect / abnormal points (NaN: none)
  int false_defects = 0;
};

struct TurntableEvaluation {
  std::vector<TurntableDefectScore> defects;
  int false_defects = 0;     // defects found with no point within a spacing of a true one
  int false_points = 0;      // abnormal points farther than a spacing from any true defect
  double precision = 0;      // point precision (NaN when nothing is abnormal)
  int baseline_false_defects = 0;  // over the baseline's frames
  int baseline_false_points = 0;
  std::vector<int> baseline_frames;
  double magnification_error = 0;  // |fx / fx_true - 1|
  double axis_error_deg = 0;       // the table axis in the camera frame
  double centre_error_px = 0;
  double pose_position_error_mm = 0;  // the part origin, across the line of sight
  double pose_angle_error_deg = 0;
  std::vector<LambdaRow> lambda_table;
};

// Scores a result against the sequence's truth: per-defect recall for ours and the
// baseline, false defects, calibration and pose errors, the lambda table. Reads the
// baseline's frames from the sequence.
TurntableEvaluation EvaluateTurntable(const TurntableInspectionResult& result, const TurntableSequence& sequence,
                                      const TurntableTruth& truth, const TurntableInspectionOptions& options = {});

}  // namespace cadinspect
