// Rosin's unimodal threshold against an independent brute force of the paper's eq. 11
// and against OpenCV's triangle method; segmentation of drawn blobs on a noisy grey
// background; measurement of drawn discs and lines against their analytic figures; the
// guideline's limits at, below and above each value in each zone.
#include "cadinspect/inspect/lens/defect_segmentation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// Eq. 11 as printed, written independently: peak = first maximum, end = last non-empty
// bin, g over [peak, end].
int BruteForceEq11(const std::vector<double>& h) {
  int xs = 0;
  for (int i = 0; i < static_cast<int>(h.size()); ++i)
    if (h[i] > h[xs]) xs = i;
  int xf = static_cast<int>(h.size()) - 1;
  while (xf > 0 && h[xf] == 0) --xf;
  const double ys = h[xs], yf = h[xf];
  double best = -1;
  int arg = -1;
  for (int g = xs; g <= xf; ++g) {
    const double num = std::fabs((xf - xs) * (ys - h[g]) - (xs - g) * (yf - ys));
    const double den = std::sqrt(double(xf - xs) * (xf - xs) + (yf - ys) * (yf - ys));
    if (num / den >= best) {
      best = num / den;
      arg = g;
    }
  }
  return arg;
}

// A Gaussian background peak plus a long flat (or decaying) bright tail, with jitter.
std::vector<double> UnimodalHistogram(std::mt19937& rng, double centre, double sigma,
                                      double amplitude, int tail_end, double tail_level) {
  std::uniform_real_distribution<double> jitter(0.9, 1.1);
  std::vector<double> h(256, 0.0);
  for (int g = 0; g < 256; ++g) {
    const double z = (g - centre) / sigma;
    double v = amplitude * std::exp(-0.5 * z * z);
    if (g > centre && g <= tail_end) v += tail_level;
    h[g] = std::floor(v * jitter(rng));
  }
  return h;
}

cv::Mat ImageFromHistogram(const std::vector<double>& h) {
  std::vector<uchar> values;
  for (int g = 0; g < 256; ++g)
    for (int k = 0; k < static_cast<int>(h[g]); ++k) values.push_back(static_cast<uchar>(g));
  return cv::Mat(values, true).reshape(1, 1);
}

TEST(RosinThreshold, MatchesBruteForceEq11) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    std::uniform_real_distribution<double> u(0, 1);
    const double centre = 60 + 60 * u(rng), sigma = 3 + 6 * u(rng);
    const int tail_end = static_cast<int>(centre + 40 + 90 * u(rng));
    const std::vector<double> h =
        UnimodalHistogram(rng, centre, sigma, 2000 + 8000 * u(rng), tail_end, 2 + 10 * u(rng));
    const RosinResult r = RosinUnimodal(h);
    ASSERT_TRUE(r.found) << trial;
    EXPECT_EQ(r.threshold, BruteForceEq11(h)) << trial;
    EXPECT_EQ(r.end, tail_end) << trial;
    // The threshold lies at the foot of the peak: beyond 1 sigma, inside the tail.
    EXPECT_GT(r.threshold, centre + sigma) << trial;
    EXPECT_LT(r.threshold, centre + 6 * sigma) << trial;
  }
}

TEST(RosinThreshold, MirrorAndAuto) {
  std::mt19937 rng(11);
  const std::vector<double> h = UnimodalHistogram(rng, 90, 5, 5000, 200, 4);
  const std::vector<double> m(h.rbegin(), h.rend());
  const int t = RosinThreshold(h);
  ASSERT_GE(t, 0);
  RosinOptions dark;
  dark.side = RosinSide::kDark;
  const RosinResult rd = RosinUnimodal(m, dark);
  ASSERT_TRUE(rd.found);
  EXPECT_FALSE(rd.bright);
  EXPECT_EQ(rd.threshold, 255 - t);
  EXPECT_EQ(rd.end, 255 - 200);
  RosinOptions automatic;
  automatic.side = RosinSide::kAuto;
  EXPECT_TRUE(RosinUnimodal(h, automatic).bright);
  EXPECT_EQ(RosinUnimodal(h, automatic).threshold, t);
  EXPECT_FALSE(RosinUnimodal(m, automatic).bright);
  EXPECT_EQ(RosinUnimodal(m, automatic).threshold, 255 - t);
}

TEST(RosinThreshold, DegenerateHistograms) {
  EXPECT_EQ(RosinThreshold(std::vector<double>{}), -1);
  EXPECT_EQ(RosinThreshold(std::vector<double>(256, 0.0)), -1);
  EXPECT_EQ(RosinThreshold(std::vector<double>{5.0}), -1);
  std::vector<double> one(256, 0.0);
  one[100] = 1000;
  const RosinResult r = RosinUnimodal(one);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.threshold, -1);
  EXPECT_FALSE(r.message.empty());
  // A peak at the bright end has no bright tail; its dark one is found.
  std::vector<double> top(256, 0.0);
  top[255] = 1000;
  top[250] = 50;
  top[200] = 3;
  EXPECT_EQ(RosinThreshold(top), -1);
  RosinOptions dark;
  dark.side = RosinSide::kDark;
  EXPECT_GE(RosinThreshold(top, dark), 200);
  // Two bins: the line joins both points, every distance is 0: the end bin.
  EXPECT_EQ(RosinThreshold(std::vector<double>{10.0, 1.0}), 1);
  std::vector<double> bad(10, 1.0);
  bad[3] = -1;
  try {
    RosinThreshold(bad);
    FAIL() << "no throw";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "histogram[3]");
  }
  bad[3] = std::nan("");
  EXPECT_THROW(RosinThreshold(bad), InputError);
  EXPECT_THROW(RosinThreshold(cv::Mat(4, 4, CV_8UC3, cv::Scalar::all(1))), InputError);
  EXPECT_THROW(RosinThreshold(cv::Mat(4, 4, CV_8UC1, cv::Scalar(1)), cv::Mat(3, 4, CV_8UC1)),
               InputError);
}

TEST(RosinThreshold, OpenCvTriangleIsOursPlusOne) {
  std::mt19937 rng(3);
  int differ = 0;
  for (int trial = 0; trial < 30; ++trial) {
    std::uniform_real_distribution<double> u(0, 1);
    const double centre = 50 + 50 * u(rng), sigma = 3 + 5 * u(rng);
    const int tail_end = static_cast<int>(centre + 60 + 80 * u(rng));
    const std::vector<double> h =
        UnimodalHistogram(rng, centre, sigma, 3000 + 3000 * u(rng), tail_end, 3 + 20 * u(rng));
    const cv::Mat image = ImageFromHistogram(h);
    cv::Mat dst;
    const double cv_t = cv::threshold(image, dst, 0, 255, cv::THRESH_BINARY | cv::THRESH_TRIANGLE);
    RosinOptions triangle;
    triangle.opencv_triangle = true;
    EXPECT_EQ(RosinThreshold(image, {}, triangle) + 1, static_cast<int>(cv_t)) << trial;
    // Eq. 11 proper (line to the last bin's height, absolute distance) differs: the
    // line ends higher, the tail's points lie closer to it.
    const int ours = RosinThreshold(image);
    EXPECT_EQ(ours, BruteForceEq11(h));
    if (ours + 1 != static_cast<int>(cv_t)) ++differ;
    EXPECT_LE(std::abs(ours + 1 - cv_t), 3 * sigma) << trial;
  }
  std::cout << "eq. 11 vs OpenCV triangle - 1: differ in " << differ << " of 30\n";
}

// ---------------------------------------------------------------------------------

cv::Mat Zones(cv::Size size, int split_x) {
  cv::Mat z(size, CV_8UC1, cv::Scalar(static_cast<int>(LensZone::kRed)));
  z.colRange(split_x, size.width).setTo(static_cast<int>(LensZone::kGreen));
  return z;
}

TEST(LensDefectSegmentation, BlobsOnNoisyBackground) {
  const cv::Size size(240, 200);
  cv::Mat aspect(size, CV_8UC1);
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(100.0, 2.0);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x)
      aspect.at<uchar>(y, x) = cv::saturate_cast<uchar>(std::lround(noise(rng)));
  cv::Mat truth = cv::Mat::zeros(size, CV_8UC1);
  auto disc = [&](cv::Point c, int r, int value) {
    cv::circle(aspect, c, r, cv::Scalar(value), cv::FILLED, cv::LINE_8);
    cv::circle(truth, c, r, cv::Scalar(255), cv::FILLED, cv::LINE_8);
  };
  disc({50, 50}, 6, 200);
  disc({200, 60}, 3, 180);
  cv::line(aspect, {30, 150}, {119, 150}, cv::Scalar(220), 1, cv::LINE_8);
  cv::line(truth, {30, 150}, {119, 150}, cv::Scalar(255), 1, cv::LINE_8);
  // A bright blob outside the ROI.
  cv::Mat roi(size, CV_8UC1, cv::Scalar(255));
  roi.rowRange(185, 200).setTo(0);
  cv::circle(aspect, {120, 192}, 4, cv::Scalar(250), cv::FILLED);

  LensSegmentationOptions options;
  options.min_region_px = 4;
  const LensDefectResult r = SegmentDefects(aspect, roi, Zones(size, 120), 0.1, options);
  ASSERT_TRUE(r.threshold_found) << r.message;
  std::cout << "threshold " << r.threshold << ", noise regions " << r.noise_regions << "\n";
  EXPECT_GT(r.threshold, 100);
  EXPECT_LT(r.threshold, 180);
  EXPECT_EQ(r.roi_pixels, 240 * 185);
  ASSERT_EQ(r.defects.size(), 3u);
  // Raster order: disc at (50, 50), small disc at (200, 60), line at y = 150.
  const int n_disc = cv::countNonZero(truth(cv::Rect(40, 40, 21, 21)));
  const int n_small = cv::countNonZero(truth(cv::Rect(195, 55, 11, 11)));
  // A noise pixel next to a blob may join it: at most a couple of pixels more.
  EXPECT_GE(r.defects[0].pixels, n_disc);
  EXPECT_LE(r.defects[0].pixels, n_disc + 2);
  EXPECT_GE(r.defects[1].pixels, n_small);
  EXPECT_LE(r.defects[1].pixels, n_small + 2);
  EXPECT_GE(r.defects[2].pixels, 90);
  EXPECT_LE(r.defects[2].pixels, 92);
  EXPECT_NEAR(r.defects[0].centroid_px.x, 50, 0.2);
  EXPECT_NEAR(r.defects[0].centroid_px.y, 50, 0.2);
  EXPECT_EQ(r.defects[0].zone, LensZone::kRed);
  EXPECT_EQ(r.defects[1].zone, LensZone::kGreen);
  EXPECT_EQ(r.defects[2].zone, LensZone::kRed);  // 90 px red, 0 green (x < 120)
  EXPECT_EQ(r.defects[0].kind, LensDefectKind::kPunctual);
  EXPECT_EQ(r.defects[1].kind, LensDefectKind::kPunctual);
  EXPECT_EQ(r.defects[2].kind, LensDefectKind::kLinear);
  // Every segmented pixel is a drawn one or touches one (nothing on the background).
  cv::Mat grown;
  cv::dilate(truth, grown, cv::Mat::ones(3, 3, CV_8UC1));
  const cv::Mat segmented = r.labels > 0;
  EXPECT_EQ(cv::countNonZero(segmented & ~grown), 0);
  EXPECT_EQ(cv::countNonZero(truth & ~segmented), 0);
}

TEST(LensDefectSegmentation, FlatImageHasNoThreshold) {
  const cv::Mat flat(50, 50, CV_8UC1, cv::Scalar(100));
  const LensDefectResult r = SegmentDefects(flat, {}, Zones(flat.size(), 25), 0.1);
  EXPECT_FALSE(r.threshold_found);
  EXPECT_TRUE(r.defects.empty());
  EXPECT_FALSE(r.message.empty());
}

LensDefectResult SegmentDrawn(const cv::Mat& drawn, double mm_per_px) {
  LensSegmentationOptions options;
  options.fixed_threshold = 0;
  return SegmentDefects(drawn, {}, Zones(drawn.size(), drawn.cols), mm_per_px, options);
}

// An analytic disc of radius R (pixel centres within R of the centre): diameter 2R,
// area pi R^2.
TEST(LensDefectMeasure, DiscAreaAndMajorAxis) {
  for (double radius : {3.2, 5.5, 10.3, 17.9}) {
    cv::Mat drawn = cv::Mat::zeros(100, 100, CV_8UC1);
    const cv::Point2d c(49.3, 50.6);
    for (int y = 0; y < 100; ++y)
      for (int x = 0; x < 100; ++x)
        if (std::hypot(x - c.x, y - c.y) <= radius) drawn.at<uchar>(y, x) = 255;
    const double s = 0.05;
    const LensDefectResult res = SegmentDrawn(drawn, s);
    ASSERT_EQ(res.defects.size(), 1u);
    const LensDefect& d = res.defects[0];
    const int count = cv::countNonZero(drawn);
    EXPECT_EQ(d.pixels, count);
    EXPECT_DOUBLE_EQ(d.area_mm2, count * s * s);
    const double diameter = 2 * radius, area = std::numbers::pi * radius * radius;
    EXPECT_NEAR(count, area, 0.25 * std::numbers::pi * diameter) << radius;
    EXPECT_NEAR(d.major_axis_mm / s, diameter, 1.0) << radius;
    EXPECT_NEAR(d.equivalent_diameter_mm / s, diameter, 0.5) << radius;
    EXPECT_NEAR(d.centroid_px.x, c.x, 0.25);  // digitisation of small discs
    EXPECT_NEAR(d.centroid_px.y, c.y, 0.25);
    EXPECT_EQ(d.kind, LensDefectKind::kPunctual);
    std::cout << "disc R " << radius << ": " << count << " px (pi R^2 " << area
              << "), Feret " << d.major_axis_mm / s << " px, equivalent diameter "
              << d.equivalent_diameter_mm / s << " px (2R " << diameter << ")\n";
  }
  // OpenCV's filled circle of radius r spans 2r + 1 pixels: Feret exactly 2r + 1.
  for (int r : {3, 8, 18}) {
    cv::Mat drawn = cv::Mat::zeros(100, 100, CV_8UC1);
    cv::circle(drawn, {50, 50}, r, cv::Scalar(255), cv::FILLED, cv::LINE_8);
    const LensDefectResult res = SegmentDrawn(drawn, 1.0);
    ASSERT_EQ(res.defects.size(), 1u);
    EXPECT_DOUBLE_EQ(res.defects[0].major_axis_mm, 2 * r + 1);
    EXPECT_NEAR(res.defects[0].equivalent_diameter_mm, 2 * r, 1.0);
  }
}

TEST(LensDefectMeasure, LineLength) {
  struct Case {
    cv::Point a, b;
  };
  for (const Case& c : {Case{{10, 50}, {109, 50}}, Case{{10, 10}, {80, 80}},
                        Case{{10, 100}, {90, 130}}, Case{{120, 20}, {125, 130}}}) {
    cv::Mat drawn = cv::Mat::zeros(160, 160, CV_8UC1);
    cv::line(drawn, c.a, c.b, cv::Scalar(255), 1, cv::LINE_8);
    const double s = 0.1;
    const LensDefectResult res = SegmentDrawn(drawn, s);
    ASSERT_EQ(res.defects.size(), 1u);
    const LensDefect& d = res.defects[0];
    const double truth_px = std::hypot(c.b.x - c.a.x, c.b.y - c.a.y) + 1;  // + one pixel
    EXPECT_NEAR(d.major_axis_mm / s, truth_px, 1.0) << c.a << c.b;
    EXPECT_EQ(d.kind, LensDefectKind::kLinear) << c.a << c.b;
    EXPECT_GT(d.elongation, 3.0);
  }
  EXPECT_DOUBLE_EQ(LargestFeretDistance({{0, 0}, {3, 4}, {1, 1}}), 5.0);
  EXPECT_DOUBLE_EQ(LargestFeretDistance({{2, 2}}), 0.0);
}

TEST(LensDefectSegmentation, BadInputsNameTheKey) {
  const cv::Mat a(20, 30, CV_8UC1, cv::Scalar(100));
  const cv::Mat z = Zones(a.size(), 10);
  auto key_of = [](auto&& call) -> std::string {
    try {
      call();
    } catch (const InputError& e) {
      return e.key();
    }
    return "(no throw)";
  };
  EXPECT_EQ(key_of([&] { SegmentDefects(cv::Mat(20, 30, CV_16UC1), {}, z, 0.1); }), "aspect");
  EXPECT_EQ(key_of([&] { SegmentDefects(cv::Mat(), {}, z, 0.1); }), "aspect");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, cv::Mat(20, 31, CV_8UC1), z, 0.1); }), "roi_mask");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, cv::Mat(20, 30, CV_32F), z, 0.1); }), "roi_mask");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, Zones({30, 21}, 10), 0.1); }), "zone_map");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, cv::Mat(), 0.1); }), "zone_map");
  cv::Mat z3 = z.clone();
  z3.at<uchar>(5, 5) = 3;
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z3, 0.1); }), "zone_map");
  cv::Mat roi(a.size(), CV_8UC1, cv::Scalar(255));
  roi.at<uchar>(5, 5) = 0;  // outside the ROI the zone map is not read
  EXPECT_EQ(key_of([&] { SegmentDefects(a, roi, z3, 0.1); }), "(no throw)");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, 0.0); }), "mm_per_px");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, -0.1); }), "mm_per_px");
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, std::nan("")); }), "mm_per_px");
  LensSegmentationOptions o;
  o.min_region_px = 0;
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, 0.1, o); }), "min_region_px");
  o = {};
  o.fixed_threshold = 256;
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, 0.1, o); }), "fixed_threshold");
  o = {};
  o.linear_elongation = 0.5;
  EXPECT_EQ(key_of([&] { SegmentDefects(a, {}, z, 0.1, o); }), "linear_elongation");
  LensGuideline g;
  g.zones[1].max_linear_mm = -1;
  EXPECT_EQ(key_of([&] { JudgeDefects({}, g); }), "zones.yellow.max_linear_mm");
  g = {};
  g.zones[2].max_count = -1;
  EXPECT_EQ(key_of([&] { JudgeDefects({}, g); }), "zones.green.max_count");
}

// ---------------------------------------------------------------------------------

LensGuideline Guideline() {
  LensGuideline g;
  g.zones[0] = {0.3, 1.0, 0.5, 2};  // red
  g.zones[1] = {0.5, 2.0, 1.0, 3};  // yellow
  g.zones[2] = {1.0, 3.0, 2.0, 5};  // green
  return g;
}

LensDefect Defect(LensZone zone, LensDefectKind kind, double major_mm, double area_mm2) {
  LensDefect d;
  d.zone = zone;
  d.kind = kind;
  d.major_axis_mm = major_mm;
  d.area_mm2 = area_mm2;
  return d;
}

TEST(LensJudge, EachLimitAtBelowAndAbove) {
  const LensGuideline g = Guideline();
  for (int z = 0; z < kLensZoneCount; ++z) {
    const LensZone zone = static_cast<LensZone>(z);
    const ZoneLimits& l = g.zones[z];
    struct Probe {
      LensDefectKind kind;
      double major, area;
      const char* limit;  // what the "above" variant violates
    };
    const double tiny_area = 1e-4;
    for (const Probe& p :
         {Probe{LensDefectKind::kPunctual, l.max_punctual_mm, tiny_area, "max_punctual_mm"},
          Probe{LensDefectKind::kLinear, l.max_linear_mm, tiny_area, "max_linear_mm"},
          Probe{LensDefectKind::kPunctual, 0.01, l.max_surface_mm2, "max_surface_mm2"}}) {
      const bool on_area = std::string(p.limit) == "max_surface_mm2";
      for (double factor : {0.99, 1.0, 1.01}) {
        const double major = on_area ? p.major : p.major * factor;
        const double area = on_area ? p.area * factor : p.area;
        const LensDecision d = JudgeDefects({Defect(zone, p.kind, major, area)}, g);
        EXPECT_EQ(d.accepted, factor <= 1.0) << z << " " << p.limit << " " << factor;
        EXPECT_EQ(d.count_per_zone[z], 1);
        if (factor > 1.0) {
          ASSERT_EQ(d.violations.size(), 1u);
          EXPECT_EQ(d.violations[0].limit, p.limit);
          EXPECT_EQ(d.violations[0].defect, 0);
          EXPECT_EQ(d.violations[0].zone, zone);
          EXPECT_FALSE(d.violations[0].reason.empty());
        }
      }
    }
    // A scratch longer than the punctual limit but within the linear one: accepted.
    EXPECT_TRUE(
        JudgeDefects({Defect(zone, LensDefectKind::kLinear, l.max_punctual_mm * 1.5, 1e-4)}, g)
            .accepted);
    // The same length as a spot: rejected.
    EXPECT_FALSE(
        JudgeDefects({Defect(zone, LensDefectKind::kPunctual, l.max_punctual_mm * 1.5, 1e-4)},
                     g)
            .accepted);
    // The count rule: max_count small defects pass, one more rejects.
    std::vector<LensDefect> many(l.max_count, Defect(zone, LensDefectKind::kPunctual, 0.01, 1e-4));
    EXPECT_TRUE(JudgeDefects(many, g).accepted) << z;
    many.push_back(many.back());
    const LensDecision over = JudgeDefects(many, g);
    EXPECT_FALSE(over.accepted) << z;
    ASSERT_EQ(over.violations.size(), 1u);
    EXPECT_EQ(over.violations[0].limit, "max_count");
    EXPECT_EQ(over.violations[0].defect, -1);
    EXPECT_EQ(over.violations[0].zone, zone);
    EXPECT_EQ(over.violations[0].value, l.max_count + 1);
  }
  // Zones are counted apart: 2 red + 3 yellow + 5 green pass.
  std::vector<LensDefect> spread;
  for (int z = 0; z < kLensZoneCount; ++z)
    for (int k = 0; k < g.zones[z].max_count; ++k)
      spread.push_back(Defect(static_cast<LensZone>(z), LensDefectKind::kPunctual, 0.01, 1e-4));
  EXPECT_TRUE(JudgeDefects(spread, g).accepted);
  EXPECT_TRUE(JudgeDefects({}, g).accepted);
}

// The paper's rule: a region of more than 50 px is a defect (KO), at most 50 px is OK.
// At 0.1 mm/px it is the surface limit 50 * 0.01 = 0.5 mm^2.
TEST(LensJudge, FiftyPixelRule) {
  const double s = 0.1;
  LensGuideline g;
  for (ZoneLimits& l : g.zones) l = {100.0, 100.0, 50 * s * s, 10};
  for (int extra : {-1, 0, 1}) {
    cv::Mat drawn = cv::Mat::zeros(40, 40, CV_8UC1);
    drawn(cv::Rect(10, 10, 5, 10)).setTo(255);  // 50 px
    if (extra > 0) drawn.at<uchar>(20, 10) = 255;
    if (extra < 0) drawn.at<uchar>(10, 10) = 0;
    const LensDefectResult r = SegmentDrawn(drawn, s);
    ASSERT_EQ(r.defects.size(), 1u);
    EXPECT_EQ(r.defects[0].pixels, 50 + extra);
    const LensDecision d = JudgeDefects(r.defects, g);
    EXPECT_EQ(d.accepted, extra <= 0) << extra;
    if (extra > 0) {
      EXPECT_EQ(d.violations.at(0).limit, "max_surface_mm2");
    }
  }
}

}  // namespace
}  // namespace cadinspect
