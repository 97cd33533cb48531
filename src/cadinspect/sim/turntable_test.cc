// The simulated turntable: the sample part, the defects' geometry, the rendered frames
// and the calibration board's images.
#include <gtest/gtest.h>

#include <utility>

#include <vector>

#include <string>

#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <cstdlib>
#include <iostream>
#include <numbers>

#include "cadinspect/sim/turntable.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(TurntablePartTest, LProfileBlockOnItsBottom) {
  const Mesh part = MakeTurntablePart();
  const Eigen::AlignedBox3d& box = part.bounding_box();
  EXPECT_NEAR((box.min() - Eigen::Vector3d(-15, -9, 0)).norm(), 0, 1e-6);
  EXPECT_NEAR((box.max() - Eigen::Vector3d(15, 9, 14)).norm(), 0, 1e-6);
  // Surface area: two L faces (30*8 + 14*6 each) and the 18 mm wide strips around the
  // profile (perimeter 30 + 8 + 16 + 6 + 14 + 14 = 88 mm).
  EXPECT_NEAR(part.area(), 2 * (240 + 84) + 18 * 88, 1e-3);
  EXPECT_EQ(part.CountBoundaryEdges(), 0u);
  EXPECT_NEAR(part.SignedVolume(), 4320 + 1512, 1e-3);  // outward: positive
}

TEST(TurntableDefectTest, ScratchDistanceAndTilt) {
  TurntableDefect scratch{TurntableDefect::Kind::kScratch, "s", Eigen::Vector3d::UnitZ(),
                          {0, 0, 8}, {10, 0, 8}, 0.5, 12.0};
  EXPECT_DOUBLE_EQ(scratch.Distance({5, 0.1, 8}), 0.0);
  EXPECT_NEAR(scratch.Distance({5, 1.0, 8}), 0.75, 1e-12);
  EXPECT_NEAR(scratch.Distance({13, 4, 8}), std::hypot(3.0, 4.0 - 0.25), 1e-12);  // square end
  EXPECT_TRUE(std::isinf(scratch.Distance({5, 0, 9})));          // not on its face
  Eigen::Vector3d n;
  ASSERT_TRUE(scratch.PerturbNormal({5, 0.2, 8}, &n));
  EXPECT_NEAR(std::acos(n.z()), 12 * kDeg, 1e-12);
  EXPECT_NEAR(n.y(), -std::sin(12 * kDeg), 1e-12);  // towards the centre line (-y)
  EXPECT_FALSE(scratch.PerturbNormal({5, 0.3, 8}, &n));
  EXPECT_NEAR(scratch.AreaMm2(), 0.5 * 10, 1e-12);
}

TEST(TurntableDefectTest, DentTiltGrowsToTheRim) {
  TurntableDefect dent{TurntableDefect::Kind::kDent, "d", Eigen::Vector3d::UnitZ(),
                       {0, 0, 8}, {0, 0, 8}, 2.0, 20.0, 5.0};
  Eigen::Vector3d n;
  ASSERT_TRUE(dent.PerturbNormal({0.5, 0, 8}, &n));
  EXPECT_NEAR(std::acos(n.z()), 12.5 * kDeg, 1e-12);  // 5 + 15 * 0.5
  EXPECT_LT(n.x(), 0);
  EXPECT_FALSE(dent.PerturbNormal({1.01, 0, 8}, &n));
  EXPECT_NEAR(dent.Distance({0, 3, 8}), 2.0, 1e-12);
}

TEST(TurntableDefectTest, SampleParts) {
  EXPECT_EQ(TurntableSampleDefects("scratches").size(), 2u);
  EXPECT_EQ(TurntableSampleDefects("dent").size(), 1u);
  EXPECT_TRUE(TurntableSampleDefects("clean").empty());
  EXPECT_THROW(TurntableSampleDefects("bent"), InputError);
}

TurntableStationOptions Quiet() {
  TurntableStationOptions options;
  options.noise_sigma = 0;
  options.angle_step_deg = 5;
  return options;
}

TEST(TurntableStationTest, PartBrighterThanTableAndDeterministic) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  TurntableStationOptions options = Quiet();
  options.noise_sigma = 1.5;
  const TurntableStation station(part, Rigid3::Identity(), {}, options);
  EXPECT_EQ(station.frame_count(), 72);
  const cv::Mat a = station.Image(3), b = station.Image(3);
  ASSERT_EQ(a.type(), CV_8U);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  // The base top's centre and a table point far from the part.
  const Rigid3 cam_from_part = station.cam_from_table() * TurntableStation::TableRotation(15);
  Eigen::Vector2d top, table;
  ASSERT_TRUE(station.camera().Project(cam_from_part * Eigen::Vector3d(7, 0, 8), &top));
  ASSERT_TRUE(station.camera().Project(station.cam_from_table() * Eigen::Vector3d(0, 20, 0), &table));
  const double top_grey = a.at<std::uint8_t>(std::lround(top.y()), std::lround(top.x()));
  const double table_grey = a.at<std::uint8_t>(std::lround(table.y()), std::lround(table.x()));
  EXPECT_GT(top_grey, table_grey + 50) << top_grey << " vs " << table_grey;
}

// A defect changes only the pixels it covers; a scratch glints at some table angles and
// hardly shows at others.
TEST(TurntableStationTest, DefectsChangeOnlyTheirPixelsAndOnlyAtSomeAngles) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  std::vector<TurntableDefect> defects = TurntableSampleDefects("scratches");
  defects.push_back(TurntableSampleDefects("dent")[0]);
  const TurntableStation clean(part, Rigid3::Identity(), {}, Quiet());
  std::vector<cv::Mat> clean_images;
  for (int frame = 0; frame < clean.frame_count(); ++frame) clean_images.push_back(clean.Image(frame));
  for (const TurntableDefect& defect : defects) {
    const TurntableStation scratched(part, Rigid3::Identity(), {defect}, Quiet());
    double strongest = 0, weakest = 1e9;
    for (int frame = 0; frame < clean.frame_count(); ++frame) {
      cv::Mat difference;
      cv::absdiff(clean_images[frame], scratched.Image(frame), difference);
      // Pixels farther than 1.5 px from the defect's projection do not change.
      const Rigid3 cam_from_part =
          clean.cam_from_table() * TurntableStation::TableRotation(clean.AngleDeg(frame));
      Eigen::Vector2d a, b;
      clean.camera().Project(cam_from_part * defect.start, &a);
      clean.camera().Project(cam_from_part * defect.end, &b);
      cv::Mat near = cv::Mat::zeros(difference.size(), CV_8U);
      const int reach = static_cast<int>(std::ceil(0.5 * defect.width_mm * clean.camera().fx() + 1.5));
      cv::line(near, cv::Point(std::lround(a.x()), std::lround(a.y())),
               cv::Point(std::lround(b.x()), std::lround(b.y())), 255, 2 * reach + 1);
      cv::Mat outside;
      difference.copyTo(outside, ~near);
      EXPECT_EQ(cv::countNonZero(outside), 0) << defect.name << " frame " << frame;
      double high = 0;
      cv::minMaxLoc(difference, nullptr, &high);
      strongest = std::max(strongest, high);
      weakest = std::min(weakest, high);
    }
    std::cout << defect.name << ": largest change over the turn " << strongest << ", smallest " << weakest
              << " grey levels\n";
    EXPECT_GT(strongest, 40.0) << defect.name;  // a glint at some angle
    // A straight groove hardly shows at other angles; some ring of a round dent always
    // glints (each of its points only at some angles).
    if (defect.kind == TurntableDefect::Kind::kScratch) EXPECT_LT(weakest, 20.0) << defect.name;
  }
}

TEST(TurntableStationTest, BoardCornersWhereProjected) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  const TurntableStation station(part, Rigid3::Identity(), {}, Quiet());
  const TurntableBoard board;
  for (double angle : {0.0, 70.0, 215.0}) {
    const cv::Mat image = station.BoardImage(board, angle);
    const Rigid3 cam_from_board =
        station.cam_from_table() * TurntableStation::TableRotation(angle) * board.TableFromBoard();
    std::vector<cv::Point2f> corners;
    std::vector<Eigen::Vector2d> truth;
    for (const Eigen::Vector3d& p : board.InnerCorners()) {
      Eigen::Vector2d pixel;
      ASSERT_TRUE(station.camera().Project(cam_from_board * p, &pixel));
      truth.push_back(pixel);
      corners.emplace_back(pixel.x() + 0.6, pixel.y() - 0.5);  // start off the truth
    }
    cv::cornerSubPix(image, corners, cv::Size(9, 9), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
    double worst = 0;
    for (std::size_t i = 0; i < corners.size(); ++i) {
      worst = std::max(worst, (Eigen::Vector2d(corners[i].x, corners[i].y) - truth[i]).norm());
    }
    EXPECT_LT(worst, 0.15) << "angle " << angle;  // within cornerSubPix's own bias
  }
}

// Pixel integration and optical blur (issue 21): the same light, averaged over each
// pixel's area or blurred, keeps the faces' greys away from their edges and mixes them at
// the edges, where the pixel-centre image only steps from one face to the next.
TEST(TurntableStationTest, PixelAreaAndBlurMixTheFacesAtEdgesOnly) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  TurntableStationOptions centres = Quiet(), areas = Quiet(), blurred = Quiet();
  areas.pixel_samples = 4;
  blurred.blur_sigma_px = 1.0;
  const cv::Mat a = TurntableStation(part, Rigid3::Identity(), {}, centres).Image(3);
  const cv::Mat b = TurntableStation(part, Rigid3::Identity(), {}, areas).Image(3);
  const cv::Mat c = TurntableStation(part, Rigid3::Identity(), {}, blurred).Image(3);
  // Where the pixel-centre image is flat (its 5 x 5 neighbourhood one grey), the others agree.
  cv::Mat low, high;
  cv::erode(a, low, cv::Mat::ones(5, 5, CV_8U));
  cv::dilate(a, high, cv::Mat::ones(5, 5, CV_8U));
  const cv::Mat flat = (high - low) <= 1;
  ASSERT_GT(cv::countNonZero(flat), 100000);
  cv::Mat diff_b, diff_c;
  cv::absdiff(a, b, diff_b);
  cv::absdiff(a, c, diff_c);
  double max_b = 0, max_c = 0;
  cv::minMaxLoc(diff_b, nullptr, &max_b, nullptr, nullptr, flat);
  cv::minMaxLoc(diff_c, nullptr, &max_c, nullptr, nullptr, flat);
  EXPECT_LE(max_b, 3);
  EXPECT_LE(max_c, 3);
  // At the edges (a step of 30 greys or more between neighbours) they differ: mixed greys.
  const cv::Mat edges = (high - low) >= 30;
  ASSERT_GT(cv::countNonZero(edges), 500);
  EXPECT_GT(cv::countNonZero((diff_b > 10) & edges), 0.1 * cv::countNonZero(edges));
  EXPECT_GT(cv::countNonZero((diff_c > 10) & edges), 0.1 * cv::countNonZero(edges));
  // One sample per pixel and no blur is the image it always was.
  TurntableStationOptions same = Quiet();
  same.pixel_samples = 1;
  EXPECT_EQ(cv::norm(a, TurntableStation(part, Rigid3::Identity(), {}, same).Image(3), cv::NORM_INF), 0.0);
}

// Rounded convex edges (issue 21): the normal turns as on a fillet of radius r, over r *
// tan(90 / 2) = r of each face of a right-angled crease, and not at concave creases.
TEST(TurntableStationTest, RoundedEdgesTurnTheNormalAsAFillet) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  TurntableStationOptions options = Quiet();
  options.edge_radius_mm = 0.5;
  const TurntableStation station(part, Rigid3::Identity(), {}, options);
  const Eigen::Vector3d up = Eigen::Vector3d::UnitZ(), plus_x = Eigen::Vector3d::UnitX();
  const auto expect_near = [](const Eigen::Vector3d& got, const Eigen::Vector3d& want, const char* where) {
    EXPECT_LT((got - want.normalized()).norm(), 1e-9) << where << ": " << got.transpose();
  };
  const double c30 = std::cos(30 * kDeg), s30 = std::sin(30 * kDeg), s45 = std::sqrt(0.5);
  // The step top (z = 14) along its convex edge with the -x end face (x = -15).
  expect_near(station.ShadingNormal({-15 + 0.6, 0, 14}, up), up, "beyond the fillet");
  expect_near(station.ShadingNormal({-15 + 0.25, 0, 14}, up), {-s30, 0, c30}, "asin(0.25 / 0.5) = 30 deg");
  expect_near(station.ShadingNormal({-15 + 0.05, 0, 14}, up), {-s45, 0, s45}, "half the dihedral at most");
  // The riser (x = -1) below its convex edge with the step top: turned up.
  expect_near(station.ShadingNormal({-1, 0, 14 - 0.25}, plus_x), {c30, 0, s30}, "riser");
  // The base top's concave crease with the riser stays sharp.
  expect_near(station.ShadingNormal({-1 + 0.1, 0, 8}, up), up, "concave");
  // A corner of the step top: both edges turn it, as much towards -x as towards -y.
  const Eigen::Vector3d corner = station.ShadingNormal({-15 + 0.25, -9 + 0.25, 14}, up);
  EXPECT_NEAR(corner.x(), corner.y(), 1e-9);
  EXPECT_LT(corner.x(), -0.4);
  EXPECT_NEAR(corner.norm(), 1.0, 1e-12);
  // Sharp edges by default.
  const TurntableStation sharp(part, Rigid3::Identity(), {}, Quiet());
  expect_near(sharp.ShadingNormal({-15 + 0.05, 0, 14}, up), up, "sharp");
  // In the image, the rounding shows only near the edges: where the sharp image has no
  // edge within 4 px (0.3 mm at 12 px/mm and a pixel), the two agree.
  options.edge_radius_mm = 0.25;
  const cv::Mat a = sharp.Image(3);
  const cv::Mat b = TurntableStation(part, Rigid3::Identity(), {}, options).Image(3);
  cv::Mat low, high, diff;
  cv::erode(a, low, cv::Mat::ones(9, 9, CV_8U));
  cv::dilate(a, high, cv::Mat::ones(9, 9, CV_8U));
  const cv::Mat flat = (high - low) <= 1;
  ASSERT_GT(cv::countNonZero(flat), 100000);
  cv::absdiff(a, b, diff);
  double max_flat = 0;
  cv::minMaxLoc(diff, nullptr, &max_flat, nullptr, nullptr, flat);
  EXPECT_LE(max_flat, 1);
  EXPECT_GT(cv::countNonZero(diff > 10), 100);  // the edges catch the light
}

// Roughness varying over the part (issue 21): the specular exponent changes smoothly by up
// to the option's amplitude, and nothing else does.
TEST(TurntableStationTest, RoughnessVariesSmoothlyOverThePart) {
  auto part = std::make_shared<const Mesh>(MakeTurntablePart());
  TurntableStationOptions options = Quiet();
  options.shininess_variation = 0.3;
  const TurntableStation varied(part, Rigid3::Identity(), {}, options);
  const TurntableStation plain(part, Rigid3::Identity(), {}, Quiet());
  const double s0 = Shader::ToSurfaceMaterial(options.part_material).shininess;
  double lowest = 1e9, highest = 0, steepest = 0;
  for (double x = -14.5; x <= 14.5; x += 0.5) {
    for (double y = -8.5; y <= 8.5; y += 0.5) {
      const Eigen::Vector3d p(x, y, 8), q(x + 0.1, y, 8);
      const Shader::SurfaceMaterial m = varied.MaterialAt(p), plain_m = plain.MaterialAt(p);
      EXPECT_EQ(plain_m.shininess, static_cast<float>(s0));
      EXPECT_EQ(m.albedo, plain_m.albedo);
      EXPECT_EQ(m.specular, plain_m.specular);
      lowest = std::min<double>(lowest, m.shininess);
      highest = std::max<double>(highest, m.shininess);
      steepest = std::max<double>(steepest, std::abs(varied.MaterialAt(q).shininess - m.shininess));
    }
  }
  EXPECT_GE(lowest, 0.7 * s0 - 1e-3);
  EXPECT_LE(highest, 1.3 * s0 + 1e-3);
  EXPECT_GT(highest - lowest, 0.1 * s0);
  // Waves of 6 mm at the shortest: 0.1 mm changes it by at most 0.3 * 2 pi * 0.1 / 6.
  EXPECT_LT(steepest, 0.3 * 2 * std::numbers::pi * 0.1 / 6 * s0 + 1e-3);
}

TEST(TurntableStationTest, BadOptionsNameTheField) {
  for (auto [field, bad] : std::vector<std::pair<std::string, std::function<void(TurntableStationOptions*)>>>{
           {"pixel_samples", [](TurntableStationOptions* o) { o->pixel_samples = 0; }},
           {"blur_sigma_px", [](TurntableStationOptions* o) { o->blur_sigma_px = -1; }},
           {"shininess_variation", [](TurntableStationOptions* o) { o->shininess_variation = 1.0; }},
           {"edge_radius_mm", [](TurntableStationOptions* o) { o->edge_radius_mm = std::nan(""); }}}) {
    TurntableStationOptions o;
    bad(&o);
    try {
      o.Check();
      ADD_FAILURE() << field;
    } catch (const InputError& e) {
      EXPECT_EQ(e.key(), field);
    }
  }
  TurntableStationOptions options;
  options.angle_step_deg = 0;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "angle_step_deg");
  }
}

}  // namespace
}  // namespace cadinspect
