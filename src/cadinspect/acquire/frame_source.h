// Acquisition (docs/ARCHITECTURE.md, "acquire"; issue 22): cameras as sources of frames,
// one at a time, whatever drives them. Three kinds plug in here: recorded frames (a
// sequence folder's images or video, io/sequence.h), frames rendered on demand (the
// simulated station, sim/), and a live GenICam camera through Aravis
// (acquire/aravis_camera.h).
#pragma once

#include <opencv2/core.hpp>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "cadinspect/geometry/rigid3.h"
#include "cadinspect/io/sequence.h"

namespace cadinspect {

struct AcquiredFrame {
  cv::Mat image;          // 8-bit grey
  int index = 0;          // frames delivered before it by this source
  double timestamp_s = 0; // the camera's clock (live), or index / fps (recorded, rendered)
  std::string camera_id;
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  // The next frame; false at the end of a finite source. A live camera that fails
  // throws RuntimeError (exit 1) naming the camera; a recorded frame that cannot be read
  // is an InputError naming the file.
  virtual bool Next(AcquiredFrame* frame) = 0;
  virtual std::string camera_id() const = 0;
  // Frames the camera sent but that arrived incomplete or failed, and were skipped
  // (reported by a live camera; 0 for the others).
  virtual int lost_frames() const { return 0; }
  // Frames it will deliver in all; -1 when unknown (a live camera, a video that does not say).
  virtual int count() const { return -1; }
};

// A sequence folder's frames or video (the sequence must outlive the source).
class RecordedFrameSource : public FrameSource {
 public:
  explicit RecordedFrameSource(const Sequence& sequence);
  bool Next(AcquiredFrame* frame) override;
  std::string camera_id() const override { return id_; }
  int count() const override { return reader_.count(); }

 private:
  FrameReader reader_;
  std::string id_;
  double fps_;
  int delivered_ = 0;
};

// Frames rendered on demand: render(k) gives frame k (8-bit grey), for k < count.
class RenderedFrameSource : public FrameSource {
 public:
  RenderedFrameSource(std::function<cv::Mat(int)> render, int count, double fps, std::string id = "simulated");
  bool Next(AcquiredFrame* frame) override;
  std::string camera_id() const override { return id_; }
  int count() const override { return count_; }

 private:
  std::function<cv::Mat(int)> render_;
  int count_;
  double fps_;
  std::string id_;
  int next_ = 0;
};

// The simulated station's camera (sim/sim_camera.h) at each exact pose in turn: frame k
// is camera.Capture(poses[k], k). The camera must outlive the source.
class SimCamera;
std::unique_ptr<FrameSource> SimulatedCameraSource(const SimCamera& camera, std::vector<Rigid3> exact_cam_from_world,
                                                   double fps = 30);

}  // namespace cadinspect
