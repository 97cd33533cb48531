// GenICam cameras (GigE Vision, USB3 Vision) through Aravis 0.8 (issue 22): a live
// FrameSource. Built when CMake finds aravis-0.8 (CADINSPECT_ARAVIS, on by default);
// without it, opening a camera is a RuntimeError that says so.
//
// A camera is named by its Aravis device id ("Aravis-Fake-GV01", as arv_get_device_id
// lists it), its serial number or its IP address; an empty id opens the first found.
// Acquisition is continuous in Mono8 into a pool of buffers. A buffer that arrives
// incomplete or failed is counted in lost_frames() and skipped; no frame within
// timeout_ms, `max_failures` times in a row (a camera unplugged or switched off), is a
// RuntimeError naming the camera.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "cadinspect/acquire/frame_source.h"

namespace cadinspect {

struct AravisOptions {
  std::string id;           // device id, serial number or IP address; empty: the first camera found
  double exposure_us = -1;  // exposure time, microseconds; 0: the camera's continuous auto exposure; < 0: as set
  double gain_db = -1;      // gain, dB; < 0: as set
  int buffers = 8;          // buffers in the stream's pool
  int timeout_ms = 2000;    // a frame not arriving within this is a failure ...
  int max_failures = 3;     // ... and this many in a row (incomplete frames too) end acquisition
  void Check() const;       // InputError("<options>", field, ...)
};

struct AravisDevice {
  std::string id, address, serial, model, protocol;
};

// Whether this build has Aravis.
bool AravisAvailable();
// The cameras Aravis finds now (discovery on every interface); empty without Aravis.
std::vector<AravisDevice> ListAravisCameras();

class AravisCamera : public FrameSource {
 public:
  // Opens and configures the camera and starts acquisition. InputError("--camera",
  // "aravis:<id>", ...) when no camera has that id (listing those found);
  // RuntimeError when it cannot be configured or streamed, or without Aravis.
  explicit AravisCamera(const AravisOptions& options);
  ~AravisCamera() override;
  AravisCamera(const AravisCamera&) = delete;
  AravisCamera& operator=(const AravisCamera&) = delete;

  bool Next(AcquiredFrame* frame) override;  // never false: a live camera has no end
  std::string camera_id() const override;
  int lost_frames() const override;
  int width() const;
  int height() const;
  // Changes the exposure (microseconds; 0: continuous auto), then drops `settle` frames,
  // which may have been exposed before the change.
  void SetExposure(double exposure_us, int settle = 2);
  double exposure_us() const;  // as the camera reports it

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cadinspect
