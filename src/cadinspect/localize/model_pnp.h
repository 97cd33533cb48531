// Model-based PnP and two-domain rectification (RoboCam, paper 003 §4.2), and the 2D
// mask error used as the pose-quality figure (§5.2.1).
//
// Model-based PnP (§4.2.1) estimates the pose a grey image was really taken from,
// without markers: the nominal CAD is rendered at the planned (believed) pose, AKAZE
// features are detected on the render and on the capture and matched (Hamming, ratio
// test, mutual nearest neighbours), each matched render keypoint is ray cast into the CAD
// (the exact ray through its sub-pixel position, from the rendered pose) to get its 3D
// point. Each match's capture position is then refined to sub-pixel by aligning the
// render's patch in the capture (Lucas-Kanade; AKAZE's positions on a noisy capture are
// ~0.5 px off, which alone costs ~0.3 mm at 600 mm), and the matches go to
// cv::solvePnPRansac and cv::solvePnPRefineLM on the inliers, then once more on the
// matches within final_inlier_px. The paper stops after one round; we re-render at the
// estimate and match again (`rounds`), because features on silhouettes and shading are
// view-dependent: once the render is taken from nearly the true pose, the two images
// agree pixel for pixel and the remaining bias of the first round vanishes.
//
// Rectification (§4.2.2): see RectifiedTarget below.
#pragma once

#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/shading.h"

namespace cadinspect {

struct AkazeOptions {
  float threshold = 0.0005f;  // detector response threshold (cv::AKAZE; lower: more features)
  int octaves = 4;            // scale-space octaves
  int octave_layers = 4;      // sub-levels per octave
  int max_features = 8000;    // the strongest keypoints kept per image (0: all)

  void Check() const;  // InputError("<options>", "akaze.<field>", ...)
};

// How the pose is found (docs/PORES.md, "Model-based PnP"):
//  - kRenderRounds: the paper's round (render at the pose, AKAZE on the render and on the
//    capture, match, ray cast, patch alignment, PnP), repeated `rounds` times from each
//    estimate. About 1.35 s per estimate at 2104 x 1560 (three renders and four AKAZE
//    runs; 3.7 s before the one-pass matcher); docs/BENCHMARKS.md.
//  - kKeyframe: the reference at a pose is a keyframe built once (a ModelPnpCache keeps
//    it for the next image planned there): textured points on a grid with their 3D points
//    by ray casting, and AKAZE features only when they are needed. First the keyframe's
//    points are aligned to the capture where they are (patch alignment, no features):
//    when the capture was taken near the pose (a rectified capture), that is the match.
//    Otherwise AKAZE features at akaze_scale on both images are matched, refined by patch
//    alignment at full size and solved by RANSAC. Then the pose is polished: a keyframe
//    at the estimate, its points aligned where they are, PnP; until the step is below
//    converged_* or `rounds` solves were made.
enum class ModelPnpMethod { kRenderRounds, kKeyframe };
std::string ToString(ModelPnpMethod method);
ModelPnpMethod ParseModelPnpMethod(const std::string& name);  // InputError for an unknown name

struct ModelPnpOptions {
  ModelPnpMethod method = ModelPnpMethod::kKeyframe;
  AkazeOptions akaze;            // features on the render and on the capture
  double ratio = 0.8;            // Lowe's ratio test: best / second-best Hamming distance below this
  bool mutual = true;            // keep only mutual nearest neighbours (cross-check)
  // Matches whose keypoints lie farther apart than this in the two images are dropped
  // (the planned pose is near the true one); 0: no limit.
  double max_displacement_px = 0;
  // A render keypoint is used only if the rendered depth in the 5x5 pixels around it is
  // hit everywhere and varies by at most this fraction of its depth (keypoints on depth
  // steps have no stable 3D point); 0: no test.
  double max_relative_depth_step = 0.03;
  // Sub-pixel refinement of each match: the render's patch around its keypoint is aligned
  // to the capture by Lucas-Kanade (translation, zero-mean patches, inverse compositional).
  // AKAZE's own positions carry the capture's noise (~0.5 px at 1 % noise); the patch
  // alignment uses every pixel of the patch. 0: keep AKAZE's positions.
  int refine_patch_radius_px = 10;
  double refine_smoothing_px = 1.0;  // Gaussian sigma applied to both images before alignment
  int refine_max_iterations = 20;
  double refine_max_shift_px = 3;    // a refined position farther than this from AKAZE's is dropped
  double refine_min_ncc = 0.8;       // and so is one whose patches correlate less than this
  int min_matches = 12;          // fewer 2D-3D matches: stop (kTooFewMatches)
  int ransac_iterations = 1000;  // cv::solvePnPRansac iterationsCount
  double ransac_reprojection_px = 2.0;  // its reprojectionError (inlier threshold)
  double ransac_confidence = 0.999;     // its confidence
  // RANSAC's hypotheses from four points (cv::SOLVEPNP_AP3P, then EPnP on the inliers)
  // instead of the iterative solver's six: with a quarter of the matches right (repeated
  // pores), a minimal sample is all inliers four times as often. false: SOLVEPNP_ITERATIVE.
  bool ransac_p3p = true;
  int min_inliers = 10;          // fewer RANSAC inliers: stop (kTooFewInliers)
  bool refine_lm = true;         // cv::solvePnPRefineLM on the inliers after RANSAC
  // After that refinement the inliers are chosen again among all matches with this
  // tighter threshold and the pose refined once more (drops matches biased by, e.g., a
  // clogged pore in the patch); 0: keep RANSAC's inliers.
  double final_inlier_px = 0.75;
  int rounds = 3;                // render-match-solve rounds (1: the paper's single round)
  double converged_mm = 0.02;    // stop the rounds when the camera centre moves less ...
  double converged_deg = 0.002;  // ... and the rotation less than this
  // An estimate farther than this from the planned pose is rejected (kDiverged).
  double max_translation_mm = 100;
  double max_rotation_deg = 20;
  // kKeyframe: AKAZE runs on both images resized by this factor (positions are refined
  // at full size by the patch alignment); 1: full size.
  double akaze_scale = 0.5;
  // kKeyframe: one textured point per square cell of this side (the strongest smallest
  // eigenvalue of the patch's structure tensor whose 3D point lies on a smooth surface).
  int track_cell_px = 32;
  // kKeyframe: pyramid levels of the Lucas-Kanade that starts the keyframe's points in the
  // capture (cv::calcOpticalFlowPyrLK; 3 follows ~30 px); 0: start where they are.
  int track_pyramid_levels = 3;
  // kKeyframe: the rounds also stop when the last step moved the inliers by less than
  // this RMS in the image (0: off; see converged_mm).
  double converged_px = 0.05;
  // kKeyframe: aligning the keyframe's points where they are counts as a match when
  // this share of the points with a 3D point end up PnP inliers; otherwise features are matched.
  double track_min_inlier_share = 0.5;
  ShadingOptions shading;        // lights of the default reference render (Render() shaded)
  std::uint64_t seed = 1;        // cv::setRNGSeed before RANSAC (OpenCV's RANSAC also seeds itself)

  void Check() const;  // InputError("<options>", field, ...) naming the bad field
};

enum class ModelPnpStop {
  kConverged,          // success: the last round moved the pose less than converged_*
  kMaxRounds,          // success: all rounds were run
  kUnsupportedCamera,  // telecentric camera (no PnP model) or image size != camera size
  kEmptyRender,        // the CAD is not in view at the planned pose
  kTooFewFeatures,     // too few AKAZE keypoints on the render or the capture
  kTooFewMatches,      // fewer than min_matches 2D-3D correspondences
  kRansacFailed,       // cv::solvePnPRansac found no pose
  kTooFewInliers,      // fewer than min_inliers
  kDiverged,           // the estimate is beyond max_translation_mm / max_rotation_deg
};
std::string ToString(ModelPnpStop stop);

struct ModelPnpResult {
  bool success = false;
  ModelPnpStop stop = ModelPnpStop::kTooFewMatches;
  std::string message;           // one line on why it stopped, for reports and logs
  Rigid3 cam_from_world;         // the estimate; the planned pose when !success
  int rounds = 0;                // rounds run (a failed later round keeps the earlier estimate)
  int render_keypoints = 0;      // of the last round (kKeyframe: its keyframe's points or features)
  int captured_keypoints = 0;    // AKAZE keypoints on the capture (kKeyframe: 0 when none were needed)
  int matches = 0;               // 2D-3D correspondences given to RANSAC (last round)
  int refined = 0;               // of which refined by patch alignment (the others were dropped)
  int inliers = 0;               // inliers of the final pose (last round; see final_inlier_px)
  double rms_reprojection_px = 0;  // over the inliers, with the final pose
  double translation_from_planned_mm = 0;  // distance between the camera centres
  double rotation_from_planned_deg = 0;
  // Seconds per stage over all rounds: "render" (the reference at each round's pose),
  // "akaze_render", "akaze_capture", "match", "raycast" (3D points of the matches),
  // "refine" (patch alignment), "solve" (solvePnPRansac and the LM refinements).
  std::map<std::string, double> seconds;
};

// Renders the reference grey image (CV_32F 0..1 or CV_8U) of the CAD at a pose, e.g.
// RenderBacklit for mesh screens. Empty function: Render() shaded with options.shading.
using ReferenceImageFn = std::function<cv::Mat(const Rigid3& cam_from_world)>;

// Keyframes of the kKeyframe method by pose, to be reused by the next estimate that
// starts at the same pose with the same camera, CAD, reference renderer and options (the
// caller's promise: a cache belongs to one inspection). Not thread-safe.
class ModelPnpCache {
 public:
  ModelPnpCache();
  ~ModelPnpCache();
  ModelPnpCache(const ModelPnpCache&) = delete;
  ModelPnpCache& operator=(const ModelPnpCache&) = delete;
  int keyframes() const;  // keyframes kept
  void Clear();

  struct Impl;
  std::unique_ptr<Impl> impl;
};

// Estimates the pose `captured` (CV_8U, or CV_32F in 0..1, one channel, the camera's
// size) was taken from, starting at planned_cam_from_world. `raycaster` holds the
// nominal CAD. Expected failures are values (success = false, stop, message). Pinhole
// cameras only (distortion is passed to OpenCV); deterministic for given inputs and seed.
// `cache` (kKeyframe only; may be null) keeps the keyframe built at the planned pose.
ModelPnpResult EstimatePoseModelPnp(const cv::Mat& captured, const Camera& camera,
                                    const Rigid3& planned_cam_from_world, const Raycaster& raycaster,
                                    const ModelPnpOptions& options = {},
                                    const ReferenceImageFn& render_reference = {}, ModelPnpCache* cache = nullptr);

// The physical-domain rectification of §4.2.2, on SE(3). The arm was commanded to the
// camera pose P_k (world_from_cam) and reached P̂ (as estimated by model-based PnP). If
// its error is locally constant, either in the world frame (P̂ = E P_k) or in the camera
// frame (P̂ = P_k E), then commanding P_r reaches
//     E P_r = P_k  with  E = P̂ P_k⁻¹:   P_r = E⁻¹ P_k = P_k P̂⁻¹ P_k,
//     P_r E = P_k  with  E = P_k⁻¹ P̂:   P_r = P_k E⁻¹ = P_k P̂⁻¹ P_k,
// the same pose either way. For an error on both sides (P̂ = L P_k R) the reached pose
// is P_k up to second order in the error (translation error x rotation error). The
// formula is the same for cam_from_world poses (invert all three), so
// RectifiedTarget(planned_cam_from_world, estimated_cam_from_world) gives the rectified
// cam_from_world. The paper's component-wise P_k - (P̂ - P_k) is its first-order form.
Rigid3 RectifiedTarget(const Rigid3& planned_world_from_cam, const Rigid3& reached_world_from_cam);

// 2D mask error (§5.2.1) figures.
struct MaskError {
  double error = 0;          // unmatched / denominator (0 when the denominator is 0)
  long long unmatched = 0;   // pixels that differ
  long long denominator = 0; // pixels compared against (see the functions)
};

// Part-id masks (CV_32S, -1 = background, as Render's part_id): a pixel is unmatched
// when the two ids differ; the denominator is the union (pixels where either is not
// background). The masks must have the same size (CADINSPECT_CHECK).
MaskError PartMaskError(const cv::Mat& part_id_a, const cv::Mat& part_id_b);
// Renders the CAD's part-id mask at cam_from_world and compares it with `reference_part_id`.
MaskError PartMaskErrorAtPose(const Raycaster& raycaster, const Camera& camera,
                              const Rigid3& cam_from_world, const cv::Mat& reference_part_id);
// The paper's own definition on grey images: a pixel is unmatched when the grey values
// differ by more than `threshold` (8-bit levels; CV_32F images in 0..1 are scaled by
// 255); the denominator is every pixel of the captured image.
MaskError GreyMaskError(const cv::Mat& captured, const cv::Mat& rendered, double threshold = 20);

}  // namespace cadinspect
