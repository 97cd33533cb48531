// Surface grid, point tracking and clustering on the simulated turntable's part
// (sim/turntable.h, an L-profile block) under the turntable scene's telecentric camera
// (800 x 600, 16 px/mm, looking down at 35 degrees from the vertical at (0, 0, 5)).
// Golden values are analytic: lattice counts of the part's rectangular and L-shaped
// faces, the step's shadow on the base top, the facing condition over a turn; pixel
// values are checked against OpenCV's cv::pointPolygonTest on the projected cells, and
// visibility against rays cast from the camera's side (Raycaster::Cast).
#include "cadinspect/inspect/surface/surface_tracking.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <iostream>
#include <limits>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/turntable.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kWidth = 800;
constexpr int kHeight = 600;
constexpr double kF = 16.0;  // px/mm

Camera TurntableCamera() { return Camera::Telecentric(kWidth, kHeight, kF, kF, 399.5, 299.5); }

Eigen::Vector3d Eye() { return {0.0, -100.0 * std::sin(35 * kDeg), 100.0 * std::cos(35 * kDeg)}; }
Eigen::Vector3d Target() { return {0.0, 0.0, 5.0}; }

Rigid3 CamFromTable() { return Rigid3::LookAt(Eye(), Target(), Eigen::Vector3d::UnitZ()); }

Rigid3 TableFromPart(double angle_deg) {
  return Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), angle_deg * kDeg);
}

Rigid3 CamFromPart(double angle_deg) { return CamFromTable() * TableFromPart(angle_deg); }

// The direction towards the (telecentric) camera in the part frame at a table angle.
Eigen::Vector3d ToCameraInPart(double angle_deg) {
  return TableFromPart(angle_deg).Inverse().Rotate((Eye() - Target()).normalized());
}

const Mesh& TurntablePart() {
  static const Mesh part = MakeTurntablePart();
  return part;
}

const SurfaceGrid& DefaultGrid() {
  static const SurfaceGrid grid = MakeSurfaceGrid(TurntablePart());
  return grid;
}

// The surface with this outward normal whose plane is normal . x = offset; -1 if none.
int FindSurface(const SurfaceGrid& grid, const Eigen::Vector3d& normal, double offset) {
  for (int s = 0; s < static_cast<int>(grid.surfaces.size()); ++s) {
    const GridSurface& surface = grid.surfaces[s];
    if (surface.normal.dot(normal) > 1 - 1e-9 &&
        std::abs(surface.origin.dot(normal) - offset) < 1e-4) {
      return s;
    }
  }
  return -1;
}

std::unique_ptr<Raycaster> PartRaycaster() {
  Assembly assembly;
  assembly.name = "turntable";
  Part part;
  part.name = "part";
  part.mesh = std::make_shared<const Mesh>(TurntablePart());
  assembly.AddPart(std::move(part));
  return std::make_unique<Raycaster>(assembly);
}

// --- grid -----------------------------------------------------------------------

// Points of a centred lattice with the margin: floor((L - 2 m) / s) + 1.
int LatticeCount(double length, double spacing, double margin) {
  return static_cast<int>(std::floor((length - 2 * margin) / spacing + 1e-9)) + 1;
}

TEST(SurfaceGrid, CountsOfTheTurntablePartsFaces) {
  const SurfaceGrid& grid = DefaultGrid();
  EXPECT_DOUBLE_EQ(grid.spacing_mm, 0.6);
  ASSERT_EQ(grid.surfaces.size(), 8u) << "bottom, base top, step top, riser, 4 sides";
  const double s = 0.6, m = 0.3;
  struct Face {
    const char* name;
    Eigen::Vector3d normal;
    double offset;
    int expected;
  };
  // Lattice sizes: base top 16 x 18, step top 14 x 18, riser 18 x 6, +x side 18 x 8,
  // -x side 18 x 14, bottom 30 x 18. The y sides are L-shaped (30 x 8 below z = 8 and
  // 14 x 6 above it on x < -1): a 50 x 23 lattice at x = -14.7 + 0.6 k, z = 0.4 + 0.6 l;
  // kept: z <= 7.7 (13 rows of 50) and, above, x <= -1.3 (10 rows of 23) = 880.
  const std::vector<Face> faces = {
      {"base top", Eigen::Vector3d::UnitZ(), 8.0, LatticeCount(16, s, m) * LatticeCount(18, s, m)},
      {"step top", Eigen::Vector3d::UnitZ(), 14.0, LatticeCount(14, s, m) * LatticeCount(18, s, m)},
      {"riser", Eigen::Vector3d::UnitX(), -1.0, LatticeCount(18, s, m) * LatticeCount(6, s, m)},
      {"+x side", Eigen::Vector3d::UnitX(), 15.0, LatticeCount(18, s, m) * LatticeCount(8, s, m)},
      {"-x side", -Eigen::Vector3d::UnitX(), 15.0, LatticeCount(18, s, m) * LatticeCount(14, s, m)},
      {"bottom", -Eigen::Vector3d::UnitZ(), 0.0, LatticeCount(30, s, m) * LatticeCount(18, s, m)},
      {"+y side", Eigen::Vector3d::UnitY(), 9.0, 13 * 50 + 10 * 23},
      {"-y side", -Eigen::Vector3d::UnitY(), 9.0, 13 * 50 + 10 * 23},
  };
  int total = 0;
  for (const Face& face : faces) {
    const int index = FindSurface(grid, face.normal, face.offset);
    ASSERT_GE(index, 0) << face.name;
    const GridSurface& surface = grid.surfaces[index];
    EXPECT_EQ(surface.point_count, face.expected) << face.name;
    total += face.expected;
    std::cout << "[ figures  ] " << face.name << ": " << surface.point_count << " points ("
              << surface.columns << " x " << surface.rows << " lattice), "
              << surface.area_mm2 << " mm^2\n";
  }
  EXPECT_EQ(static_cast<int>(grid.points.size()), total);
  EXPECT_EQ(faces[0].expected, 26 * 30);  // the formula, spelled out for the base top

  // Base top: 26 x 30, on z = 8, inside x in [-1, 15], y in [-9, 9] by the margin.
  const GridSurface& top = grid.surfaces[FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0)];
  EXPECT_EQ(top.columns, 26);
  EXPECT_EQ(top.rows, 30);
  EXPECT_NEAR(top.area_mm2, 16.0 * 18.0, 1e-3);
  EXPECT_NEAR(std::abs(top.u.dot(Eigen::Vector3d::UnitX())), 1.0, 1e-12);
  EXPECT_NEAR(top.normal.dot(top.u.cross(top.v)), 1.0, 1e-12);
  for (int p = top.first_point; p < top.first_point + top.point_count; ++p) {
    const GridPoint& point = grid.points[p];
    EXPECT_EQ(point.surface, FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0));
    EXPECT_NEAR(point.point_in_part.z(), 8.0, 1e-5);
    EXPECT_GE(point.point_in_part.x(), -1.0 + m - 1e-5);
    EXPECT_LE(point.point_in_part.x(), 15.0 - m + 1e-5);
    EXPECT_GE(point.point_in_part.y(), -9.0 + m - 1e-5);
    EXPECT_LE(point.point_in_part.y(), 9.0 - m + 1e-5);
    EXPECT_NEAR((point.normal_in_part - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-6);
    const Eigen::Vector3d lattice = top.origin + point.i * s * top.u + point.j * s * top.v;
    EXPECT_NEAR((lattice - point.point_in_part).norm(), 0.0, 1e-5);
  }
  // The centred lattice is symmetric about the face's centre (7, 0).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int p = top.first_point; p < top.first_point + top.point_count; ++p) {
    mean += grid.points[p].point_in_part / top.point_count;
  }
  EXPECT_NEAR((mean - Eigen::Vector3d(7.0, 0.0, 8.0)).norm(), 0.0, 1e-5);

  // Every point of every face lies on the part's surface plane of its face.
  for (const GridPoint& point : grid.points) {
    const GridSurface& surface = grid.surfaces[point.surface];
    EXPECT_NEAR((point.point_in_part - surface.origin).dot(surface.normal), 0.0, 1e-5);
    EXPECT_NEAR(point.normal_in_part.dot(surface.normal), 1.0, 1e-6);
  }
}

TEST(SurfaceGrid, OtherSpacingAndMargin) {
  SurfaceGridOptions options;
  options.spacing_mm = 0.7;
  options.edge_margin_mm = 0.35;
  const SurfaceGrid grid = MakeSurfaceGrid(TurntablePart(), options);
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0);
  ASSERT_GE(top, 0);
  EXPECT_EQ(grid.surfaces[top].point_count, 22 * 25);  // floor(15.3/.7)+1, floor(17.3/.7)+1
  // A 2 mm margin: floor((16 - 4) / 0.7) + 1 = 18 by floor((18 - 4) / 0.7) + 1 = 21.
  options.edge_margin_mm = 2.0;
  const SurfaceGrid inner = MakeSurfaceGrid(TurntablePart(), options);
  const int inner_top = FindSurface(inner, Eigen::Vector3d::UnitZ(), 8.0);
  ASSERT_GE(inner_top, 0);
  EXPECT_EQ(inner.surfaces[inner_top].point_count, 18 * 21);
  for (int p = inner.surfaces[inner_top].first_point;
       p < inner.surfaces[inner_top].first_point + inner.surfaces[inner_top].point_count; ++p) {
    EXPECT_GE(inner.points[p].point_in_part.x(), 1.0 - 1e-5);  // 2 mm from the riser
  }
  // Regions below min_area_mm2 are not surfaces: the riser (108 mm^2) goes at 120.
  options = {};
  options.min_area_mm2 = 120.0;
  const SurfaceGrid large = MakeSurfaceGrid(TurntablePart(), options);
  EXPECT_EQ(large.surfaces.size(), 7u);
  EXPECT_EQ(large.small_regions, 1);
  EXPECT_LT(FindSurface(large, Eigen::Vector3d::UnitX(), -1.0), 0);
}

// --- tracking -------------------------------------------------------------------

// The max of `image` over the pixels whose centres lie in the projected cell of a
// point (and the pixel nearest to it), projected by the telecentric formula and tested
// with OpenCV.
float ReferenceCellMax(const cv::Mat& image, const Rigid3& cam_from_part,
                       const GridSurface& surface, const GridPoint& point, double spacing) {
  auto project = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d c = cam_from_part * p;
    return cv::Point2f(static_cast<float>(kF * c.x() + 399.5), static_cast<float>(kF * c.y() + 299.5));
  };
  const double h = spacing / 2;
  const Eigen::Vector3d& p = point.point_in_part;
  std::vector<cv::Point2f> quad = {project(p - h * surface.u - h * surface.v),
                                   project(p + h * surface.u - h * surface.v),
                                   project(p + h * surface.u + h * surface.v),
                                   project(p - h * surface.u + h * surface.v)};
  const cv::Point2f centre = project(p);
  float best = image.at<float>(static_cast<int>(std::lround(centre.y)),
                               static_cast<int>(std::lround(centre.x)));
  const cv::Rect box = cv::boundingRect(quad);
  for (int y = box.y - 1; y <= box.y + box.height + 1; ++y) {
    for (int x = box.x - 1; x <= box.x + box.width + 1; ++x) {
      if (x < 0 || y < 0 || x >= image.cols || y >= image.rows) continue;
      if (cv::pointPolygonTest(quad, cv::Point2f(static_cast<float>(x), static_cast<float>(y)),
                               false) >= 0) {
        best = std::max(best, image.at<float>(y, x));
      }
    }
  }
  return best;
}

TEST(Tracking, ValueIsTheMaxOverTheProjectedCell) {
  const SurfaceGrid& grid = DefaultGrid();
  // A pattern with no order: every pixel of a cell matters for its max.
  cv::Mat pattern(kHeight, kWidth, CV_8U);
  for (int y = 0; y < kHeight; ++y) {
    for (int x = 0; x < kWidth; ++x) pattern.at<std::uint8_t>(y, x) = (37 * x + 101 * y) % 251;
  }
  cv::Mat pattern32;
  pattern.convertTo(pattern32, CV_32F);
  const double angle = 30.0;
  TrackingOptions paper;  // the paper's cell: every pixel whose centre falls inside it
  paper.border_px = 0;
  TransitionTracker tracker(grid, TurntablePart(), TurntableCamera(), 2, paper);
  tracker.AddFrame(0, pattern, CamFromPart(angle));
  tracker.AddFrame(1, pattern32, CamFromPart(angle));
  EXPECT_EQ(tracker.frames_added(), 2);
  int checked = 0, mismatched = 0;
  for (int p = 0; p < tracker.point_count(); ++p) {
    const float value = tracker.transitions().at<float>(p, 0);
    const float value32 = tracker.transitions().at<float>(p, 1);
    if (std::isnan(value)) {
      EXPECT_TRUE(std::isnan(value32));
      continue;
    }
    EXPECT_EQ(value, value32);
    const GridPoint& point = grid.points[p];
    const float expected =
        ReferenceCellMax(pattern32, CamFromPart(angle), grid.surfaces[point.surface], point, 0.6);
    ++checked;
    if (value != expected) ++mismatched;
  }
  std::cout << "[ figures  ] " << checked << " visible points at 30 degrees checked, "
            << mismatched << " mismatched\n";
  EXPECT_GT(checked, 2500);  // base and step tops (1470), -y side, -x side, riser...
  EXPECT_EQ(mismatched, 0);
}

// The border band (issue 21): an image where the step's top (z = 14) is bright and all
// else dark, blurred as a lens and a sensor's pixel area blur it, so that the top's light
// spills a pixel or two onto the faces below its edges. With the paper's cell the points
// of the riser and the sides next to that edge take the spill as their max; with the band
// no other face's point sees it, and the points that keep a value are still most of them.
TEST(Tracking, BorderBandKeepsTheNextFacesLightOut) {
  const SurfaceGrid& grid = DefaultGrid();
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 14.0);
  ASSERT_GE(top, 0);
  const double angle = 250.0;  // the riser (+x) and the -y side face the camera
  const std::unique_ptr<Raycaster> raycaster = PartRaycaster();
  RenderOptions ids;
  ids.depth = ids.part_id = ids.normal = ids.shaded = false;
  const cv::Mat triangles = Render(*raycaster, TurntableCamera(), CamFromPart(angle), ids).triangle_id;
  cv::Mat image(kHeight, kWidth, CV_32F, cv::Scalar(20));
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const int t = triangles.at<int>(y, x);
      if (t >= 0 && grid.surface_of_triangle[static_cast<std::size_t>(t)] == top) image.at<float>(y, x) = 200;
    }
  cv::GaussianBlur(image, image, cv::Size(0, 0), 0.7);
  TrackingOptions paper, banded;
  paper.border_px = 0;
  TransitionTracker with_cell(grid, TurntablePart(), TurntableCamera(), 1, paper);
  TransitionTracker with_band(grid, TurntablePart(), TurntableCamera(), 1, banded);
  with_cell.AddFrame(0, image, CamFromPart(angle));
  with_band.AddFrame(0, image, CamFromPart(angle));
  int spilled_cell = 0, spilled_band = 0, seen_cell = 0, seen_band = 0;
  for (int p = 0; p < with_cell.point_count(); ++p) {
    if (grid.points[p].surface == top) continue;
    const float a = with_cell.transitions().at<float>(p, 0), b = with_band.transitions().at<float>(p, 0);
    if (std::isfinite(a)) ++seen_cell, spilled_cell += a > 25;
    if (std::isfinite(b)) ++seen_band, spilled_band += b > 25;
  }
  std::cout << "[ figures  ] points of other faces: " << seen_cell << " seen, " << spilled_cell
            << " with the top's light (paper's cell); " << seen_band << " seen, " << spilled_band << " (band)\n";
  EXPECT_GT(spilled_cell, 20);
  EXPECT_EQ(spilled_band, 0);
  EXPECT_GT(seen_band, 0.8 * seen_cell);
  // The top's own points keep the top's value.
  for (int p = grid.surfaces[top].first_point; p < grid.surfaces[top].first_point + grid.surfaces[top].point_count; ++p) {
    const float b = with_band.transitions().at<float>(p, 0);
    if (std::isfinite(b)) {
      EXPECT_NEAR(b, 200, 1) << p;
    }
  }
}

TEST(Tracking, VisibilityFollowsTheGeometry) {
  const SurfaceGrid& grid = DefaultGrid();
  const cv::Mat image(kHeight, kWidth, CV_32F, cv::Scalar(0.5));
  const std::vector<double> angles = {0.0, 90.0, 270.0};
  TrackingOptions centre_only;  // the points' own visibility (the cells' is checked below)
  centre_only.whole_cell_visible = false;
  TransitionTracker tracker(grid, TurntablePart(), TurntableCamera(), static_cast<int>(angles.size()),
                            centre_only);
  for (int f = 0; f < static_cast<int>(angles.size()); ++f) {
    tracker.AddFrame(f, image, CamFromPart(angles[f]));
  }
  auto visible = [&](int p, int f) { return !std::isnan(tracker.transitions().at<float>(p, f)); };
  auto count_visible = [&](int surface, int f) {
    int n = 0;
    for (int p = grid.surfaces[surface].first_point;
         p < grid.surfaces[surface].first_point + grid.surfaces[surface].point_count; ++p) {
      n += visible(p, f);
    }
    return n;
  };
  const int riser = FindSurface(grid, Eigen::Vector3d::UnitX(), -1.0);
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0);
  ASSERT_GE(riser, 0);
  ASSERT_GE(top, 0);
  // The riser (normal +x) is seen edge-on at 0 (cos 0), from behind at 90 and from
  // in front at 270 (cos = sin 35 / |..| = 0.60), fully: nothing is in front of it.
  EXPECT_NEAR(ToCameraInPart(0.0).dot(Eigen::Vector3d::UnitX()), 0.0, 1e-12);
  EXPECT_EQ(count_visible(riser, 0), 0);
  EXPECT_EQ(count_visible(riser, 1), 0);
  EXPECT_EQ(count_visible(riser, 2), grid.surfaces[riser].point_count);

  // At 90 degrees the camera lies towards -x in the part frame: the step (6 mm above the
  // base top) shades the base top up to x = -1 + 6 tan(theta), theta the view's angle
  // from the vertical.
  const Eigen::Vector3d to_camera = ToCameraInPart(90.0);
  EXPECT_LT(to_camera.x(), -0.5);
  EXPECT_NEAR(to_camera.y(), 0.0, 1e-12);
  const double shadow_end = -1.0 + 6.0 * (-to_camera.x() / to_camera.z());
  EXPECT_NEAR(shadow_end, 3.4744, 1e-3);
  // Rays cast from the camera's side towards each point: seen when the first hit is
  // the point itself.
  const std::unique_ptr<Raycaster> raycaster = PartRaycaster();
  std::vector<Ray3> rays;
  for (int p = grid.surfaces[top].first_point;
       p < grid.surfaces[top].first_point + grid.surfaces[top].point_count; ++p) {
    rays.push_back({grid.points[p].point_in_part + 100.0 * to_camera, -to_camera});
  }
  const std::vector<RayHit> hits = raycaster->Cast(rays);
  int shaded = 0;
  for (int k = 0; k < grid.surfaces[top].point_count; ++k) {
    const int p = grid.surfaces[top].first_point + k;
    const double x = grid.points[p].point_in_part.x();
    const bool seen_by_cast = std::abs(hits[k].distance - 100.0) < 1e-3;
    const bool seen_analytic = x > shadow_end;
    EXPECT_EQ(visible(p, 1), seen_by_cast) << "x = " << x;
    if (std::abs(x - shadow_end) > 0.02) {
      EXPECT_EQ(visible(p, 1), seen_analytic) << "x = " << x;
    }
    EXPECT_EQ(tracker.occluded().at<std::uint8_t>(p, 1), visible(p, 1) ? 0 : 1);
    shaded += !visible(p, 1);
  }
  // Columns x = -0.7 + 0.6 k < 3.4744: k = 0..6 (7 of 26; x = 3.5 is just out), all
  // 30 rows.
  EXPECT_EQ(shaded, 7 * 30);
  // At 0 and 270 the base top is in full view.
  EXPECT_EQ(count_visible(top, 0), grid.surfaces[top].point_count);
  EXPECT_EQ(count_visible(top, 2), grid.surfaces[top].point_count);

  // With whole cells (the default), a point counts as seen only when its cell's corners
  // are too: at 90 degrees the column whose cell straddles the shadow's end (x = 3.5,
  // cell from 3.2) goes as well, and so does the riser's bottom row, whose cells reach
  // down to the base top it stands on.
  TransitionTracker cells(grid, TurntablePart(), TurntableCamera(), static_cast<int>(angles.size()));
  for (std::size_t f = 0; f < angles.size(); ++f) {
    cells.AddFrame(static_cast<int>(f), image, CamFromPart(angles[f]));
  }
  int cell_shaded = 0;
  for (int p = grid.surfaces[top].first_point; p < grid.surfaces[top].first_point + grid.surfaces[top].point_count;
       ++p) {
    cell_shaded += std::isnan(cells.transitions().at<float>(p, 1));
  }
  EXPECT_EQ(cell_shaded, 8 * 30);
  int riser_seen = 0;
  for (int p = grid.surfaces[riser].first_point;
       p < grid.surfaces[riser].first_point + grid.surfaces[riser].point_count; ++p) {
    riser_seen += !std::isnan(cells.transitions().at<float>(p, 2));
  }
  EXPECT_EQ(riser_seen, grid.surfaces[riser].point_count - 30);
}

TEST(Tracking, PinholeCameraOcclusion) {
  // A pinhole camera at the same eye (f = 1600 px: 16 px/mm at 100 mm): the rays go to
  // its centre. Check the base top's visibility against rays cast from the centre.
  const SurfaceGrid& grid = DefaultGrid();
  const Camera camera = Camera::Pinhole(kWidth, kHeight, 1600, 1600, 399.5, 299.5);
  const cv::Mat image(kHeight, kWidth, CV_8U, cv::Scalar(9));
  const double angle = 90.0;
  TrackingOptions centre_only;
  centre_only.whole_cell_visible = false;
  TransitionTracker tracker(grid, TurntablePart(), camera, 1, centre_only);
  tracker.AddFrame(0, image, CamFromPart(angle));
  const Eigen::Vector3d centre = TableFromPart(angle).Inverse() * Eye();
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0);
  const std::unique_ptr<Raycaster> raycaster = PartRaycaster();
  std::vector<Ray3> rays;
  for (int p = grid.surfaces[top].first_point;
       p < grid.surfaces[top].first_point + grid.surfaces[top].point_count; ++p) {
    rays.push_back({centre, (grid.points[p].point_in_part - centre).normalized()});
  }
  const std::vector<RayHit> hits = raycaster->Cast(rays);
  int seen = 0;
  for (int k = 0; k < grid.surfaces[top].point_count; ++k) {
    const int p = grid.surfaces[top].first_point + k;
    const double distance = (grid.points[p].point_in_part - centre).norm();
    const bool seen_by_cast = std::abs(hits[k].distance - distance) < 1e-3;
    const float value = tracker.transitions().at<float>(p, 0);
    EXPECT_EQ(!std::isnan(value), seen_by_cast) << grid.points[p].point_in_part.transpose();
    if (!std::isnan(value)) {
      EXPECT_EQ(value, 9.0f);
      ++seen;
    }
  }
  EXPECT_GT(seen, 400);
  EXPECT_LT(seen, grid.surfaces[top].point_count - 150);  // a shadow of ~7 columns
}

TEST(Tracking, FullTurnOfTheRealGrid) {
  const SurfaceGrid& grid = DefaultGrid();
  const Camera camera = TurntableCamera();
  const std::unique_ptr<Raycaster> raycaster = PartRaycaster();
  RenderOptions render_options;
  render_options.depth = render_options.part_id = render_options.triangle_id = false;
  render_options.normal = false;
  const cv::Mat shaded = Render(*raycaster, camera, CamFromPart(0.0), render_options).shaded;
  ASSERT_EQ(shaded.type(), CV_32F);

  constexpr int kFrames = 360;
  TrackingOptions paper;  // the frame counts below are the cells' geometry, without the border band
  paper.border_px = 0;
  TransitionTracker tracker(grid, TurntablePart(), camera, kFrames, paper);
  const auto start = std::chrono::steady_clock::now();
  for (int f = 0; f < kFrames; ++f) tracker.AddFrame(f, shaded, CamFromPart(f));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::cout << "[ figures  ] " << kFrames << " frames x " << grid.points.size()
            << " points: " << seconds << " s (" << 1000 * seconds / kFrames << " ms/frame)\n";
  EXPECT_EQ(tracker.frames_added(), kFrames);
  EXPECT_LT(seconds, 60.0);

  auto seen_frames = [&](int p) {
    int n = 0;
    for (int f = 0; f < kFrames; ++f) n += !std::isnan(tracker.transitions().at<float>(p, f));
    return n;
  };
  // The bottom is never seen.
  const int bottom = FindSurface(grid, -Eigen::Vector3d::UnitZ(), 0.0);
  ASSERT_GE(bottom, 0);
  for (int p = grid.surfaces[bottom].first_point;
       p < grid.surfaces[bottom].first_point + grid.surfaces[bottom].point_count; ++p) {
    ASSERT_EQ(seen_frames(p), 0);
  }
  // A vertical face is seen when sin(35) cos(phi) / |d| > 0.15, phi the angle between its
  // normal and the camera's azimuth: |phi| < acos(0.15 / 0.598) = 75.5 degrees, 151 of
  // 360 frames. Nothing of the part stands in front of the side faces.
  const double horizontal = std::sin(35 * kDeg) / (Eye() - Target()).norm() * 100.0;
  const double half_width = std::acos(0.15 / horizontal) / kDeg;
  int expected_frames = 0;
  for (int f = 0; f < kFrames; ++f) {
    // Any side; the count is the same for all four.
    expected_frames += horizontal * std::cos(f * kDeg) > 0.15;
  }
  EXPECT_NEAR(expected_frames, 2 * half_width, 1.5);
  EXPECT_NEAR(expected_frames / 360.0, 0.42, 0.01);  // "about half the turn"
  const std::vector<std::pair<Eigen::Vector3d, double>> sides = {
      {Eigen::Vector3d::UnitX(), 15.0}, {-Eigen::Vector3d::UnitX(), 15.0},
      {Eigen::Vector3d::UnitY(), 9.0}, {-Eigen::Vector3d::UnitY(), 9.0}};
  for (const auto& [normal, offset] : sides) {
    const int side = FindSurface(grid, normal, offset);
    ASSERT_GE(side, 0);
    int min_seen = kFrames, max_seen = 0;
    for (int p = grid.surfaces[side].first_point;
         p < grid.surfaces[side].first_point + grid.surfaces[side].point_count; ++p) {
      min_seen = std::min(min_seen, seen_frames(p));
      max_seen = std::max(max_seen, seen_frames(p));
    }
    std::cout << "[ figures  ] side " << normal.transpose() << ": seen in " << min_seen << ".."
              << max_seen << " of " << kFrames << " frames (facing: " << expected_frames << ")\n";
    EXPECT_EQ(max_seen, expected_frames) << normal.transpose();
    EXPECT_GE(min_seen, expected_frames - 2) << normal.transpose();  // image edge, if any
  }
}

// --- clustering -----------------------------------------------------------------

TEST(Cluster, BlobsDiagonalsAndMinPoints) {
  const SurfaceGrid& grid = DefaultGrid();
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0);
  const int step = FindSurface(grid, Eigen::Vector3d::UnitZ(), 14.0);
  ASSERT_GE(top, 0);
  ASSERT_GE(step, 0);
  const GridSurface& surface = grid.surfaces[top];
  auto index = [&](int s, int i, int j) {
    for (int p = grid.surfaces[s].first_point;
         p < grid.surfaces[s].first_point + grid.surfaces[s].point_count; ++p) {
      if (grid.points[p].i == i && grid.points[p].j == j) return p;
    }
    ADD_FAILURE() << "no point " << i << " " << j;
    return 0;
  };
  std::vector<std::uint8_t> flagged(grid.points.size(), 0);
  // Blob A: a 3 x 3 block at (2..4, 2..4) and a diagonal chain (5, 5), (6, 6), (7, 7).
  for (int j = 2; j <= 4; ++j)
    for (int i = 2; i <= 4; ++i) flagged[index(top, i, j)] = 1;
  for (int k = 5; k <= 7; ++k) flagged[index(top, k, k)] = 1;
  // Blob B: a 2 x 2 block at (15..16, 20..21); a single point two columns from it.
  for (int j = 20; j <= 21; ++j)
    for (int i = 15; i <= 16; ++i) flagged[index(top, i, j)] = 1;
  flagged[index(top, 18, 21)] = 1;
  // On the step top at the lattice position of a blob-A point: another surface.
  flagged[index(step, 3, 3)] = 1;

  int dropped = -1;
  const std::vector<PointCluster> clusters = ClusterPoints(grid, flagged, 2, &dropped);
  EXPECT_EQ(dropped, 2);
  ASSERT_EQ(clusters.size(), 2u);
  const double s = 0.6;
  const PointCluster& a = clusters[0];
  const PointCluster& b = clusters[1];
  EXPECT_EQ(a.surface, top);
  EXPECT_EQ(a.points.size(), 12u);
  EXPECT_NEAR(a.area_mm2, 12 * s * s, 1e-12);
  EXPECT_NEAR(a.length_mm, (std::sqrt(50.0) + 1.0) * s, 1e-9);  // (2, 2) to (7, 7)
  EXPECT_TRUE(std::is_sorted(a.points.begin(), a.points.end()));
  EXPECT_EQ(b.points.size(), 4u);
  EXPECT_NEAR(b.area_mm2, 4 * s * s, 1e-12);
  EXPECT_NEAR(b.length_mm, (std::sqrt(2.0) + 1.0) * s, 1e-9);
  const Eigen::Vector3d b_centre = surface.origin + 15.5 * s * surface.u + 20.5 * s * surface.v;
  EXPECT_NEAR((b.centroid_in_part - b_centre).norm(), 0.0, 1e-5);
  Eigen::Vector3d a_centre = Eigen::Vector3d::Zero();
  for (int j = 2; j <= 4; ++j)
    for (int i = 2; i <= 4; ++i) a_centre += surface.origin + (i * s) * surface.u + (j * s) * surface.v;
  for (int k = 5; k <= 7; ++k) a_centre += surface.origin + (k * s) * surface.u + (k * s) * surface.v;
  EXPECT_NEAR((a.centroid_in_part - a_centre / 12.0).norm(), 0.0, 1e-5);

  // min_points 1 keeps all four, in the order of their lowest point index.
  const std::vector<PointCluster> all = ClusterPoints(grid, flagged, 1, &dropped);
  EXPECT_EQ(dropped, 0);
  ASSERT_EQ(all.size(), 4u);
  for (std::size_t c = 1; c < all.size(); ++c) EXPECT_LT(all[c - 1].points[0], all[c].points[0]);
  int singles = 0;
  for (const PointCluster& cluster : all) {
    if (cluster.points.size() == 1) {
      ++singles;
      EXPECT_NEAR(cluster.length_mm, s, 1e-12);
    }
  }
  EXPECT_EQ(singles, 2);
  // Breaking the diagonal splits blob A: the chain is its own cluster.
  flagged[index(top, 5, 5)] = 0;
  const std::vector<PointCluster> split = ClusterPoints(grid, flagged, 2);
  ASSERT_EQ(split.size(), 3u);
  EXPECT_EQ(split[0].points.size(), 9u);
  EXPECT_EQ(split[1].points.size() + split[2].points.size(), 6u);
}

TEST(Cluster, HysteresisKeepsPeakedClustersWithTheirRim) {
  const SurfaceGrid& grid = DefaultGrid();
  const int top = FindSurface(grid, Eigen::Vector3d::UnitZ(), 8.0);
  ASSERT_GE(top, 0);
  auto index = [&](int i, int j) {
    for (int p = grid.surfaces[top].first_point; p < grid.surfaces[top].first_point + grid.surfaces[top].point_count;
         ++p) {
      if (grid.points[p].i == i && grid.points[p].j == j) return p;
    }
    ADD_FAILURE() << "no point " << i << " " << j;
    return 0;
  };
  // strength: distance / lambda. A defect: a 3 x 3 block whose centre stands 50 lambdas
  // out and whose rim only just passes lambda; a smooth bump: a 3 x 3 block at 1.5 to 3.9.
  std::vector<double> strength(grid.points.size(), 0.2);
  std::vector<std::uint8_t> flagged(grid.points.size(), 0);
  for (int j = 2; j <= 4; ++j) {
    for (int i = 2; i <= 4; ++i) {
      strength[index(i, j)] = (i == 3 && j == 3) ? 50.0 : 1.1;
      strength[index(i + 10, j)] = 1.5 + 0.3 * (i - 2) + 0.9 * (j - 2);  // up to 3.9
    }
  }
  strength[index(2, 2)] = std::nan("");  // ignored
  for (std::size_t p = 0; p < flagged.size(); ++p) flagged[p] = strength[p] > 1.0;
  flagged[index(2, 2)] = 1;
  const std::vector<PointCluster> clusters = ClusterPoints(grid, flagged, 3);
  ASSERT_EQ(clusters.size(), 2u);
  int weak = -1;
  const std::vector<PointCluster> defects = KeepPeakedClusters(clusters, strength, 4.0, &weak);
  EXPECT_EQ(weak, 1);
  ASSERT_EQ(defects.size(), 1u);
  EXPECT_EQ(defects[0].points.size(), 9u);  // the rim joins the peak
  EXPECT_EQ(std::count(defects[0].points.begin(), defects[0].points.end(), index(3, 3)), 1);
  // The bump's peak is 3.9: kept at 3.9, not above it; min_peak 1 keeps both.
  EXPECT_EQ(KeepPeakedClusters(clusters, strength, 3.9, &weak).size(), 2u);
  EXPECT_EQ(weak, 0);
  EXPECT_EQ(KeepPeakedClusters(clusters, strength, 3.91, &weak).size(), 1u);
  EXPECT_EQ(KeepPeakedClusters(clusters, strength, 1.0, &weak).size(), 2u);
  // A cluster of NaN strengths only has no peak.
  std::vector<double> unknown(grid.points.size(), std::nan(""));
  EXPECT_EQ(KeepPeakedClusters(clusters, unknown, 1.0, &weak).size(), 0u);
  EXPECT_EQ(weak, 2);
  testing::ExpectInputErrorKey([&] { KeepPeakedClusters(clusters, std::vector<double>(3, 1.0), 1.0); }, "strength");
}

// --- options --------------------------------------------------------------------

TEST(Tracking, BadOptionsNameTheField) {
  auto grid_with = [](const std::function<void(SurfaceGridOptions&)>& change) {
    return [change] {
      SurfaceGridOptions options;
      change(options);
      MakeSurfaceGrid(TurntablePart(), options);
    };
  };
  testing::ExpectInputErrorKey(grid_with([](auto& o) { o.spacing_mm = 0; }), "spacing_mm");
  testing::ExpectInputErrorKey(grid_with([](auto& o) { o.spacing_mm = std::nan(""); }), "spacing_mm");
  testing::ExpectInputErrorKey(grid_with([](auto& o) { o.edge_margin_mm = -0.1; }), "edge_margin_mm");
  testing::ExpectInputErrorKey(grid_with([](auto& o) { o.max_angle_deg = 200; }), "max_angle_deg");
  testing::ExpectInputErrorKey(grid_with([](auto& o) { o.min_area_mm2 = -1; }), "min_area_mm2");

  const SurfaceGrid& grid = DefaultGrid();
  const Camera camera = TurntableCamera();
  auto tracker_with = [&](const std::function<void(TrackingOptions&)>& change) {
    return [&, change] {
      TrackingOptions options;
      change(options);
      TransitionTracker tracker(grid, TurntablePart(), camera, 3, options);
    };
  };
  testing::ExpectInputErrorKey(tracker_with([](auto& o) { o.min_facing_cos = 1.0; }), "min_facing_cos");
  testing::ExpectInputErrorKey(tracker_with([](auto& o) { o.min_facing_cos = -0.1; }), "min_facing_cos");
  testing::ExpectInputErrorKey(tracker_with([](auto& o) { o.occlusion_bias_mm = 0; }), "occlusion_bias_mm");
  testing::ExpectInputErrorKey(tracker_with([](auto& o) { o.border_px = -1; }), "border_px");
  // The band needs the grid of this part: one surface per triangle.
  SurfaceGrid foreign = grid;
  foreign.surface_of_triangle.pop_back();
  testing::ExpectInputErrorKey([&] { TransitionTracker tracker(foreign, TurntablePart(), camera, 3); }, "grid");
  testing::ExpectInputErrorKey([&] { TransitionTracker tracker(grid, TurntablePart(), camera, 0); }, "frames");
  testing::ExpectInputErrorKey([&] { TransitionTracker tracker(grid, TurntablePart(), Camera(), 3); }, "camera");

  TransitionTracker tracker(grid, TurntablePart(), camera, 3);
  const cv::Mat good(kHeight, kWidth, CV_8U, cv::Scalar(1));
  testing::ExpectInputErrorKey([&] { tracker.AddFrame(3, good, CamFromPart(0)); }, "frame");
  testing::ExpectInputErrorKey([&] { tracker.AddFrame(-1, good, CamFromPart(0)); }, "frame");
  testing::ExpectInputErrorKey([&] { tracker.AddFrame(0, cv::Mat(kHeight, kWidth / 2, CV_8U), CamFromPart(0)); },
                   "image");
  testing::ExpectInputErrorKey([&] { tracker.AddFrame(0, cv::Mat(kHeight, kWidth, CV_8UC3), CamFromPart(0)); },
                   "image");
  testing::ExpectInputErrorKey([&] { tracker.AddFrame(0, cv::Mat(kHeight, kWidth, CV_16U), CamFromPart(0)); },
                   "image");
  EXPECT_EQ(tracker.frames_added(), 0);

  testing::ExpectInputErrorKey([&] { ClusterPoints(grid, std::vector<std::uint8_t>(3, 0), 1); }, "flagged");
  testing::ExpectInputErrorKey(
      [&] { ClusterPoints(grid, std::vector<std::uint8_t>(grid.points.size(), 0), 0); },
      "min_points");
}

}  // namespace
}  // namespace cadinspect
