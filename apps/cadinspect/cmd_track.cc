// cadinspect track <sequence> --out DIR [--plan plan.json] [--live]: the hand-held mode
// (issue 18, docs/HANDHELD.md). Tracks the camera through the sequence against the CAD,
// inspects the well-tracked key frames, updates each element's state as frames arrive
// and guides to the viewpoints still needed; writes DIR/poses.json (every frame's pose,
// quality and state), DIR/result.json (as inspect's, with the frames that decided each
// element), DIR/overlay.mp4 (the video with the CAD's outline in the elements' colours
// and the guidance arrow) and DIR/report.html. --live prints one JSON line per frame on
// stdout (pose, quality, element states, guidance) and a last line with the decisions.
// With --camera aravis[:ID] (issue 22) the frames come live from a GenICam camera instead,
// with --intrinsics, --first-pose and --assembly in place of the sequence folder, until
// --frames are tracked or Ctrl-C.
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <optional>

#include "commands.h"
#include "cadinspect/acquire/aravis_camera.h"
#include "cadinspect/acquire/frame_source.h"
#include "cadinspect/inspect/assembly/result_json.h"
#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/inspect/handheld/handheld.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/video_writer.h"
#include "cadinspect/report/handheld_report.h"
#include "cadinspect/report/overlay.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect::app {

namespace {

volatile sig_atomic_t interrupted = 0;
void OnInterrupt(int) { interrupted = 1; }

Json LiveJson(const FrameUpdate& update, const Assembly& assembly) {
  Json elements = Json::array();
  for (const ElementLive& e : update.elements) {
    Json j = {{"name", e.name}, {"state", LiveStateName(e.decision)}, {"support_share", e.support_share},
              {"frames", e.frames}};
    if (!e.reason.empty()) j["reason"] = e.reason;
    elements.push_back(j);
  }
  Json guidance = Json::array();
  for (const Guidance& g : update.guidance)
    guidance.push_back({{"element", assembly.parts[static_cast<std::size_t>(g.element)].name},
                        {"viewpoint", g.viewpoint},
                        {"move_mm", VectorToJson(g.move_mm)},
                        {"turn_deg", VectorToJson(g.turn_deg)},
                        {"distance_mm", g.distance_mm},
                        {"angle_deg", g.angle_deg},
                        {"visited", g.visited}});
  return {{"type", "frame"},
          {"index", update.frame.index},
          {"state", ToString(update.frame.state)},
          {"quality", update.frame.quality},
          {"cam_from_world", PoseToJson(update.frame.cam_from_world)},
          {"inspected", update.inspected},
          {"elements", elements},
          {"guidance", guidance},
          {"ms", 1000 * update.seconds}};
}

}  // namespace

Action RegisterTrack(CLI::App& app) {
  struct Options {
    std::string sequence, out, plan, camera, intrinsics, first_pose, assembly;
    bool overwrite = false, live = false, video = true;
    int frames = 0;
    double fps = 30;
    HandheldOptions handheld;
    AravisOptions aravis;
  };
  auto o = std::make_shared<Options>();
  app.add_option("sequence", o->sequence, "sequence folder (FORMATS.md, \"Sequence folder\"), or --camera");
  app.add_option("--camera", o->camera, "track live from a GenICam camera: aravis or aravis:ID (with --intrinsics, "
                                        "--first-pose, --assembly)");
  app.add_option("--intrinsics", o->intrinsics, "with --camera: its calibration (camera.json of cadinspect calibrate)");
  app.add_option("--first-pose", o->first_pose, "with --camera: cam_from_world of the first frame (16 numbers, JSON)");
  app.add_option("--assembly", o->assembly, "with --camera: the assembly filmed (assembly.json, STEP or mesh)");
  app.add_option("--frames", o->frames, "with --camera: stop after this many frames (0: at Ctrl-C)")->capture_default_str();
  app.add_option("--fps", o->fps, "with --camera: the overlay video's frame rate")->capture_default_str();
  app.add_option("--out", o->out, "output folder for poses.json, result.json, report.html and the overlay video")
      ->required();
  app.add_option("--plan", o->plan, "plan.json of `cadinspect plan`: the viewpoints guidance leads to "
                                    "(default: the planner's candidates for each element)");
  app.add_flag("--live", o->live, "print one JSON line per frame on stdout (pose, quality, element states, guidance)");
  app.add_flag("!--no-video", o->video, "do not write the overlay video");
  app.add_flag("--overwrite", o->overwrite, "replace the files of an existing output folder");
  app.add_option("--inspect-every", o->handheld.inspect_every, "inspect at most one tracked frame in this many")
      ->capture_default_str();
  app.add_option("--key-frame-deg", o->handheld.key_frame_deg,
                 "inspect a frame only when its viewing direction is this far from every inspected frame's (0: off)")
      ->capture_default_str();
  app.add_option("--min-quality", o->handheld.min_quality,
                 "tracking quality (share of the outline supported beyond chance) a frame needs to be inspected")
      ->capture_default_str();
  app.add_option("--track-levels", o->handheld.tracker.refine.pyramid_levels,
                 "edge pyramid levels of the frame-to-frame refinement")->capture_default_str();
  app.add_option("--track-iterations", o->handheld.tracker.refine.max_iterations,
                 "Gauss-Newton iterations of the refinement at full resolution")->capture_default_str();
  app.add_flag("!--no-point-prediction", o->handheld.tracker.point_prediction,
               "predict each frame from the constant velocity alone (no KLT points between frames)");
  app.add_option("--point-apart-px", o->handheld.tracker.point_apart_px,
                 "the points' start is refined too when it is this far from the motion's (px)")->capture_default_str();
  app.add_option("--point-margin", o->handheld.tracker.point_quality_margin,
                 "... and wins when its outline's support share is higher by this")->capture_default_str();
  app.add_option("--point-redetect", o->handheld.tracker.point_redetect_frames,
                 "corners are detected afresh every this many frames")->capture_default_str();
  app.add_option("--photometric-weight", o->handheld.tracker.photometric.weight,
                 "weight of the dense photometric term (a keyframe's grey levels on the CAD) against the edges; "
                 "0: the edges alone")->capture_default_str();
  app.add_option("--keyframe-deg", o->handheld.tracker.photometric.keyframe_deg,
                 "the photometric term takes a new keyframe once the camera turned this far from the last")
      ->capture_default_str();
  app.add_option("--lost-inliers", o->handheld.tracker.min_inlier_share,
                 "inlier share below which a frame is lost")->capture_default_str();
  app.add_option("--lost-support", o->handheld.tracker.min_support_share,
                 "share of the outline supported beyond chance below which a frame is lost")->capture_default_str();
  app.add_option("--lost-median-px", o->handheld.tracker.max_median_px,
                 "median edge distance above which a frame is lost, px")->capture_default_str();
  app.add_option("--recovery-after", o->handheld.tracker.recovery_after_lost,
                 "lost frames in a row after which the tracker also restarts from the viewpoints (plan or candidates)")
      ->capture_default_str();
  app.add_option("--recovery-tries", o->handheld.tracker.recovery_poses_per_frame,
                 "viewpoints tried per lost frame, in turn")->capture_default_str();
  app.add_option("--reached-mm", o->handheld.guidance.reached_mm,
                 "guidance: a viewpoint counts as visited within this distance ...")->capture_default_str();
  app.add_option("--reached-deg", o->handheld.guidance.reached_deg, "... and this turn")->capture_default_str();
  AddInspectionOptions(app, &o->handheld.inspection, true);
  return [o]() {
    o->handheld.Check();
    if (o->sequence.empty() == o->camera.empty())
      throw InputError("<option>", "sequence", "expected a sequence folder or --camera, not both");
    Sequence sequence;
    std::unique_ptr<AravisCamera> live_camera;
    if (o->camera.empty()) {
      for (const auto& [value, name] : {std::pair{&o->intrinsics, "--intrinsics"}, {&o->first_pose, "--first-pose"},
                                         {&o->assembly, "--assembly"}})
        if (!value->empty()) throw InputError("<option>", name, "expected only with --camera");
      sequence = ReadSequence(o->sequence);
    } else {
      for (const auto& [value, name] : {std::pair{&o->intrinsics, "--intrinsics"}, {&o->first_pose, "--first-pose"},
                                         {&o->assembly, "--assembly"}})
        if (value->empty()) throw InputError("<option>", name, "expected with --camera");
      if (!(o->fps > 0)) throw InputError("<option>", "--fps", "expected > 0");
      o->aravis.id = AravisIdFromOption(o->camera);
      sequence.assembly = ReadAnyAssembly(o->assembly);
      sequence.camera = ReadCameraFile(o->intrinsics);
      const JsonNode pose = JsonNode::Load(o->first_pose);
      sequence.first_cam_from_world = ParsePose(pose.IsObject() ? pose["cam_from_world"] : pose);
      sequence.fps = o->fps;
      live_camera = std::make_unique<AravisCamera>(o->aravis);
      if (live_camera->width() != sequence.camera.width() || live_camera->height() != sequence.camera.height())
        throw InputError(o->intrinsics, "width", "expected the camera's image size " + std::to_string(live_camera->width()) +
                                                     " x " + std::to_string(live_camera->height()));
      sequence.name = "live_" + live_camera->camera_id();
    }
    std::vector<GuideViewpoint> viewpoints;
    if (!o->plan.empty()) {
      viewpoints = ViewpointsFromPlan(ReadPlanViewpoints(o->plan), sequence.assembly, o->plan);
    } else {
      const Raycaster raycaster(sequence.assembly);
      viewpoints = CandidateViewpoints(sequence.assembly, raycaster, sequence.camera);
    }
    PrepareOutputFolder(o->out, o->overwrite);
    const std::filesystem::path out(o->out);
    const bool terminal = !o->live && isatty(STDERR_FILENO);
    HandheldSession session(sequence.assembly, sequence.camera, sequence.first_cam_from_world, o->handheld,
                            std::move(viewpoints));
    std::optional<VideoFileWriter> video;
    if (o->video) video.emplace(out / "overlay", sequence.fps, cv::Size(sequence.camera.width(), sequence.camera.height()));
    std::vector<std::pair<int, cv::Mat>> inspected_images;
    std::unique_ptr<FrameSource> recorded;
    if (!live_camera) recorded = std::make_unique<RecordedFrameSource>(sequence);
    FrameSource& source = live_camera ? static_cast<FrameSource&>(*live_camera) : *recorded;
    const int total = live_camera ? o->frames : source.count();
    if (live_camera) signal(SIGINT, OnInterrupt);
    AcquiredFrame acquired;
    int done = 0;
    while (!interrupted && (!live_camera || o->frames <= 0 || done < o->frames) && source.Next(&acquired)) {
      const cv::Mat& grey = acquired.image;
      const int index = acquired.index;
      const FrameUpdate update = session.Feed(grey, index);
      if (update.inspected) inspected_images.emplace_back(index, grey.clone());
      if (video) video->Write(DrawHandheldFrame(grey, sequence.assembly, session.tracker().outline(), update,
                                                 session.tracker().outline_stride()));
      ++done;
      if (o->live) {
        std::cout << LiveJson(update, sequence.assembly).dump() << "\n" << std::flush;
      } else if (terminal) {
        ShowProgress("tracking", done, total);
      }
    }
    if (terminal) std::cerr << "\n";
    const HandheldResult result = session.Finish(sequence.name);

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
                        {"photometric_points", f.photometric_points},
                        {"state", ToString(f.state)},
                        {"prediction", f.prediction},
                        {"note", f.note}});
    }
    WriteJsonFile(out / "poses.json", {{"format", "cadinspect.track/1"},
                                       {"sequence", sequence.name},
                                       {"frames", frames},
                                       {"tracking_seconds", result.tracking_seconds}});
    Json json = ResultToJson(result.inspection, o->handheld.inspection);
    Json inspected = Json::array();
    for (int i : result.inspected_frames) inspected.push_back(i);
    json["inspected_frames"] = inspected;
    for (std::size_t e = 0; e < result.inspection.elements.size(); ++e) {
      Json decided = Json::array();
      for (int i : result.element_frames[e]) decided.push_back(i);
      json["parts"][result.inspection.elements[e].name]["frames"] = decided;
    }
    json["seconds"] = {{"tracking", result.tracking_seconds},
                       {"views", result.view_seconds},
                       {"decisions", result.decision_seconds}};
    WriteJsonFile(out / "result.json", json);

    HandheldReportInput report;
    report.sequence = sequence.name;
    report.result = &result;
    for (std::size_t k = 0; k < inspected_images.size(); ++k) {
      std::vector<const ElementView*> views;
      for (const ElementResult& e : result.inspection.elements)
        if (k < e.views.size()) views.push_back(&e.views[k]);
      report.key_frames.push_back({inspected_images[k].first, DrawEdgelets(inspected_images[k].second, views)});
    }
    if (video) report.video = video->Commit().filename().string();
    WriteHandheldReport(out / "report.html", report);

    std::ostream& summary = o->live ? std::cerr : std::cout;
    if (o->live) {
      Json final_line = {{"type", "final"}, {"parts", json["parts"]}};
      std::cout << final_line.dump() << "\n" << std::flush;
    }
    for (const ElementResult& e : result.inspection.elements)
      summary << "  " << e.name << ": " << ToString(e.decision) << (e.reason.empty() ? "" : " " + e.reason) << ": "
              << e.explanation << "\n";
    const double n = std::max<double>(1, static_cast<double>(result.frames.size()));
    if (live_camera) summary << "camera " << live_camera->camera_id() << ": " << live_camera->lost_frames() << " incomplete frames skipped\n";
    summary << result.frames.size() << " frames, " << lost << " lost, " << result.inspected_frames.size()
            << " inspected; tracking " << result.tracking_seconds * 1000 / n << " ms a frame, inspection "
            << (result.view_seconds + result.decision_seconds) * 1000 / n << " ms a frame; wrote " << o->out
            << "/poses.json, result.json, report.html" << (video ? ", " + video->path().filename().string() : "")
            << "\n";
    return 0;
  };
}

}  // namespace cadinspect::app
