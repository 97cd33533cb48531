// The headlamp lens inspection chain (paper 004, figure 12; issue 8):
//   plan (view_planning.h) -> per pose: uniform and stripe images -> aspect image
//   (eq. 9) -> ROI -> segmentation (Rosin, eq. 11) -> measurement -> the lens judged by
//   its guideline.
//
// Per pose the inspection needs only what planning made from the CAD (the paper: "for
// every sensor pose, a binary mask is defined"): the ROI (pixels of the elements the
// pose covers within every constraint), the owned mask (pixels of the elements the plan
// gives to this pose, so that a defect seen from two poses is counted once: a region
// belongs to the pose that owns the pixel under its centroid), the zone of each pixel
// and its depth (for the local scale). A recorded station supplies the same from its
// own plan (lens/lens_dataset.h).
//
// Lighting: with stripes, transparent defects are bright in the aspect image (Rosin on
// the bright side); in the uniform back-light, opaque defects are dark (Rosin on the dark
// side). Both are segmented in the ROI. Beyond the paper, a region is measured at the
// scale of its own depth (depth / f * x_c) rather than the pose's nominal one, and a
// minimum contrast keeps Rosin's threshold out of the noise of a defect-free image.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/inspect/lens/defect_segmentation.h"
#include "cadinspect/inspect/lens/guideline.h"
#include "cadinspect/inspect/lens/sensor_planning.h"
#include "cadinspect/inspect/lens/view_planning.h"
#include "cadinspect/lens/lens_model.h"
#include "cadinspect/lens/station.h"

namespace cadinspect {

// The segmentation's defaults for lens images: regions of at least 4 pixels, a
// threshold at least 10 grey levels from the background peak, regions measured at half
// their contrast, and linear when the major axis exceeds 1.6 equivalent diameters (a
// scratch of length L and width W has sqrt(pi L / 4 W): 1.6 is L > 3.3 W; a disc is 1).
inline LensSegmentationOptions LensSegmentationDefaults() {
  LensSegmentationOptions options;
  options.min_region_px = 4;
  options.min_contrast = 10;
  options.half_contrast_sizing = true;
  options.linear_elongation = 1.6;
  return options;
}

struct LensInspectionOptions {
  LensSegmentationOptions segmentation = LensSegmentationDefaults();
  int crop_margin_px = 24;      // around each defect's box in its crop
  bool keep_images = false;     // keep the aspect image and labels of poses with defects

  void Check() const;  // the segmentation's InputError
};

struct LensPoseSetup {
  int index = 0;
  ViewPose view;
  double mm_per_px = 0;  // at the aimed element, h / f * x_c
  cv::Mat roi;           // CV_8UC1, 255 inspected
  cv::Mat owned;         // CV_8UC1, 255 where this pose owns the element
  cv::Mat zones;         // CV_8UC1, a LensZone per pixel (0 off the lens)
  cv::Mat depth_mm;      // CV_32FC1, 0 off the lens
};

// From the station's per-pixel geometry, the pose's covered elements (a row of the
// quality matrix) and the plan's owners. The ROI is the covered elements' pixels grown
// by roi_margin_mm (at the pose's scale) over the lens: a defect owned by this pose but
// reaching past its covered area is then seen whole, not cut at the ROI's edge (and
// counted by the other pose as a second, smaller defect).
LensPoseSetup MakeLensPoseSetup(int index, const LensPoseGeometry& geometry,
                                const std::vector<int>& covered, const std::vector<int>& owner,
                                const std::vector<LensElement>& elements, const LensSensor& sensor,
                                double roi_margin_mm = 5.0);

enum class LensLighting { kStripes, kUniform };
std::string ToString(LensLighting lighting);

struct FoundLensDefect {
  int pose = 0;
  LensLighting lighting = LensLighting::kStripes;  // stripes: transparent; uniform: opaque
  LensDefect measured;          // at the local scale; centroid/bbox in the pose's pixels
  double mm_per_px = 0;         // the local scale used
  Eigen::Vector3d centre_in_lens = Eigen::Vector3d::Zero();
  bool within_limits = true;    // its own figures within its zone's limits
  bool cut_by_image_edge = false;  // the region touches the image border
  // For the report: the image it was found in around it, and its pixels there.
  cv::Mat crop;                 // CV_8UC1
  cv::Mat crop_mask;            // CV_8UC1, 255 on the region
  cv::Point crop_origin;        // the crop's top-left pixel in the pose image
};

struct LensPoseResult {
  int pose = 0;
  LensDefectResult stripes;     // the aspect image's segmentation
  LensDefectResult uniform;     // the uniform image's
  int regions_not_owned = 0;    // regions left to the pose that owns them
  std::vector<FoundLensDefect> defects;
  cv::Mat aspect;               // CV_8UC1, with keep_images and a defect found (the
                                // segmentations' labels likewise); empty otherwise
  double seconds = 0;
};

// One pose: the aspect image of the stripes, both segmentations, owned regions measured.
LensPoseResult InspectLensPose(const LensPoseSetup& setup, const LensPoseImages& images,
                               const LensSensor& sensor, const LensGuideline& guideline,
                               const LensInspectionOptions& options = {});

struct LensInspectionResult {
  std::vector<LensPoseResult> poses;
  std::vector<FoundLensDefect> defects;  // all poses', less the duplicates
  int duplicates = 0;  // regions cut by an image border that another pose saw whole
  LensDecision decision;                 // JudgeDefects over them
  double seconds = 0;
};
// Gathers the poses' defects and judges them. A region cut by its image's border whose
// centre lies within half the two major axes plus a millimetre of a defect another pose
// found in the same lighting is that defect's part: it is dropped (the owned masks
// count a defect once, except when the owning pose sees only part of it).
LensInspectionResult JudgeLens(std::vector<LensPoseResult> poses, const LensGuideline& guideline);

// Scoring against a simulated lens's truth. A true defect is found when a found one lies
// within match_mm + its size of its centre (3-D, lens frame) and was seen in the right
// lighting.
struct LensDefectMatch {
  int truth = -1;
  int found = -1;            // index into LensInspectionResult::defects; -1 missed
  bool above_limit = false;  // the truth is at or above its zone's limit
  double measured_mm = 0;    // the found defect's judged size (diameter or length)
};
struct LensEvaluation {
  int defects_total = 0, defects_found = 0;
  int above_total = 0, above_found = 0;
  int false_defects = 0;         // found defects that match no true one
  bool should_reject = false;    // the truth violates the guideline
  bool rejected = false;
  bool false_reject = false, false_accept = false;
  std::vector<LensDefectMatch> matches;
};
LensEvaluation EvaluateLens(const LensInspectionResult& result,
                            const std::vector<SimulatedLensDefect>& truth,
                            const LensGuideline& guideline, double match_mm = 2.0);

}  // namespace cadinspect
