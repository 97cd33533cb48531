// Surface point tracking on a turntable (paper 002, "System Overview" and "Surface Point
// Tracking"): the part's flat surfaces are covered with grid points every 0.6 mm; as the
// part turns under a fixed camera each grid point is followed through the image sequence
// and its pixel value transition recorded: per frame, the maximum pixel value over its
// lattice cell ("maximum pixel values in minimum lattices composed of these grid
// points"), or NaN where the point is not seen.
//
// Grid (MakeSurfaceGrid). The part mesh is segmented into regions of nearly equal
// normals (geometry/segmentation.h, SegmentMesh with a small angle); each region of
// enough area is one surface with a plane (its area-weighted mean normal through its
// area-weighted centroid) and an in-plane orthonormal basis: u is the world axis (x, y,
// z, the first on ties) most nearly in the plane, projected onto it and normalised, and
// v = normal x u. The lattice is centred in the region's (u, v) bounding box shrunk by the
// edge margin: along u, n_u = floor((extent_u - 2 margin) / spacing) + 1 columns spaced
// `spacing_mm` apart and centred in that box (so a rectangle keeps exactly n_u x n_v
// points); likewise along v. A lattice point is kept when it lies inside one of the
// region's triangles (seen along the normal) and at least `edge_margin_mm` from the
// region's boundary (its edges used by one of its triangles only): points at an edge
// would mix the pixels of two faces. A kept point is moved along the normal onto the
// triangle it lies in and takes that triangle's outward face normal (for a planar
// region: the plane and the region's normal).
//
// Tracking (TransitionTracker). Frame by frame, a grid point is visible when
//  - its outward normal faces the camera: cos(normal, direction to the camera) >
//    min_facing_cos (grazing views are not used). The direction to the camera is the
//    camera's -z axis in the part frame for a telecentric camera and towards the
//    camera centre for a pinhole one;
//  - its lattice cell (the square of side spacing centred on it in its surface plane)
//    projects inside the image: all four corners (Camera::Project, Camera::IsInside);
//  - a ray from the point, lifted by occlusion_bias_mm along its normal, towards the
//    camera hits nothing of the part (render/raycaster.h Raycaster::Occluded; one call
//    per frame for all candidate points).
// Its value is then the maximum of the image over the pixels whose centres fall inside
// the projected cell (a convex quadrilateral; pixels on its edges count), and at least
// the pixel nearest to the projected point. With the border band (border_px > 0, the
// default; issue 21) only those of the pixels that lie border_px inside the point's own
// surface in the part rendered at the frame's pose count, and a cell left with none is
// not seen in that frame: pixels along an edge mix the next face's light (pixel area,
// blur, pose error) and the paper's max took it. Points are processed in parallel (oneTBB);
// each writes only its own entries, so the result does not depend on the thread count.
//
// Clustering (ClusterPoints): connected components of flagged points on one surface,
// 8-neighbourhood in the lattice coordinates (i, j).
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <memory>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/mesh.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

class Raycaster;

struct SurfaceGridOptions {
  double spacing_mm = 0.6;        // grid point interval along u and v (the paper's 0.6 mm)
  double edge_margin_mm = 0.3;    // kept points are at least this far from the surface's
                                  // boundary (half the default spacing); >= 0
  double max_angle_deg = 5.0;     // SegmentMesh's max_angle_deg: a surface's faces are
                                  // within this angle of its mean normal
  double min_area_mm2 = 2.0;      // regions with less area are not surfaces (fillets,
                                  // chamfers, slivers)

  void Check() const;  // InputError("<options>", field, ...)
};

// One grid point: the lattice point (i, j) of its surface.
struct GridPoint {
  int surface = -1;  // index into SurfaceGrid::surfaces
  int i = 0;         // lattice column (along the surface's u), 0..columns-1
  int j = 0;         // lattice row (along v), 0..rows-1
  Eigen::Vector3d point_in_part = Eigen::Vector3d::Zero();   // on the part's surface, mm
  Eigen::Vector3d normal_in_part = Eigen::Vector3d::Zero();  // outward unit normal
};

// One flat surface: a region of the segmentation with at least one grid point.
struct GridSurface {
  int region = -1;  // region id in the segmentation (SegmentationResult::regions)
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // outward unit normal of the plane
  // The lattice point (0, 0) in the plane; point (i, j) is
  // origin + i * spacing * u + j * spacing * v (then moved onto its triangle).
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d u = Eigen::Vector3d::UnitX();  // in-plane unit axis of the columns
  Eigen::Vector3d v = Eigen::Vector3d::UnitY();  // normal x u, axis of the rows
  double area_mm2 = 0;  // area of the region's triangles
  int columns = 0;      // lattice size along u (not all lattice points are kept)
  int rows = 0;         // lattice size along v
  int first_point = 0;  // its points are SurfaceGrid::points[first_point ..
  int point_count = 0;  //   first_point + point_count), by rows j then columns i
};

struct SurfaceGrid {
  double spacing_mm = 0;
  std::vector<GridSurface> surfaces;  // in the segmentation's region order
  std::vector<GridPoint> points;      // grouped by surface
  std::vector<int> surface_of_triangle;  // per part triangle: its surface, -1 for none
  int regions = 0;                    // regions found by the segmentation
  int small_regions = 0;              // below min_area_mm2, not surfaces
  int empty_regions = 0;              // large enough but no point kept (too narrow)
};

// Throws InputError("<options>", ...) for bad options. A part with no surface gives an
// empty grid.
SurfaceGrid MakeSurfaceGrid(const Mesh& part, const SurfaceGridOptions& options = {});

struct TrackingOptions {
  double min_facing_cos = 0.15;     // visible only when cos(normal, to camera) exceeds
                                    // this; in [0, 1)
  double occlusion_bias_mm = 0.01;  // occlusion rays start this far above the surface; > 0
  bool whole_cell_visible = true;   // also the cell's four corners must be unoccluded (else
                                    // its max can take the occluder's pixels at a shadow's edge)
  // Border band (issue 21): the part is rendered at each frame's pose (triangle ids), and
  // a cell takes only the pixels whose centre has its own surface within this radius
  // all round: pixels whose footprint, blur or pose error reaches another face, the
  // table or the background are left out. A frame where none of the cell's pixels
  // remain leaves the point unseen there (NaN). 0: the paper's cell, every pixel
  // whose centre falls inside it. The default 2 px covers half a pixel of integration,
  // about a pixel of lens blur or a renderer's pixel filter, and the pose's uncertainty
  // (0.05 mm, 0.6 px at 12 px/mm); docs/TURNTABLE.md, "Borders".
  double border_px = 2.0;

  void Check() const;  // InputError("<options>", field, ...)
};

// Pixel value transitions of a grid's points over a sequence of frames, filled one frame
// at a time (a sequence is never held in memory). Not copyable (owns a ray caster).
class TransitionTracker {
 public:
  // The grid of `part` (MakeSurfaceGrid), the camera of every frame, the number of
  // frames. Copies what it needs of the grid. InputError("<options>", ...) for bad
  // options, InputError("<tracking>", "frames", ...) for frames < 1 and
  // InputError("<tracking>", "camera", ...) for an invalid camera.
  TransitionTracker(const SurfaceGrid& grid, const Mesh& part, const Camera& camera, int frames,
                    const TrackingOptions& options = {});
  ~TransitionTracker();
  TransitionTracker(const TransitionTracker&) = delete;
  TransitionTracker& operator=(const TransitionTracker&) = delete;

  // Samples every point in `image` (CV_8UC1 or CV_32FC1 grey of the camera's size) seen
  // with the part at cam_from_part; fills column `frame` of transitions() (a frame added
  // again is overwritten). InputError("<tracking>", "frame" / "image", ...) otherwise.
  void AddFrame(int frame, const cv::Mat& image, const Rigid3& cam_from_part);

  // CV_32F, points x frames: row p is point p's transition; NaN where not visible or
  // not yet added.
  const cv::Mat& transitions() const { return transitions_; }
  // CV_8U, points x frames: 1 where the point was facing the camera and inside the image
  // but occluded by the part (diagnostics; NaN in transitions()).
  const cv::Mat& occluded() const { return occluded_; }
  int point_count() const { return static_cast<int>(points_.size()); }
  int frame_count() const { return transitions_.cols; }
  int frames_added() const { return frames_added_; }  // distinct frames added so far

 private:
  struct TrackedPoint {
    Eigen::Vector3d point;
    Eigen::Vector3d normal;
    Eigen::Vector3d half_u;  // spacing / 2 along the surface's u
    Eigen::Vector3d half_v;
    int surface = -1;
  };

  Camera camera_;
  TrackingOptions options_;
  std::vector<TrackedPoint> points_;
  std::unique_ptr<Raycaster> raycaster_;
  std::vector<int> surface_of_triangle_;
  cv::Mat transitions_;
  cv::Mat occluded_;
  std::vector<std::uint8_t> added_;
  int frames_added_ = 0;
};

// A connected group of flagged grid points on one surface.
struct PointCluster {
  std::vector<int> points;  // grid point indices, ascending
  int surface = -1;
  Eigen::Vector3d centroid_in_part = Eigen::Vector3d::Zero();  // mean of its points
  double area_mm2 = 0;    // points * spacing^2
  double length_mm = 0;   // largest distance between two of its points + one spacing
                          // (the extent of their cells); spacing for a single point
};

// Connected components of the flagged points (flagged[p] != 0) of each surface,
// 8-neighbourhood in (i, j); components with fewer than min_points points are dropped and
// counted in *dropped_clusters (when not null). Ordered by their lowest point index.
// InputError("<clusters>", "flagged", ...) unless there is one flag per grid point,
// InputError("<clusters>", "min_points", ...) for min_points < 1.
std::vector<PointCluster> ClusterPoints(const SurfaceGrid& grid,
                                        const std::vector<std::uint8_t>& flagged, int min_points,
                                        int* dropped_clusters = nullptr);

// Hysteresis on clusters (issue 21): the clusters holding a point whose strength (e.g. its
// distance over its surface's lambda, the threshold that flagged it) reaches min_peak;
// the others are counted in *weak_clusters (when not null). With flags at strength > 1
// and min_peak > 1, a defect needs one point well above the threshold, and its rim points
// still join it above the threshold alone; min_peak <= 1 then keeps every cluster (the
// paper's rule). A cluster's NaN strengths are ignored.
// InputError("<clusters>", "strength", ...) unless there is one value per grid point.
std::vector<PointCluster> KeepPeakedClusters(std::vector<PointCluster> clusters, const std::vector<double>& strength,
                                             double min_peak, int* weak_clusters = nullptr);

}  // namespace cadinspect
