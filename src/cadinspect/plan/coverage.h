// Coverage pose planning for one screen (paper 003, RoboCam §4.1), its "inspectable
// region" rule (§4.3.2) and the §5.3.1 baselines (exhaustive grid, offline 15-block plan).
//
// Plane C. The screen is projected orthographically along its mean normal d (plane C's
// normal, pointing from the screen towards the cameras) into a raster: a telecentric
// render (render/renderer.h) of the screen's part alone, whose pixels keep the surface
// point and the face normal they hit. The paper projects with a pinhole; orthographic is
// what the brief asks for and keeps the pixel size uniform (coverage = inspected pixels
// / screen pixels over this raster, as §5.3.1 defines it). Pixels are "screen pixels"
// where the ray hits one of the screen's triangles: the through-holes of a perforated
// screen are not screen pixels (they can be neither inspected nor uninspected). For a
// perforated sheet pass its top-surface region (SegmentMesh, geometry/segmentation.h) as
// the screen's triangles: otherwise the pore walls, which no camera sees within T1,
// count as screen pixels that can never be inspected. The raster's image axes: d is
// the viewing direction reversed; "up" in the raster is world +z projected onto the
// plane (world +y when |d.z| > 0.9).
//
// Window selection (§4.1.1, SelectWindow). C is cut into W x W windows (W = window_px,
// row-major from the top-left; the last row and column are clipped to the raster). A
// window holding no inspected pixel grows one pixel per step: each step every side
// that can moves out by one pixel, a side stopping when its next row or column would
// take in an inspected pixel or leave the raster (kPerSide); so in the first iteration,
// with nothing inspected, every window grows into the whole raster, the rectangle
// holding the whole screen (the paper's w_1). A window already holding inspected pixels
// does not grow. kWhole is the other reading of the paper's sentence: all sides move
// together (clamped at the raster) and the window stops as a whole at the first
// inspected pixel. The window with the most uninspected screen pixels ("grey" pixels)
// is w_k (ties: the first window in row-major order).
//
// Pose (§4.1.2). The centre a_k of w_k is ray cast along -d onto the screen (Raycaster,
// this part only); if that ray misses the screen (a pore, a gap, off the screen's
// outline), the grey pixel of w_k nearest to the centre is cast instead. The camera is
// placed at d_co along the surface normal n at the hit point, looking at it:
// cam_from_world = Rigid3::LookAt(point + d_co n, point, up) with up = plane C's up
// direction (so the image rows follow plane C's rows and consecutive poses do not roll;
// plane C's right direction when up is within 8 degrees of n). The normal is the hit
// face's, turned to the side d points to.
//
// Iteration. After each pose an inspect hook reports which plane-C pixels the image
// actually inspected (the pores loop: the robot's real pose, rectified, and its
// inspectable region; by default InspectedPixels at the planned pose, an ideal robot).
// Coverage is the union of the reports over the screen pixels, so it never decreases;
// planning stops when coverage reaches target_coverage, when one iteration adds less
// than min_gain, or after max_iterations.
//
// Inspected pixels (§4.3.2). A screen pixel is inspected from a pose when its point
// projects into the image (with a margin), nothing lies between it and the camera (an
// Embree occlusion ray), and its face normal n is within T1 of the camera axis f:
// cosine distance 1 - (-n . f) <= T1 (kCosineDistance, T1 = 0.2: 36.9 degrees), or the
// paper's Euclidean form |(-n) - f| <= T1 (kEuclidean, 0.2: 11.5 degrees). The test is
// done per plane-C pixel (the full inspectable mask), not on the rendered image: a plane-C
// pixel at a pore's rim stays inspected although its nearest image pixel may look into
// the pore. The paper's largest inscribed rectangle of the inspectable image region is
// left to inspect/pores; map such an image-space region back to plane C with
// PlaneCPixelsInImageMask. InspectableImageMask is the image-space rule itself (a
// render of part id, triangle id and normals at the pose).
//
// Determinism: the results depend only on the inputs and options (the seconds aside).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"

namespace cadinspect {

// What to cover: one part of the raycaster's assembly, or some of its triangles (a
// region from SegmentMesh).
struct CoverageScreen {
  int part = 0;                // index into the assembly's parts
  std::vector<int> triangles;  // triangle indices of the part's mesh; empty: all of them
  // Plane C's normal (towards the cameras); zero: the area-weighted mean face normal,
  // or, when the normals nearly cancel (a closed sheet: top and bottom), the principal
  // direction of the normals (the largest eigenvector of sum area n n^T), signed to
  // world +z (then +y, then +x) — the camera looks down on the holder.
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::Zero();
};

// A one-part assembly holding a mesh given in world coordinates (a screen as a Mesh).
Assembly ScreenAssembly(std::shared_ptr<const Mesh> mesh_in_world, const std::string& name = "screen");

struct PlaneCOptions {
  // Pixel size (mm); 0: the screen's longer extent on the plane / long_side_px.
  double pixel_mm = 0.0;
  // Pixels along the longer extent when pixel_mm is 0.
  int long_side_px = 640;
  // Empty pixels around the screen's extent on each side.
  int margin_px = 2;

  void Check() const;  // InputError("<options>", field, ...)
};

// The plane C raster of one screen.
struct PlaneC {
  int part = -1;
  // Per triangle of the part: 1 when it belongs to the screen; empty: all do.
  std::vector<std::uint8_t> in_screen;
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::UnitZ();  // d, unit
  Eigen::Vector3d right_in_world = Eigen::Vector3d::UnitX();   // raster columns grow along this
  Eigen::Vector3d down_in_world = -Eigen::Vector3d::UnitY();   // raster rows grow along this
  double pixel_mm = 0.0;
  Camera camera;          // the telecentric camera whose image is the raster
  Rigid3 cam_from_world;  // its pose
  cv::Mat screen;         // CV_8U, 1 on screen pixels
  cv::Mat point_in_world;   // CV_32FC3, the surface point hit by the pixel's ray
  cv::Mat normal_in_world_px;  // CV_32FC3, the hit face's unit normal turned towards d
  int screen_pixels = 0;

  int width() const { return screen.cols; }
  int height() const { return screen.rows; }
  bool InScreen(int triangle) const { return in_screen.empty() || in_screen[triangle] != 0; }
};

// Projects the screen (CoverageScreen) of the raycaster's assembly onto plane C.
// InputError for a bad part or triangle index or an empty screen.
PlaneC ProjectToPlaneC(const Raycaster& raycaster, const CoverageScreen& screen, const PlaneCOptions& options = {});

struct InspectableOptions {
  enum class NormalMetric { kCosineDistance, kEuclidean };
  // T1: the largest distance between the reversed face normal and the camera axis.
  double t1 = 0.2;
  // How that distance is measured (see the file comment).
  NormalMetric metric = NormalMetric::kCosineDistance;
  // Points must project at least this far (px) inside the image.
  double image_margin_px = 0.0;
  // Occlusion rays start this far (mm) from the surface point.
  double occlusion_epsilon_mm = 0.05;

  void Check() const;
};

// CV_8U plane-C mask (1 = inspected) of the screen pixels inspected from a camera pose.
cv::Mat InspectedPixels(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                        const Rigid3& cam_from_world, const InspectableOptions& options = {});
// CV_8U image mask (camera size, 1 = inspectable) of §4.3.2 from a render at the pose:
// pixels showing the screen whose normal is within T1 of the camera axis.
cv::Mat InspectableImageMask(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                             const Rigid3& cam_from_world, const InspectableOptions& options = {});
// CV_8U plane-C mask of the screen pixels that are visible from the pose and project
// into a non-zero pixel of image_mask (CV_8U, camera size): an image-space inspectable
// region (for example its inscribed rectangle) mapped to plane C.
cv::Mat PlaneCPixelsInImageMask(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                                const Rigid3& cam_from_world, const cv::Mat& image_mask,
                                const InspectableOptions& options = {});

struct WindowChoice {
  bool found = false;       // false when no window holds an uninspected screen pixel
  cv::Rect rect;            // w_k in plane-C pixels
  int uninspected_px = 0;   // its grey pixels
  int windows = 0;          // windows considered
};

enum class WindowGrowth { kPerSide, kWhole };

// §4.1.1 on a screen mask and an inspected mask (CV_8U, same size).
WindowChoice SelectWindow(const cv::Mat& screen, const cv::Mat& inspected, int window_px,
                          WindowGrowth growth = WindowGrowth::kPerSide);

struct CoverageOptions {
  PlaneCOptions plane_c;            // used by the functions that project the screen themselves
  InspectableOptions inspectable;   // the default inspect hook's rule
  int window_px = 20;               // W
  WindowGrowth growth = WindowGrowth::kPerSide;
  double camera_distance_mm = 200;  // d_co
  double target_coverage = 0.999;   // stop when coverage reaches this
  double min_gain = 1e-3;           // stop when one iteration adds less coverage than this
  int max_iterations = 50;
  int max_failed_poses = 5;         // images the hook could not use (InspectHook) before the loop gives up

  void Check() const;
};

struct CoveragePose {
  int iteration = 0;      // 1-based
  Rigid3 cam_from_world;  // the planned pose P_k
  Eigen::Vector3d target_in_world = Eigen::Vector3d::Zero();  // the ray-cast point
  Eigen::Vector3d normal_in_world = Eigen::Vector3d::Zero();  // the surface normal there
  cv::Rect window;          // w_k (for the baselines: the grid cell or block)
  int window_uninspected_px = 0;
  Eigen::Vector2i aim_px = Eigen::Vector2i::Zero();  // the plane-C pixel that was ray cast
  bool aim_at_centre = true;  // false when the centre missed and the nearest grey pixel was cast
  bool failed = false;         // the hook could not use the image (it returned an empty Mat)
  int newly_inspected_px = 0;  // the hook's report, less what was inspected before
  double window_overlap = 0.0; // figure 12(b): share of w_k's screen pixels the hook's report covers
  double coverage = 0.0;       // after this pose
  double plan_seconds = 0.0;     // choosing w_k and the pose
  double inspect_seconds = 0.0;  // the inspect hook
};

enum class CoverageStop {
  kTargetReached,  // coverage >= target_coverage
  kNoGain,         // the last iteration added less than min_gain
  kMaxIterations,  // max_iterations poses (for baselines: the plan ran out)
  kNothingLeft,    // no uninspected screen pixel left
  kGivenUp,        // what is left are windows whose images could not be used (or too many were not)
};
std::string ToString(CoverageStop stop);

struct CoveragePlan {
  std::string method;                // "robocam", "exhaustive_grid", "offline_blocks"
  std::vector<CoveragePose> poses;   // in the order they were taken
  std::vector<double> coverage;      // after each pose (== poses[i].coverage)
  cv::Mat inspected;                 // CV_8U plane-C mask of the union
  int screen_pixels = 0;
  int inspected_pixels = 0;
  double final_coverage = 0.0;
  CoverageStop stop = CoverageStop::kMaxIterations;
  double plan_seconds = 0.0;     // all iterations
  double inspect_seconds = 0.0;  // all hook calls
};

// Reports the plane-C pixels (CV_8U mask of plane C's size; non-screen pixels are
// ignored) that the image taken for `pose` inspected; an empty Mat when the image could
// not be used (e.g. its pose could not be found): PlanCoverage then gives up the part of
// that window within 2W of where it aimed and goes on with the next window (at most
// max_failed_poses times), where an empty mask would stop it for want of gain.
using InspectHook = std::function<cv::Mat(const CoveragePose& pose)>;

// The RoboCam loop on a projected screen; the default hook is InspectedPixels at the
// planned pose with options.inspectable.
CoveragePlan PlanCoverage(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                          const CoverageOptions& options = {}, const InspectHook& inspect = {});

struct GridPlanOptions {
  double spacing_mm = 10.0;  // the paper's 1 cm interval
  // false: every pose looks along -d from d_co above its grid point's surface point (a
  // robot translating over the screen); true: along the surface normal there.
  bool follow_surface_normal = false;

  void Check() const;
};

// §5.3.1 exhaustive search: grid points over the screen's extent on plane C, rows from
// the bottom of the raster to the top, alternating direction (a boustrophedon); a grid
// point off the screen aims at the nearest screen pixel of its cell, a cell without
// screen pixels is skipped. Runs every pose or stops at target_coverage.
CoveragePlan PlanExhaustiveGrid(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                                const CoverageOptions& options = {}, const GridPlanOptions& grid = {},
                                const InspectHook& inspect = {});

struct BlockPlanOptions {
  int blocks = 15;  // equal blocks over the screen's extent: rows x cols = blocks, as square as possible

  void Check() const;
};

// §5.3.1 offline plan: the screen's extent on plane C cut into equal blocks, one pose
// per block at d_co along the surface normal at the block's centre (nearest screen
// pixel when the centre is off the screen), row-major from the top. Runs every pose or
// stops at target_coverage.
CoveragePlan PlanOfflineBlocks(const PlaneC& plane_c, const Raycaster& raycaster, const Camera& camera,
                               const CoverageOptions& options = {}, const BlockPlanOptions& blocks = {},
                               const InspectHook& inspect = {});

}  // namespace cadinspect
