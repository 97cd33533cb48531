// Headlamp lens inspection (paper 004): planning time and processing time per pose.
//
// Planning, on the procedural lens with the default options: the genetic algorithm,
// the greedy set cover and the ILP bound (GLPK) side by side, each with its number of
// views and seconds (PlanLens; one run: the GA is seeded, so repeats give the same
// plan in about the same time).
//
// Per pose, on --lenses simulated lenses (clean, below, above in turn), --repeat times
// each: the simulator's Acquire (printed apart; it is not inspection), ours
// (InspectLensPose: the aspect image of eq. 9 over the N stripe frames, Rosin's
// threshold and regions on it and on the uniform image, measurement at the local scale)
// and the peer in the same run: the same aspect image with cv::Mat accumulation, then
// OpenCV's THRESH_TRIANGLE on the ROI's pixels (the nearest OpenCV has to Rosin) and
// cv::connectedComponentsWithStats on both images, with no measurement. Median seconds
// per pose, and the ratio ours / peer.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "cadinspect/lens/simulate.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

// The peer: OpenCV only.
int PeerPose(const LensPoseSetup& setup, const LensPoseImages& images) {
  cv::Mat sum = cv::Mat::zeros(images.uniform.size(), CV_32FC1);
  for (const cv::Mat& frame : images.stripes) cv::accumulate(frame, sum);
  cv::Mat aspect;
  sum.convertTo(aspect, CV_8UC1, 1.0 / images.stripes.size());
  int regions = 0;
  for (int pass = 0; pass < 2; ++pass) {
    cv::Mat image = pass == 0 ? aspect : 255 - images.uniform;  // dark defects made bright
    cv::Mat pixels;
    image.copyTo(pixels, setup.roi);
    std::vector<std::uint8_t> values;
    values.reserve(cv::countNonZero(setup.roi));
    for (int y = 0; y < image.rows; ++y) {
      const std::uint8_t* v = image.ptr<std::uint8_t>(y);
      const std::uint8_t* m = setup.roi.ptr<std::uint8_t>(y);
      for (int x = 0; x < image.cols; ++x) {
        if (m[x]) values.push_back(v[x]);
      }
    }
    if (values.empty()) continue;
    cv::Mat row(1, static_cast<int>(values.size()), CV_8UC1, values.data());
    cv::Mat ignored;
    const double t = cv::threshold(row, ignored, 0, 255, cv::THRESH_BINARY | cv::THRESH_TRIANGLE);
    cv::Mat binary = (pixels > t) & setup.roi;
    cv::Mat labels, stats, centroids;
    regions += cv::connectedComponentsWithStats(binary, labels, stats, centroids, 8, CV_32S) - 1;
  }
  return regions;
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int lenses = 3, repeat = 3;
  for (int i = 1; i < argc; ++i) {
    const bool has_value = i + 1 < argc;
    if (!std::strcmp(argv[i], "--lenses") && has_value) {
      lenses = std::atoi(argv[++i]);
    } else if (!std::strcmp(argv[i], "--repeat") && has_value) {
      repeat = std::atoi(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: lens_bench [--lenses N] [--repeat R]\n");
      return 2;
    }
  }
  if (lenses < 1 || repeat < 1) {
    std::fprintf(stderr, "lens_bench: --lenses and --repeat must be >= 1\n");
    return 2;
  }
  try {
    const LensGuideline guideline = DefaultLensGuideline();
    const FuzzyResolutionSystem rules = ReadFuzzyRules(std::string(CADINSPECT_DATA_DIR) + "/lens/resolution_rules.json");
    const LensSetupOptions options;
    double t0 = 0;
    const LensSetup setup = PlanLens(options, guideline, rules);
    const LensPlan& plan = setup.plan;
    std::printf("lens %.0f x %.0f mm, %zu elements, N = %d control genes, %d candidates\n",
                options.lens.length_mm, options.lens.width_mm, setup.lens.elements.size(),
                plan.genetic.control_genes, plan.candidates);
    std::printf("planning      views   seconds\n");
    std::printf("genetic       %5zu   %7.2f  (%d before dropping redundant views; %lld view evaluations)\n",
                plan.views.size(), plan.genetic_seconds, plan.genetic.views_before_drop,
                plan.genetic.view_evaluations);
    std::printf("greedy        %5d   %7.2f\n", plan.greedy_views, plan.greedy_seconds);
    std::printf("ILP (GLPK)    %5d   %7.2f  (%s)\n", plan.ilp_views, plan.ilp_seconds, plan.ilp_status.c_str());
    std::printf("uncovered elements: %zu; whole setup %.2f s\n", plan.uncovered.size(), setup.seconds);
    {
      // For context: the ILP over the candidate grid alone, without the GA's views (the
      // plan's bound includes them, so this says what the continuous poses gained).
      const QualityMatrix q = BuildQualityMatrix(*setup.model, CandidateViews(*setup.model, options.plan.candidates));
      CoverProblem problem;
      problem.views = static_cast<int>(q.rows.size());
      problem.elements = q.elements;
      problem.demand.assign(q.elements, 0);
      for (const std::vector<int>& row : q.rows) {
        problem.serves.emplace_back();
        for (int e : row) {
          problem.serves.back().emplace_back(e, 1.0);
          problem.demand[e] = 1;
        }
      }
      t0 = Now();
      const auto ilp = IlpCover(problem, options.plan.ilp);
      std::printf("ILP over the candidates alone: %d views (%s), %.2f s\n",
                  ilp && ilp->complete ? static_cast<int>(ilp->views.size()) : -1,
                  ilp ? ilp->status.c_str() : "not solved", Now() - t0);
    }

    LensSimulationOptions simulation;
    LensStation station(setup.lens, setup.sensor, simulation.station);
    t0 = Now();
    const std::vector<LensPoseGeometry> geometry = PrepareLensPoses(station, setup);
    const double prepare = (Now() - t0) / geometry.size();
    const std::vector<LensPoseSetup> setups = MakeLensPoseSetups(setup, geometry);
    std::vector<double> acquire, ours, peer;
    int our_regions = 0, peer_regions = 0;
    const LensSampleKind kinds[] = {LensSampleKind::kClean, LensSampleKind::kBelow, LensSampleKind::kAbove};
    for (int l = 0; l < lenses; ++l) {
      const auto defects = SampleLensDefects(setup.lens, guideline, kinds[l % 3], LensDefectSeed(1, l));
      for (std::size_t p = 0; p < setups.size(); ++p) {
        t0 = Now();
        const LensPoseImages images = station.Acquire(geometry[p], defects, static_cast<int>(p));
        acquire.push_back(Now() - t0);
        for (int r = 0; r < repeat; ++r) {
          t0 = Now();
          const LensPoseResult result = InspectLensPose(setups[p], images, setup.sensor, guideline);
          ours.push_back(Now() - t0);
          t0 = Now();
          const int regions = PeerPose(setups[p], images);
          peer.push_back(Now() - t0);
          if (r == 0) {
            our_regions += static_cast<int>(result.stripes.defects.size() + result.uniform.defects.size());
            peer_regions += regions;
          }
        }
      }
    }
    const int w = setup.sensor.width, h = setup.sensor.height;
    std::printf("\nper pose (%dx%d, 1 uniform + %d stripe images), median of %zu\n", w, h,
                simulation.station.stripes.Frames(), ours.size());
    std::printf("simulator: prepare (ray cast) %.3f s, acquire %.3f s\n", prepare, Median(acquire));
    std::printf("ours (aspect + Rosin + regions + measurement)   %.4f s\n", Median(ours));
    std::printf("peer (OpenCV accumulate + THRESH_TRIANGLE + CC) %.4f s\n", Median(peer));
    std::printf("ratio ours / peer: %.2f\n", Median(ours) / Median(peer));
    std::printf("regions segmented over all poses: ours %d, peer %d\n", our_regions, peer_regions);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lens_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
