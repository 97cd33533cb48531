#include "cadinspect/render/renderer.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/util/error.h"
#include "cadinspect/testing/images.h"
#include "cadinspect/testing/scenes.h"
#include "cadinspect/util/parallel.h"

namespace cadinspect {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();

using testing::MakeScene;
using testing::PlacedMesh;

Camera TestPinhole() { return Camera::Pinhole(320, 240, 300, 300, 159.5, 119.5); }

// The ray through a pixel in the world frame, from Camera::Unproject (double).
Ray3 WorldRay(const Camera& camera, const Rigid3& cam_from_world, const Eigen::Vector2d& pixel) {
  const Ray3 in_cam = camera.Unproject(pixel);
  const Rigid3 world_from_cam = cam_from_world.Inverse();
  return {world_from_cam * in_cam.origin, world_from_cam.Rotate(in_cam.direction)};
}

// Analytic first intersection of a line (t may be negative when allow_behind) with an
// axis-aligned box of `size` centred on the origin of world_from_box. Returns t along
// the unit ray (inf for a miss) and the outward face normal in the world frame.
double IntersectBox(const Ray3& ray, const Eigen::Vector3d& size, const Rigid3& world_from_box,
                    Eigen::Vector3d* normal_in_world, bool allow_behind = false) {
  const Rigid3 box_from_world = world_from_box.Inverse();
  const Eigen::Vector3d origin = box_from_world * ray.origin;
  const Eigen::Vector3d direction = box_from_world.Rotate(ray.direction);
  double t_near = -kInf, t_far = kInf;
  int axis_near = -1;
  double sign_near = 0;
  for (int axis = 0; axis < 3; ++axis) {
    const double half = size[axis] / 2;
    if (std::abs(direction[axis]) < 1e-15) {
      if (std::abs(origin[axis]) > half) return kInf;
      continue;
    }
    double t0 = (-half - origin[axis]) / direction[axis];
    double t1 = (half - origin[axis]) / direction[axis];
    double sign = -1;  // entering through the -half face
    if (t0 > t1) {
      std::swap(t0, t1);
      sign = 1;
    }
    if (t0 > t_near) {
      t_near = t0;
      axis_near = axis;
      sign_near = sign;
    }
    t_far = std::min(t_far, t1);
  }
  if (t_near > t_far || axis_near < 0) return kInf;
  if (!allow_behind && t_near < 0) return kInf;
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  normal[axis_near] = sign_near;
  if (normal_in_world) *normal_in_world = world_from_box.Rotate(normal);
  return t_near;
}

double IntersectSphere(const Ray3& ray, const Eigen::Vector3d& centre, double radius) {
  const Eigen::Vector3d oc = ray.origin - centre;
  const double b = oc.dot(ray.direction);
  const double c = oc.squaredNorm() - radius * radius;
  const double discriminant = b * b - c;
  if (discriminant < 0) return kInf;
  const double t = -b - std::sqrt(discriminant);
  return t >= 0 ? t : kInf;
}

// Distance of the facets of a sphere mesh centred on the origin from the centre: the
// faceted surface lies between this and the radius (the sagitta).
double InnerRadius(const Mesh& mesh) {
  double inner = kInf;
  for (std::size_t i = 0; i < mesh.triangle_count(); ++i) {
    const Eigen::Vector3d v0 = mesh.vertices()[mesh.triangles()[i][0]].cast<double>();
    inner = std::min(inner, std::abs(mesh.face_normals()[i].cast<double>().dot(v0)));
  }
  return inner;
}

int CountEqual(const cv::Mat& mat, int value) { return cv::countNonZero(mat == value); }

using testing::BitEqual;

const Eigen::Vector3d kBoxSize(40, 30, 20);

// Tests against analytic truth run with both methods of computing the primary buffers.
constexpr RenderOptions::Method kBothMethods[] = {RenderOptions::Method::kRayCast,
                                                  RenderOptions::Method::kRaster};

RenderOptions MethodOptions(RenderOptions::Method method) {
  RenderOptions options;
  options.method = method;
  return options;
}

// Run with both methods by the TEST below.
void BoxDepthNormalsAndSilhouetteMatchAnalytic(RenderOptions::Method method) {
  const Rigid3 world_from_box = Rigid3::AxisAngle(Eigen::Vector3d(1, 2, 3).normalized(), 0.4);
  const Assembly scene = MakeScene({{MakeCenteredBox(kBoxSize), world_from_box}});
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(60, -40, 150), Eigen::Vector3d(2, 1, 0), Eigen::Vector3d::UnitY());
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, MethodOptions(method));
  ASSERT_EQ(buffers.depth.type(), CV_32F);
  ASSERT_EQ(buffers.part_id.type(), CV_32S);
  ASSERT_EQ(buffers.normal.type(), CV_32FC3);

  // Silhouette: the convex hull of the projected corners.
  std::vector<cv::Point2f> corners;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(((i & 1) ? 0.5 : -0.5) * kBoxSize.x(),
                                 ((i & 2) ? 0.5 : -0.5) * kBoxSize.y(),
                                 ((i & 4) ? 0.5 : -0.5) * kBoxSize.z());
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(cam_from_world * (world_from_box * corner), &pixel));
    corners.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
  }
  std::vector<cv::Point2f> hull;
  cv::convexHull(corners, hull);

  int hits = 0, silhouette_violations = 0;
  double max_depth_error = 0, min_normal_dot = 1;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      const int part = buffers.part_id.at<int>(v, u);
      const double inside = cv::pointPolygonTest(hull, cv::Point2f(u, v), true);
      if ((inside > 0.5 && part != 0) || (inside < -0.5 && part != -1)) ++silhouette_violations;
      if (part != 0) {
        EXPECT_EQ(buffers.depth.at<float>(v, u), 0.0f);
        EXPECT_EQ(buffers.triangle_id.at<int>(v, u), -1);
        continue;
      }
      const int triangle = buffers.triangle_id.at<int>(v, u);
      EXPECT_TRUE(triangle >= 0 && triangle < 12);
      const Ray3 ray = WorldRay(camera, cam_from_world, Eigen::Vector2d(u, v));
      Eigen::Vector3d normal_in_world = Eigen::Vector3d::Zero();
      const double t = IntersectBox(ray, kBoxSize, world_from_box, &normal_in_world);
      if (inside < 0.5) continue;  // next to the silhouette the analytic ray may miss
      ASSERT_TRUE(std::isfinite(t));
      ++hits;
      const double depth = (cam_from_world * (ray.origin + t * ray.direction)).z();
      max_depth_error = std::max(max_depth_error, std::abs(buffers.depth.at<float>(v, u) - depth));
      const cv::Vec3f n = buffers.normal.at<cv::Vec3f>(v, u);
      const Eigen::Vector3d normal_in_cam = cam_from_world.Rotate(normal_in_world);
      min_normal_dot = std::min(min_normal_dot, Eigen::Vector3d(n[0], n[1], n[2]).dot(normal_in_cam));
    }
  }
  EXPECT_GT(hits, 2000);
  EXPECT_EQ(silhouette_violations, 0);
  EXPECT_LT(max_depth_error, 0.1);
  EXPECT_GT(min_normal_dot, 0.9999);
}

TEST(RendererTest, BoxDepthNormalsAndSilhouetteMatchAnalytic) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    BoxDepthNormalsAndSilhouetteMatchAnalytic(method);
  }
}

// Run with both methods by the TEST below.
void SphereDepthNormalsAndSilhouetteMatchAnalytic(RenderOptions::Method method) {
  const double radius = 30;
  const Eigen::Vector3d centre(5, -3, 10);
  Mesh sphere = MakeIcosphere(radius, 5);
  const double inner = InnerRadius(sphere);
  ASSERT_GT(inner, radius - 0.05);
  const Assembly scene = MakeScene({{std::move(sphere), Rigid3::Translation(centre)}});
  const Raycaster raycaster(scene);
  const Camera camera = Camera::Pinhole(400, 400, 500, 500, 199.5, 199.5);
  const double distance = 200;
  const Rigid3 cam_from_world = Rigid3::LookAt(centre + Eigen::Vector3d(0, 0, distance), centre,
                                               Eigen::Vector3d::UnitY());
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, MethodOptions(method));

  // The silhouette is a circle of radius f tan(asin(r / D)) about the principal point.
  const double expected_radius = 500 * std::tan(std::asin(radius / distance));
  const double area = CountEqual(buffers.part_id, 0);
  EXPECT_NEAR(std::sqrt(area / kPi), expected_radius, 0.5);

  int checked = 0;
  double max_depth_error = 0, min_normal_dot = 1;
  for (int v = 0; v < camera.height(); ++v) {
    for (int u = 0; u < camera.width(); ++u) {
      if (buffers.part_id.at<int>(v, u) != 0) continue;
      const Ray3 ray = WorldRay(camera, cam_from_world, Eigen::Vector2d(u, v));
      const double t_outer = IntersectSphere(ray, centre, radius);
      const double t_inner = IntersectSphere(ray, centre, inner);
      if (!std::isfinite(t_inner)) continue;  // grazing: the facets decide
      const double depth_outer = (cam_from_world * (ray.origin + t_outer * ray.direction)).z();
      const double depth_inner = (cam_from_world * (ray.origin + t_inner * ray.direction)).z();
      const double depth = buffers.depth.at<float>(v, u);
      // The faceted surface lies between the two spheres.
      EXPECT_GE(depth, depth_outer - 1e-3);
      EXPECT_LE(depth, depth_inner + 1e-3);
      if (depth_inner - depth_outer > 0.1) continue;
      ++checked;
      max_depth_error = std::max(max_depth_error, std::abs(depth - depth_outer));
      const Eigen::Vector3d normal_in_cam =
          cam_from_world.Rotate((ray.origin + t_outer * ray.direction - centre).normalized());
      const cv::Vec3f n = buffers.normal.at<cv::Vec3f>(v, u);
      min_normal_dot = std::min(min_normal_dot, Eigen::Vector3d(n[0], n[1], n[2]).dot(normal_in_cam));
    }
  }
  EXPECT_GT(checked, 0.9 * area);
  EXPECT_LT(max_depth_error, 0.1);
  EXPECT_GT(min_normal_dot, std::cos(0.03));  // facets of about 2 degrees
}

TEST(RendererTest, SphereDepthNormalsAndSilhouetteMatchAnalytic) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    SphereDepthNormalsAndSilhouetteMatchAnalytic(method);
  }
}

// Run with both methods by the TEST below.
void TelecentricSilhouetteIsFocalTimesSizeAndSeesBehindTheImagePlane(RenderOptions::Method method) {
  const Eigen::Vector3d size(20, 10, 5);
  const Assembly scene = MakeScene({{MakeCenteredBox(size), Rigid3::Identity()}});
  const Raycaster raycaster(scene);
  const double fx = 8, fy = 8;  // pixels per mm
  const Camera camera = Camera::Telecentric(320, 240, fx, fy, 159.7, 119.7);
  for (double height : {100.0, 0.0}) {  // 0: the image plane cuts the box
    const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, height),
                                                 Eigen::Vector3d(0, 0, -1000), Eigen::Vector3d::UnitY());
    const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, MethodOptions(method));
    const cv::Mat mask = buffers.part_id == 0;
    const cv::Rect box = cv::boundingRect(mask);
    // The box spans [-10, 10] mm: (cx - 80, cx + 80) = (79.7, 239.7), centres 80 .. 239.
    EXPECT_EQ(box.width, static_cast<int>(fx * size.x())) << "height " << height;
    EXPECT_EQ(box.height, static_cast<int>(fy * size.y())) << "height " << height;
    EXPECT_NEAR(cv::countNonZero(mask), fx * size.x() * fy * size.y(), 1.0);
    // Depth is z in the camera frame of the top face (world z = 2.5).
    EXPECT_NEAR(buffers.depth.at<float>(120, 160), height - 2.5, 1e-3) << "height " << height;
    const cv::Vec3f n = buffers.normal.at<cv::Vec3f>(120, 160);
    EXPECT_NEAR(n[2], -1.0, 1e-6);
  }
}

TEST(RendererTest, TelecentricSilhouetteIsFocalTimesSizeAndSeesBehindTheImagePlane) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    TelecentricSilhouetteIsFocalTimesSizeAndSeesBehindTheImagePlane(method);
  }
}

TEST(RendererTest, DistortedPinholeRaysAgreeWithCameraProject) {
  const Camera camera =
      Camera::Pinhole(320, 240, 280, 290, 162.3, 117.8, {-0.25, 0.08, 0.002, -0.001, -0.01});
  const Eigen::Vector3d plane_size(400, 300, 2);
  std::vector<PlacedMesh> placed = {{MakeCenteredBox(plane_size), Rigid3::Identity()}};
  // Small cubes standing on the plane, off-centre where distortion is strongest.
  const std::vector<Eigen::Vector3d> cube_centres = {
      {-60, -45, 3}, {60, 45, 3}, {-55, 40, 3}, {0, 0, 3}, {50, -40, 3}};
  for (const auto& centre : cube_centres)
    placed.push_back({MakeCenteredBox(Eigen::Vector3d(4, 4, 4)), Rigid3::Translation(centre)});
  const Assembly scene = MakeScene(std::move(placed));
  const Raycaster raycaster(scene);
  const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(3, -2, 150), Eigen::Vector3d(0, 0, 0),
                                               Eigen::Vector3d::UnitY());
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world);
  // Each cube's top centre projects onto a pixel whose ray hits that cube.
  for (std::size_t i = 0; i < cube_centres.size(); ++i) {
    Eigen::Vector2d pixel;
    ASSERT_TRUE(camera.Project(cam_from_world * (cube_centres[i] + Eigen::Vector3d(0, 0, 2)), &pixel));
    ASSERT_TRUE(camera.IsInside(pixel, 2));
    EXPECT_EQ(buffers.part_id.at<int>(std::lround(pixel.y()), std::lround(pixel.x())),
              static_cast<int>(i) + 1)
        << "cube " << i << " at pixel " << pixel.transpose();
  }
  // The renderer's ray of each pixel meets the plane where Camera::Project maps back to
  // that pixel, and the depth is that point's z.
  const std::vector<float> rays = PixelRaysInWorld(raycaster, camera, cam_from_world);
  double max_pixel_error = 0, max_depth_error = 0;
  for (int v = 0; v < camera.height(); v += 7) {
    for (int u = 0; u < camera.width(); u += 7) {
      if (buffers.part_id.at<int>(v, u) != 0) continue;
      const float* r = &rays[(static_cast<std::size_t>(v) * camera.width() + u) * 6];
      const Eigen::Vector3d origin(r[0], r[1], r[2]), direction(r[3], r[4], r[5]);
      const double t = (1.0 - origin.z()) / direction.z();  // top face of the plane, z = 1
      const Eigen::Vector3d point_in_cam = cam_from_world * (origin + t * direction);
      Eigen::Vector2d pixel;
      ASSERT_TRUE(camera.Project(point_in_cam, &pixel));
      max_pixel_error = std::max(max_pixel_error, (pixel - Eigen::Vector2d(u, v)).norm());
      max_depth_error =
          std::max(max_depth_error, std::abs(buffers.depth.at<float>(v, u) - point_in_cam.z()));
    }
  }
  EXPECT_LT(max_pixel_error, 0.01);
  EXPECT_LT(max_depth_error, 0.01);
}

// Part 0 in front of part 1 (seen from +z), part 2 off to the side.
Assembly FrontBackScene() {
  return MakeScene({{MakeCenteredBox(Eigen::Vector3d(30, 30, 5)), Rigid3::Translation({0, 0, 20})},
                    {MakeCenteredBox(Eigen::Vector3d(20, 20, 5)), Rigid3::Translation({0, 0, 0})},
                    {MakeCenteredBox(Eigen::Vector3d(10, 10, 5)), Rigid3::Translation({40, 0, 0})}});
}

Rigid3 TopCamera() {
  return Rigid3::LookAt(Eigen::Vector3d(5, 0, 200), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d::UnitY());
}

Eigen::Vector2i PixelOf(const Camera& camera, const Rigid3& cam_from_world, const Eigen::Vector3d& p) {
  Eigen::Vector2d pixel;
  camera.Project(cam_from_world * p, &pixel);
  return {static_cast<int>(std::lround(pixel.x())), static_cast<int>(std::lround(pixel.y()))};
}

// Run with both methods by the TEST below.
void HiddenAndOnlyParts(RenderOptions::Method method) {
  const Assembly scene = FrontBackScene();
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world = TopCamera();
  const Eigen::Vector2i centre = PixelOf(camera, cam_from_world, {0, 0, 0});
  const Eigen::Vector2i side = PixelOf(camera, cam_from_world, {40, 0, 0});

  RenderOptions options;
  options.method = method;
  RenderBuffers all = Render(raycaster, camera, cam_from_world, options);
  EXPECT_EQ(all.part_id.at<int>(centre.y(), centre.x()), 0);
  EXPECT_NEAR(all.depth.at<float>(centre.y(), centre.x()), 200 - 22.5, 1e-3);
  EXPECT_EQ(all.part_id.at<int>(side.y(), side.x()), 2);
  EXPECT_EQ(CountEqual(all.part_id, 1), 0);  // fully behind part 0

  options.hidden_parts = {0};
  RenderBuffers hidden = Render(raycaster, camera, cam_from_world, options);
  EXPECT_EQ(hidden.part_id.at<int>(centre.y(), centre.x()), 1);
  EXPECT_NEAR(hidden.depth.at<float>(centre.y(), centre.x()), 200 - 2.5, 1e-3);
  EXPECT_EQ(hidden.part_id.at<int>(side.y(), side.x()), 2);
  EXPECT_EQ(CountEqual(hidden.part_id, 0), 0);

  options.hidden_parts = {};
  options.only_parts = {1};
  RenderBuffers only = Render(raycaster, camera, cam_from_world, options);
  EXPECT_EQ(only.part_id.at<int>(centre.y(), centre.x()), 1);
  EXPECT_EQ(only.part_id.at<int>(side.y(), side.x()), -1);
  EXPECT_EQ(CountEqual(only.part_id, 1) + CountEqual(only.part_id, -1), camera.width() * camera.height());

  options.hidden_parts = {1};  // everything hidden
  options.shading.background = 0.25;
  RenderBuffers none = Render(raycaster, camera, cam_from_world, options);
  EXPECT_EQ(CountEqual(none.part_id, -1), camera.width() * camera.height());
  EXPECT_EQ(CountEqual(none.triangle_id, -1), camera.width() * camera.height());
  EXPECT_EQ(cv::countNonZero(none.depth), 0);
  EXPECT_EQ(cv::countNonZero(none.shaded != 0.25f), 0);

  options.only_parts = {};
  options.hidden_parts = {3};
  EXPECT_THROW(Render(raycaster, camera, cam_from_world, options), InternalError);
}

TEST(RendererTest, HiddenAndOnlyParts) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    HiddenAndOnlyParts(method);
  }
}

// Run with both methods by the TEST below.
void HidingWorksWithMoreThan32Parts(RenderOptions::Method method) {
  // 40 plates stacked along z: the filter-function path (no ray-mask bit per part).
  std::vector<PlacedMesh> placed;
  for (int i = 0; i < 40; ++i)
    placed.push_back({MakeCenteredBox(Eigen::Vector3d(20, 20, 1)), Rigid3::Translation({0, 0, 100.0 - 2 * i})});
  const Assembly scene = MakeScene(std::move(placed));
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world = TopCamera();
  const Eigen::Vector2i centre = PixelOf(camera, cam_from_world, {0, 0, 0});
  RenderOptions options;
  options.method = method;
  EXPECT_EQ(Render(raycaster, camera, cam_from_world, options).part_id.at<int>(centre.y(), centre.x()), 0);
  for (int i = 0; i < 35; ++i) options.hidden_parts.push_back(i);
  RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
  EXPECT_EQ(buffers.part_id.at<int>(centre.y(), centre.x()), 35);
  EXPECT_NEAR(buffers.depth.at<float>(centre.y(), centre.x()), 200 - (100 - 70 + 0.5), 1e-3);
  options.hidden_parts = {};
  options.only_parts = {38};
  EXPECT_EQ(Render(raycaster, camera, cam_from_world, options).part_id.at<int>(centre.y(), centre.x()), 38);
  // Sparse queries take the same path.
  const Ray3 down{Eigen::Vector3d(0, 0, 200), -Eigen::Vector3d::UnitZ()};
  RayQuery query;
  query.hidden_parts = {0, 1, 2};
  const std::vector<RayHit> hits = raycaster.Cast(std::span<const Ray3>(&down, 1), query);
  EXPECT_EQ(hits[0].part, 3);
  EXPECT_NEAR(hits[0].distance, 200 - (100 - 6 + 0.5), 1e-3);
}

TEST(RendererTest, HidingWorksWithMoreThan32Parts) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    HidingWorksWithMoreThan32Parts(method);
  }
}

Assembly BoxAndSphereScene() {
  return MakeScene({{MakeCenteredBox(kBoxSize), Rigid3::AxisAngle(Eigen::Vector3d(0, 1, 1).normalized(), 0.3)},
                    {MakeIcosphere(15, 4), Rigid3::Translation({25, 10, 15})},
                    {MakeCenteredBox(Eigen::Vector3d(300, 300, 2)), Rigid3::Translation({0, 0, -20})}});
}

TEST(RaycasterTest, SparseCastWithHiddenPartEqualsDenseRender) {
  const Assembly scene = BoxAndSphereScene();
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(30, 20, 150), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d::UnitY());
  RenderOptions options;
  options.hidden_parts = {0};  // the box: the sphere and the plate behind it show
  const RenderBuffers dense = Render(raycaster, camera, cam_from_world, options);
  const std::vector<float> pixel_rays = PixelRaysInWorld(raycaster, camera, cam_from_world);

  std::mt19937 random(7);
  std::vector<Ray3> rays;
  std::vector<Eigen::Vector2i> pixels;
  for (int i = 0; i < 5000; ++i) {
    const int u = static_cast<int>(random() % camera.width()), v = static_cast<int>(random() % camera.height());
    const float* r = &pixel_rays[(static_cast<std::size_t>(v) * camera.width() + u) * 6];
    rays.push_back({Eigen::Vector3d(r[0], r[1], r[2]), Eigen::Vector3d(r[3], r[4], r[5]).normalized()});
    pixels.emplace_back(u, v);
  }
  RayQuery query;
  query.hidden_parts = {0};
  const std::vector<RayHit> hits = raycaster.Cast(rays, query);
  ASSERT_EQ(hits.size(), rays.size());
  int mismatches = 0, hit_count = 0;
  for (std::size_t i = 0; i < hits.size(); ++i) {
    const int u = pixels[i].x(), v = pixels[i].y();
    const int part = dense.part_id.at<int>(v, u);
    if (hits[i].part != part || hits[i].triangle != dense.triangle_id.at<int>(v, u)) {
      ++mismatches;
      continue;
    }
    EXPECT_NE(hits[i].part, 0);
    if (!hits[i].hit()) {
      EXPECT_TRUE(std::isinf(hits[i].distance));
      continue;
    }
    ++hit_count;
    // Dense depth is the distance along a direction with camera z = 1.
    const float* r = &pixel_rays[(static_cast<std::size_t>(v) * camera.width() + u) * 6];
    const double length = Eigen::Vector3d(r[3], r[4], r[5]).norm();
    EXPECT_NEAR(hits[i].distance, dense.depth.at<float>(v, u) * length, 1e-3);
    // World normal: the dense camera-frame normal turned back, up to the facing flip.
    const cv::Vec3f n = dense.normal.at<cv::Vec3f>(v, u);
    const Eigen::Vector3d normal_in_world =
        cam_from_world.Inverse().Rotate(Eigen::Vector3d(n[0], n[1], n[2]));
    EXPECT_NEAR(std::abs(normal_in_world.dot(hits[i].normal_in_world.cast<double>())), 1.0, 1e-5);
  }
  EXPECT_GT(hit_count, 4000);
  EXPECT_LE(mismatches, 5);  // rays exactly on a triangle edge may pick either side
}

TEST(RaycasterTest, CastReportsFaceNormalsAndRespectsRange) {
  const Assembly scene = FrontBackScene();
  const Raycaster raycaster(scene);
  EXPECT_EQ(raycaster.part_count(), 3);
  EXPECT_EQ(raycaster.triangle_count(), 36u);
  const std::vector<Ray3> rays = {
      {Eigen::Vector3d(1, 2, 100), Eigen::Vector3d(0, 0, -2)},   // not unit: normalised
      {Eigen::Vector3d(1, 2, 100), Eigen::Vector3d(0, 0, 1)},    // away from everything
      {Eigen::Vector3d(100, 2, 0), Eigen::Vector3d(-1, 0, 0)}};  // hits part 2 from +x
  const std::vector<RayHit> hits = raycaster.Cast(rays);
  EXPECT_EQ(hits[0].part, 0);
  EXPECT_NEAR(hits[0].distance, 100 - 22.5, 1e-4);
  EXPECT_NEAR(hits[0].normal_in_world.z(), 1.0, 1e-6);
  EXPECT_FALSE(hits[1].hit());
  EXPECT_EQ(hits[1].triangle, -1);
  EXPECT_EQ(hits[2].part, 2);
  EXPECT_NEAR(hits[2].distance, 100 - 45, 1e-4);
  EXPECT_NEAR(hits[2].normal_in_world.x(), 1.0, 1e-6);
  RayQuery query;
  query.t_min = 80;  // past part 0's top face and into its body: its bottom face
  EXPECT_EQ(raycaster.Cast(std::span<const Ray3>(&rays[0], 1), query)[0].part, 0);
  EXPECT_NEAR(raycaster.Cast(std::span<const Ray3>(&rays[0], 1), query)[0].distance, 100 - 17.5, 1e-4);
  query.t_min = 90;
  EXPECT_EQ(raycaster.Cast(std::span<const Ray3>(&rays[0], 1), query)[0].part, 1);
  query.t_max = 50;
  query.t_min = 60;
  EXPECT_THROW(raycaster.Cast(rays, query), InternalError);
}

TEST(RaycasterTest, Occluded) {
  const Assembly scene = FrontBackScene();
  const Raycaster raycaster(scene);
  const std::vector<Ray3> rays = {
      {Eigen::Vector3d(0, 0, 100), Eigen::Vector3d(0, 0, -1)},
      {Eigen::Vector3d(0, 0, 100), Eigen::Vector3d(0, 0, 1)},
      {Eigen::Vector3d(40, 0, 100), Eigen::Vector3d(0, 0, -1)}};
  EXPECT_EQ(raycaster.Occluded(rays), (std::vector<std::uint8_t>{1, 0, 1}));
  RayQuery query;
  query.t_max = 50;  // part 0's top face is 77.5 away
  EXPECT_EQ(raycaster.Occluded(rays, query), (std::vector<std::uint8_t>{0, 0, 0}));
  query.t_max = std::numeric_limits<float>::infinity();
  query.hidden_parts = {0, 2};
  EXPECT_EQ(raycaster.Occluded(rays, query), (std::vector<std::uint8_t>{1, 0, 0}));  // part 1
  query.hidden_parts = {0, 1, 2};
  EXPECT_EQ(raycaster.Occluded(rays, query), (std::vector<std::uint8_t>{0, 0, 0}));
}

// A large plate facing +z, tilted about the x axis by `tilt_rad`, under a camera on +z.
float CentreShade(double tilt_rad, const ShadingOptions& shading, const Material& material) {
  const Assembly scene = MakeScene({{MakeCenteredBox(Eigen::Vector3d(200, 200, 2)),
                                     Rigid3::AxisAngle(Eigen::Vector3d::UnitX(), tilt_rad), material}});
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, 150), Eigen::Vector3d(0, 0, 0),
                                               Eigen::Vector3d::UnitY());
  RenderOptions options;
  options.shading = shading;
  options.method = RenderOptions::Method::kRayCast;
  const float ray_cast = Render(raycaster, camera, cam_from_world, options).shaded.at<float>(120, 160);
  options.method = RenderOptions::Method::kRaster;
  const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
  EXPECT_NEAR(buffers.shaded.at<float>(120, 160), ray_cast, 1e-5);  // both methods shade alike
  return buffers.shaded.at<float>(120, 160);  // the principal point: the ray is -z
}

TEST(ShadingTest, RingLightFavoursFacingSurfacesAndFollowsLambert) {
  Material matte;
  matte.albedo = 0.6;
  matte.specular = 0.0;
  ShadingOptions ring;
  ring.ambient = 0.1;
  ring.ring_light = 1.0;
  const float facing = CentreShade(0.0, ring, matte);
  const float tilted = CentreShade(0.7, ring, matte);
  EXPECT_GT(facing, tilted);
  // The centre ray is nearly along -z (principal point at pixel 159.5, 119.5).
  EXPECT_NEAR(facing, 0.6 * 0.1 + 0.6 * 1.0, 2e-3);
  EXPECT_NEAR(tilted, 0.6 * 0.1 + 0.6 * std::cos(0.7), 5e-3);

  // A directional light alone: the cosine law.
  ShadingOptions directional;
  directional.ambient = 0;
  directional.ring_light = 0;
  for (double angle : {0.0, 0.5, 1.0, 1.4}) {
    directional.directional = {{Eigen::Vector3d(0, std::sin(angle), -std::cos(angle)), 1.0}};
    EXPECT_NEAR(CentreShade(0.0, directional, matte), 0.6 * std::cos(angle), 1e-4) << angle;
  }
  // From behind the surface: dark; background where nothing is hit.
  directional.directional = {{Eigen::Vector3d(0, 0, 1), 1.0}};
  EXPECT_NEAR(CentreShade(0.0, directional, matte), 0.0, 1e-6);

  // Specular adds a highlight for the ring light, and the output is clamped.
  Material shiny = matte;
  shiny.specular = 0.5;
  EXPECT_GT(CentreShade(0.0, ring, shiny), facing);
  ring.ring_light = 5;
  EXPECT_EQ(CentreShade(0.0, ring, shiny), 1.0f);
}

void ShadowsDarkenOccludedPoints(RenderOptions::Method method) {
  // A plate at z = 0 and a small block floating above it.
  Material matte;
  matte.specular = 0;
  const Assembly scene = MakeScene(
      {{MakeCenteredBox(Eigen::Vector3d(200, 200, 2)), Rigid3::Translation({0, 0, -1}), matte},
       {MakeCenteredBox(Eigen::Vector3d(10, 10, 10)), Rigid3::Translation({0, 30, 30}), matte}});
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world = Rigid3::LookAt(Eigen::Vector3d(0, 0, 150), Eigen::Vector3d(0, 0, 0),
                                               Eigen::Vector3d::UnitY());
  RenderOptions options;
  options.method = method;
  options.shading.ring_light = 0;
  options.shading.ambient = 0.1;
  options.shading.background = 0.25;
  // Light travelling along -y and -z at 45 degrees: the block's shadow falls at y ~ 0.
  options.shading.directional = {{Eigen::Vector3d(0, -1, -1), 1.0}};
  const Eigen::Vector2i under = PixelOf(camera, cam_from_world, {0, 0, 0});
  const Eigen::Vector2i lit = PixelOf(camera, cam_from_world, {0, -40, 0});
  const RenderBuffers without = Render(raycaster, camera, cam_from_world, options);
  options.shading.shadows = true;
  const RenderBuffers with = Render(raycaster, camera, cam_from_world, options);
  EXPECT_NEAR(without.shaded.at<float>(under.y(), under.x()), without.shaded.at<float>(lit.y(), lit.x()), 1e-3);
  EXPECT_NEAR(with.shaded.at<float>(lit.y(), lit.x()), without.shaded.at<float>(lit.y(), lit.x()), 1e-6);
  EXPECT_NEAR(with.shaded.at<float>(under.y(), under.x()), 0.7 * 0.1, 1e-4);  // ambient only
  // Hidden parts cast no shadow.
  options.hidden_parts = {1};
  const RenderBuffers hidden = Render(raycaster, camera, cam_from_world, options);
  EXPECT_NEAR(hidden.shaded.at<float>(under.y(), under.x()), without.shaded.at<float>(under.y(), under.x()), 1e-6);
}

TEST(ShadingTest, ShadowsDarkenOccludedPoints) {
  for (RenderOptions::Method method : kBothMethods) {
    SCOPED_TRACE(method == RenderOptions::Method::kRaster ? "raster" : "raycast");
    ShadowsDarkenOccludedPoints(method);
  }
}

TEST(RendererTest, DeterministicAcrossThreadCountsAndTraversalModes) {
  const Assembly scene = BoxAndSphereScene();
  const Camera camera = Camera::Pinhole(333, 251, 300, 300, 166, 125, {-0.1, 0.01, 0, 0, 0});
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(70, -50, 120), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ());
  RenderOptions options;
  options.shading.directional = {{Eigen::Vector3d(1, 1, -2), 0.5}};
  options.shading.shadows = true;
  RenderBuffers reference;
  {
    ThreadLimit limit(1);
    const Raycaster raycaster(scene);
    reference = Render(raycaster, camera, cam_from_world, options);
  }
  EXPECT_GT(CountEqual(reference.part_id, 1), 100);
  for (int threads : {2, 3}) {
    ThreadLimit limit(threads);
    const Raycaster raycaster(scene);
    for (bool streams : {false, true}) {
      for (int tile : {16, 8, 32}) {
        options.ray_streams = streams;
        options.tile_size = tile;
        const RenderBuffers buffers = Render(raycaster, camera, cam_from_world, options);
        const std::string where = "threads " + std::to_string(threads) + " streams " +
                                  std::to_string(streams) + " tile " + std::to_string(tile);
        EXPECT_TRUE(BitEqual(buffers.depth, reference.depth)) << where;
        EXPECT_TRUE(BitEqual(buffers.part_id, reference.part_id)) << where;
        EXPECT_TRUE(BitEqual(buffers.triangle_id, reference.triangle_id)) << where;
        EXPECT_TRUE(BitEqual(buffers.normal, reference.normal)) << where;
        EXPECT_TRUE(BitEqual(buffers.shaded, reference.shaded)) << where;
      }
    }
  }
}

TEST(RendererTest, UnrequestedBuffersAreEmptyAndOptionsAreChecked) {
  const Assembly scene = FrontBackScene();
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  RenderOptions options;
  options.shaded = false;
  options.triangle_id = false;
  const RenderBuffers buffers = Render(raycaster, camera, TopCamera(), options);
  EXPECT_TRUE(buffers.shaded.empty());
  EXPECT_TRUE(buffers.triangle_id.empty());
  EXPECT_EQ(buffers.depth.size(), cv::Size(camera.width(), camera.height()));
  EXPECT_EQ(buffers.normal.size(), cv::Size(camera.width(), camera.height()));
  // Background normals are zero.
  EXPECT_EQ(buffers.normal.at<cv::Vec3f>(0, 0), cv::Vec3f(0, 0, 0));

  options.tile_size = 6;
  EXPECT_THROW(Render(raycaster, camera, TopCamera(), options), InternalError);
  options.tile_size = 16;
  options.shading.ambient = -1;
  EXPECT_THROW(Render(raycaster, camera, TopCamera(), options), InternalError);
  options.shading.ambient = 0;
  options.shading.directional = {{Eigen::Vector3d::Zero(), 1.0}};
  EXPECT_THROW(Render(raycaster, camera, TopCamera(), options), InternalError);
}

TEST(RendererTest, RenderIntoReusesBuffersAndMatchesRender) {
  const Assembly scene = BoxAndSphereScene();
  const Raycaster raycaster(scene);
  const Camera camera = TestPinhole();
  const Rigid3 cam_from_world =
      Rigid3::LookAt(Eigen::Vector3d(30, 20, 150), Eigen::Vector3d(5, 0, 0), Eigen::Vector3d::UnitY());
  RenderBuffers buffers;
  RenderOptions options;
  RenderInto(raycaster, camera, cam_from_world, options, &buffers);
  const uchar* depth_data = buffers.depth.data;
  RenderInto(raycaster, camera, TopCamera(), options, &buffers);
  EXPECT_EQ(buffers.depth.data, depth_data);  // the same allocation, new content
  const RenderBuffers fresh = Render(raycaster, camera, TopCamera(), options);
  EXPECT_TRUE(BitEqual(buffers.depth, fresh.depth));
  EXPECT_TRUE(BitEqual(buffers.normal, fresh.normal));
  EXPECT_TRUE(BitEqual(buffers.shaded, fresh.shaded));
  options.shaded = false;
  RenderInto(raycaster, camera, TopCamera(), options, &buffers);
  EXPECT_TRUE(buffers.shaded.empty());
  // A view into a larger image is replaced by a continuous buffer.
  cv::Mat big(camera.height() + 10, camera.width() + 10, CV_32F);
  buffers.depth = big(cv::Rect(5, 5, camera.width(), camera.height()));
  RenderInto(raycaster, camera, TopCamera(), options, &buffers);
  EXPECT_TRUE(buffers.depth.isContinuous());
  EXPECT_TRUE(BitEqual(buffers.depth, fresh.depth));
}

TEST(RaycasterTest, MovedRaycasterStillCasts) {
  Raycaster first(FrontBackScene());
  Raycaster second = std::move(first);
  const Ray3 down{Eigen::Vector3d(0, 0, 100), -Eigen::Vector3d::UnitZ()};
  EXPECT_EQ(second.Cast(std::span<const Ray3>(&down, 1))[0].part, 0);
  Raycaster third(Assembly{});
  third = std::move(second);
  EXPECT_EQ(third.Cast(std::span<const Ray3>(&down, 1))[0].part, 0);
  EXPECT_EQ(third.part_count(), 3);
}

TEST(RaycasterTest, EmptyAssemblyHitsNothing) {
  const Assembly scene;
  const Raycaster raycaster(scene);
  EXPECT_EQ(raycaster.part_count(), 0);
  const RenderBuffers buffers = Render(raycaster, TestPinhole(), TopCamera());
  EXPECT_EQ(CountEqual(buffers.part_id, -1), 320 * 240);
  const RenderBuffers telecentric =
      Render(raycaster, Camera::Telecentric(32, 24, 1, 1, 16, 12), TopCamera());
  EXPECT_EQ(CountEqual(telecentric.part_id, -1), 32 * 24);
}

}  // namespace
}  // namespace cadinspect
