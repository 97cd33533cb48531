// Turntable surface inspection (paper 002): the whole chain on one simulated sequence,
// per stage, beside the single-shot baseline of the paper's figure 6.
//
// One sequence is simulated into --out/sequence (SimulateTurntableSequence: the
// simulator's time is printed apart, it is not inspection), then InspectTurntable runs
// --repeat times and the median seconds of each stage are printed (calibration, pose,
// grid, read_images, tracking, discrimination, clustering, total), with read_images and
// tracking also per image.
//
// The peer, timed per image in the same run: the single-shot baseline as
// EvaluateTurntable applies it to its chosen frames, here over every frame of the
// sequence: read the image (ReadGreyImage), Gaussian blur sigma 1, cv::Laplacian ksize 3,
// |L|, and the max |L| over each grid point's cell with a one-frame TransitionTracker on
// the inspection's grid, camera and poses (so both sample the same points the same way).
// Its time includes building its tracker, as ours' tracking stage includes building its.
// Ours per image = (read_images + tracking) / frames.
//
// Then EvaluateTurntable's figures (recall per defect, false defects, the baseline's
// recall), so that what was timed is seen to be right.
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/info.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "cadinspect/io/image_io.h"
#include "cadinspect/turntable/simulate.h"
#include "cadinspect/turntable/turntable_inspection.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"
#include "cadinspect/util/memory.h"

using namespace cadinspect;
namespace fs = std::filesystem;

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

std::string Fmt(double v, const char* format = "%.3f") {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

// Bitwise equality of two CV_32F matrices (NaN included).
bool SameBits(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  for (int r = 0; r < a.rows; ++r) {
    if (std::memcmp(a.ptr(r), b.ptr(r), a.cols * a.elemSize()) != 0) return false;
  }
  return true;
}

struct BaselineTimes {
  double setup = 0, read = 0, filter = 0, sample = 0, total = 0;
};

// The single-shot baseline over every frame; the max |L| per grid point goes to *values
// (points x frames) for the first call only (when not null).
BaselineTimes RunBaseline(const TurntableSequence& sequence, const TurntableInspectionResult& result,
                          const TurntableInspectionOptions& options, cv::Mat* values) {
  BaselineTimes t;
  const double start = Now();
  TransitionTracker tracker(result.grid, *sequence.part, result.calibration.camera, 1, options.tracking);
  t.setup = Now() - start;
  const int frames = static_cast<int>(sequence.frames.size());
  if (values) *values = cv::Mat(static_cast<int>(result.grid.points.size()), frames, CV_32F);
  const std::string json = (sequence.folder / "turntable.json").string();
  for (int k = 0; k < frames; ++k) {
    double t0 = Now();
    const cv::Mat image = ReadGreyImage(sequence.frames[k].image, sequence.width, sequence.height, json,
                                        "frames[" + std::to_string(k) + "].image");
    double t1 = Now();
    t.read += t1 - t0;
    cv::Mat blurred, laplacian;
    image.convertTo(blurred, CV_32F);
    if (options.baseline.blur_sigma_px > 0) cv::GaussianBlur(blurred, blurred, cv::Size(), options.baseline.blur_sigma_px);
    cv::Laplacian(blurred, laplacian, CV_32F, options.baseline.laplacian_ksize);
    laplacian = cv::abs(laplacian);
    t0 = Now();
    t.filter += t0 - t1;
    tracker.AddFrame(0, laplacian, CamFromPart(result, sequence.frames[k].angle_deg));
    t1 = Now();
    t.sample += t1 - t0;
    if (values) tracker.transitions().col(0).copyTo(values->col(k));
  }
  t.total = Now() - start;
  return t;
}

void Usage() {
  std::fprintf(stderr,
               "usage: turntable_bench --out DIR [--alpha DEG] [--calibration-step DEG] [--part NAME] [--repeat N]\n"
               "  --out DIR               the simulated sequence is written to DIR/sequence (must be empty or absent)\n"
               "  --alpha DEG             table step between frames (default 1: 360 images)\n"
               "  --calibration-step DEG  table step between board images (default 10)\n"
               "  --part NAME             scratches, dent or clean (default scratches)\n"
               "  --repeat N              inspections (and baseline runs) to take medians over (default 1)\n");
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  double alpha = 1.0, calibration_step = 10.0;
  std::string part = "scratches", out;
  int repeat = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "turntable_bench: error: %s needs a value\n", a.c_str());
        Usage();
        std::exit(2);
      }
      return argv[++i];
    };
    auto number = [&](const std::string& text, double low, double high) -> double {
      char* end = nullptr;
      errno = 0;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || errno != 0 || !(v >= low && v <= high)) {
        std::fprintf(stderr, "turntable_bench: error: %s: expected a number in %g..%g, got '%s'\n", a.c_str(), low,
                     high, text.c_str());
        std::exit(2);
      }
      return v;
    };
    if (a == "--alpha") alpha = number(next(), 1e-3, 90);
    else if (a == "--calibration-step") calibration_step = number(next(), 1e-3, 45);
    else if (a == "--part") part = next();
    else if (a == "--repeat") {
      const double v = number(next(), 1, 1000);
      if (v != std::floor(v)) {
        std::fprintf(stderr, "turntable_bench: error: --repeat: expected an integer, got %g\n", v);
        return 2;
      }
      repeat = static_cast<int>(v);
    } else if (a == "--out") out = next();
    else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      std::fprintf(stderr, "turntable_bench: error: unknown option '%s'\n", a.c_str());
      Usage();
      return 2;
    }
  }
  if (out.empty()) {
    std::fprintf(stderr, "turntable_bench: error: --out DIR is required\n");
    Usage();
    return 2;
  }
  const fs::path folder = fs::path(out) / "sequence";
  std::error_code ec;
  if (fs::exists(folder, ec) && !(fs::is_directory(folder, ec) && fs::is_empty(folder, ec))) {
    std::fprintf(stderr, "turntable_bench: error: %s exists and is not an empty folder\n", folder.string().c_str());
    return 2;
  }
  fs::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "turntable_bench: error: --out %s: %s\n", out.c_str(), ec.message().c_str());
    return 2;
  }

  try {
    double load[3] = {-1, -1, -1};
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
      if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = load[1] = load[2] = -1;
      std::fclose(f);
    }
    std::printf("machine: %d threads (tbb default concurrency), %u hardware threads, OpenCV %d threads, "
                "load %.2f %.2f %.2f at the start\n",
                tbb::info::default_concurrency(), std::thread::hardware_concurrency(), cv::getNumThreads(), load[0],
                load[1], load[2]);
    std::printf("part=%s alpha=%g deg calibration_step=%g deg repeat=%d out=%s\n", part.c_str(), alpha,
                calibration_step, repeat, out.c_str());

    // The simulator (not inspection).
    TurntableSimulationOptions sim;
    sim.station.angle_step_deg = alpha;
    sim.calibration_step_deg = calibration_step;
    double t = Now();
    const TurntableSequence sequence = SimulateTurntableSequence(folder, part, sim);
    const double simulate_s = Now() - t;
    const auto truth = ReadTurntableTruth(folder);
    if (!truth) throw std::runtime_error("no truth.json in " + folder.string());
    const int frames = static_cast<int>(sequence.frames.size());
    std::printf("\nsimulation (the simulator, not inspection): %.2f s for %zu board images + %d frames of %dx%d "
                "(written to %s)\n",
                simulate_s, sequence.calibration.size(), frames, sequence.width, sequence.height,
                folder.string().c_str());

    // Ours.
    const TurntableInspectionOptions options;
    std::vector<TurntableInspectionResult> runs;
    std::vector<double> calibration, pose, grid, read, tracking, discrimination, clustering, total;
    for (int r = 0; r < repeat; ++r) {
      TurntableInspectionResult result = InspectTurntable(sequence, options);
      if (!result.ok) {
        std::fprintf(stderr, "turntable_bench: error: inspection failed: %s\n", result.message.c_str());
        return 1;
      }
      const TurntableStageSeconds& s = result.seconds;
      calibration.push_back(s.calibration), pose.push_back(s.pose), grid.push_back(s.grid);
      read.push_back(s.read_images), tracking.push_back(s.tracking), discrimination.push_back(s.discrimination);
      clustering.push_back(s.clustering), total.push_back(s.total);
      if (runs.empty()) runs.push_back(std::move(result));
      else if (!SameBits(runs.front().transitions, result.transitions) || runs.front().status != result.status) {
        std::fprintf(stderr, "turntable_bench: error: repeat %d differs from the first run\n", r + 1);
        return 1;
      }
    }
    const TurntableInspectionResult& result = runs.front();
    std::printf("\ninspection: %zu grid points on %zu surfaces, %d inspected, %d abnormal, %d uninspected, "
                "%zu defects found (%d clusters dropped)\n",
                result.grid.points.size(), result.grid.surfaces.size(), result.inspected, result.abnormal,
                result.uninspected, result.defects.size(), result.dropped_clusters);
    std::printf("\nInspectTurntable per stage, median of %d run(s):\n", repeat);
    std::printf("  %-16s %10s %12s\n", "stage", "seconds", "ms/image");
    const auto row = [&](const char* name, const std::vector<double>& v, bool per_image) {
      const double m = Median(v);
      std::printf("  %-16s %10.3f %12s\n", name, m, per_image ? Fmt(1e3 * m / frames).c_str() : "");
    };
    row("calibration", calibration, false);
    row("pose", pose, false);
    row("grid", grid, false);
    row("read_images", read, true);
    row("tracking", tracking, true);
    row("discrimination", discrimination, false);
    row("clustering", clustering, false);
    row("total", total, true);

    // The peer: the single-shot baseline over every frame.
    std::vector<double> b_setup, b_read, b_filter, b_sample, b_total;
    cv::Mat baseline_values;
    for (int r = 0; r < repeat; ++r) {
      const BaselineTimes b = RunBaseline(sequence, result, options, r == 0 ? &baseline_values : nullptr);
      b_setup.push_back(b.setup), b_read.push_back(b.read), b_filter.push_back(b.filter);
      b_sample.push_back(b.sample), b_total.push_back(b.total);
    }
    // Both sample the same points: the baseline's visible entries are ours'.
    int mismatched = 0;
    for (int p = 0; p < baseline_values.rows; ++p) {
      for (int k = 0; k < frames; ++k) {
        mismatched += std::isfinite(baseline_values.at<float>(p, k)) != std::isfinite(result.transitions.at<float>(p, k));
      }
    }
    const double ours_ms = 1e3 * (Median(read) + Median(tracking)) / frames;
    const double base_ms = 1e3 * Median(b_total) / frames;
    std::printf("\nper image, %d frames, median of %d run(s):\n", frames, repeat);
    std::printf("  ours (read + track)                     %8.3f ms/image  (read %.3f, track %.3f)\n", ours_ms,
                1e3 * Median(read) / frames, 1e3 * Median(tracking) / frames);
    std::printf("  single-shot baseline (read + blur +      %8.3f ms/image  (read %.3f, blur+Laplacian+abs %.3f, "
                "sample %.3f, tracker setup %.3f)\n"
                "    Laplacian + |L| + max per point)\n",
                base_ms, 1e3 * Median(b_read) / frames, 1e3 * Median(b_filter) / frames,
                1e3 * Median(b_sample) / frames, 1e3 * Median(b_setup) / frames);
    std::printf("  ratio ours / baseline                   %8.3f\n", ours_ms / base_ms);
    std::printf("  visibility of the baseline's samples vs ours: %d of %d entries differ\n", mismatched,
                baseline_values.rows * frames);

    // What was timed was right.
    const TurntableEvaluation ev = EvaluateTurntable(result, sequence, *truth, options);
    std::printf("\nevaluation (EvaluateTurntable):\n");
    std::printf("  calibration: magnification error %.2e, axis error %.3f deg, centre error %.2f px\n",
                ev.magnification_error, ev.axis_error_deg, ev.centre_error_px);
    std::printf("  pose: position error %.3f mm, angle error %.3f deg\n", ev.pose_position_error_mm,
                ev.pose_angle_error_deg);
    std::printf("  %-14s %-8s %9s %13s %8s %14s %10s %16s\n", "defect", "kind", "area mm2", "found/truth", "recall",
                "baseline frame", "baseline", "baseline recall");
    for (const TurntableDefectScore& d : ev.defects) {
      std::printf("  %-14s %-8s %9.3f %6d/%-6d %8s %14d %10d %16s\n", d.name.c_str(), d.kind.c_str(), d.area_mm2,
                  d.found_points, d.truth_points, Fmt(d.recall).c_str(), d.baseline_frame, d.baseline_found,
                  Fmt(d.baseline_recall).c_str());
    }
    if (ev.defects.empty()) std::printf("  (no defects on part '%s')\n", part.c_str());
    std::printf("  ours: false defects %d, false points %d, point precision %s\n", ev.false_defects, ev.false_points,
                Fmt(ev.precision).c_str());
    std::printf("  baseline (frames");
    for (int k : ev.baseline_frames) std::printf(" %d", k);
    std::printf("): false defects %d, false points %d\n", ev.baseline_false_defects, ev.baseline_false_points);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "turntable_bench: error: %s\n", e.what());
    return 1;
  }
}
