#include "cadinspect/inspect/handheld/handheld.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "cadinspect/util/error.h"

namespace cadinspect {

void HandheldOptions::Check() const {
  tracker.Check();
  inspection.Check();
  guidance.Check();
  if (inspect_every < 1) throw InputError("<options>", "inspect_every", "expected >= 1");
  if (!(min_quality >= 0 && min_quality <= 1)) throw InputError("<options>", "min_quality", "expected 0..1");
  if (!(key_frame_deg >= 0 && key_frame_deg < 90)) throw InputError("<options>", "key_frame_deg", "expected 0..90 deg");
}

std::string FrameViewId(int index) {
  char id[32];
  std::snprintf(id, sizeof(id), "frame_%04d", index);
  return id;
}

std::string LiveStateName(Decision decision) {
  return decision == Decision::kUninspectable ? "undecided" : ToString(decision);
}

namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

}  // namespace

HandheldSession::HandheldSession(const Assembly& assembly, const Camera& camera, const Rigid3& first_cam_from_world,
                                 const HandheldOptions& options, std::vector<GuideViewpoint> viewpoints)
    : assembly_(assembly),
      camera_(camera),
      options_((options.Check(), options)),
      tracker_(assembly, camera, first_cam_from_world, options.tracker),
      inspector_(assembly, options.inspection),
      guide_(std::move(viewpoints), options.guidance),
      centre_in_world_(assembly.WorldBoundingBox().center()) {
  // Lost, the tracker restarts from the viewpoints too: guidance sends the operator there.
  std::vector<Rigid3> recovery;
  for (const GuideViewpoint& viewpoint : guide_.viewpoints()) recovery.push_back(viewpoint.cam_from_world);
  tracker_.SetRecoveryPoses(std::move(recovery));
  for (int part : assembly_.InspectedPartIndices()) {
    ElementResult element;
    element.name = assembly_.parts[static_cast<std::size_t>(part)].name;
    element.part = part;
    result_.inspection.elements.push_back(element);
  }
  result_.element_frames.resize(result_.inspection.elements.size());
  live_ = LiveStates();
}

HandheldSession::~HandheldSession() = default;

Eigen::Vector3d HandheldSession::ViewingDirection(const Rigid3& cam_from_world) const {
  return (cam_from_world.Inverse().translation() - centre_in_world_).normalized();
}

bool HandheldSession::IsKeyFrame(const Eigen::Vector3d& direction) const {
  const double min_cos = std::cos(options_.key_frame_deg * std::numbers::pi / 180);
  for (const Eigen::Vector3d& d : directions_)
    if (d.dot(direction) > min_cos) return false;
  return true;
}

std::vector<ElementLive> HandheldSession::LiveStates() const {
  std::vector<ElementLive> live;
  const int parts = static_cast<int>(result_.inspection.elements.size());
  for (const ElementResult& element : result_.inspection.elements) {
    const NominalReading reading = ReadNominalEvidence(element.views, parts, options_.inspection);
    live.push_back({element.part, element.name, reading.decision, reading.reason, reading.support_share, reading.views});
  }
  return live;
}

FrameUpdate HandheldSession::Feed(const cv::Mat& grey, int index) {
  const auto start = std::chrono::steady_clock::now();
  FrameUpdate update;
  update.frame = tracker_.Track(grey, index);
  result_.tracking_seconds += Seconds(start);
  const TrackedFrame& frame = update.frame;
  if (frame.state == TrackState::kTracked) guide_.Visit(frame.cam_from_world);
  const Eigen::Vector3d direction = ViewingDirection(frame.cam_from_world);
  if (frame.state == TrackState::kTracked && frame.quality >= options_.min_quality &&
      index - last_inspected_ >= options_.inspect_every && IsKeyFrame(direction)) {
    const auto view_start = std::chrono::steady_clock::now();
    ViewInspection inspection;
    ViewState state;
    std::vector<ElementView> views =
        inspector_.InspectView(FrameViewId(index), grey, camera_, frame.cam_from_world, &inspection, &state);
    for (std::size_t e = 0; e < views.size(); ++e) {
      if (views[e].decision != Decision::kUninspectable) result_.element_frames[e].push_back(index);
      result_.inspection.elements[e].views.push_back(std::move(views[e]));
    }
    result_.inspection.views.push_back(inspection);
    states_.push_back(std::move(state));
    directions_.push_back(direction);
    result_.inspected_frames.push_back(index);
    last_inspected_ = index;
    update.inspected = true;
    live_ = LiveStates();  // they change only with the evidence
    result_.view_seconds += Seconds(view_start);
  }
  update.elements = live_;
  std::vector<int> needed;
  for (const ElementLive& e : update.elements)
    if (e.decision == Decision::kUninspectable) needed.push_back(e.part);
  update.guidance = guide_.Next(frame.cam_from_world, needed);
  result_.frames.push_back(frame);
  update.seconds = Seconds(start);
  return update;
}

HandheldResult HandheldSession::Finish(const std::string& name) {
  const auto start = std::chrono::steady_clock::now();
  result_.inspection.dataset = name;
  inspector_.DecideElements(&result_.inspection, states_);
  result_.decision_seconds = Seconds(start);
  return result_;
}

HandheldResult TrackAndInspect(const Sequence& sequence, const HandheldOptions& options,
                               const std::function<void(int, int)>& progress) {
  HandheldSession session(sequence.assembly, sequence.camera, sequence.first_cam_from_world, options);
  FrameReader reader(sequence);
  cv::Mat grey;
  int index = 0, done = 0;
  while (reader.Next(&grey, &index)) {
    session.Feed(grey, index);
    if (progress) progress(++done, reader.count());
  }
  return session.Finish(sequence.name);
}

}  // namespace cadinspect
