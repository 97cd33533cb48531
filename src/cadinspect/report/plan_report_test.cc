// The plan's HTML page (plan_report.h): one row per inspected element and per chosen
// view, the images decode at their sizes, a sphere marks exactly the views serving its
// element, the path image draws the path where the planned path goes (detours and the
// closing leg included, as long as path.h says), and an element no view can inspect
// is marked so with its reason.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "cadinspect/geometry/primitives.h"
#include "cadinspect/plan/candidates.h"
#include "cadinspect/plan/planner.h"
#include "cadinspect/render/raycaster.h"
#include "cadinspect/report/plan_report.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/testing/scenes.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

using testing::Base64Decode;
using testing::Count;

// Every embedded image of the page, in page order, with its alt text.
struct PageImage {
  std::string alt;
  cv::Mat image;
};
std::vector<PageImage> PageImages(const std::string& html) {
  std::vector<PageImage> images;
  const std::string tag = "<img alt=\"", prefix = "src=\"data:image/png;base64,";
  for (std::size_t at = html.find(tag); at != std::string::npos; at = html.find(tag, at + 1)) {
    PageImage image;
    const std::size_t alt = at + tag.size();
    image.alt = html.substr(alt, html.find('"', alt) - alt);
    const std::size_t src = html.find(prefix, at);
    if (src == std::string::npos) break;
    const std::size_t begin = src + prefix.size();
    const std::string png = Base64Decode(html.substr(begin, html.find('"', begin) - begin));
    image.image = cv::imdecode(std::vector<uchar>(png.begin(), png.end()), cv::IMREAD_UNCHANGED);
    images.push_back(std::move(image));
  }
  return images;
}

// The cells of the table rows starting with `row_start`, tags stripped.
std::vector<std::vector<std::string>> Rows(const std::string& html, const std::string& row_start) {
  std::vector<std::vector<std::string>> rows;
  for (std::size_t at = html.find(row_start); at != std::string::npos; at = html.find(row_start, at + 1)) {
    const std::size_t end = html.find("</tr>", at);
    std::vector<std::string> cells;
    for (std::size_t td = html.find("<td", at); td != std::string::npos && td < end; td = html.find("<td", td + 1)) {
      const std::size_t open = html.find('>', td) + 1, close = html.find("</td>", open);
      std::string text;
      bool in_tag = false;
      for (std::size_t i = open; i < close; ++i) {
        if (html[i] == '<') in_tag = true;
        else if (html[i] == '>') in_tag = false;
        else if (!in_tag) text += html[i];
      }
      cells.push_back(text);
    }
    rows.push_back(cells);
  }
  return rows;
}

bool Is(const cv::Vec3b& p, const cv::Scalar& c) { return p[0] == c[0] && p[1] == c[1] && p[2] == c[2]; }

// Pixels of exactly colour c in rows [0, max_row).
int CountColour(const cv::Mat& image, const cv::Scalar& c, int max_row = -1) {
  int n = 0;
  const int rows = max_row < 0 ? image.rows : std::min(max_row, image.rows);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < image.cols; ++x) n += Is(image.at<cv::Vec3b>(y, x), c);
  return n;
}

bool Near(const cv::Mat& image, const cv::Point& p, const cv::Scalar& c, int radius = 1) {
  for (int dy = -radius; dy <= radius; ++dy)
    for (int dx = -radius; dx <= radius; ++dx) {
      const cv::Point q = p + cv::Point(dx, dy);
      if (q.x >= 0 && q.y >= 0 && q.x < image.cols && q.y < image.rows && Is(image.at<cv::Vec3b>(q), c)) return true;
    }
  return false;
}

// Above the sphere's legend (which draws a sample ring) at the default 360 px.
constexpr int kSphereArea = 292;

// The procedural sample, planned once for the suite, and its page.
class PlanReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    assembly_ = new Assembly(MakeSampleAssembly({}));
    plan_ = new PlanResult(PlanInspection(*assembly_, DefaultInspectionCamera()));
    raycaster_ = new Raycaster(*assembly_);
    PlanReportOptions options;
    options.timestamp = "2026-12-12T13:50:00+0000";
    html_ = new std::string(PlanReportHtml(*plan_, *assembly_, options));
  }
  static void TearDownTestSuite() {
    delete html_;
    delete raycaster_;
    delete plan_;
    delete assembly_;
  }

  static Assembly* assembly_;
  static PlanResult* plan_;
  static Raycaster* raycaster_;
  static std::string* html_;
};

Assembly* PlanReportTest::assembly_ = nullptr;
PlanResult* PlanReportTest::plan_ = nullptr;
Raycaster* PlanReportTest::raycaster_ = nullptr;
std::string* PlanReportTest::html_ = nullptr;

TEST_F(PlanReportTest, OneRowPerElementAndPerChosenViewWithTheirViews) {
  const std::string& html = *html_;
  const PlanResult& plan = *plan_;
  ASSERT_EQ(plan.elements.size(), assembly_->InspectedPartIndices().size());
  ASSERT_GE(plan.views.size(), 2u);
  EXPECT_EQ(Count(html, "<tr class=\"element"), static_cast<int>(plan.elements.size()));
  EXPECT_EQ(Count(html, "<tr class=\"view\">"), static_cast<int>(plan.views.size()));
  // Element rows in plan order: name, inspectable, best f_score, good, accessible, demand, the serving views.
  const auto elements = Rows(html, "<tr class=\"element");
  ASSERT_EQ(elements.size(), plan.elements.size());
  for (std::size_t e = 0; e < plan.elements.size(); ++e) {
    const ElementPlan& element = plan.elements[e];
    ASSERT_EQ(elements[e].size(), 7u);
    ASSERT_GE(element.best_candidate, 0) << element.name;
    EXPECT_EQ(elements[e][0], element.name);
    EXPECT_EQ(elements[e][1], element.inspectable ? "inspectable" : "not inspectable from any view: " + element.reason);
    char best[32];
    std::snprintf(best, sizeof best, "%.3f",
                  element.candidates[static_cast<std::size_t>(element.best_candidate)].score.f_score);
    EXPECT_EQ(elements[e][2], best) << element.name;
    EXPECT_EQ(elements[e][3], std::to_string(element.good_candidates));
    EXPECT_EQ(elements[e][5], std::to_string(element.demand));
    std::string ids;
    for (int v : element.views) ids += (ids.empty() ? "" : ", ") + plan.views[static_cast<std::size_t>(v)].id;
    EXPECT_EQ(elements[e][6], ids) << element.name;
  }
  // View rows in path order: id, target, position, the served elements with their f_score.
  const auto views = Rows(html, "<tr class=\"view\">");
  ASSERT_EQ(views.size(), plan.views.size());
  for (std::size_t v = 0; v < plan.views.size(); ++v) {
    const PlannedView& view = plan.views[v];
    ASSERT_EQ(views[v].size(), 4u);
    EXPECT_EQ(views[v][0], view.id);
    EXPECT_EQ(views[v][1], plan.elements[static_cast<std::size_t>(view.element)].name);
    ASSERT_FALSE(view.serves.empty());
    for (const ServedElement& s : view.serves) {
      char served[128];
      std::snprintf(served, sizeof served, "%s %.3f", plan.elements[static_cast<std::size_t>(s.element)].name.c_str(),
                    s.score.f_score);
      EXPECT_NE(views[v][3].find(served), std::string::npos) << view.id << ": " << views[v][3];
    }
    EXPECT_EQ(Count(views[v][3], ", ") + 1, static_cast<int>(view.serves.size())) << views[v][3];
  }
  // The summary: chosen views, the ILP's answer, path length and cycle time.
  EXPECT_NE(html.find("<b>" + std::to_string(plan.greedy_views) + " views chosen</b>"), std::string::npos);
  ASSERT_TRUE(plan.ilp_views);
  EXPECT_NE(html.find("ILP optimum: " + std::to_string(*plan.ilp_views) + " views"), std::string::npos);
  char path[96];
  std::snprintf(path, sizeof path, "Path %.0f mm (closed", plan.path.length_mm);
  EXPECT_NE(html.find(path), std::string::npos);
  std::snprintf(path, sizeof path, "cycle time <b>%.1f s</b>", plan.path.cycle_time_s);
  EXPECT_NE(html.find(path), std::string::npos);
  EXPECT_NE(html.find("<title>cadinspect plan: " + EscapeHtml(assembly_->name) + ", 2026-12-12T13:50:00+0000</title>"),
            std::string::npos);
}

TEST_F(PlanReportTest, SelfContainedWithThePathAndOneSpherePerElement) {
  const std::string& html = *html_;
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(Count(html, "src=\""), Count(html, "src=\"data:image/png;base64,"));
  const std::vector<PageImage> images = PageImages(html);
  ASSERT_EQ(images.size(), 1 + plan_->elements.size());
  ASSERT_FALSE(images[0].image.empty());
  EXPECT_EQ(images[0].image.type(), CV_8UC3);
  EXPECT_EQ(images[0].image.cols, 960);
  EXPECT_EQ(images[0].image.rows, 720);
  // The embedded path image is DrawPlanPath's, pixel for pixel (PNG is lossless).
  const cv::Mat path = DrawPlanPath(*raycaster_, *plan_);
  EXPECT_EQ(cv::norm(images[0].image, path, cv::NORM_INF), 0);
  for (std::size_t e = 0; e < plan_->elements.size(); ++e) {
    const cv::Mat& sphere = images[1 + e].image;
    ASSERT_FALSE(sphere.empty());
    EXPECT_EQ(images[1 + e].alt, "candidate sphere of " + plan_->elements[e].name);
    EXPECT_EQ(sphere.type(), CV_8UC3);
    EXPECT_EQ(sphere.cols, 360);
    EXPECT_EQ(sphere.rows, 360);
    EXPECT_EQ(cv::norm(sphere, DrawCandidateSphere(*plan_, static_cast<int>(e)), cv::NORM_INF), 0);
  }
  // No images when asked.
  PlanReportOptions tables;
  tables.images = false;
  EXPECT_EQ(Count(PlanReportHtml(*plan_, *assembly_, tables), "<img"), 0);
}

TEST_F(PlanReportTest, SpheresRingExactlyTheViewsServingTheirElement) {
  const PlanResult& plan = *plan_;
  // The same plan without chosen views: no ring anywhere above the legend.
  PlanResult bare = plan;
  bare.views.clear();
  int unserved = 0;  // (element, view) pairs where the view does not serve the element
  for (std::size_t e = 0; e < plan.elements.size(); ++e) {
    const ElementPlan& element = plan.elements[e];
    ASSERT_TRUE(element.inspectable) << element.name;
    ASSERT_FALSE(element.views.empty()) << element.name;
    const cv::Mat sphere = DrawCandidateSphere(plan, static_cast<int>(e));
    const cv::Mat without = DrawCandidateSphere(bare, static_cast<int>(e));
    // Rings and ids: dozens of pixels per serving view; none without views.
    EXPECT_GE(CountColour(sphere, PlanViewColour(), kSphereArea), 25 * static_cast<int>(element.views.size()))
        << element.name;
    EXPECT_EQ(CountColour(without, PlanViewColour(), kSphereArea), 0) << element.name;
    // The legend's sample ring is there in both.
    EXPECT_GT(CountColour(without, PlanViewColour()), 0);
    // The views change the image only around the rings: most of it is the same.
    cv::Mat diff;
    cv::absdiff(sphere, without, diff);
    cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
    EXPECT_LT(cv::countNonZero(diff), 0.05 * sphere.total()) << element.name;
    // A view that serves the element only from another element's candidate still gets
    // a ring: removing it removes ring pixels.
    for (int v : element.views) {
      const PlannedView& view = plan.views[static_cast<std::size_t>(v)];
      if (view.element == static_cast<int>(e)) continue;
      PlanResult fewer = plan;
      fewer.views.erase(fewer.views.begin() + v);  // v indexes views
      EXPECT_LT(CountColour(DrawCandidateSphere(fewer, static_cast<int>(e)), PlanViewColour(), kSphereArea),
                CountColour(sphere, PlanViewColour(), kSphereArea))
          << element.name << " " << view.id;
    }
    // A view that does not serve the element leaves its sphere as it was.
    for (std::size_t v = 0; v < plan.views.size(); ++v) {
      if (std::find(element.views.begin(), element.views.end(), static_cast<int>(v)) != element.views.end()) continue;
      PlanResult fewer = plan;
      fewer.views.erase(fewer.views.begin() + static_cast<std::ptrdiff_t>(v));
      EXPECT_EQ(cv::norm(DrawCandidateSphere(fewer, static_cast<int>(e)), sphere, cv::NORM_INF), 0)
          << element.name << " " << plan.views[v].id;
      ++unserved;
    }
    // Good candidates are drawn near the ramp's green end.
    int greenish = 0;
    for (int y = 0; y < kSphereArea; ++y)
      for (int x = 0; x < sphere.cols; ++x) {
        const cv::Vec3b p = sphere.at<cv::Vec3b>(y, x);
        greenish += p[1] > 150 && p[0] < 110 && p[2] < 150;
      }
    EXPECT_GT(greenish, 10) << element.name;
  }
  EXPECT_GT(unserved, 0);
  // Deterministic.
  EXPECT_EQ(cv::norm(DrawCandidateSphere(plan, 0), DrawCandidateSphere(plan, 0), cv::NORM_INF), 0);
  EXPECT_THROW(DrawCandidateSphere(plan, static_cast<int>(plan.elements.size())), InternalError);
}

TEST_F(PlanReportTest, ThePathIsDrawnWhereThePlannedPathGoes) {
  const PlanResult& plan = *plan_;
  const PlanPathOptions options;
  // The drawn polyline is the planned path: its length is path.h's, closing leg and
  // detours included; open, it is the sum of the legs without the last.
  const std::vector<Eigen::Vector3d> points = PlanPathPoints(*raycaster_, plan, options.path);
  ASSERT_GE(points.size(), plan.views.size() + 1);
  EXPECT_TRUE(points.front() == plan.views.front().eye_in_world);
  EXPECT_TRUE(points.back() == plan.views.front().eye_in_world);
  double length = 0;
  for (std::size_t k = 1; k < points.size(); ++k) length += (points[k] - points[k - 1]).norm();
  EXPECT_NEAR(length, plan.path.length_mm, 1e-6 * plan.path.length_mm);
  PathOptions open = options.path;
  open.closed = false;
  const std::vector<Eigen::Vector3d> open_points = PlanPathPoints(*raycaster_, plan, open);
  double open_length = 0, legs = 0;
  for (std::size_t k = 1; k < open_points.size(); ++k) open_length += (open_points[k] - open_points[k - 1]).norm();
  for (std::size_t k = 1; k < plan.views.size(); ++k)
    legs += LegLength(*raycaster_, plan.views[k - 1].eye_in_world, plan.views[k].eye_in_world, open);
  EXPECT_NEAR(open_length, legs, 1e-6 * legs);
  EXPECT_TRUE(open_points.back() == plan.views.back().eye_in_world);

  // The overview sees every point of the path and the assembly's box.
  const PlanOverview overview = PlanOverviewCamera(*raycaster_, plan, options);
  auto pixel = [&](const Eigen::Vector3d& p) {
    Eigen::Vector2d px;
    EXPECT_TRUE(overview.camera.Project(overview.cam_from_world * p, &px));
    EXPECT_TRUE(overview.camera.IsInside(px)) << px.transpose();
    return px;
  };
  for (const Eigen::Vector3d& p : points) pixel(p);
  for (int c = 0; c < 8; ++c)
    pixel(raycaster_->world_bounds().corner(static_cast<Eigen::AlignedBox3d::CornerType>(c)));

  const cv::Mat image = DrawPlanPath(*raycaster_, plan, options);
  const cv::Mat plain = RenderPlanOverview(*raycaster_, plan, options);
  ASSERT_EQ(image.size(), plain.size());
  ASSERT_EQ(image.type(), CV_8UC3);
  // The plain render shows the assembly and has no path or view colour.
  EXPECT_EQ(CountColour(plain, PlanPathColour()), 0);
  EXPECT_EQ(CountColour(plain, PlanViewColour()), 0);
  cv::Mat grey;
  cv::cvtColor(plain, grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::countNonZero(grey < 250), 0.02 * grey.total()) << "the assembly is not in the overview";
  // Along every segment of the path (away from its ends, where markers sit) the image
  // has the path colour where the plain render has not.
  int samples = 0, on_path = 0;
  for (std::size_t k = 1; k < points.size(); ++k) {
    const Eigen::Vector2d a = pixel(points[k - 1]), b = pixel(points[k]);
    const double n = (b - a).norm();
    for (double t = 20; t < n - 20; t += 10) {
      const cv::Point p(static_cast<int>(std::lround(a.x() + (b.x() - a.x()) * t / n)),
                        static_cast<int>(std::lround(a.y() + (b.y() - a.y()) * t / n)));
      ++samples;
      on_path += Near(image, p, PlanPathColour());
    }
  }
  ASSERT_GT(samples, 20);
  EXPECT_GT(on_path, 0.9 * samples) << on_path << " of " << samples;
  // Each chosen camera is a marker in the view colour.
  for (const PlannedView& view : plan.views) {
    const Eigen::Vector2d p = pixel(view.eye_in_world);
    EXPECT_TRUE(Near(image, cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))),
                     PlanViewColour(), 2))
        << view.id;
  }
  // From each camera a line starts toward the centre of the element it targets.
  int toward = 0;
  for (const PlannedView& view : plan.views) {
    const Eigen::Vector3d centre =
        ElementCentre(*assembly_, plan.elements[static_cast<std::size_t>(view.element)].part);
    const Eigen::Vector2d p = pixel(view.eye_in_world + 0.15 * (centre - view.eye_in_world));
    toward += Near(image, cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))),
                   PlanViewColour(), 2);
  }
  EXPECT_GE(toward, 0.8 * static_cast<double>(plan.views.size()));
  // Away from the path, the markers, their labels and sight lines, the image is the
  // plain render.
  cv::Mat marks(image.size(), CV_8U, cv::Scalar(0));
  for (const PlannedView& view : plan.views) {
    const Eigen::Vector3d centre =
        ElementCentre(*assembly_, plan.elements[static_cast<std::size_t>(view.element)].part);
    const Eigen::Vector2d a = pixel(view.eye_in_world), b = pixel(view.eye_in_world + 0.3 * (centre - view.eye_in_world));
    const cv::Point pa(static_cast<int>(a.x()), static_cast<int>(a.y())), pb(static_cast<int>(b.x()), static_cast<int>(b.y()));
    cv::line(marks, pa, pb, cv::Scalar(255), 16);
    // The arrow head's wings, a quarter of the line's length.
    cv::circle(marks, pb, static_cast<int>(0.3 * cv::norm(pb - pa)) + 8, cv::Scalar(255), cv::FILLED);
  }
  for (std::size_t k = 1; k < points.size(); ++k) {
    const Eigen::Vector2d a = pixel(points[k - 1]), b = pixel(points[k]);
    cv::line(marks, cv::Point(static_cast<int>(a.x()), static_cast<int>(a.y())),
             cv::Point(static_cast<int>(b.x()), static_cast<int>(b.y())), cv::Scalar(255), 12);
  }
  for (const PlannedView& view : plan.views) {
    const Eigen::Vector2d p = pixel(view.eye_in_world);
    cv::circle(marks, cv::Point(static_cast<int>(p.x()), static_cast<int>(p.y())), 70, cv::Scalar(255), cv::FILLED);
  }
  cv::Mat differs;
  cv::absdiff(image, plain, differs);
  cv::cvtColor(differs, differs, cv::COLOR_BGR2GRAY);
  EXPECT_EQ(cv::countNonZero(differs & (marks == 0)), 0);
  EXPECT_GT(cv::countNonZero(differs), 1000);
}

// Two camera positions on either side of a box: path.h's leg goes up over it, and so
// does the drawn path, there and back (closed).
TEST(PlanPathTest, BlockedLegsAreDrawnOverTheAssembly) {
  const Assembly a = testing::MakeScene({{MakeCenteredBox({100, 100, 100}), Rigid3()}});
  const Raycaster raycaster(a);
  PlanResult plan;
  plan.assembly = "box";
  for (const double x : {-200.0, 200.0}) {
    PlannedView view;
    view.id = x < 0 ? "p00" : "p01";
    view.eye_in_world = Eigen::Vector3d(x, 0, 0);
    view.cam_from_world = Rigid3::LookAt(view.eye_in_world, Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
    plan.views.push_back(view);
  }
  PathOptions path;
  path.safe_height_mm = 50;
  const std::vector<Eigen::Vector3d> points = PlanPathPoints(raycaster, plan, path);
  // Up to z = 50 + 50, across, down; and back the same way.
  const std::vector<Eigen::Vector3d> expected = {{-200, 0, 0}, {-200, 0, 100}, {200, 0, 100}, {200, 0, 0},
                                                 {200, 0, 100}, {-200, 0, 100}, {-200, 0, 0}};
  ASSERT_EQ(points.size(), expected.size());
  for (std::size_t k = 0; k < points.size(); ++k) EXPECT_LT((points[k] - expected[k]).norm(), 1e-6) << k;
  EXPECT_NEAR(2 * LegLength(raycaster, plan.views[0].eye_in_world, plan.views[1].eye_in_world, path), 1200, 1e-6);
  path.closed = false;
  EXPECT_EQ(PlanPathPoints(raycaster, plan, path).size(), 4u);
  // Drawn: the middle of the top leg is path-coloured, the straight line through the
  // box is not drawn (its middle, the box's centre, is as the plain render has it).
  PlanPathOptions options;
  options.path.safe_height_mm = 50;
  const PlanOverview overview = PlanOverviewCamera(raycaster, plan, options);
  const cv::Mat image = DrawPlanPath(raycaster, plan, options);
  const cv::Mat plain = RenderPlanOverview(raycaster, plan, options);
  auto at = [&](const Eigen::Vector3d& p) {
    Eigen::Vector2d px;
    EXPECT_TRUE(overview.camera.Project(overview.cam_from_world * p, &px));
    return cv::Point(static_cast<int>(std::lround(px.x())), static_cast<int>(std::lround(px.y())));
  };
  EXPECT_TRUE(Near(image, at({0, 0, 100}), PlanPathColour()));
  EXPECT_TRUE(Near(image, at({-200, 0, 50}), PlanPathColour()));
  EXPECT_FALSE(Near(image, at({0, 0, 0}), PlanPathColour(), 3));
  EXPECT_EQ(image.at<cv::Vec3b>(at({0, 0, 0})), plain.at<cv::Vec3b>(at({0, 0, 0})));
}

TEST_F(PlanReportTest, WritesTheSamePageAtomically) {
  testing::TempDir folder;
  const auto path = folder.path() / "out" / "plan.html";
  PlanReportOptions options;
  options.timestamp = "2026-12-12T13:50:00+0000";
  WritePlanReport(path, *plan_, *assembly_, options);
  EXPECT_EQ(ReadFileToString(path), *html_);
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path()))
    EXPECT_EQ(entry.path().filename(), "plan.html") << "a temporary file was left behind";
}

// An element enclosed in a closed box cannot be seen from any candidate: its row says
// so with the reason, its sphere has crosses and no ring, and the page escapes names.
TEST(PlanReportHtmlTest, AnElementNoViewCanInspectIsMarkedWithItsReason) {
  Assembly a = testing::MakeScene(
      {{MakeCenteredBox({200, 200, 200}), Rigid3()}, {MakeCenteredBox({20, 20, 20}), Rigid3()}});
  a.parts[1].inspect = true;
  a.name = "box<&>\"";
  PlanOptions options;
  options.candidates.radius_mm = 400;
  const PlanResult plan = PlanInspection(a, DefaultInspectionCamera(), options);
  ASSERT_EQ(plan.elements.size(), 1u);
  ASSERT_FALSE(plan.elements[0].inspectable);
  ASSERT_TRUE(plan.views.empty());
  const std::string html = PlanReportHtml(plan, a);
  EXPECT_EQ(Count(html, "<tr class=\"element not-inspectable\">"), 1);
  EXPECT_EQ(Count(html, "<tr class=\"view\">"), 0);
  const auto rows = Rows(html, "<tr class=\"element");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0][1], "not inspectable from any view: " + EscapeHtml(plan.elements[0].reason));
  EXPECT_EQ(rows[0][2], "–");  // no best f_score
  EXPECT_NE(html.find("<title>cadinspect plan: box&lt;&amp;&gt;&quot;</title>"), std::string::npos);
  EXPECT_EQ(html.find("box<&>"), std::string::npos);
  const std::vector<PageImage> images = PageImages(html);
  ASSERT_EQ(images.size(), 2u);
  const cv::Mat& sphere = images[1].image;
  EXPECT_EQ(CountColour(sphere, PlanViewColour(), kSphereArea), 0);
  // Every candidate is a dark red cross: plenty of those pixels, no score colours.
  int crosses = 0, scored = 0;
  for (int y = 40; y < kSphereArea; ++y)  // below the title
    for (int x = 0; x < sphere.cols; ++x) {
      const cv::Vec3b p = sphere.at<cv::Vec3b>(y, x);
      crosses += p[2] > 100 && p[2] - p[1] > 60 && p[0] < 110;
      scored += p[1] > 150 && p[2] < 150 && p[0] < 110;
    }
  EXPECT_GT(crosses, 100);
  EXPECT_EQ(scored, 0);
}

TEST(PlanReportHtmlTest, BadOptionsNameTheField) {
  PlanReportOptions options;
  options.sphere.size_px = 10;
  try {
    options.Check();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("size_px"), std::string::npos);
  }
  options = {};
  options.path_image.margin = 0.5;
  EXPECT_THROW(options.Check(), InputError);
}

}  // namespace
}  // namespace cadinspect
