// report.html (one row per element, non-conforming first, self-contained, valid
// embedded PNGs, escaped text) and the SQLite history (round trip, one transaction).
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <fstream>
#include <limits>

#include "cadinspect/report/history.h"
#include "cadinspect/report/report_html.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/sim/true_scene.h"
#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

using testing::Base64Decode;
using testing::Count;

// The decisions of the table's rows, in page order (the badge after each row start).
std::vector<std::string> RowDecisions(const std::string& html) {
  std::vector<std::string> decisions;
  const std::string row = "<tr class=\"element\">", badge = "<span class=\"badge ";
  for (std::size_t at = html.find(row); at != std::string::npos; at = html.find(row, at + 1)) {
    const std::size_t b = html.find(badge, at) + badge.size();
    decisions.push_back(html.substr(b, html.find('"', b) - b));
  }
  return decisions;
}

// A simulated dataset with random defects, written and read back, and its inspection:
// built once for the suite.
class ReportTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    folder_ = new testing::TempDir();
    const Assembly nominal = MakeSampleAssembly({});
    RandomDefectOptions defects;
    defects.seed = 5;
    const TrueScene scene = MakeTrueScene(nominal, MakeRandomDefects(nominal, defects));
    OrbitOptions orbit;
    orbit.count = 2;
    const ViewSet planned = MakeOrbitViews(nominal, DefaultInspectionCamera(), orbit);
    const SimulatedViews simulated = SimulateViews(nominal, scene, planned, StationOptions{});
    WriteDataset(folder_->path() / "sample_ds", nominal, simulated.views, simulated.images, simulated.truth, false);
    dataset_ = new Dataset(ReadDataset(folder_->path() / "sample_ds"));
    const AssemblyInspector inspector(dataset_->assembly);
    options_ = inspector.options();
    result_ = new AssemblyInspectionResult(inspector.InspectDataset(*dataset_));
    ReportOptions report;
    report.timestamp = "2026-12-12T13:50:00+0000";
    html_ = new std::string(AssemblyReportHtml(*result_, *dataset_, options_, report));
  }
  static void TearDownTestSuite() {
    delete html_;
    delete result_;
    delete dataset_;
    delete folder_;
  }

  static testing::TempDir* folder_;
  static Dataset* dataset_;
  static AssemblyInspectionOptions options_;
  static AssemblyInspectionResult* result_;
  static std::string* html_;
};

testing::TempDir* ReportTest::folder_ = nullptr;
Dataset* ReportTest::dataset_ = nullptr;
AssemblyInspectionOptions ReportTest::options_;
AssemblyInspectionResult* ReportTest::result_ = nullptr;
std::string* ReportTest::html_ = nullptr;

TEST_F(ReportTest, OneRowPerElementNonConformingFirst) {
  const std::string& html = *html_;
  ASSERT_EQ(result_->elements.size(), dataset_->assembly.InspectedPartIndices().size());
  EXPECT_EQ(Count(html, "<tr class=\"element\">"), static_cast<int>(result_->elements.size()));
  const std::vector<std::string> decisions = RowDecisions(html);
  ASSERT_EQ(decisions.size(), result_->elements.size());
  int ok = 0, nok = 0, uninspectable = 0;
  for (const ElementResult& e : result_->elements) {
    ok += e.decision == Decision::kOk;
    nok += e.decision == Decision::kNok;
    uninspectable += e.decision == Decision::kUninspectable;
  }
  ASSERT_GT(nok + uninspectable, 0) << "the random defects should give a non-conforming element";
  ASSERT_GT(ok, 0);
  std::vector<std::string> expected;
  expected.insert(expected.end(), static_cast<std::size_t>(nok), "nok");
  expected.insert(expected.end(), static_cast<std::size_t>(uninspectable), "uninspectable");
  expected.insert(expected.end(), static_cast<std::size_t>(ok), "ok");
  EXPECT_EQ(decisions, expected);
  // Every element's name appears in the table; the title has the dataset and the time.
  for (const ElementResult& e : result_->elements)
    EXPECT_NE(html.find("<td class=\"name\">" + EscapeHtml(e.name) + "</td>"), std::string::npos) << e.name;
  EXPECT_NE(html.find("<title>cadinspect report: " + EscapeHtml(result_->dataset) + ", 2026-12-12T13:50:00+0000</title>"),
            std::string::npos);
  // Each non-conforming element has its reason in the table and a close-up section.
  for (const ElementResult& e : result_->elements) {
    if (e.decision == Decision::kOk) continue;
    EXPECT_NE(html.find("<h2>" + EscapeHtml(e.name) + ": " + ToString(e.decision)), std::string::npos) << e.name;
    EXPECT_NE(html.find("alt=\"close-up of " + EscapeHtml(e.name) + " in view "), std::string::npos) << e.name;
    if (!e.reason.empty()) {
      EXPECT_NE(html.find(">" + EscapeHtml(e.reason) + "</td>"), std::string::npos) << e.name;
    }
  }
  EXPECT_NE(html.find(std::to_string(ok) + " ok</b>, <b>" + std::to_string(nok) + " nok</b>, <b>" +
                      std::to_string(uninspectable) + " uninspectable</b>"),
            std::string::npos);
}

TEST_F(ReportTest, IsSelfContained) {
  const std::string& html = *html_;
  EXPECT_EQ(html.find("http://"), std::string::npos);
  EXPECT_EQ(html.find("https://"), std::string::npos);
  EXPECT_EQ(html.find("src=\"file"), std::string::npos);
  EXPECT_EQ(html.find("<link"), std::string::npos);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  // Every src is an embedded PNG.
  EXPECT_EQ(Count(html, "src=\""), Count(html, "src=\"data:image/png;base64,"));
}

TEST_F(ReportTest, EmbedsOneValidDownscaledPngPerView) {
  const std::string& html = *html_;
  const std::string prefix = "class=\"view\" alt=\"view ";
  int images = 0;
  for (std::size_t at = html.find(prefix); at != std::string::npos; at = html.find(prefix, at + 1)) {
    const std::size_t begin = html.find("base64,", at) + 7;
    const std::string png = Base64Decode(html.substr(begin, html.find('"', begin) - begin));
    const cv::Mat image = cv::imdecode(std::vector<uchar>(png.begin(), png.end()), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(image.empty()) << "image " << images << " is not a PNG";
    EXPECT_EQ(image.type(), CV_8UC3);
    EXPECT_EQ(image.cols, 960);  // the sample camera is 1280 x 960: downscaled to the default width
    EXPECT_EQ(image.rows, 720);
    // Edgelets are drawn: some pixels are clearly green or red.
    int coloured = 0;
    for (int y = 0; y < image.rows; ++y)
      for (int x = 0; x < image.cols; ++x) {
        const cv::Vec3b p = image.at<cv::Vec3b>(y, x);
        coloured += std::abs(p[1] - p[2]) > 100;
      }
    EXPECT_GT(coloured, 100);
    ++images;
  }
  EXPECT_EQ(images, static_cast<int>(dataset_->views.views.size()));
  // Full size when asked.
  ReportOptions full;
  full.max_image_width_px = 0;
  full.images = true;
  const std::string big = AssemblyReportHtml(*result_, *dataset_, options_, full);
  EXPECT_NE(big.find("width=\"1280\" height=\"960\""), std::string::npos);
}

TEST_F(ReportTest, SameInputGivesTheSamePage) {
  ReportOptions report;
  report.timestamp = "2026-12-12T13:50:00+0000";
  EXPECT_EQ(AssemblyReportHtml(*result_, *dataset_, options_, report), *html_);
}

TEST_F(ReportTest, WritesTheFileAtomically) {
  const auto path = folder_->path() / "out" / "report.html";
  ReportOptions report;
  report.timestamp = "2026-12-12T13:50:00+0000";
  WriteAssemblyReport(path, *result_, *dataset_, options_, report);
  EXPECT_EQ(ReadFileToString(path), *html_);
  for (const auto& entry : std::filesystem::directory_iterator(path.parent_path()))
    EXPECT_EQ(entry.path().filename(), "report.html") << "a temporary file was left behind";
}

TEST(ReportHtmlTest, EscapesAllText) {
  AssemblyInspectionResult result;
  result.dataset = "a<b>&\"c\"";
  ElementResult element;
  element.name = "<script>alert('x')</script>&co";
  element.decision = Decision::kNok;
  ElementView view;
  view.view = "v<1>";
  element.views.push_back(view);
  result.elements.push_back(element);
  ViewInspection inspection;
  inspection.id = "v<1>";
  inspection.refinement.stop_reason = "<b>stop</b>";
  result.views.push_back(inspection);
  Dataset dataset;  // no views, no root: the name comes from the result
  ReportOptions report;
  report.timestamp = "<now>";
  const std::string html = AssemblyReportHtml(result, dataset, AssemblyInspectionOptions{}, report);
  EXPECT_EQ(html.find("<script"), std::string::npos);
  EXPECT_EQ(html.find("alert('x')"), std::string::npos);
  EXPECT_EQ(html.find("<now>"), std::string::npos);
  EXPECT_EQ(html.find("v<1>"), std::string::npos);
  EXPECT_EQ(html.find("a<b>"), std::string::npos);
  EXPECT_NE(html.find("&lt;script&gt;alert(&#39;x&#39;)&lt;/script&gt;&amp;co"), std::string::npos);
  EXPECT_NE(html.find("a&lt;b&gt;&amp;&quot;c&quot;"), std::string::npos);
  EXPECT_EQ(Count(html, "<tr class=\"element\">"), 1);
  EXPECT_EQ(EscapeHtml("plain text"), "plain text");
}

TEST(ReportHtmlTest, Base64MatchesRfc4648) {
  EXPECT_EQ(Base64Encode(""), "");
  EXPECT_EQ(Base64Encode("f"), "Zg==");
  EXPECT_EQ(Base64Encode("fo"), "Zm8=");
  EXPECT_EQ(Base64Encode("foo"), "Zm9v");
  EXPECT_EQ(Base64Encode("foob"), "Zm9vYg==");
  EXPECT_EQ(Base64Encode("fooba"), "Zm9vYmE=");
  EXPECT_EQ(Base64Encode("foobar"), "Zm9vYmFy");
  std::string all;
  for (int i = 0; i < 256; ++i) all += static_cast<char>(i);
  EXPECT_EQ(Base64Decode(Base64Encode(all)), all);
}

TEST(ReportHtmlTest, ChecksItsOptions) {
  ReportOptions report;
  report.max_image_width_px = -1;
  EXPECT_THROW(report.Check(), InputError);
}

// History ----------------------------------------------------------------------------

ElementResult Element(const std::string& name, Decision decision, double ratio, double similarity, int views) {
  ElementResult e;
  e.name = name;
  e.decision = decision;
  e.matched_ratio = ratio;
  e.similarity = similarity;
  e.inspectable_views = views;
  return e;
}

void ExpectSameRun(const HistoryRow& row, const AssemblyInspectionResult& result, const std::string& dataset,
                   const std::string& serial, const std::string& time) {
  EXPECT_EQ(row.dataset, dataset);
  EXPECT_EQ(row.serial, serial);
  EXPECT_EQ(row.time, time);
  ASSERT_EQ(row.decisions.size(), result.elements.size());
  for (std::size_t i = 0; i < row.decisions.size(); ++i) {
    const HistoryDecision& d = row.decisions[i];
    const ElementResult& e = result.elements[i];
    EXPECT_EQ(d.element, e.name);
    EXPECT_EQ(d.decision, e.decision) << e.name;
    if (std::isnan(e.matched_ratio)) EXPECT_TRUE(std::isnan(d.matched_ratio));
    else EXPECT_EQ(d.matched_ratio, e.matched_ratio) << e.name;  // REAL is a double: exact
    if (std::isnan(e.similarity)) EXPECT_TRUE(std::isnan(d.similarity));
    else EXPECT_EQ(d.similarity, e.similarity) << e.name;
    EXPECT_EQ(d.inspectable_views, e.inspectable_views) << e.name;
  }
}

TEST(HistoryTest, TwoAppendsGiveTwoRunsWithTheirDecisions) {
  testing::TempDir dir;
  const auto db = dir.path() / "history.sqlite";
  AssemblyInspectionResult first;
  first.elements = {Element("bolt_1", Decision::kNok, 0.123456789, 0.5, 2), Element("clip_2", Decision::kOk, 0.9, 0.95, 3),
                    Element("l_bracket_0", Decision::kUninspectable, 0, std::numeric_limits<double>::quiet_NaN(), 0)};
  AssemblyInspectionResult second;
  second.elements = {Element("bolt_1", Decision::kOk, 0.8, 0.85, 4), Element("it's \"quoted\"", Decision::kOk, 1, 1, 1)};
  AppendToHistory(db, first, "/data/ds1", "SN-001", "2026-12-12T13:50:00+0000");
  AppendToHistory(db, second, "/data/ds2", "", "2026-12-12T13:51:00+0000");
  const std::vector<HistoryRow> rows = ReadHistory(db);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_LT(rows[0].run_id, rows[1].run_id);
  ExpectSameRun(rows[0], first, "/data/ds1", "SN-001", "2026-12-12T13:50:00+0000");
  ExpectSameRun(rows[1], second, "/data/ds2", "", "2026-12-12T13:51:00+0000");
}

TEST(HistoryTest, AFailedInsertLeavesNoPartialRun) {
  testing::TempDir dir;
  const auto db = dir.path() / "history.sqlite";
  AssemblyInspectionResult good;
  good.elements = {Element("bolt_1", Decision::kOk, 0.8, 0.9, 2)};
  AppendToHistory(db, good, "/data/ds1", "SN-1", "t1");
  // The second decision breaks the (run_id, element) primary key: the run row and the
  // first decision were already inserted inside the transaction and must be rolled back.
  AssemblyInspectionResult bad;
  bad.elements = {Element("clip_1", Decision::kNok, 0.1, 0.2, 1), Element("clip_1", Decision::kOk, 0.9, 0.9, 1)};
  try {
    AppendToHistory(db, bad, "/data/ds2", "SN-2", "t2");
    FAIL() << "expected a RuntimeError";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find(db.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("clip_1"), std::string::npos) << e.what();
  }
  const std::vector<HistoryRow> rows = ReadHistory(db);  // would throw on an orphan decision
  ASSERT_EQ(rows.size(), 1u);
  ExpectSameRun(rows[0], good, "/data/ds1", "SN-1", "t1");
  // And the database is still usable.
  AppendToHistory(db, good, "/data/ds3", "SN-3", "t3");
  EXPECT_EQ(ReadHistory(db).size(), 2u);
}

TEST(HistoryTest, NotADatabaseIsAnInputError) {
  testing::TempDir dir;
  const auto db = dir.path() / "notes.txt";
  std::ofstream(db) << "this is not a SQLite database, it is a text file long enough to have a header\n";
  AssemblyInspectionResult result;
  result.elements = {Element("bolt_1", Decision::kOk, 0.8, 0.9, 2)};
  try {
    AppendToHistory(db, result, "/data/ds1", "", "t1");
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), db.string());
  }
  EXPECT_THROW(ReadHistory(db), InputError);
  EXPECT_THROW(ReadHistory(dir.path() / "absent.sqlite"), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "absent.sqlite"));
}

TEST(HistoryTest, UnopenableFileIsARuntimeErrorNamingIt) {
  testing::TempDir dir;
  const auto db = dir.path() / "no" / "such" / "folder" / "history.sqlite";
  try {
    AppendToHistory(db, AssemblyInspectionResult{}, "/data/ds1", "", "t1");
    FAIL() << "expected a RuntimeError";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find(db.string()), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cadinspect
