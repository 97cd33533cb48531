#include "cadinspect/lens/station.h"

#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr char kStation[] = "<lens station>";
constexpr char kSample[] = "<lens sample>";
constexpr int kMaxFramesPerPose = 63;        // noise streams: 64 images per pose
constexpr std::uint64_t kRowStride = 1u << 20;  // noise streams: rows per image
constexpr double kMinSpacingMm = 15.0;       // between sampled defects (edge to edge + sizes)
constexpr double kMinDefectMm = 0.3;         // smallest sampled size: a few pixels when imaged
constexpr int kPlacementTries = 2000;
constexpr double kMinScratchAspect = 5.0;    // length / width of a sampled scratch, at least
constexpr double kMinScratchWidthMm = 0.2;  // narrower scratches are sampled as spots

// value finite and in [low, high] (strictly above low when open_low).
void RequireInRange(double value, double low, double high, bool open_low, const char* file,
                    const char* field, const std::string& expected) {
  const bool above_low = open_low ? value > low : value >= low;
  if (!(std::isfinite(value) && above_low && value <= high)) throw InputError(file, field, expected);
}

// The limit a defect of this kind is judged by in a zone.
double LimitOf(const ZoneLimits& limits, LensDefectKind kind) {
  return kind == LensDefectKind::kPunctual ? limits.max_punctual_mm : limits.max_linear_mm;
}

// Unit tangent of the surface at a point with normal n, at angle theta from the lens
// x axis's projection.
Eigen::Vector3d Tangent(const Eigen::Vector3d& normal, double theta) {
  const Eigen::Vector3d t1 = (Eigen::Vector3d::UnitX() - normal * normal.x()).normalized();
  const Eigen::Vector3d t2 = normal.cross(t1);
  return (std::cos(theta) * t1 + std::sin(theta) * t2).normalized();
}

// The distance from a point to the defect's core and the core's radius: a disc of the
// diameter for punctual ones, a capsule of the width round a centred segment of
// length - width for linear ones.
void DistanceToCore(const SimulatedLensDefect& defect, const Eigen::Vector3d& point,
                    double* distance, double* radius) {
  if (defect.kind == LensDefectKind::kPunctual) {
    *distance = (point - defect.centre_in_lens).norm();
    *radius = 0.5 * defect.size_mm;
    return;
  }
  const double half = 0.5 * std::max(0.0, defect.size_mm - defect.width_mm);
  const Eigen::Vector3d along = defect.direction_in_lens.normalized();
  const double t = std::clamp((point - defect.centre_in_lens).dot(along), -half, half);
  *distance = (point - (defect.centre_in_lens + t * along)).norm();
  *radius = 0.5 * defect.width_mm;
}

// Two independent standard normals from one Box-Muller pair (half the logarithms of
// Random::Normal, which keeps only the cosine).
struct NormalPair {
  double next = 0;
  bool has_next = false;
  double operator()(Random& random) {
    if (has_next) {
      has_next = false;
      return next;
    }
    double u1 = random.Uniform();
    if (u1 < 1e-300) u1 = 1e-300;
    const double u2 = random.Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    next = r * std::sin(2.0 * std::numbers::pi * u2);
    has_next = true;
    return r * std::cos(2.0 * std::numbers::pi * u2);
  }
};

std::uint8_t ToGrey(double value) {
  return static_cast<std::uint8_t>(std::floor(std::clamp(value, 0.0, 255.0) + 0.5));
}

}  // namespace

std::string ToString(LensDefectOptics optics) {
  return optics == LensDefectOptics::kOpaque ? "opaque" : "transparent";
}

bool SimulatedLensDefect::AboveLimit(const LensGuideline& guideline) const {
  return size_mm >= LimitOf(guideline[zone], kind);
}

void LensSampleOptions::Check() const {
  const double inf = std::numeric_limits<double>::infinity();
  RequireInRange(below_min, 0, 1, true, kSample, "below_min", "expected 0 < below_min <= below_max < 1");
  if (!(std::isfinite(below_max) && below_max >= below_min && below_max < 1))
    throw InputError(kSample, "below_max", "expected below_min <= below_max < 1");
  RequireInRange(above_min, 1, inf, false, kSample, "above_min", "expected 1 <= above_min <= above_max");
  if (!(std::isfinite(above_max) && above_max >= above_min))
    throw InputError(kSample, "above_max", "expected above_min <= above_max, finite");
  RequireInRange(margin_uv, 0, 0.5, false, kSample, "margin_uv", "expected 0 <= margin_uv < 0.5");
  if (margin_uv >= 0.5) throw InputError(kSample, "margin_uv", "expected 0 <= margin_uv < 0.5");
}

std::vector<SimulatedLensDefect> SampleLensDefects(const LensModel& lens,
                                                   const LensGuideline& guideline,
                                                   LensSampleKind kind, std::uint64_t seed,
                                                   const LensSampleOptions& options) {
  options.Check();
  CheckLensGuideline(guideline);
  std::vector<SimulatedLensDefect> defects;
  if (kind == LensSampleKind::kClean) return defects;
  Random random = Random::Stream(seed, 0x1E45);
  const LensModelOptions& shape = lens.options;
  // The narrowest half extent of the patch in mm per unit of u or v, to keep a linear
  // defect's ends inside the margin too.
  const double mm_per_uv = 0.5 * std::min(shape.length_mm, shape.width_mm * (1.0 - shape.taper));

  // One defect in `zone` of a size fraction in [low, high] of its limit: a random kind
  // (the other one when a limit is 0), a random optics, placed by rejection away from
  // the others. False when no place was found.
  auto add = [&](LensZone zone, double low, double high, bool below) {
    SimulatedLensDefect defect;
    defect.optics = random.Below(2) == 0 ? LensDefectOptics::kOpaque : LensDefectOptics::kTransparent;
    defect.kind = random.Below(2) == 0 ? LensDefectKind::kPunctual : LensDefectKind::kLinear;
    const ZoneLimits& limits = guideline[zone];
    if (LimitOf(limits, defect.kind) <= 0) {
      defect.kind = defect.kind == LensDefectKind::kPunctual ? LensDefectKind::kLinear
                                                            : LensDefectKind::kPunctual;
    }
    const double limit = LimitOf(limits, defect.kind);
    if (below && limit <= 0) return false;  // nothing is accepted: no below-limit defect
    const double fraction = random.Uniform(low, high);
    if (limit <= 0) {
      defect.size_mm = 1.0;  // any size is above a zero limit
    } else if (below) {
      // At least kMinDefectMm when that stays within the range.
      defect.size_mm = std::max(fraction * limit, std::min(kMinDefectMm, high * limit));
    } else {
      defect.size_mm = std::max(fraction * limit, kMinDefectMm);
    }
    // A linear defect is a scratch 0.3-0.5 mm wide and at least five times as long as
    // wide, so that it is linear by its shape too (the inspection tells the kinds by
    // shape, and judges each by its own limit); one too short for that at 0.2 mm wide is
    // a spot instead, of the same size.
    if (defect.kind == LensDefectKind::kLinear) {
      defect.width_mm = std::min(random.Uniform(0.3, 0.5), defect.size_mm / kMinScratchAspect);
      if (defect.width_mm < kMinScratchWidthMm) defect.kind = LensDefectKind::kPunctual;
    }
    if (defect.kind == LensDefectKind::kPunctual) {
      const double punctual_limit = LimitOf(limits, LensDefectKind::kPunctual);
      if (punctual_limit > 0 && limit > 0) defect.size_mm *= punctual_limit / limit;  // same fraction
      defect.width_mm = defect.size_mm;
    }
    defect.zone = zone;
    const double margin = options.margin_uv + 0.5 * defect.size_mm / mm_per_uv;
    const double span = 1.0 - margin;
    if (span <= 0) return false;
    for (int attempt = 0; attempt < kPlacementTries; ++attempt) {
      const Eigen::Vector2d uv(random.Uniform(-span, span), random.Uniform(-span, span));
      // The whole defect, with a millimetre to spare, in elements of its zone: the zone
      // map inspection sees is the CAD's, per element.
      const double reach = 0.5 * defect.size_mm + 1.0;
      const double du = reach / (0.5 * shape.length_mm), dv = reach / mm_per_uv;
      bool inside = true;
      for (const Eigen::Vector2d& probe : {uv, Eigen::Vector2d(uv.x() - du, uv.y()), Eigen::Vector2d(uv.x() + du, uv.y()),
                                           Eigen::Vector2d(uv.x(), uv.y() - dv), Eigen::Vector2d(uv.x(), uv.y() + dv)}) {
        if (lens.ElementZoneAt(probe.x(), probe.y()) != zone) inside = false;
      }
      if (!inside) continue;
      const Eigen::Vector3d centre = lens.Point(uv.x(), uv.y());
      bool apart = true;
      for (const SimulatedLensDefect& other : defects) {
        const double needed = kMinSpacingMm + 0.5 * (defect.size_mm + other.size_mm);
        if ((other.centre_in_lens - centre).norm() < needed) apart = false;
      }
      if (!apart) continue;
      defect.uv = uv;
      defect.centre_in_lens = centre;
      defect.direction_in_lens =
          Tangent(lens.Normal(uv.x(), uv.y()), random.Uniform(0.0, std::numbers::pi));
      defects.push_back(defect);
      return true;
    }
    return false;
  };

  auto random_zone = [&] { return static_cast<LensZone>(random.Below(kLensZoneCount)); };
  if (kind == LensSampleKind::kBelow) {
    for (int z = 0; z < kLensZoneCount; ++z) {
      const LensZone zone = static_cast<LensZone>(z);
      const int count = static_cast<int>(random.Below(static_cast<std::uint64_t>(guideline[zone].max_count) + 1));
      for (int i = 0; i < count; ++i) add(zone, options.below_min, options.below_max, true);
    }
    return defects;
  }
  // kAbove: the one defect that rejects the lens, then at most one accepted one.
  for (int attempt = 0; attempt < 16 && defects.empty(); ++attempt) {
    add(random_zone(), options.above_min, options.above_max, false);
  }
  CADINSPECT_CHECK(!defects.empty()) << "no place for an above-limit defect";
  if (random.Below(2) == 1) add(random_zone(), options.below_min, options.below_max, true);
  return defects;
}

void LensStationOptions::Check() const {
  stripes.Check();
  if (stripes.Frames() > kMaxFramesPerPose)
    throw InputError(kStation, "stripes.shift_px",
                     "expected at most " + std::to_string(kMaxFramesPerPose) + " frames (T / Delta)");
  const double inf = std::numeric_limits<double>::infinity();
  const std::string positive = "expected a finite number > 0";
  const std::string non_negative = "expected a finite number >= 0";
  const std::string fraction = "expected a fraction in [0, 1]";
  RequireInRange(monitor_distance_mm, 0, inf, true, kStation, "monitor_distance_mm", positive);
  RequireInRange(monitor_pixel_mm, 0, inf, true, kStation, "monitor_pixel_mm", positive);
  RequireInRange(uniform_level, 0, 255, false, kStation, "uniform_level", "expected 0 <= uniform_level <= 255");
  RequireInRange(stripe_gain, 0, inf, false, kStation, "stripe_gain", non_negative);
  RequireInRange(opaque_transmission, 0, 1, false, kStation, "opaque_transmission", fraction);
  RequireInRange(transparent_scatter, 0, 1, false, kStation, "transparent_scatter", fraction);
  RequireInRange(scatter_radius_mm, 0, inf, false, kStation, "scatter_radius_mm", non_negative);
  RequireInRange(monitor_blur_mm, 0, inf, false, kStation, "monitor_blur_mm", non_negative);
  RequireInRange(noise_sigma, 0, inf, false, kStation, "noise_sigma", non_negative);
}

LensStation::LensStation(const LensModel& lens, const LensSensor& sensor,
                         const LensStationOptions& options)
    : lens_(lens), sensor_(sensor), options_(options) {
  options_.Check();
  if (lens.mesh == nullptr || lens.mesh->empty())
    throw InputError(kStation, "lens", "expected a lens with a mesh");
  if (sensor.width < 1 || sensor.height < 1)
    throw InputError("<sensor>", "width", "expected an image of at least 1 x 1 pixels");
  if (!(std::isfinite(sensor.pixel_mm) && sensor.pixel_mm > 0))
    throw InputError("<sensor>", "pixel_mm", "expected a finite number > 0");
  if (!(std::isfinite(sensor.focal_mm) && sensor.focal_mm > 0))
    throw InputError("<sensor>", "focal_mm", "expected a finite number > 0");
  const double f_px = sensor.focal_mm / sensor.pixel_mm;
  camera_ = Camera::Pinhole(sensor.width, sensor.height, f_px, f_px, 0.5 * (sensor.width - 1),
                            0.5 * (sensor.height - 1));
  // The lens frame is the scene's world frame.
  Assembly scene;
  Part part;
  part.name = "lens";
  part.mesh = lens.mesh;
  part.mesh_source = "<freeform lens>";
  scene.parts.push_back(part);
  raycaster_ = std::make_unique<Raycaster>(scene);
}

LensPoseGeometry LensStation::Prepare(const ViewPose& view) const {
  const int width = camera_.width(), height = camera_.height();
  LensPoseGeometry geometry;
  geometry.view = view;
  geometry.element = cv::Mat(height, width, CV_32SC1, cv::Scalar(-1));
  geometry.depth_mm = cv::Mat(height, width, CV_32FC1, cv::Scalar(0));
  geometry.monitor_x = cv::Mat(height, width, CV_32FC1, cv::Scalar(0));
  geometry.hit_in_lens = cv::Mat(height, width, CV_32FC3, cv::Scalar(0, 0, 0));
  const double monitor_depth_mm = view.aim_distance_mm + options_.monitor_distance_mm;
  // The monitor plane is normal to the axis: one image pixel spans a constant length on it.
  geometry.monitor_px_per_image_px = monitor_depth_mm / camera_.fx() / options_.monitor_pixel_mm;

  const Rigid3 lens_from_cam = view.cam_from_lens.Inverse();
  std::vector<Ray3> rays_in_lens(static_cast<std::size_t>(width) * height);
  std::vector<Eigen::Vector3d> directions_in_cam(rays_in_lens.size());
  tbb::parallel_for(0, height, [&](int y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      const Ray3 ray_in_cam = camera_.Unproject(Eigen::Vector2d(x, y));
      directions_in_cam[i] = ray_in_cam.direction.normalized();
      rays_in_lens[i].origin = lens_from_cam * ray_in_cam.origin;
      rays_in_lens[i].direction = lens_from_cam.Rotate(directions_in_cam[i]);
    }
  });
  const std::vector<RayHit> hits = raycaster_->Cast(rays_in_lens);
  tbb::parallel_for(0, height, [&](int y) {
    auto* element = geometry.element.ptr<std::int32_t>(y);
    auto* depth = geometry.depth_mm.ptr<float>(y);
    auto* monitor_x = geometry.monitor_x.ptr<float>(y);
    auto* hit_in_lens = geometry.hit_in_lens.ptr<cv::Vec3f>(y);
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      const Eigen::Vector3d& d = directions_in_cam[i];
      // The thin lens does not turn the ray: it goes on straight to the monitor.
      monitor_x[x] = static_cast<float>(d.x() / d.z() * monitor_depth_mm / options_.monitor_pixel_mm);
      const RayHit& hit = hits[i];
      if (!hit.hit()) continue;
      element[x] = lens_.element_of_triangle[hit.triangle];
      depth[x] = static_cast<float>(hit.distance * d.z());
      const Eigen::Vector3d point = rays_in_lens[i].origin + hit.distance * rays_in_lens[i].direction;
      hit_in_lens[x] = cv::Vec3f(static_cast<float>(point.x()), static_cast<float>(point.y()),
                                 static_cast<float>(point.z()));
    }
  });
  return geometry;
}

LensPoseImages LensStation::Acquire(const LensPoseGeometry& geometry,
                                    const std::vector<SimulatedLensDefect>& defects,
                                    int pose_index) const {
  CADINSPECT_CHECK_GE(pose_index, 0);
  const int width = camera_.width(), height = camera_.height();
  CADINSPECT_CHECK(geometry.element.rows == height && geometry.element.cols == width);
  const LensStationOptions& o = options_;
  const double fx = camera_.fx();

  // Per-pixel coverage by transparent and opaque defects, computed only inside each
  // defect's projected bounding box (the rest of the image is untouched).
  cv::Mat transparent(height, width, CV_32FC1, cv::Scalar(0));
  cv::Mat opaque(height, width, CV_32FC1, cv::Scalar(0));
  for (const SimulatedLensDefect& defect : defects) {
    const Eigen::Vector3d centre_in_cam = geometry.view.cam_from_lens * defect.centre_in_lens;
    Eigen::Vector2d centre_px;
    if (!camera_.Project(centre_in_cam, &centre_px)) continue;
    // Half the defect plus the soft edge, at its nearest possible depth.
    const double edge_mm = 2.0 * centre_in_cam.z() / fx;
    const double extent_mm = 0.5 * std::max(defect.size_mm, defect.width_mm) + edge_mm;
    const double nearest_mm = centre_in_cam.z() - extent_mm;
    if (nearest_mm <= 0) continue;
    const double radius_px = extent_mm * fx / nearest_mm + 2.0;
    const int x0 = std::max(0, static_cast<int>(std::floor(centre_px.x() - radius_px)));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(centre_px.x() + radius_px)));
    const int y0 = std::max(0, static_cast<int>(std::floor(centre_px.y() - radius_px)));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(centre_px.y() + radius_px)));
    cv::Mat& coverage = defect.optics == LensDefectOptics::kTransparent ? transparent : opaque;
    for (int y = y0; y <= y1; ++y) {
      const auto* element = geometry.element.ptr<std::int32_t>(y);
      const auto* depth = geometry.depth_mm.ptr<float>(y);
      const auto* hit = geometry.hit_in_lens.ptr<cv::Vec3f>(y);
      auto* out = coverage.ptr<float>(y);
      for (int x = x0; x <= x1; ++x) {
        if (element[x] < 0) continue;  // the monitor seen past the lens: no defect
        double distance = 0, radius = 0;
        DistanceToCore(defect, Eigen::Vector3d(hit[x][0], hit[x][1], hit[x][2]), &distance, &radius);
        // A soft edge one pixel footprint wide: the fraction of the pixel inside.
        const double footprint_mm = depth[x] / fx;
        const double c = std::clamp(0.5 + (radius - distance) / footprint_mm, 0.0, 1.0);
        out[x] = std::max(out[x], static_cast<float>(c));
      }
    }
  }

  const StripeOptions& stripes = o.stripes;
  const int frames = stripes.Frames();
  LensPoseImages images;
  images.uniform = cv::Mat(height, width, CV_8UC1);
  images.stripes.resize(frames);
  for (cv::Mat& frame : images.stripes) frame = cv::Mat(height, width, CV_8UC1);
  // The box each pixel sees on the monitor (its footprint, widened by the defocus) and
  // the scatter window of a transparent defect, in monitor pixels.
  const double box_px = std::max(geometry.monitor_px_per_image_px, o.monitor_blur_mm / o.monitor_pixel_mm);
  const double scatter_px = o.scatter_radius_mm / o.monitor_pixel_mm;
  const double absorbed = 1.0 - o.opaque_transmission;
  const std::uint64_t pose = static_cast<std::uint64_t>(pose_index);
  auto stream = [&](int image, int y) {
    return Random::Stream(o.seed, (pose * (kMaxFramesPerPose + 1) + image) * kRowStride + y);
  };
  // Rows in parallel; each (image, row) draws from its own stream, so the result does
  // not depend on the thread count.
  tbb::parallel_for(0, height, [&](int y) {
    const auto* c_t = transparent.ptr<float>(y);
    const auto* c_o = opaque.ptr<float>(y);
    const auto* monitor_x = geometry.monitor_x.ptr<float>(y);
    {
      Random random = stream(0, y);
      NormalPair normal;
      auto* out = images.uniform.ptr<std::uint8_t>(y);
      for (int x = 0; x < width; ++x) {
        const double clean = o.uniform_level * (1.0 - absorbed * c_o[x]);
        out[x] = ToGrey(clean + o.noise_sigma * normal(random));
      }
    }
    for (int n = 0; n < frames; ++n) {
      Random random = stream(1 + n, y);
      NormalPair normal;
      auto* out = images.stripes[n].ptr<std::uint8_t>(y);
      for (int x = 0; x < width; ++x) {
        const double mx = monitor_x[x];
        const double p = StripeCoverage(stripes, mx - 0.5 * box_px, mx + 0.5 * box_px, n);
        double value = (1.0 - absorbed * c_o[x]) * p;
        if (c_t[x] > 0) {
          // The scattered part gathers the monitor within the scatter radius.
          const double s = o.transparent_scatter * c_t[x];
          const double b = scatter_px > 0 ? StripeCoverage(stripes, mx - scatter_px, mx + scatter_px, n) : p;
          value = (1.0 - s) * value + s * b;
        }
        out[x] = ToGrey(o.stripe_gain * value + o.noise_sigma * normal(random));
      }
    }
  });
  return images;
}

}  // namespace cadinspect
