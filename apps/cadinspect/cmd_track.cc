// cadinspect track <sequence> --out DIR: the hand-held mode (issue 18). Tracks the
// camera through the sequence against the CAD, inspects the well-tracked frames, and
// writes DIR/poses.json (every frame's pose, quality and state) and DIR/result.json (as
// inspect's, its views the inspected frames).
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "commands.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/inspect/handheld/handheld.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

Action RegisterTrack(CLI::App& app) {
  struct Options {
    std::string sequence, out;
    bool overwrite = false;
    HandheldOptions handheld;
  };
  auto o = std::make_shared<Options>();
  app.add_option("sequence", o->sequence, "sequence folder (FORMATS.md, \"Sequence folder\")")->required();
  app.add_option("--out", o->out, "output folder for poses.json and result.json")->required();
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  app.add_option("--inspect-every", o->handheld.inspect_every, "inspect one tracked frame in this many")
      ->capture_default_str();
  app.add_option("--min-quality", o->handheld.min_quality,
                 "tracking quality (share of the outline supported beyond chance) a frame needs to be inspected")
      ->capture_default_str();
  app.add_option("--track-levels", o->handheld.tracker.refine.pyramid_levels,
                 "edge pyramid levels of the frame-to-frame refinement")->capture_default_str();
  app.add_option("--lost-inliers", o->handheld.tracker.min_inlier_share,
                 "inlier share below which a frame is lost")->capture_default_str();
  app.add_option("--lost-support", o->handheld.tracker.min_support_share,
                 "share of the outline supported beyond chance below which a frame is lost")->capture_default_str();
  app.add_option("--lost-median-px", o->handheld.tracker.max_median_px,
                 "median edge distance above which a frame is lost, px")->capture_default_str();
  AddInspectionOptions(app, &o->handheld.inspection, true);
  return [o]() {
    const Sequence sequence = ReadSequence(o->sequence);
    PrepareOutputFolder(o->out, o->overwrite);
    const bool terminal = isatty(STDERR_FILENO);
    const HandheldResult result = TrackAndInspect(sequence, o->handheld, [&](int done, int total) {
      if (!terminal) return;
      if (total > 0) {
        const int width = 30, filled = width * std::min(done, total) / total;
        std::cerr << "\rtracking [" << std::string(static_cast<std::size_t>(filled), '#')
                  << std::string(static_cast<std::size_t>(width - filled), ' ') << "] " << done << "/" << total << std::flush;
      } else {
        std::cerr << "\rtracking frame " << done << std::flush;
      }
    });
    if (terminal) std::cerr << "\n";
    Json frames = Json::array();
    int lost = 0;
    for (const TrackedFrame& f : result.frames) {
      lost += f.state == TrackState::kLost;
      frames.push_back({{"index", f.index},
                        {"cam_from_world", PoseToJson(f.cam_from_world)},
                        {"quality", f.quality},
                        {"inlier_share", f.inlier_share},
                        {"median_edge_distance_px", f.median_px},
                        {"edgelets", f.edgelets},
                        {"state", ToString(f.state)},
                        {"note", f.note}});
    }
    const std::filesystem::path out(o->out);
    WriteJsonFile(out / "poses.json", {{"format", "cadinspect.track/1"},
                                       {"sequence", sequence.name},
                                       {"frames", frames},
                                       {"tracking_seconds", result.tracking_seconds}});
    Json json = ResultToJson(result.inspection, o->handheld.inspection);
    Json inspected = Json::array();
    for (int index : result.inspected_frames) inspected.push_back(index);
    json["inspected_frames"] = inspected;
    json["inspection_seconds"] = result.inspection_seconds;
    WriteJsonFile(out / "result.json", json);
    for (const ElementResult& e : result.inspection.elements)
      std::cout << "  " << e.name << ": " << ToString(e.decision) << (e.reason.empty() ? "" : " " + e.reason) << ": "
                << e.explanation << "\n";
    std::cout << result.frames.size() << " frames, " << lost << " lost, " << result.inspected_frames.size()
              << " inspected; tracking " << result.tracking_seconds * 1000 / std::max<std::size_t>(1, result.frames.size())
              << " ms a frame; wrote " << o->out << "/poses.json and " << o->out << "/result.json\n";
    return 0;
  };
}

}  // namespace cadinspect::app
