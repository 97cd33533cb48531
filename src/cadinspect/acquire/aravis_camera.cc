#include "cadinspect/acquire/aravis_camera.h"

#include <cmath>
#include <sstream>

#include "cadinspect/util/error.h"

#ifdef CADINSPECT_HAVE_ARAVIS
#include <arv.h>
#endif

namespace cadinspect {

void AravisOptions::Check() const {
  if (std::isnan(exposure_us) || exposure_us > 1e8)
    throw InputError("<options>", "exposure_us", "expected microseconds up to 1e8, 0 (auto) or < 0 (as set)");
  if (std::isnan(gain_db) || gain_db >= 100) throw InputError("<options>", "gain_db", "expected dB below 100, or < 0 (as set)");
  if (buffers < 2 || buffers > 64) throw InputError("<options>", "buffers", "expected 2..64");
  if (timeout_ms < 10 || timeout_ms > 60000) throw InputError("<options>", "timeout_ms", "expected 10..60000 ms");
  if (max_failures < 1) throw InputError("<options>", "max_failures", "expected >= 1");
}

#ifdef CADINSPECT_HAVE_ARAVIS

namespace {

// Throws RuntimeError("<what>: <GError message>") and frees the error, when set.
void ThrowIf(GError* error, const std::string& what) {
  if (error == nullptr) return;
  const std::string message = what + ": " + error->message;
  g_error_free(error);
  throw RuntimeError(message);
}

std::string Text(const char* s) { return s != nullptr ? s : ""; }

}  // namespace

bool AravisAvailable() { return true; }

std::vector<AravisDevice> ListAravisCameras() {
  arv_update_device_list();
  std::vector<AravisDevice> devices;
  for (unsigned i = 0; i < arv_get_n_devices(); ++i) {
    devices.push_back({Text(arv_get_device_id(i)), Text(arv_get_device_address(i)), Text(arv_get_device_serial_nbr(i)),
                       Text(arv_get_device_model(i)), Text(arv_get_device_protocol(i))});
  }
  return devices;
}

struct AravisCamera::Impl {
  AravisOptions options;
  std::string id;
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  int width = 0, height = 0;
  int lost = 0, delivered = 0;
  bool acquiring = false;

  ~Impl() {
    if (acquiring) arv_camera_stop_acquisition(camera, nullptr);
    if (stream != nullptr) g_object_unref(stream);
    if (camera != nullptr) g_object_unref(camera);
  }
  // The next complete frame, or RuntimeError after max_failures failures in a row.
  ArvBuffer* Pop() {
    int failures = 0;
    while (true) {
      ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream, static_cast<guint64>(options.timeout_ms) * 1000);
      if (buffer == nullptr) {
        if (++failures >= options.max_failures) {
          std::ostringstream message;
          message << "camera " << id << ": no frame for " << failures << " x " << options.timeout_ms
                  << " ms (disconnected or stopped?)";
          throw RuntimeError(message.str());
        }
        continue;
      }
      if (arv_buffer_get_status(buffer) == ARV_BUFFER_STATUS_SUCCESS) return buffer;
      ++lost;
      arv_stream_push_buffer(stream, buffer);
      if (++failures >= options.max_failures) {
        throw RuntimeError("camera " + id + ": " + std::to_string(failures) + " incomplete frames in a row");
      }
    }
  }
};

AravisCamera::AravisCamera(const AravisOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  Impl& m = *impl_;
  m.options = options;
  // Find the camera: by device id, serial number or address.
  const std::vector<AravisDevice> devices = ListAravisCameras();
  std::string device_id;
  if (options.id.empty()) {
    if (devices.empty()) throw InputError("--camera", "aravis", "no GenICam camera found (arv_update_device_list)");
    device_id = devices.front().id;
  } else {
    for (const AravisDevice& d : devices) {
      if (d.id == options.id || d.serial == options.id || d.address == options.id) device_id = d.id;
    }
  }
  GError* error = nullptr;
  // A camera discovery did not list (another subnet) may still answer at its address.
  m.camera = arv_camera_new(device_id.empty() ? options.id.c_str() : device_id.c_str(), &error);
  if (m.camera == nullptr || error != nullptr) {
    const std::string why = error != nullptr ? error->message : "no answer";
    if (error != nullptr) g_error_free(error);
    if (device_id.empty()) {
      std::string found;
      for (const AravisDevice& d : devices) found += (found.empty() ? "" : ", ") + d.id + " (" + d.address + ")";
      throw InputError("--camera", "aravis:" + options.id,
                       "no camera with this id, serial number or address; found: " + (found.empty() ? "none" : found));
    }
    throw RuntimeError("camera " + device_id + ": cannot open: " + why);
  }
  if (device_id.empty()) device_id = options.id;
  m.id = device_id;
  arv_camera_set_pixel_format(m.camera, ARV_PIXEL_FORMAT_MONO_8, &error);
  ThrowIf(error, "camera " + device_id + ": cannot set pixel format Mono8");
  arv_camera_set_acquisition_mode(m.camera, ARV_ACQUISITION_MODE_CONTINUOUS, &error);
  ThrowIf(error, "camera " + device_id + ": cannot set continuous acquisition");
  if (options.gain_db >= 0) {
    arv_camera_set_gain(m.camera, options.gain_db, &error);
    ThrowIf(error, "camera " + device_id + ": cannot set gain");
  }
  if (options.exposure_us >= 0) {
    if (options.exposure_us == 0) {
      arv_camera_set_exposure_time_auto(m.camera, ARV_AUTO_CONTINUOUS, &error);
      ThrowIf(error, "camera " + device_id + ": cannot set auto exposure");
    } else {
      if (arv_camera_is_exposure_auto_available(m.camera, nullptr)) arv_camera_set_exposure_time_auto(m.camera, ARV_AUTO_OFF, nullptr);
      arv_camera_set_exposure_time(m.camera, options.exposure_us, &error);
      ThrowIf(error, "camera " + device_id + ": cannot set exposure");
    }
  }
  gint x = 0, y = 0;
  arv_camera_get_region(m.camera, &x, &y, &m.width, &m.height, &error);
  ThrowIf(error, "camera " + device_id + ": cannot read its image size");
  m.stream = arv_camera_create_stream(m.camera, nullptr, nullptr, &error);
  ThrowIf(error, "camera " + device_id + ": cannot create a stream");
  if (m.stream == nullptr) throw RuntimeError("camera " + device_id + ": cannot create a stream");
  const guint payload = arv_camera_get_payload(m.camera, &error);
  ThrowIf(error, "camera " + device_id + ": cannot read its payload size");
  for (int i = 0; i < options.buffers; ++i) arv_stream_push_buffer(m.stream, arv_buffer_new(payload, nullptr));
  arv_camera_start_acquisition(m.camera, &error);
  ThrowIf(error, "camera " + device_id + ": cannot start acquisition");
  m.acquiring = true;
}

AravisCamera::~AravisCamera() = default;

bool AravisCamera::Next(AcquiredFrame* frame) {
  Impl& m = *impl_;
  ArvBuffer* buffer = m.Pop();
  const int width = arv_buffer_get_image_width(buffer), height = arv_buffer_get_image_height(buffer);
  const ArvPixelFormat format = arv_buffer_get_image_pixel_format(buffer);
  std::size_t size = 0;
  const void* data = arv_buffer_get_data(buffer, &size);
  if (format != ARV_PIXEL_FORMAT_MONO_8 || size < static_cast<std::size_t>(width) * height) {
    arv_stream_push_buffer(m.stream, buffer);
    throw RuntimeError("camera " + m.id + ": a frame not in Mono8 (pixel format 0x" +
                       [&] { std::ostringstream s; s << std::hex << format; return s.str(); }() + ")");
  }
  frame->image = cv::Mat(height, width, CV_8UC1, const_cast<void*>(data)).clone();
  frame->timestamp_s = static_cast<double>(arv_buffer_get_timestamp(buffer)) * 1e-9;
  frame->index = m.delivered++;
  frame->camera_id = m.id;
  arv_stream_push_buffer(m.stream, buffer);
  return true;
}

std::string AravisCamera::camera_id() const { return impl_->id; }
int AravisCamera::lost_frames() const { return impl_->lost; }
int AravisCamera::width() const { return impl_->width; }
int AravisCamera::height() const { return impl_->height; }

void AravisCamera::SetExposure(double exposure_us, int settle) {
  Impl& m = *impl_;
  GError* error = nullptr;
  if (exposure_us == 0) {
    arv_camera_set_exposure_time_auto(m.camera, ARV_AUTO_CONTINUOUS, &error);
  } else {
    if (arv_camera_is_exposure_auto_available(m.camera, nullptr)) arv_camera_set_exposure_time_auto(m.camera, ARV_AUTO_OFF, nullptr);
    arv_camera_set_exposure_time(m.camera, exposure_us, &error);
  }
  ThrowIf(error, "camera " + m.id + ": cannot set exposure");
  for (int i = 0; i < settle; ++i) arv_stream_push_buffer(m.stream, m.Pop());
}

double AravisCamera::exposure_us() const { return arv_camera_get_exposure_time(impl_->camera, nullptr); }

#else  // no Aravis

bool AravisAvailable() { return false; }
std::vector<AravisDevice> ListAravisCameras() { return {}; }
struct AravisCamera::Impl {};
AravisCamera::AravisCamera(const AravisOptions& options) {
  options.Check();
  throw RuntimeError("this cadinspect was built without Aravis (install libaravis-dev and rebuild with -DCADINSPECT_ARAVIS=ON)");
}
AravisCamera::~AravisCamera() = default;
bool AravisCamera::Next(AcquiredFrame*) { return false; }
std::string AravisCamera::camera_id() const { return ""; }
int AravisCamera::lost_frames() const { return 0; }
int AravisCamera::width() const { return 0; }
int AravisCamera::height() const { return 0; }
void AravisCamera::SetExposure(double, int) {}
double AravisCamera::exposure_us() const { return 0; }

#endif

}  // namespace cadinspect
