// The procedural lens (areas, normals, zones, the wrap, options) and the simulated
// station: what each pixel sees, a homogeneous aspect background on a clean lens,
// transparent defects bright in the aspect image and absent from the uniform one,
// opaque ones dark, imaged areas against the true ones, determinism, and the sampled
// defect sets against the guideline.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "cadinspect/inspect/lens/aspect_image.h"
#include "cadinspect/lens/lens_model.h"
#include "cadinspect/lens/station.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/parallel.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

LensModelOptions CoarseOptions() {
  LensModelOptions options;
  options.grid_mm = 4.0;
  options.element_mm = 8.0;
  return options;
}

const LensModel& CoarseLens() {
  static const LensModel lens = MakeFreeformLens(CoarseOptions());
  return lens;
}

double AngleDeg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * kRadToDeg;
}

TEST(LensModel, ElementAreasAddUpToTheMesh) {
  const LensModel& lens = CoarseLens();
  ASSERT_TRUE(lens.mesh);
  EXPECT_EQ(lens.element_of_triangle.size(), lens.mesh->triangle_count());
  EXPECT_EQ(lens.element_uv.size(), lens.elements.size());
  double total = 0;
  for (const LensElement& element : lens.elements) {
    EXPECT_GT(element.area_mm2, 0);
    total += element.area_mm2;
  }
  EXPECT_NEAR(total, lens.mesh->area(), 1e-6 * lens.mesh->area());
  for (int e : lens.element_of_triangle) {
    ASSERT_GE(e, 0);
    ASSERT_LT(e, static_cast<int>(lens.elements.size()));
  }
  // Elements are about element_mm: the area is about the count times element_mm^2.
  const double mean_area = total / lens.elements.size();
  EXPECT_GT(mean_area, 0.6 * 64.0);
  EXPECT_LT(mean_area, 1.4 * 64.0);
  std::cout << "coarse lens: " << lens.elements.size() << " elements, " << lens.mesh->triangle_count()
            << " triangles, area " << total << " mm^2\n";
}

TEST(LensModel, DefaultLensBuilds) {
  const auto start = std::chrono::steady_clock::now();
  const LensModel lens = MakeFreeformLens();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double total = 0;
  for (const LensElement& element : lens.elements) total += element.area_mm2;
  EXPECT_NEAR(total, lens.mesh->area(), 1e-6 * lens.mesh->area());
  // Finer grid, same elements: the areas agree with the coarse lens's closely.
  EXPECT_EQ(lens.elements.size(), CoarseLens().elements.size());
  EXPECT_NEAR(total, CoarseLens().mesh->area(), 1e-3 * total);
  std::cout << "default lens: " << lens.elements.size() << " elements, " << lens.mesh->triangle_count()
            << " triangles, area " << total << " mm^2, built in " << seconds << " s\n";
}

TEST(LensModel, NormalsAgreeWithTheAnalyticSurface) {
  const LensModel& lens = CoarseLens();
  double worst_element = 0;
  for (std::size_t e = 0; e < lens.elements.size(); ++e) {
    const Eigen::Vector2d uv = lens.element_uv[e];
    const LensElement& element = lens.elements[e];
    EXPECT_NEAR(element.normal_in_lens.norm(), 1.0, 1e-9);
    worst_element = std::max(worst_element, AngleDeg(element.normal_in_lens, lens.Normal(uv.x(), uv.y())));
    // The centre lies on the surface near the patch's centre point (the chordal sag).
    EXPECT_LT((element.centre_in_lens - lens.Point(uv.x(), uv.y())).norm(), 2.0);
  }
  // Face normals: the +z side, and close to the analytic normal at the face's corner
  // average (the face winding is outwards, towards the cameras).
  const Mesh& mesh = *lens.mesh;
  double worst_face = 0;
  for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
    const Eigen::Vector3d n = mesh.face_normals()[t].cast<double>();
    EXPECT_GT(n.z(), 0);
    // Recover (u, v) of the centroid from x (u) and y (v) of the patch equations.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (auto i : mesh.triangles()[t]) c += mesh.vertices()[i].cast<double>() / 3.0;
    const double u = c.x() / (0.5 * lens.options.length_mm);
    const double v = c.y() / (0.5 * lens.options.width_mm * (1.0 - lens.options.taper * std::pow(u, 6)));
    worst_face = std::max(worst_face, AngleDeg(n, lens.Normal(u, v)));
  }
  std::cout << "worst normal error: elements " << worst_element << " deg, faces " << worst_face << " deg\n";
  EXPECT_LT(worst_element, 2.0);
  EXPECT_LT(worst_face, 3.0);
}

TEST(LensModel, ZonesRedCentreGreenRimSomeYellow) {
  const LensModel& lens = CoarseLens();
  EXPECT_EQ(lens.ZoneAt(0, 0), LensZone::kRed);
  EXPECT_EQ(lens.ZoneAt(0.6, 0), LensZone::kYellow);  // 0.6 / 0.45 = 1.33 < 1.6
  EXPECT_EQ(lens.ZoneAt(0.95, 0.95), LensZone::kGreen);
  EXPECT_EQ(lens.ZoneAt(0, 0.99), LensZone::kGreen);
  int count[kLensZoneCount] = {0, 0, 0};
  for (std::size_t e = 0; e < lens.elements.size(); ++e) {
    const Eigen::Vector2d uv = lens.element_uv[e];
    EXPECT_EQ(lens.elements[e].zone, lens.ZoneAt(uv.x(), uv.y()));
    EXPECT_EQ(lens.ElementAt(uv.x(), uv.y()), static_cast<int>(e));
    ++count[static_cast<int>(lens.elements[e].zone)];
    if (std::max(std::abs(uv.x()), std::abs(uv.y())) > 0.9) {
      EXPECT_EQ(lens.elements[e].zone, LensZone::kGreen) << uv.transpose();
    }
  }
  std::cout << "elements per zone: red " << count[0] << ", yellow " << count[1] << ", green "
            << count[2] << "\n";
  EXPECT_GT(count[0], 10);
  EXPECT_GT(count[1], 10);
  EXPECT_GT(count[2], 10);
}

TEST(LensModel, PlusXEndWrapsBack) {
  const LensModel& lens = CoarseLens();
  const double tilt_end = AngleDeg(lens.Normal(1.0, 0.0), Eigen::Vector3d::UnitZ());
  const double tilt_minus = AngleDeg(lens.Normal(-1.0, 0.0), Eigen::Vector3d::UnitZ());
  double tilt_elements = 0;
  for (std::size_t e = 0; e < lens.elements.size(); ++e) {
    tilt_elements = std::max(tilt_elements, AngleDeg(lens.elements[e].normal_in_lens, Eigen::Vector3d::UnitZ()));
  }
  std::cout << "normal tilt from z: +x end " << tilt_end << " deg, -x end " << tilt_minus
            << " deg, largest element " << tilt_elements << " deg\n";
  EXPECT_GT(tilt_end, 45.0);
  EXPECT_GT(tilt_end, tilt_minus + 20.0);  // the wrap is on the +x end only
  EXPECT_GT(lens.Normal(1.0, 0.0).x(), 0.5);  // it turns towards +x (round the corner)
  EXPECT_GT(tilt_elements, 40.0);
  // The surface falls back at the +x end.
  EXPECT_LT(lens.Point(1.0, 0.0).z(), lens.Point(-1.0, 0.0).z() - 50.0);
}

std::string LensOptionsKey(LensModelOptions options) {
  return testing::InputErrorKey([&] { MakeFreeformLens(options); }, "<lens model>");
}

TEST(LensModel, BadOptionsNameTheField) {
  auto with = [](auto set) {
    LensModelOptions options = CoarseOptions();
    set(options);
    return LensOptionsKey(options);
  };
  EXPECT_EQ(with([](LensModelOptions&) {}), "");
  EXPECT_EQ(with([](LensModelOptions& o) { o.length_mm = 0; }), "length_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.width_mm = -1; }), "width_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.taper = 1.0; }), "taper");
  EXPECT_EQ(with([](LensModelOptions& o) { o.crown_mm = NAN; }), "crown_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.bulge_mm = -2; }), "bulge_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.sweep_mm = INFINITY; }), "sweep_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.red_u = 0; }), "red_u");
  EXPECT_EQ(with([](LensModelOptions& o) { o.red_v = 1.5; }), "red_v");
  EXPECT_EQ(with([](LensModelOptions& o) { o.yellow_scale = 0.9; }), "yellow_scale");
  EXPECT_EQ(with([](LensModelOptions& o) { o.grid_mm = 0; }), "grid_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.grid_mm = 0.01; }), "grid_mm");
  EXPECT_EQ(with([](LensModelOptions& o) { o.element_mm = 10; }), "element_mm");  // 10 / 4
  EXPECT_EQ(with([](LensModelOptions& o) { o.element_mm = 2; }), "element_mm");   // < grid
}

// -----------------------------------------------------------------------------------

// A camera 500 mm out along the normal at (u, v), looking back at it, image x along the
// lens x (up = lens +y).
ViewPose ViewAt(const LensModel& lens, double u, double v, double distance_mm = 500.0) {
  const Eigen::Vector3d target = lens.Point(u, v);
  const Eigen::Vector3d eye = target + distance_mm * lens.Normal(u, v);
  ViewPose view;
  view.cam_from_lens = Rigid3::LookAt(eye, target, Eigen::Vector3d::UnitY());
  view.viewpoint = Viewpoint{eye.x(), eye.y(), eye.z(), 0.0};
  view.aim_distance_mm = distance_mm;
  int nearest = 0;
  for (std::size_t e = 0; e < lens.elements.size(); ++e) {
    if ((lens.elements[e].centre_in_lens - target).norm() <
        (lens.elements[nearest].centre_in_lens - target).norm())
      nearest = static_cast<int>(e);
  }
  view.aim_element = nearest;
  return view;
}

class LensStationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    station_ = new LensStation(CoarseLens(), LensSensor{}, LensStationOptions{});
    centre_view_ = new ViewPose(ViewAt(CoarseLens(), 0.0, 0.0));
    const auto start = std::chrono::steady_clock::now();
    centre_ = new LensPoseGeometry(station_->Prepare(*centre_view_));
    const auto prepared = std::chrono::steady_clock::now();
    clean_ = new LensPoseImages(station_->Acquire(*centre_, {}, 0));
    const auto acquired = std::chrono::steady_clock::now();
    std::cout << "1034 x 778 pose: Prepare "
              << std::chrono::duration<double>(prepared - start).count() << " s, Acquire (1 + "
              << clean_->stripes.size() << " images) "
              << std::chrono::duration<double>(acquired - prepared).count() << " s\n";
  }
  static void TearDownTestSuite() {
    delete clean_;
    delete centre_;
    delete centre_view_;
    delete station_;
  }
  // The pixels that see the lens.
  static cv::Mat LensMask(const LensPoseGeometry& geometry) { return geometry.element >= 0; }

  static LensStation* station_;
  static ViewPose* centre_view_;
  static LensPoseGeometry* centre_;
  static LensPoseImages* clean_;
};
LensStation* LensStationTest::station_ = nullptr;
ViewPose* LensStationTest::centre_view_ = nullptr;
LensPoseGeometry* LensStationTest::centre_ = nullptr;
LensPoseImages* LensStationTest::clean_ = nullptr;

TEST_F(LensStationTest, PrepareSeesTheLensAndTheMonitor) {
  const LensPoseGeometry& g = *centre_;
  const Camera& camera = station_->camera();
  ASSERT_EQ(g.element.rows, 778);
  ASSERT_EQ(g.element.cols, 1034);
  const int cx = 516, cy = 388;
  EXPECT_GE(g.element.at<std::int32_t>(cy, cx), 0);
  EXPECT_NEAR(g.depth_mm.at<float>(cy, cx), 500.0, 0.05);
  const cv::Vec3f hit = g.hit_in_lens.at<cv::Vec3f>(cy, cx);
  EXPECT_LT((Eigen::Vector3d(hit[0], hit[1], hit[2]) - CoarseLens().Point(0, 0)).norm(), 0.1);
  // The whole 96 x 72 mm field lies on the lens here.
  EXPECT_EQ(cv::countNonZero(LensMask(g)), 1034 * 778);
  // The monitor 80 mm behind the aim: x = (px - cx) / fx * 580 mm in 0.25 mm pixels.
  for (int x : {0, 300, 1033}) {
    const double expected = (x - camera.cx()) / camera.fx() * 580.0 / 0.25;
    EXPECT_NEAR(g.monitor_x.at<float>(100, x), expected, 1e-3);
  }
  EXPECT_NEAR(g.monitor_px_per_image_px, 580.0 / camera.fx() / 0.25, 1e-12);

  // Aimed near the rim (v = 0.9): the image top looks past the lens's +y edge.
  const LensPoseGeometry rim = station_->Prepare(ViewAt(CoarseLens(), 0.0, 0.9));
  EXPECT_EQ(rim.element.at<std::int32_t>(0, 516), -1);
  EXPECT_EQ(rim.depth_mm.at<float>(0, 516), 0.0f);
  EXPECT_GE(rim.element.at<std::int32_t>(777, 516), 0);
  const double expected = (516 - camera.cx()) / camera.fx() * 580.0 / 0.25;
  EXPECT_NEAR(rim.monitor_x.at<float>(0, 516), expected, 1e-3);  // the monitor, seen directly
  const int off_lens = 1034 * 778 - cv::countNonZero(LensMask(rim));
  std::cout << "rim view: " << off_lens << " pixels miss the lens\n";
  EXPECT_GT(off_lens, 1034 * 100);
}

// The noise-free aspect background of the 1-D model, averaged over the pixel phase:
// each frame's box of box_px on the monitor saturated at 255 (by fine integration of
// StripeValue, independent of StripeCoverage).
double ModelBackground(const LensStationOptions& o, double box_px) {
  constexpr int kPhases = 200, kSteps = 400;
  const int frames = o.stripes.Frames();
  double total = 0;
  for (int p = 0; p < kPhases; ++p) {
    const double centre = (p + 0.5) / kPhases;
    for (int n = 0; n < frames; ++n) {
      double white = 0;
      for (int i = 0; i < kSteps; ++i)
        white += StripeValue(o.stripes, centre - 0.5 * box_px + (i + 0.5) * box_px / kSteps, n);
      total += std::min(255.0, o.stripe_gain * white / kSteps);
    }
  }
  return total / (kPhases * frames);
}

TEST_F(LensStationTest, CleanAspectBackgroundIsHomogeneous) {
  const LensStationOptions& o = station_->options();
  ASSERT_EQ(clean_->stripes.size(), 18u);
  const cv::Mat aspect = AspectImage(clean_->stripes);
  cv::Scalar mean, stddev;
  cv::meanStdDev(aspect, mean, stddev, LensMask(*centre_));
  const double box_px = std::max(centre_->monitor_px_per_image_px, o.monitor_blur_mm / o.monitor_pixel_mm);
  const double model = ModelBackground(o, box_px);
  std::cout << "clean aspect background: mean " << mean[0] << " (duty cycle x 255 = "
            << o.stripes.DutyCycle() * 255 << ", saturated model " << model << "), std dev "
            << stddev[0] << "\n";
  // The white saturates, so the background is at least alpha 255; partly white boxes
  // saturate too and add the model's excess. The noise clipped at 0 in the 12 dark
  // frames adds E[max(0, round(N(0, 2)))] 12 / 18 ~ 0.55.
  EXPECT_GE(mean[0], o.stripes.DutyCycle() * 255);
  EXPECT_NEAR(mean[0], model + 0.55, 0.6);
  // Noise: ~1.2 per dark frame, sqrt(12) / 18 of it in the mean (0.23), plus rounding
  // to integers (0.29) and the model's phase ripple (~0.15): ~0.4.
  EXPECT_LT(stddev[0], 0.8);
  // The uniform image: uniform_level with the per-image noise.
  cv::meanStdDev(clean_->uniform, mean, stddev);
  EXPECT_NEAR(mean[0], o.uniform_level, 0.1);
  EXPECT_NEAR(stddev[0], std::hypot(o.noise_sigma, 0.29), 0.2);
}

SimulatedLensDefect CentreDefect(LensDefectOptics optics, LensDefectKind kind, double size_mm,
                                 double width_mm = 0.4) {
  const LensModel& lens = CoarseLens();
  SimulatedLensDefect defect;
  defect.optics = optics;
  defect.kind = kind;
  defect.uv = Eigen::Vector2d(0.02, 0.03);
  defect.centre_in_lens = lens.Point(0.02, 0.03);
  defect.direction_in_lens = (Eigen::Vector3d(1, 1, 0) - lens.Normal(0.02, 0.03) * lens.Normal(0.02, 0.03).dot(Eigen::Vector3d(1, 1, 0))).normalized();
  defect.size_mm = size_mm;
  defect.width_mm = kind == LensDefectKind::kPunctual ? size_mm : width_mm;
  defect.zone = lens.ZoneAt(0.02, 0.03);
  return defect;
}

// The mean of image over the pixels within [r0, r1) of a pixel.
double RingMean(const cv::Mat& image, const Eigen::Vector2d& centre, double r0, double r1) {
  double sum = 0;
  int count = 0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      const double r = std::hypot(x - centre.x(), y - centre.y());
      if (r >= r0 && r < r1) {
        sum += image.at<std::uint8_t>(y, x);
        ++count;
      }
    }
  }
  return sum / std::max(count, 1);
}

TEST_F(LensStationTest, DefectsInTheUniformAndAspectImages) {
  const Camera& camera = station_->camera();
  const double footprint_mm = 500.0 / camera.fx();  // mm per pixel at the defect
  Eigen::Vector2d centre_px;
  const SimulatedLensDefect bubble = CentreDefect(LensDefectOptics::kTransparent, LensDefectKind::kPunctual, 1.5);
  ASSERT_TRUE(camera.Project(centre_view_->cam_from_lens * bubble.centre_in_lens, &centre_px));
  const double radius_px = 0.75 / footprint_mm;

  const LensPoseImages with_bubble = station_->Acquire(*centre_, {bubble}, 0);
  const cv::Mat aspect = AspectImage(with_bubble.stripes);
  const double core = RingMean(aspect, centre_px, 0, radius_px - 2);
  const double background = RingMean(aspect, centre_px, radius_px + 10, radius_px + 60);
  const double uniform_core = RingMean(with_bubble.uniform, centre_px, 0, radius_px - 2);
  const double uniform_background = RingMean(with_bubble.uniform, centre_px, radius_px + 10, radius_px + 60);
  // Bright region: halfway between background and core, near the defect.
  const double threshold = 0.5 * (core + background);
  int bright = 0;
  for (int y = 0; y < aspect.rows; ++y)
    for (int x = 0; x < aspect.cols; ++x)
      if (std::hypot(x - centre_px.x(), y - centre_px.y()) < 2 * radius_px && aspect.at<std::uint8_t>(y, x) > threshold)
        ++bright;
  const double true_area_px = std::numbers::pi * radius_px * radius_px;
  std::cout << "transparent 1.5 mm spot (r = " << radius_px << " px): aspect core " << core
            << " vs background " << background << " (contrast " << core - background
            << "); uniform core " << uniform_core << " vs " << uniform_background << "; bright area "
            << bright << " px vs true " << true_area_px << " px ("
            << 100.0 * (bright - true_area_px) / true_area_px << " %)\n";
  EXPECT_GT(core - background, 15.0);  // the background's std dev is < 1
  EXPECT_NEAR(uniform_core, uniform_background, 1.0);  // a transparent defect is not seen
  EXPECT_NEAR(bright, true_area_px, 0.15 * true_area_px);

  // A linear transparent defect: 5 mm x 0.4 mm, the bright area of its capsule.
  const SimulatedLensDefect scratch = CentreDefect(LensDefectOptics::kTransparent, LensDefectKind::kLinear, 5.0, 0.4);
  const cv::Mat scratch_aspect = AspectImage(station_->Acquire(*centre_, {scratch}, 0).stripes);
  const double scratch_threshold = background + 0.5 * (core - background);
  int scratch_bright = 0;
  for (int y = 0; y < aspect.rows; ++y)
    for (int x = 0; x < aspect.cols; ++x)
      if (std::hypot(x - centre_px.x(), y - centre_px.y()) < 3.5 / footprint_mm &&
          scratch_aspect.at<std::uint8_t>(y, x) > scratch_threshold)
        ++scratch_bright;
  const double capsule_mm2 = (5.0 - 0.4) * 0.4 + std::numbers::pi * 0.2 * 0.2;
  const double capsule_px = capsule_mm2 / (footprint_mm * footprint_mm);
  std::cout << "transparent 5 x 0.4 mm scratch: bright area " << scratch_bright << " px vs true "
            << capsule_px << " px (" << 100.0 * (scratch_bright - capsule_px) / capsule_px << " %)\n";
  EXPECT_NEAR(scratch_bright, capsule_px, 0.2 * capsule_px);

  // An opaque spot: dark in the uniform image (transmission 0.25) and in the aspect one.
  const SimulatedLensDefect dirt = CentreDefect(LensDefectOptics::kOpaque, LensDefectKind::kPunctual, 1.5);
  const LensPoseImages with_dirt = station_->Acquire(*centre_, {dirt}, 0);
  const double dirt_uniform = RingMean(with_dirt.uniform, centre_px, 0, radius_px - 2);
  const double dirt_aspect = RingMean(AspectImage(with_dirt.stripes), centre_px, 0, radius_px - 2);
  std::cout << "opaque 1.5 mm spot: uniform core " << dirt_uniform << " vs " << uniform_background
            << "; aspect core " << dirt_aspect << " vs " << background << "\n";
  EXPECT_NEAR(dirt_uniform, 0.25 * 200.0, 2.0);
  EXPECT_LT(dirt_aspect, background - 30.0);
  // Off its box, the image is the clean one (same noise streams).
  EXPECT_EQ(with_dirt.uniform.at<std::uint8_t>(10, 10), clean_->uniform.at<std::uint8_t>(10, 10));
}

TEST_F(LensStationTest, DeterministicForASeed) {
  const SimulatedLensDefect bubble = CentreDefect(LensDefectOptics::kTransparent, LensDefectKind::kPunctual, 1.5);
  const LensPoseImages a = station_->Acquire(*centre_, {bubble}, 3);
  LensPoseImages b;
  {
    const ThreadLimit one_thread(1);  // the row streams do not depend on the threads
    b = station_->Acquire(*centre_, {bubble}, 3);
  }
  EXPECT_EQ(cv::countNonZero(a.uniform != b.uniform), 0);
  ASSERT_EQ(a.stripes.size(), b.stripes.size());
  for (std::size_t n = 0; n < a.stripes.size(); ++n) EXPECT_EQ(cv::countNonZero(a.stripes[n] != b.stripes[n]), 0);
  // Another pose index draws other noise; so does another seed.
  const LensPoseImages c = station_->Acquire(*centre_, {bubble}, 4);
  EXPECT_GT(cv::countNonZero(a.uniform != c.uniform), 1034 * 778 / 2);
  LensStationOptions other;
  other.seed = 2;
  const LensStation reseeded(CoarseLens(), LensSensor{}, other);
  const LensPoseImages d = reseeded.Acquire(*centre_, {bubble}, 3);
  EXPECT_GT(cv::countNonZero(a.uniform != d.uniform), 1034 * 778 / 2);
  // Prepare is deterministic too.
  const LensPoseGeometry again = station_->Prepare(*centre_view_);
  EXPECT_EQ(cv::countNonZero(again.element != centre_->element), 0);
  EXPECT_EQ(cv::countNonZero(again.depth_mm != centre_->depth_mm), 0);
}

std::string StationKey(LensStationOptions options) {
  return testing::InputErrorKey([&] { options.Check(); });
}

TEST(LensStation, BadOptionsNameTheField) {
  auto with = [](auto set) {
    LensStationOptions options;
    set(options);
    return StationKey(options);
  };
  EXPECT_EQ(with([](LensStationOptions&) {}), "");
  EXPECT_EQ(with([](LensStationOptions& o) { o.stripes.shift_px = 4; }), "shift_px");
  EXPECT_EQ(with([](LensStationOptions& o) { o.monitor_distance_mm = 0; }), "monitor_distance_mm");
  EXPECT_EQ(with([](LensStationOptions& o) { o.monitor_pixel_mm = -1; }), "monitor_pixel_mm");
  EXPECT_EQ(with([](LensStationOptions& o) { o.uniform_level = 300; }), "uniform_level");
  EXPECT_EQ(with([](LensStationOptions& o) { o.stripe_gain = NAN; }), "stripe_gain");
  EXPECT_EQ(with([](LensStationOptions& o) { o.opaque_transmission = 1.5; }), "opaque_transmission");
  EXPECT_EQ(with([](LensStationOptions& o) { o.transparent_scatter = -0.1; }), "transparent_scatter");
  EXPECT_EQ(with([](LensStationOptions& o) { o.scatter_radius_mm = -1; }), "scatter_radius_mm");
  EXPECT_EQ(with([](LensStationOptions& o) { o.monitor_blur_mm = INFINITY; }), "monitor_blur_mm");
  EXPECT_EQ(with([](LensStationOptions& o) { o.noise_sigma = -1; }), "noise_sigma");
  EXPECT_EQ(with([](LensStationOptions& o) { o.stripes = StripeOptions{1, 64, 1}; }), "stripes.shift_px");
}

// -----------------------------------------------------------------------------------

double LimitOf(const LensGuideline& guideline, const SimulatedLensDefect& defect) {
  const ZoneLimits& limits = guideline[defect.zone];
  return defect.kind == LensDefectKind::kPunctual ? limits.max_punctual_mm : limits.max_linear_mm;
}

void ExpectWellPlaced(const LensModel& lens, const std::vector<SimulatedLensDefect>& defects,
                      const LensSampleOptions& options) {
  for (std::size_t i = 0; i < defects.size(); ++i) {
    const SimulatedLensDefect& d = defects[i];
    EXPECT_LE(std::abs(d.uv.x()), 1.0 - options.margin_uv);
    EXPECT_LE(std::abs(d.uv.y()), 1.0 - options.margin_uv);
    EXPECT_EQ(d.zone, lens.ElementZoneAt(d.uv.x(), d.uv.y()));
    EXPECT_LT((d.centre_in_lens - lens.Point(d.uv.x(), d.uv.y())).norm(), 1e-9);
    EXPECT_NEAR(d.direction_in_lens.norm(), 1.0, 1e-9);
    EXPECT_NEAR(d.direction_in_lens.dot(lens.Normal(d.uv.x(), d.uv.y())), 0.0, 1e-9);
    EXPECT_GE(d.size_mm, 0.3 - 1e-12);
    if (d.kind == LensDefectKind::kLinear) {  // a scratch by its shape: 5 times as long as wide
      EXPECT_GE(d.width_mm, 0.2 - 1e-12);
      EXPECT_LE(d.width_mm, std::min(0.5, d.size_mm / 5 + 1e-12));
    } else {
      EXPECT_EQ(d.width_mm, d.size_mm);
    }
    for (std::size_t j = 0; j < i; ++j) EXPECT_GE((d.centre_in_lens - defects[j].centre_in_lens).norm(), 15.0);
  }
}

TEST(SampleLensDefects, CleanBelowAndAbove) {
  const LensModel& lens = CoarseLens();
  const LensGuideline guideline = DefaultLensGuideline();
  const LensSampleOptions options;
  int below_total = 0, above_extra = 0;
  for (std::uint64_t seed = 1; seed <= 40; ++seed) {
    EXPECT_TRUE(SampleLensDefects(lens, guideline, LensSampleKind::kClean, seed).empty());

    const auto below = SampleLensDefects(lens, guideline, LensSampleKind::kBelow, seed);
    int per_zone[kLensZoneCount] = {0, 0, 0};
    for (const SimulatedLensDefect& d : below) {
      EXPECT_FALSE(d.AboveLimit(guideline));
      EXPECT_LE(d.size_mm, options.below_max * LimitOf(guideline, d) + 1e-12);
      ++per_zone[static_cast<int>(d.zone)];
    }
    for (int z = 0; z < kLensZoneCount; ++z) EXPECT_LE(per_zone[z], guideline.zones[z].max_count);
    ExpectWellPlaced(lens, below, options);
    below_total += static_cast<int>(below.size());

    const auto above = SampleLensDefects(lens, guideline, LensSampleKind::kAbove, seed);
    int rejecting = 0;
    for (const SimulatedLensDefect& d : above) {
      if (!d.AboveLimit(guideline)) continue;
      ++rejecting;
      EXPECT_GE(d.size_mm, options.above_min * LimitOf(guideline, d) - 1e-12);
      EXPECT_LE(d.size_mm, options.above_max * LimitOf(guideline, d) + 1e-12);
    }
    EXPECT_EQ(rejecting, 1) << "seed " << seed;
    EXPECT_LE(above.size(), 2u);
    above_extra += static_cast<int>(above.size()) - 1;
    ExpectWellPlaced(lens, above, options);

    // Deterministic for the seed.
    const auto again = SampleLensDefects(lens, guideline, LensSampleKind::kBelow, seed);
    ASSERT_EQ(again.size(), below.size());
    for (std::size_t i = 0; i < below.size(); ++i) {
      EXPECT_EQ(again[i].uv, below[i].uv);
      EXPECT_EQ(again[i].size_mm, below[i].size_mm);
    }
  }
  std::cout << "40 seeds: " << below_total << " below-limit defects, " << above_extra
            << " extra below-limit defects with the above ones\n";
  EXPECT_GT(below_total, 40);  // up to 1 + 2 + 3 per lens
  EXPECT_GT(above_extra, 5);
}

std::string SampleKey(LensSampleOptions options) {
  return testing::InputErrorKey(
      [&] { SampleLensDefects(CoarseLens(), DefaultLensGuideline(), LensSampleKind::kBelow, 1, options); });
}

TEST(SampleLensDefects, BadOptionsNameTheField) {
  auto with = [](auto set) {
    LensSampleOptions options;
    set(options);
    return SampleKey(options);
  };
  EXPECT_EQ(with([](LensSampleOptions&) {}), "");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.below_min = 0; }), "below_min");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.below_max = 1.0; }), "below_max");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.below_max = 0.2; }), "below_max");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.above_min = 0.9; }), "above_min");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.above_max = 1.1; }), "above_max");
  EXPECT_EQ(with([](LensSampleOptions& o) { o.margin_uv = 0.6; }), "margin_uv");
}

}  // namespace
}  // namespace cadinspect
