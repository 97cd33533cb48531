// The Aravis camera against Aravis's own fake GigE Vision camera (arv-fake-gv-camera-0.8,
// Debian's aravis-tools), which speaks the real protocol on the loopback interface: open
// by address, frames, exposure, a camera that disappears mid-acquisition, a wrong id.
#include "cadinspect/acquire/aravis_camera.h"

#include <gtest/gtest.h>

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <string>
#include <thread>

#include "cadinspect/testing/testing.h"
#include "cadinspect/util/error.h"

extern char** environ;

namespace cadinspect {
namespace {

// The fake camera as a child process on `address` (an interface's address; CTest runs
// the tests that use the loopback's port one at a time: RESOURCE_LOCK gige_loopback), its
// lifetime bounded by coreutils' timeout, stopped when this object dies.
class FakeCamera {
 public:
  FakeCamera(const std::string& address, const std::string& serial) {
    const char* argv[] = {"timeout", "120", "arv-fake-gv-camera-0.8", "-i", address.c_str(), "-s", serial.c_str(), nullptr};
    started_ = posix_spawnp(&pid_, "timeout", nullptr, nullptr, const_cast<char* const*>(argv), environ) == 0;
  }
  ~FakeCamera() { Stop(); }
  bool started() const { return started_; }
  bool running() const { return started_ && waitpid(pid_, nullptr, WNOHANG) == 0; }
  void Stop() {
    if (!started_) return;
    kill(pid_, SIGTERM);
    int status = 0;
    waitpid(pid_, &status, 0);
    started_ = false;
  }

 private:
  pid_t pid_ = 0;
  bool started_ = false;
};

bool FakeCameraInstalled() { return std::system("command -v arv-fake-gv-camera-0.8 > /dev/null 2>&1") == 0; }

// Opens the camera, trying for up to 5 s while the fake camera starts.
std::unique_ptr<AravisCamera> OpenWhenUp(const FakeCamera& fake, const AravisOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  while (true) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    try {
      return std::make_unique<AravisCamera>(options);
    } catch (const InputError&) {
      if (!fake.running() || std::chrono::steady_clock::now() - start > std::chrono::seconds(5)) throw;
    }
  }
}

TEST(AravisCameraTest, TheFakeGigEVisionCamera) {
  if (!AravisAvailable()) GTEST_SKIP() << "built without Aravis (libaravis-dev)";
  if (!FakeCameraInstalled()) GTEST_SKIP() << "arv-fake-gv-camera-0.8 not installed (aravis-tools)";
  FakeCamera fake("127.0.0.1", "CADTEST2");
  ASSERT_TRUE(fake.started());
  AravisOptions options;
  options.id = "127.0.0.1";
  options.exposure_us = 2000;
  options.timeout_ms = 300;
  std::unique_ptr<AravisCamera> camera = OpenWhenUp(fake, options);
  EXPECT_EQ(camera->width(), 512);  // the fake camera's sensor
  EXPECT_EQ(camera->height(), 512);
  EXPECT_NEAR(camera->exposure_us(), 2000, 1);
  AcquiredFrame frame;
  double last = -1;
  for (int k = 0; k < 5; ++k) {
    ASSERT_TRUE(camera->Next(&frame));
    EXPECT_EQ(frame.index, k);
    EXPECT_EQ(frame.image.type(), CV_8UC1);
    EXPECT_EQ(frame.image.cols, 512);
    EXPECT_EQ(frame.image.rows, 512);
    EXPECT_GT(frame.timestamp_s, last);
    last = frame.timestamp_s;
    double lo = 0, hi = 0;
    cv::minMaxLoc(frame.image, &lo, &hi);
    EXPECT_GT(hi, lo) << "the fake camera's pattern, not a blank frame";
  }
  EXPECT_FALSE(frame.camera_id.empty());
  camera->SetExposure(5000);
  EXPECT_NEAR(camera->exposure_us(), 5000, 1);
  ASSERT_TRUE(camera->Next(&frame));
  // The camera disappears: a RuntimeError naming it, after max_failures timeouts.
  fake.Stop();
  const auto start = std::chrono::steady_clock::now();
  try {
    for (int k = 0; k < 100; ++k) camera->Next(&frame);  // frames already in the pool first
    FAIL() << "frames after the camera stopped";
  } catch (const RuntimeError& e) {
    EXPECT_NE(std::string(e.what()).find(camera->camera_id()), std::string::npos) << e.what();
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 5.0);
  // A wrong id is an input error that names it.
  AravisOptions wrong;
  wrong.id = "NO-SUCH-CAMERA-42";
  try {
    AravisCamera nope(wrong);
    FAIL() << "opened a camera that does not exist";
  } catch (const InputError& e) {
    EXPECT_EQ(e.key(), "aravis:NO-SUCH-CAMERA-42") << e.what();
  }
}

TEST(AravisCameraTest, BadOptionsNameTheField) {
  const auto with = [](auto change) {
    return [change] {
      AravisOptions o;
      change(o);
      o.Check();
    };
  };
  testing::ExpectInputErrorKey(with([](AravisOptions& o) { o.buffers = 1; }), "buffers");
  testing::ExpectInputErrorKey(with([](AravisOptions& o) { o.timeout_ms = 0; }), "timeout_ms");
  testing::ExpectInputErrorKey(with([](AravisOptions& o) { o.max_failures = 0; }), "max_failures");
  testing::ExpectInputErrorKey(with([](AravisOptions& o) { o.exposure_us = std::nan(""); }), "exposure_us");
  testing::ExpectInputErrorKey(with([](AravisOptions& o) { o.gain_db = 200; }), "gain_db");
}

}  // namespace
}  // namespace cadinspect
