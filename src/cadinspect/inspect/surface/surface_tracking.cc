#include "cadinspect/inspect/surface/surface_tracking.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <deque>
#include <limits>
#include <string>
#include <utility>

#include <opencv2/imgproc.hpp>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/segmentation.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kCountEps = 1e-9;   // lattice counts: (extent - 2 margin) / spacing
constexpr double kInsideEps = 1e-9;  // barycentric tolerance of the inside test (relative)
constexpr double kMarginEps = 1e-6;  // mm: a point exactly at the margin is kept

double Cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return a.x() * b.y() - a.y() * b.x();
}

// The in-plane u axis: the world axis most nearly in the plane (smallest |n . axis|,
// the first on ties), projected and normalised.
Eigen::Vector3d InPlaneAxis(const Eigen::Vector3d& normal) {
  int best = 0;
  for (int k = 1; k < 3; ++k) {
    if (std::abs(normal[k]) < std::abs(normal[best]) - 1e-12) best = k;
  }
  const Eigen::Vector3d axis = Eigen::Vector3d::Unit(best);
  return (axis - axis.dot(normal) * normal).normalized();
}

// Distance from q to the segment a-b.
double SegmentDistance(const Eigen::Vector2d& q, const Eigen::Vector2d& a,
                       const Eigen::Vector2d& b) {
  const Eigen::Vector2d ab = b - a;
  const double length2 = ab.squaredNorm();
  double t = length2 > 0 ? (q - a).dot(ab) / length2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * ab - q).norm();
}

// Number of lattice points spaced `spacing` that fit in `length`; 0 when negative.
int LatticeCount(double length, double spacing) {
  if (length < -kMarginEps) return 0;
  return static_cast<int>(std::floor(std::max(length, 0.0) / spacing + kCountEps)) + 1;
}

}  // namespace

void SurfaceGridOptions::Check() const {
  if (!(spacing_mm > 0 && std::isfinite(spacing_mm))) {
    throw InputError("<options>", "spacing_mm", "expected a finite value > 0");
  }
  if (!(edge_margin_mm >= 0 && std::isfinite(edge_margin_mm))) {
    throw InputError("<options>", "edge_margin_mm", "expected a finite value >= 0");
  }
  if (!(max_angle_deg >= 0 && max_angle_deg <= 180)) {
    throw InputError("<options>", "max_angle_deg", "expected a value in [0, 180] degrees");
  }
  if (!(min_area_mm2 >= 0 && std::isfinite(min_area_mm2))) {
    throw InputError("<options>", "min_area_mm2", "expected a finite value >= 0");
  }
}

void TrackingOptions::Check() const {
  if (!(min_facing_cos >= 0 && min_facing_cos < 1)) {
    throw InputError("<options>", "min_facing_cos", "expected a value in [0, 1)");
  }
  if (!(occlusion_bias_mm > 0 && std::isfinite(occlusion_bias_mm))) {
    throw InputError("<options>", "occlusion_bias_mm", "expected a finite value > 0");
  }
  if (!(border_px >= 0 && border_px <= 20)) throw InputError("<options>", "border_px", "expected 0..20 px");
}

SurfaceGrid MakeSurfaceGrid(const Mesh& part, const SurfaceGridOptions& options) {
  options.Check();
  SurfaceGrid grid;
  grid.spacing_mm = options.spacing_mm;
  if (part.empty()) return grid;

  SegmentationOptions segmentation_options;
  segmentation_options.max_angle_deg = options.max_angle_deg;
  segmentation_options.reference = SegmentationOptions::Reference::kRunningMean;
  segmentation_options.min_region_area_mm2 = 0.0;  // small regions are skipped here
  const SegmentationResult segmentation = SegmentMesh(part, segmentation_options);
  grid.regions = static_cast<int>(segmentation.regions.size());

  const auto& vertices = part.vertices();
  const auto& triangles = part.triangles();
  const auto& face_normals = part.face_normals();
  const double s = options.spacing_mm;
  const double m = options.edge_margin_mm;

  for (int r = 0; r < grid.regions; ++r) {
    const MeshRegion& region = segmentation.regions[r];
    if (region.area_mm2 < options.min_area_mm2 || region.mean_normal.squaredNorm() == 0) {
      ++grid.small_regions;
      continue;
    }
    const Eigen::Vector3d normal = region.mean_normal.normalized();
    // Area-weighted centroid.
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    double area = 0;
    for (int t : region.triangles) {
      const Eigen::Vector3d a = vertices[triangles[t][0]].cast<double>();
      const Eigen::Vector3d b = vertices[triangles[t][1]].cast<double>();
      const Eigen::Vector3d c = vertices[triangles[t][2]].cast<double>();
      const double triangle_area = 0.5 * (b - a).cross(c - a).norm();
      centroid += triangle_area * (a + b + c) / 3.0;
      area += triangle_area;
    }
    if (!(area > 0)) {
      ++grid.small_regions;
      continue;
    }
    centroid /= area;
    const Eigen::Vector3d u = InPlaneAxis(normal);
    const Eigen::Vector3d v = normal.cross(u);
    auto plane = [&](std::uint32_t vertex) {
      const Eigen::Vector3d d = vertices[vertex].cast<double>() - centroid;
      return Eigen::Vector2d(d.dot(u), d.dot(v));
    };

    Eigen::Vector2d low(std::numeric_limits<double>::infinity(),
                        std::numeric_limits<double>::infinity());
    Eigen::Vector2d high = -low;
    // Edges of the region's triangles; those used once are its boundary.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> edges;
    edges.reserve(region.triangles.size() * 3);
    for (int t : region.triangles) {
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = triangles[t][k], b = triangles[t][(k + 1) % 3];
        edges.emplace_back(std::min(a, b), std::max(a, b));
        const Eigen::Vector2d p = plane(a);
        low = low.cwiseMin(p);
        high = high.cwiseMax(p);
      }
    }
    std::sort(edges.begin(), edges.end());
    std::vector<std::array<Eigen::Vector2d, 2>> boundary;
    for (std::size_t e = 0; e < edges.size();) {
      std::size_t next = e + 1;
      while (next < edges.size() && edges[next] == edges[e]) ++next;
      if (next - e == 1) boundary.push_back({plane(edges[e].first), plane(edges[e].second)});
      e = next;
    }

    const Eigen::Vector2d inner = high - low - Eigen::Vector2d::Constant(2 * m);
    const int columns = LatticeCount(inner.x(), s);
    const int rows = LatticeCount(inner.y(), s);
    if (columns == 0 || rows == 0) {
      ++grid.empty_regions;
      continue;
    }
    const double u0 = low.x() + m + (inner.x() - (columns - 1) * s) / 2.0;
    const double v0 = low.y() + m + (inner.y() - (rows - 1) * s) / 2.0;

    // The triangle each lattice point lies in (-1: none), first triangle in index order.
    std::vector<int> triangle_of(static_cast<std::size_t>(columns) * rows, -1);
    for (int t : region.triangles) {
      const Eigen::Vector2d a = plane(triangles[t][0]);
      const Eigen::Vector2d b = plane(triangles[t][1]);
      const Eigen::Vector2d c = plane(triangles[t][2]);
      const double twice_area = Cross2(b - a, c - a);
      if (std::abs(twice_area) < 1e-15) continue;  // edge-on in the plane
      const Eigen::Vector2d lo = a.cwiseMin(b).cwiseMin(c);
      const Eigen::Vector2d hi = a.cwiseMax(b).cwiseMax(c);
      const int i_lo = std::max(0, static_cast<int>(std::ceil((lo.x() - u0) / s - 1e-6)));
      const int i_hi = std::min(columns - 1, static_cast<int>(std::floor((hi.x() - u0) / s + 1e-6)));
      const int j_lo = std::max(0, static_cast<int>(std::ceil((lo.y() - v0) / s - 1e-6)));
      const int j_hi = std::min(rows - 1, static_cast<int>(std::floor((hi.y() - v0) / s + 1e-6)));
      for (int j = j_lo; j <= j_hi; ++j) {
        for (int i = i_lo; i <= i_hi; ++i) {
          int& slot = triangle_of[static_cast<std::size_t>(j) * columns + i];
          if (slot >= 0) continue;
          const Eigen::Vector2d q(u0 + i * s, v0 + j * s);
          const double wa = Cross2(b - q, c - q) / twice_area;
          const double wb = Cross2(c - q, a - q) / twice_area;
          const double wc = 1.0 - wa - wb;
          if (wa >= -kInsideEps && wb >= -kInsideEps && wc >= -kInsideEps) slot = t;
        }
      }
    }

    GridSurface surface;
    surface.region = r;
    surface.normal = normal;
    surface.u = u;
    surface.v = v;
    surface.origin = centroid + u0 * u + v0 * v;
    surface.area_mm2 = region.area_mm2;
    surface.columns = columns;
    surface.rows = rows;
    surface.first_point = static_cast<int>(grid.points.size());
    const int surface_index = static_cast<int>(grid.surfaces.size());
    for (int j = 0; j < rows; ++j) {
      for (int i = 0; i < columns; ++i) {
        const int t = triangle_of[static_cast<std::size_t>(j) * columns + i];
        if (t < 0) continue;
        const Eigen::Vector2d q(u0 + i * s, v0 + j * s);
        bool keep = true;
        for (const auto& segment : boundary) {
          if (SegmentDistance(q, segment[0], segment[1]) < m - kMarginEps) {
            keep = false;
            break;
          }
        }
        if (!keep) continue;
        GridPoint point;
        point.surface = surface_index;
        point.i = i;
        point.j = j;
        const Eigen::Vector3d in_plane = surface.origin + (i * s) * u + (j * s) * v;
        const Eigen::Vector3d face_normal = face_normals[t].cast<double>().normalized();
        const Eigen::Vector3d corner = vertices[triangles[t][0]].cast<double>();
        const double along = normal.dot(face_normal);
        point.point_in_part =
            along > 1e-6 ? in_plane + normal * ((corner - in_plane).dot(face_normal) / along)
                         : in_plane;
        point.normal_in_part = face_normal;
        grid.points.push_back(point);
      }
    }
    surface.point_count = static_cast<int>(grid.points.size()) - surface.first_point;
    if (surface.point_count == 0) {
      ++grid.empty_regions;
      continue;
    }
    grid.surfaces.push_back(surface);
  }
  grid.surface_of_triangle.assign(part.triangles().size(), -1);
  std::vector<int> surface_of_region(segmentation.regions.size(), -1);
  for (std::size_t k = 0; k < grid.surfaces.size(); ++k)
    surface_of_region[static_cast<std::size_t>(grid.surfaces[k].region)] = static_cast<int>(k);
  for (std::size_t t = 0; t < grid.surface_of_triangle.size() && t < segmentation.region_of_triangle.size(); ++t) {
    const int region = segmentation.region_of_triangle[t];
    if (region >= 0) grid.surface_of_triangle[t] = surface_of_region[static_cast<std::size_t>(region)];
  }
  return grid;
}

// ---------------------------------------------------------------------------------

TransitionTracker::TransitionTracker(const SurfaceGrid& grid, const Mesh& part,
                                     const Camera& camera, int frames,
                                     const TrackingOptions& options)
    : camera_(camera), options_(options) {
  options.Check();
  if (frames < 1) throw InputError("<tracking>", "frames", "expected at least one frame");
  if (!camera.valid()) throw InputError("<tracking>", "camera", "expected a valid camera");
  if (part.empty()) throw InputError("<tracking>", "part", "expected a non-empty mesh");
  points_.reserve(grid.points.size());
  for (const GridPoint& point : grid.points) {
    CADINSPECT_CHECK(point.surface >= 0 && point.surface < static_cast<int>(grid.surfaces.size()));
    const GridSurface& surface = grid.surfaces[point.surface];
    points_.push_back({point.point_in_part, point.normal_in_part,
                       0.5 * grid.spacing_mm * surface.u, 0.5 * grid.spacing_mm * surface.v, point.surface});
  }
  if (options.border_px > 0) {
    if (grid.surface_of_triangle.size() != part.triangles().size())
      throw InputError("<tracking>", "grid", "expected the grid of this part (one surface per triangle)");
    surface_of_triangle_ = grid.surface_of_triangle;
  }
  Assembly assembly;
  assembly.name = "tracked_part";
  Part tracked;
  tracked.name = "part";
  tracked.mesh = std::make_shared<const Mesh>(part);
  tracked.world_from_part = Rigid3::Identity();
  tracked.inspect = true;
  assembly.AddPart(std::move(tracked));
  raycaster_ = std::make_unique<Raycaster>(assembly);
  const int count = static_cast<int>(points_.size());
  transitions_ = cv::Mat(count, frames, CV_32F, cv::Scalar(std::numeric_limits<float>::quiet_NaN()));
  occluded_ = cv::Mat::zeros(count, frames, CV_8U);
  added_.assign(frames, 0);
}

TransitionTracker::~TransitionTracker() = default;

namespace {

// What a point projects to in one frame.
struct Projected {
  std::array<Eigen::Vector2d, 4> corners;  // of its cell, in order around it
  Eigen::Vector2d centre;
};

// The maximum over the pixels whose centres fall inside the projected cell (and the
// pixel nearest its centre). With `interior` (CV_32S, the surface a pixel lies well
// inside, -1 elsewhere), only the pixels of `surface` there count: NaN when none does.
template <typename T>
float CellMax(const cv::Mat& image, const Projected& projected, const cv::Mat& interior, int surface) {
  const int width = image.cols, height = image.rows;
  const auto& c = projected.corners;
  double signed_area = 0;
  for (int k = 0; k < 4; ++k) signed_area += Cross2(c[k], c[(k + 1) % 4]);
  const double orientation = signed_area >= 0 ? 1.0 : -1.0;
  Eigen::Vector2d lo = c[0], hi = c[0];
  for (int k = 1; k < 4; ++k) {
    lo = lo.cwiseMin(c[k]);
    hi = hi.cwiseMax(c[k]);
  }
  const int x_lo = std::max(0, static_cast<int>(std::ceil(lo.x())));
  const int x_hi = std::min(width - 1, static_cast<int>(std::floor(hi.x())));
  const int y_lo = std::max(0, static_cast<int>(std::ceil(lo.y())));
  const int y_hi = std::min(height - 1, static_cast<int>(std::floor(hi.y())));
  // Edge k: points q with orientation * cross(c[k+1] - c[k], q - c[k]) >= 0 are inside;
  // written as a * x + b * y + d >= 0.
  std::array<Eigen::Vector3d, 4> lines;
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d e = c[(k + 1) % 4] - c[k];
    const double a = -orientation * e.y(), b = orientation * e.x();
    const double tolerance = 1e-9 * (std::abs(a) + std::abs(b)) + 1e-12;
    lines[k] = Eigen::Vector3d(a, b, -(a * c[k].x() + b * c[k].y()) + tolerance);
  }
  const int nearest_x = std::clamp(static_cast<int>(std::lround(projected.centre.x())), 0, width - 1);
  const int nearest_y = std::clamp(static_cast<int>(std::lround(projected.centre.y())), 0, height - 1);
  const bool banded = !interior.empty();
  float best = banded ? -std::numeric_limits<float>::infinity() : static_cast<float>(image.ptr<T>(nearest_y)[nearest_x]);
  if (banded && interior.ptr<int>(nearest_y)[nearest_x] == surface)
    best = static_cast<float>(image.ptr<T>(nearest_y)[nearest_x]);
  for (int y = y_lo; y <= y_hi; ++y) {
    const T* row = image.ptr<T>(y);
    const int* label = banded ? interior.ptr<int>(y) : nullptr;
    for (int x = x_lo; x <= x_hi; ++x) {
      if (banded && label[x] != surface) continue;
      bool inside = true;
      for (const Eigen::Vector3d& line : lines) {
        if (line.x() * x + line.y() * y + line.z() < 0) {
          inside = false;
          break;
        }
      }
      if (inside) best = std::max(best, static_cast<float>(row[x]));
    }
  }
  return std::isfinite(best) ? best : std::numeric_limits<float>::quiet_NaN();
}

// Per pixel, the surface it lies inside with at least `radius` pixels of the same
// surface all round (a disc), or -1: the part rendered at the pose (triangle ids mapped
// to surfaces); a pixel is inside when the smallest and the largest label over its disc
// are its own (one erosion and one dilation of the label image, whatever the number of
// surfaces). Outside the image counts as another surface (the cell may not be whole there).
cv::Mat InteriorSurfaces(const Raycaster& raycaster, const Camera& camera, const Rigid3& cam_from_part,
                         const std::vector<int>& surface_of_triangle, double radius) {
  RenderOptions render;
  render.depth = render.part_id = render.normal = render.shaded = false;
  const cv::Mat triangles = Render(raycaster, camera, cam_from_part, render).triangle_id;
  cv::Mat labels(triangles.size(), CV_32F, cv::Scalar(-1));  // small integers, exact in float
  for (int y = 0; y < triangles.rows; ++y) {
    const int* t = triangles.ptr<int>(y);
    float* out = labels.ptr<float>(y);
    for (int x = 0; x < triangles.cols; ++x)
      if (t[x] >= 0 && t[x] < static_cast<int>(surface_of_triangle.size()))
        out[x] = static_cast<float>(surface_of_triangle[static_cast<std::size_t>(t[x])]);
  }
  const int r = static_cast<int>(std::floor(radius));
  cv::Mat disc(2 * r + 1, 2 * r + 1, CV_8U, cv::Scalar(0));
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx)
      if (dx * dx + dy * dy <= radius * radius) disc.at<std::uint8_t>(dy + r, dx + r) = 1;
  cv::Mat low, high;
  cv::erode(labels, low, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(-2));
  cv::dilate(labels, high, disc, cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, cv::Scalar(-2));
  cv::Mat interior(triangles.size(), CV_32S, cv::Scalar(-1));
  for (int y = 0; y < labels.rows; ++y) {
    const float *l = labels.ptr<float>(y), *lo = low.ptr<float>(y), *hi = high.ptr<float>(y);
    int* out = interior.ptr<int>(y);
    for (int x = 0; x < labels.cols; ++x)
      if (l[x] >= 0 && lo[x] == l[x] && hi[x] == l[x]) out[x] = static_cast<int>(l[x]);
  }
  return interior;
}

}  // namespace

void TransitionTracker::AddFrame(int frame, const cv::Mat& image, const Rigid3& cam_from_part) {
  if (frame < 0 || frame >= transitions_.cols) {
    throw InputError("<tracking>", "frame",
                     "expected a frame index in [0, " + std::to_string(transitions_.cols) + ")");
  }
  if (image.empty() || image.channels() != 1 ||
      (image.depth() != CV_8U && image.depth() != CV_32F) || image.cols != camera_.width() ||
      image.rows != camera_.height()) {
    throw InputError("<tracking>", "image",
                     "expected a CV_8UC1 or CV_32FC1 grey image of the camera's size " +
                         std::to_string(camera_.width()) + " x " +
                         std::to_string(camera_.height()));
  }
  const int count = static_cast<int>(points_.size());
  const Eigen::Matrix3d& rotation = cam_from_part.rotation();
  const bool telecentric = camera_.model() == CameraModel::kTelecentric;
  // Telecentric: the camera looks along its +z, so it lies along -z (part frame).
  const Eigen::Vector3d to_camera_axis = -rotation.row(2).transpose();
  const Eigen::Vector3d camera_centre = -(rotation.transpose() * cam_from_part.translation());

  std::vector<Projected> projected(count);
  std::vector<std::uint8_t> candidate(count, 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, count, 256), [&](const tbb::blocked_range<int>& range) {
    for (int p = range.begin(); p < range.end(); ++p) {
      const TrackedPoint& point = points_[p];
      transitions_.at<float>(p, frame) = std::numeric_limits<float>::quiet_NaN();
      occluded_.at<std::uint8_t>(p, frame) = 0;
      const Eigen::Vector3d to_camera =
          telecentric ? to_camera_axis : (camera_centre - point.point).normalized();
      if (!(point.normal.dot(to_camera) > options_.min_facing_cos)) continue;
      Projected& out = projected[p];
      if (!camera_.Project(cam_from_part * point.point, &out.centre)) continue;
      const std::array<Eigen::Vector3d, 4> corners = {
          point.point - point.half_u - point.half_v, point.point + point.half_u - point.half_v,
          point.point + point.half_u + point.half_v, point.point - point.half_u + point.half_v};
      bool inside = camera_.IsInside(out.centre);
      for (int k = 0; k < 4 && inside; ++k) {
        inside = camera_.Project(cam_from_part * corners[k], &out.corners[k]) &&
                 camera_.IsInside(out.corners[k]);
      }
      if (inside) candidate[p] = 1;
    }
  });

  // One ray from the point, and with whole_cell_visible one from each cell corner.
  const int rays_per_point = options_.whole_cell_visible ? 5 : 1;
  std::vector<int> candidates;
  std::vector<Ray3> rays;
  for (int p = 0; p < count; ++p) {
    if (!candidate[p]) continue;
    const TrackedPoint& point = points_[p];
    candidates.push_back(p);
    for (int r = 0; r < rays_per_point; ++r) {
      const Eigen::Vector3d at = r == 0 ? point.point
                                        : point.point + ((r & 1) ? 1.0 : -1.0) * point.half_u +
                                              ((r & 2) ? 1.0 : -1.0) * point.half_v;
      const Eigen::Vector3d origin = at + options_.occlusion_bias_mm * point.normal;
      const Eigen::Vector3d direction =
          telecentric ? to_camera_axis : (camera_centre - origin).normalized();
      rays.push_back({origin, direction});
    }
  }
  const std::vector<std::uint8_t> ray_blocked = raycaster_->Occluded(rays);
  std::vector<std::uint8_t> blocked(candidates.size(), 0);
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    for (int r = 0; r < rays_per_point; ++r) blocked[k] |= ray_blocked[k * rays_per_point + r];
  }

  const bool is_float = image.depth() == CV_32F;
  const cv::Mat interior = options_.border_px > 0
                               ? InteriorSurfaces(*raycaster_, camera_, cam_from_part, surface_of_triangle_, options_.border_px)
                               : cv::Mat();
  tbb::parallel_for(tbb::blocked_range<int>(0, static_cast<int>(candidates.size()), 64),
                    [&](const tbb::blocked_range<int>& range) {
                      for (int k = range.begin(); k < range.end(); ++k) {
                        const int p = candidates[k];
                        if (blocked[k]) {
                          occluded_.at<std::uint8_t>(p, frame) = 1;
                          continue;
                        }
                        const int surface = points_[p].surface;
                        transitions_.at<float>(p, frame) =
                            is_float ? CellMax<float>(image, projected[p], interior, surface)
                                     : CellMax<std::uint8_t>(image, projected[p], interior, surface);
                      }
                    });
  if (!added_[frame]) {
    added_[frame] = 1;
    ++frames_added_;
  }
}

// ---------------------------------------------------------------------------------

std::vector<PointCluster> ClusterPoints(const SurfaceGrid& grid,
                                        const std::vector<std::uint8_t>& flagged, int min_points,
                                        int* dropped_clusters) {
  if (flagged.size() != grid.points.size()) {
    throw InputError("<clusters>", "flagged",
                     "expected one flag per grid point (" + std::to_string(grid.points.size()) +
                         "), got " + std::to_string(flagged.size()));
  }
  if (min_points < 1) throw InputError("<clusters>", "min_points", "expected >= 1");
  int dropped = 0;
  std::vector<PointCluster> clusters;
  std::vector<std::uint8_t> seen(flagged.size(), 0);
  // Per surface, the point at each lattice position (-1: none); built on demand.
  std::vector<int> lattice;
  int lattice_surface = -1;
  for (std::size_t start = 0; start < flagged.size(); ++start) {
    if (!flagged[start] || seen[start]) continue;
    const int surface_index = grid.points[start].surface;
    const GridSurface& surface = grid.surfaces.at(surface_index);
    if (lattice_surface != surface_index) {
      lattice.assign(static_cast<std::size_t>(surface.columns) * surface.rows, -1);
      for (int p = surface.first_point; p < surface.first_point + surface.point_count; ++p) {
        lattice[static_cast<std::size_t>(grid.points[p].j) * surface.columns + grid.points[p].i] = p;
      }
      lattice_surface = surface_index;
    }
    PointCluster cluster;
    cluster.surface = surface_index;
    std::deque<int> queue = {static_cast<int>(start)};
    seen[start] = 1;
    while (!queue.empty()) {
      const int p = queue.front();
      queue.pop_front();
      cluster.points.push_back(p);
      for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
          const int i = grid.points[p].i + di, j = grid.points[p].j + dj;
          if ((di == 0 && dj == 0) || i < 0 || j < 0 || i >= surface.columns || j >= surface.rows) {
            continue;
          }
          const int q = lattice[static_cast<std::size_t>(j) * surface.columns + i];
          if (q >= 0 && flagged[q] && !seen[q]) {
            seen[q] = 1;
            queue.push_back(q);
          }
        }
      }
    }
    if (static_cast<int>(cluster.points.size()) < min_points) {
      ++dropped;
      continue;
    }
    std::sort(cluster.points.begin(), cluster.points.end());
    const double n = static_cast<double>(cluster.points.size());
    std::vector<cv::Point> lattice_points;
    lattice_points.reserve(cluster.points.size());
    for (int p : cluster.points) {
      cluster.centroid_in_part += grid.points[p].point_in_part / n;
      lattice_points.emplace_back(grid.points[p].i, grid.points[p].j);
    }
    cluster.area_mm2 = n * grid.spacing_mm * grid.spacing_mm;
    std::vector<cv::Point> hull;
    cv::convexHull(lattice_points, hull);
    double longest2 = 0;
    for (std::size_t a = 0; a < hull.size(); ++a) {
      for (std::size_t b = a + 1; b < hull.size(); ++b) {
        const double dx = hull[a].x - hull[b].x, dy = hull[a].y - hull[b].y;
        longest2 = std::max(longest2, dx * dx + dy * dy);
      }
    }
    cluster.length_mm = (std::sqrt(longest2) + 1.0) * grid.spacing_mm;
    clusters.push_back(std::move(cluster));
  }
  if (dropped_clusters != nullptr) *dropped_clusters = dropped;
  return clusters;
}

std::vector<PointCluster> KeepPeakedClusters(std::vector<PointCluster> clusters, const std::vector<double>& strength,
                                             double min_peak, int* weak_clusters) {
  int weak = 0;
  std::vector<PointCluster> kept;
  for (PointCluster& cluster : clusters) {
    double peak = -std::numeric_limits<double>::infinity();
    for (int p : cluster.points) {
      if (p < 0 || static_cast<std::size_t>(p) >= strength.size()) {
        throw InputError("<clusters>", "strength",
                         "expected a value for grid point " + std::to_string(p) + ", got " +
                             std::to_string(strength.size()) + " values");
      }
      if (std::isfinite(strength[p])) peak = std::max(peak, strength[p]);
    }
    if (peak >= min_peak) {
      kept.push_back(std::move(cluster));
    } else {
      ++weak;
    }
  }
  if (weak_clusters != nullptr) *weak_clusters = weak;
  return kept;
}

}  // namespace cadinspect
