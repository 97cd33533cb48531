#include "cadinspect/sim/turntable.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <map>
#include <limits>
#include <numbers>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kOnFaceMm = 0.05;  // a point this close to a defect's face plane is on it

void RequireFinitePositive(double value, const char* field) {
  if (!(std::isfinite(value) && value > 0)) {
    throw InputError("<options>", field, "expected a finite number > 0");
  }
}

}  // namespace

Mesh MakeTurntablePart() {
  // The L profile in the part's (x, z) plane, counter-clockwise seen from -y, extruded
  // 18 mm along y: the prism's (x, y, z) becomes the part's (x, 9 - z, y).
  const std::vector<Eigen::Vector2d> profile = {
      {-15.0, 0.0}, {15.0, 0.0}, {15.0, 8.0}, {-1.0, 8.0}, {-1.0, 14.0}, {-15.0, 14.0}};
  const Mesh prism = MakePrism(profile, 18.0);
  Eigen::Matrix3d part_from_prism;
  part_from_prism << 1, 0, 0,  //
      0, 0, -1,                //
      0, 1, 0;
  return prism.Transformed(Rigid3(part_from_prism, Eigen::Vector3d(0.0, 9.0, 0.0)));
}

std::string ToString(TurntableDefect::Kind kind) {
  return kind == TurntableDefect::Kind::kScratch ? "scratch" : "dent";
}

namespace {

// A point of the defect's face in the defect's frame: along the scratch (t, from its
// start) and across it (s, towards n x direction), or for a dent s = distance from
// the centre.
struct FacePoint {
  bool on_face = false;
  double along = 0;
  double across = 0;
  Eigen::Vector3d across_axis = Eigen::Vector3d::Zero();  // unit, in the face plane
};

FacePoint ToFace(const TurntableDefect& defect, const Eigen::Vector3d& point_in_part) {
  FacePoint face;
  const Eigen::Vector3d n = defect.face_normal.normalized();
  const Eigen::Vector3d offset = point_in_part - defect.start;
  face.on_face = std::abs(offset.dot(n)) <= kOnFaceMm;
  const Eigen::Vector3d in_plane = offset - offset.dot(n) * n;
  if (defect.kind == TurntableDefect::Kind::kDent) {
    face.across = in_plane.norm();
    if (face.across > 1e-12) face.across_axis = in_plane / face.across;
    return face;
  }
  const Eigen::Vector3d along_axis = (defect.end - defect.start).normalized();
  face.across_axis = n.cross(along_axis);
  face.along = in_plane.dot(along_axis);
  face.across = in_plane.dot(face.across_axis);
  return face;
}

}  // namespace

double TurntableDefect::Distance(const Eigen::Vector3d& point_in_part) const {
  const FacePoint face = ToFace(*this, point_in_part);
  if (!face.on_face) return std::numeric_limits<double>::infinity();
  const double radius = 0.5 * width_mm;
  if (kind == Kind::kDent) return std::max(0.0, face.across - radius);
  const double length = (end - start).norm();
  const double beyond = std::max({0.0, -face.along, face.along - length});
  return std::hypot(beyond, std::max(0.0, std::abs(face.across) - radius));
}

bool TurntableDefect::PerturbNormal(const Eigen::Vector3d& point_in_part,
                                    Eigen::Vector3d* normal) const {
  if (Distance(point_in_part) > 0) return false;
  const FacePoint face = ToFace(*this, point_in_part);
  if (face.across == 0) return false;  // the groove's bottom line, the dent's centre
  double tilt_deg = slope_deg;
  if (kind == Kind::kDent) {
    tilt_deg = min_slope_deg + (slope_deg - min_slope_deg) * std::min(1.0, face.across / (0.5 * width_mm));
  }
  // The wall leans towards the centre line (scratch) or the centre (dent).
  const Eigen::Vector3d to_centre = face.across > 0 ? -face.across_axis : face.across_axis;
  const double tilt = tilt_deg * kDegToRad;
  *normal = (std::cos(tilt) * face_normal.normalized() + std::sin(tilt) * to_centre).normalized();
  return true;
}

double TurntableDefect::AreaMm2() const {
  const double radius = 0.5 * width_mm;
  if (kind == Kind::kDent) return std::numbers::pi * radius * radius;
  return width_mm * (end - start).norm();
}

std::vector<TurntableDefect> TurntableSampleDefects(const std::string& part_name) {
  using Kind = TurntableDefect::Kind;
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ();
  if (part_name == "scratches") {
    TurntableDefect deep{Kind::kScratch, "deep_scratch", up, {5.0, -6.0, 8.0}, {13.0, 3.0, 8.0},
                         0.5, 18.0};
    TurntableDefect fine{Kind::kScratch, "fine_scratch", up, {-13.0, -5.0, 14.0},
                         {-4.0, 6.0, 14.0}, 0.25, 6.0};
    return {deep, fine};
  }
  if (part_name == "dent") {
    return {TurntableDefect{Kind::kDent, "dent", up, {8.0, 2.0, 8.0}, {8.0, 2.0, 8.0}, 2.4, 20.0,
                            5.0}};
  }
  if (part_name == "clean") return {};
  throw InputError("<options>", "part", "expected one of scratches, dent, clean (got '" + part_name + "')");
}

ShadingOptions TurntableStationOptions::DefaultLighting() {
  ShadingOptions shading;
  shading.ambient = 0.4;
  shading.ring_light = 0.6;
  const double tilt = 15.0 * kDegToRad;
  // Directions the light travels; the camera sits on the -y side of the table.
  shading.directional = {DirectionalLight{Eigen::Vector3d(0, 0, -1), 0.5},
                         DirectionalLight{Eigen::Vector3d(0, -std::sin(tilt), -std::cos(tilt)), 0.4}};
  return shading;
}

void TurntableStationOptions::Check() const {
  if (width < 16 || height < 16) throw InputError("<options>", "width", "expected an image of at least 16 x 16");
  RequireFinitePositive(px_per_mm, "px_per_mm");
  if (!(tilt_deg >= 0 && tilt_deg < 80)) throw InputError("<options>", "tilt_deg", "expected 0 <= tilt < 80");
  RequireFinitePositive(standoff_mm, "standoff_mm");
  if (!std::isfinite(aim_height_mm)) throw InputError("<options>", "aim_height_mm", "expected a finite number");
  RequireFinitePositive(angle_step_deg, "angle_step_deg");
  if (angle_step_deg > 90) throw InputError("<options>", "angle_step_deg", "expected at most 90 degrees");
  if (!(albedo_variation >= 0 && albedo_variation < 1)) {
    throw InputError("<options>", "albedo_variation", "expected 0 <= variation < 1");
  }
  if (!(table_albedo >= 0 && table_albedo <= 1)) throw InputError("<options>", "table_albedo", "expected 0..1");
  if (!(noise_sigma >= 0 && std::isfinite(noise_sigma))) {
    throw InputError("<options>", "noise_sigma", "expected a finite number >= 0");
  }
  if (pixel_samples < 1 || pixel_samples > 8) throw InputError("<options>", "pixel_samples", "expected 1..8");
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 10)) throw InputError("<options>", "blur_sigma_px", "expected 0..10 px");
  if (!(shininess_variation >= 0 && shininess_variation <= 0.9)) {
    throw InputError("<options>", "shininess_variation", "expected 0..0.9");
  }
  if (!(edge_radius_mm >= 0 && edge_radius_mm <= 5)) throw InputError("<options>", "edge_radius_mm", "expected 0..5 mm");
  lighting.Check();
}

std::vector<Eigen::Vector3d> TurntableBoard::InnerCorners() const {
  std::vector<Eigen::Vector3d> corners;
  for (int j = 0; j + 1 < squares_y; ++j) {
    for (int i = 0; i + 1 < squares_x; ++i) corners.emplace_back(i * square_mm, j * square_mm, 0.0);
  }
  return corners;
}

Rigid3 TurntableBoard::TableFromBoard() const {
  // The board's centre at offset_mm; its origin is the first inner corner.
  const Rigid3 yaw = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), yaw_deg * kDegToRad);
  const Eigen::Vector3d half(0.5 * (squares_x - 2) * square_mm, 0.5 * (squares_y - 2) * square_mm, 0);
  return Rigid3::Translation(Eigen::Vector3d(offset_mm.x(), offset_mm.y(), 0)) * yaw *
         Rigid3::Translation(-half);
}

TurntableStation::TurntableStation(std::shared_ptr<const Mesh> part, const Rigid3& table_from_part,
                                   std::vector<TurntableDefect> defects,
                                   const TurntableStationOptions& options)
    : part_(std::move(part)),
      table_from_part_(table_from_part),
      defects_(std::move(defects)),
      options_(options) {
  CADINSPECT_CHECK(part_ != nullptr);
  options_.Check();
  const double cx = 0.5 * (options_.width - 1), cy = 0.5 * (options_.height - 1);
  camera_ = Camera::Telecentric(options_.width, options_.height, options_.px_per_mm,
                                options_.px_per_mm, cx, cy);
  const double tilt = options_.tilt_deg * kDegToRad;
  const Eigen::Vector3d target(0, 0, options_.aim_height_mm);
  const Eigen::Vector3d eye =
      target + options_.standoff_mm * Eigen::Vector3d(0, -std::sin(tilt), std::cos(tilt));
  cam_from_table_ = Rigid3::LookAt(eye, target, Eigen::Vector3d::UnitZ());
  Assembly scene;
  Part p;
  p.name = "part";
  p.mesh = part_;
  p.material = options_.part_material;
  scene.parts.push_back(p);
  raycaster_ = std::make_unique<Raycaster>(scene);
  // A few smooth waves of colour over the part (wavelengths 6..20 mm), and others of
  // roughness.
  const auto waves = [&](std::uint64_t stream) {
    Random random = Random::Stream(options_.seed, stream);
    std::vector<Eigen::Vector4d> out;
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector3d direction(random.Normal(), random.Normal(), random.Normal());
      direction.normalize();
      const double wavelength = random.Uniform(6.0, 20.0);
      const Eigen::Vector3d k = direction * (2 * std::numbers::pi / wavelength);
      out.emplace_back(k.x(), k.y(), k.z(), random.Uniform(0, 2 * std::numbers::pi));
    }
    return out;
  };
  colour_waves_ = waves(0xC010);
  roughness_waves_ = waves(0x5106);
  if (options_.edge_radius_mm > 0) {
    // The convex creases: edges shared by two triangles whose normals differ by more than
    // 20 degrees, the second triangle's third corner behind the first one's plane.
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::vector<std::size_t>> users;
    const auto& triangles = part_->triangles();
    for (std::size_t t = 0; t < triangles.size(); ++t) {
      for (int e = 0; e < 3; ++e) {
        const std::uint32_t u = triangles[t][e], w = triangles[t][(e + 1) % 3];
        users[{std::min(u, w), std::max(u, w)}].push_back(t);
      }
    }
    const auto& vertices = part_->vertices();
    const auto& normals = part_->face_normals();
    for (const auto& [edge, faces] : users) {
      if (faces.size() != 2) continue;
      const Eigen::Vector3d n1 = normals[faces[0]].cast<double>(), n2 = normals[faces[1]].cast<double>();
      const double angle = std::acos(std::clamp(n1.dot(n2), -1.0, 1.0));
      if (angle < 20 * kDegToRad || angle > 170 * kDegToRad) continue;
      const Eigen::Vector3d a = vertices[edge.first].cast<double>(), b = vertices[edge.second].cast<double>();
      Eigen::Vector3d third = a;
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t v = triangles[faces[1]][c];
        if (v != edge.first && v != edge.second) third = vertices[v].cast<double>();
      }
      if (n1.dot(third - a) >= 0) continue;  // concave
      rounded_edges_.push_back({a, b, n1, n2, angle, options_.edge_radius_mm * std::tan(0.5 * angle)});
    }
  }
}

Eigen::Vector3d TurntableStation::ShadingNormal(const Eigen::Vector3d& point_in_part,
                                                const Eigen::Vector3d& face_normal) const {
  Eigen::Vector3d normal = face_normal;  // not normalised until the edges are done
  for (const RoundedEdge& edge : rounded_edges_) {
    // The edge's face this point lies on, and the other one.
    const bool first = face_normal.dot(edge.normal_1) > 0.999;
    if (!first && face_normal.dot(edge.normal_2) <= 0.999) continue;
    if (std::abs(face_normal.dot(point_in_part - edge.a)) > 1e-3) continue;  // another face in the plane
    const Eigen::Vector3d along = (edge.b - edge.a).normalized();
    const double s = along.dot(point_in_part - edge.a);
    if (s < 0 || s > (edge.b - edge.a).norm()) continue;
    const double d = (point_in_part - edge.a - s * along).norm();  // in the face, to the crease
    if (d >= edge.extent_mm) continue;
    // On the fillet's half over this face, the arc from the tangent point (extent from the
    // crease) turns the normal by asin(offset / r), up to half the dihedral angle.
    const double turn = std::min(0.5 * edge.angle, std::asin(std::min(1.0, (edge.extent_mm - d) / options_.edge_radius_mm)));
    // Towards the other face by that angle; at a corner the two edges' slopes add.
    const Eigen::Vector3d other = first ? edge.normal_2 : edge.normal_1;
    const Eigen::Vector3d towards = (other - other.dot(face_normal) * face_normal).normalized();
    normal += std::tan(turn) * towards;
  }
  normal.normalize();
  for (const TurntableDefect& defect : defects_) {
    if (defect.PerturbNormal(point_in_part, &normal)) break;
  }
  return normal.normalized();
}

Shader::SurfaceMaterial TurntableStation::MaterialAt(const Eigen::Vector3d& point_in_part) const {
  Shader::SurfaceMaterial material = Shader::ToSurfaceMaterial(options_.part_material);
  material.albedo = static_cast<float>(Albedo(point_in_part));
  if (options_.shininess_variation > 0) {
    double wave = 0;
    for (const Eigen::Vector4d& w : roughness_waves_) wave += std::sin(w.head<3>().dot(point_in_part) + w[3]);
    wave /= static_cast<double>(roughness_waves_.size());
    material.shininess = static_cast<float>(material.shininess * (1.0 + options_.shininess_variation * wave));
  }
  return material;
}

int TurntableStation::frame_count() const {
  return std::max(1, static_cast<int>(std::lround(360.0 / options_.angle_step_deg)));
}

Rigid3 TurntableStation::TableRotation(double angle_deg) {
  return Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), angle_deg * kDegToRad);
}

double TurntableStation::Albedo(const Eigen::Vector3d& point_in_part) const {
  double wave = 0;
  for (const Eigen::Vector4d& w : colour_waves_) {
    wave += std::sin(w.head<3>().dot(point_in_part) + w[3]);
  }
  wave /= static_cast<double>(colour_waves_.size());
  return options_.part_material.albedo * (1.0 + options_.albedo_variation * wave);
}

namespace {

// 8-bit grey of a value 0..1 with the sensor's noise.
std::uint8_t ToGrey(double value, double noise_sigma, Random* random) {
  const double grey = 255.0 * value + (noise_sigma > 0 ? noise_sigma * random->Normal() : 0.0);
  return static_cast<std::uint8_t>(std::clamp(std::lround(grey), 0l, 255l));
}

}  // namespace

cv::Mat TurntableStation::Image(int frame) const {
  const Rigid3 cam_from_part = cam_from_table_ * TableRotation(AngleDeg(frame)) * table_from_part_;
  const Rigid3 part_from_cam = cam_from_part.Inverse();
  // The light at n x n samples per pixel: a camera n times finer over the same view
  // (pixel centres at (u + 0.5) n - 0.5), averaged back over each pixel's area.
  const int n = options_.pixel_samples;
  const Camera fine = n == 1 ? camera_
                             : Camera::Telecentric(camera_.width() * n, camera_.height() * n, camera_.fx() * n,
                                                   camera_.fy() * n, (camera_.cx() + 0.5) * n - 0.5,
                                                   (camera_.cy() + 0.5) * n - 0.5);
  RenderOptions render;
  render.triangle_id = false;
  render.shaded = false;
  const RenderBuffers buffers = Render(*raycaster_, fine, cam_from_part, render);
  // Lights are fixed in the table frame; the eye looks along +z (telecentric).
  const Shader shader(options_.lighting, cam_from_table_);
  const Eigen::Vector3f to_eye(0, 0, -1);
  const Eigen::Vector3f table_normal =
      (cam_from_table_.rotation() * Eigen::Vector3d::UnitZ()).cast<float>();
  Shader::SurfaceMaterial table_material{static_cast<float>(options_.table_albedo), 0.0f, 1.0f};
  const double table_grey = shader.Shade(table_material, table_normal, to_eye, nullptr);
  const Eigen::Matrix3d part_from_cam_rotation = part_from_cam.rotation();
  cv::Mat light(fine.height(), fine.width(), CV_64F);
  tbb::parallel_for(0, fine.height(), [&](int v) {
    double* out = light.ptr<double>(v);
    for (int u = 0; u < fine.width(); ++u) {
      double value = table_grey;
      if (buffers.part_id.at<int>(v, u) >= 0) {
        const Ray3 ray = fine.Unproject(Eigen::Vector2d(u, v));
        const double depth = buffers.depth.at<float>(v, u);
        const Eigen::Vector3d point_in_cam =
            ray.origin + ray.direction * ((depth - ray.origin.z()) / ray.direction.z());
        const Eigen::Vector3d point_in_part = part_from_cam * point_in_cam;
        const cv::Vec3f& nv = buffers.normal.at<cv::Vec3f>(v, u);
        const Eigen::Vector3d normal_in_part =
            ShadingNormal(point_in_part, (part_from_cam_rotation * Eigen::Vector3d(nv[0], nv[1], nv[2])).normalized());
        const Shader::SurfaceMaterial material = MaterialAt(point_in_part);
        const Eigen::Vector3f normal_in_cam =
            (cam_from_part.rotation() * normal_in_part).normalized().cast<float>();
        value = shader.Shade(material, normal_in_cam, to_eye, nullptr);
      }
      out[u] = value;
    }
  });
  if (n > 1) cv::resize(light, light, cv::Size(camera_.width(), camera_.height()), 0, 0, cv::INTER_AREA);
  if (options_.blur_sigma_px > 0)
    cv::GaussianBlur(light, light, cv::Size(0, 0), options_.blur_sigma_px, options_.blur_sigma_px, cv::BORDER_REPLICATE);
  cv::Mat image(options_.height, options_.width, CV_8U);
  tbb::parallel_for(0, options_.height, [&](int v) {
    Random random = Random::Stream(options_.seed, static_cast<std::uint64_t>(frame) * 100003u + v);
    const double* in = light.ptr<double>(v);
    for (int u = 0; u < options_.width; ++u)
      image.at<std::uint8_t>(v, u) = ToGrey(in[u], options_.noise_sigma, &random);
  });
  return image;
}

cv::Mat TurntableStation::BoardImage(const TurntableBoard& board, double angle_deg) const {
  const Rigid3 board_from_cam =
      (cam_from_table_ * TableRotation(angle_deg) * board.TableFromBoard()).Inverse();
  const Shader shader(options_.lighting, cam_from_table_);
  const Eigen::Vector3f to_eye(0, 0, -1);
  const Eigen::Vector3f normal =
      (cam_from_table_.rotation() * Eigen::Vector3d::UnitZ()).cast<float>();
  const auto shade = [&](double albedo) {
    return shader.Shade(Shader::SurfaceMaterial{static_cast<float>(albedo), 0.0f, 1.0f}, normal,
                        to_eye, nullptr);
  };
  const double white = shade(0.8), black = shade(0.06), table = shade(options_.table_albedo);
  // Squares span [-1, squares - 1] * square in board coordinates (origin: first inner corner).
  const double s = board.square_mm;
  constexpr int kSamples = 4;  // 4 x 4 samples per pixel
  cv::Mat image(options_.height, options_.width, CV_8U);
  tbb::parallel_for(0, options_.height, [&](int v) {
    Random random = Random::Stream(options_.seed ^ 0xB0A4D, static_cast<std::uint64_t>(
                                                                std::lround(angle_deg * 1000)) * 100003u + v);
    for (int u = 0; u < options_.width; ++u) {
      double sum = 0;
      for (int sy = 0; sy < kSamples; ++sy) {
        for (int sx = 0; sx < kSamples; ++sx) {
          const Eigen::Vector2d pixel(u - 0.5 + (sx + 0.5) / kSamples, v - 0.5 + (sy + 0.5) / kSamples);
          const Ray3 ray = camera_.Unproject(pixel);
          const Eigen::Vector3d origin = board_from_cam * ray.origin;
          const Eigen::Vector3d direction = board_from_cam.rotation() * ray.direction;
          const Eigen::Vector3d p = origin - direction * (origin.z() / direction.z());
          const double i = std::floor(p.x() / s) + 1, j = std::floor(p.y() / s) + 1;
          if (i < -1 || j < -1 || i > board.squares_x || j > board.squares_y) {
            sum += table;
          } else if (i < 0 || j < 0 || i >= board.squares_x || j >= board.squares_y) {
            sum += white;  // the board's white margin, one square wide
          } else {
            sum += (static_cast<long>(i + j) % 2 == 0) ? black : white;
          }
        }
      }
      image.at<std::uint8_t>(v, u) = ToGrey(sum / (kSamples * kSamples), options_.noise_sigma, &random);
    }
  });
  return image;
}

}  // namespace cadinspect
