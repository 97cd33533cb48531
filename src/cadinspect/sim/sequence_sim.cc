#include "cadinspect/sim/sequence_sim.h"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <random>

#include "cadinspect/io/assembly_json.h"
#include "cadinspect/io/image_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/io/sequence.h"
#include "cadinspect/io/views_json.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

// Smooth random motion: a few sines of 0.5-4 Hz with random phases, unit RMS.
struct Tremor {
  struct Wave {
    double hz, phase, amplitude;
  };
  std::array<std::vector<Wave>, 6> axes;  // 3 translations, 3 rotations
  explicit Tremor(std::uint64_t seed) {
    std::mt19937_64 random(seed);
    std::uniform_real_distribution<double> hz(0.5, 4.0), phase(0, 2 * std::numbers::pi);
    for (auto& waves : axes)
      for (int k = 0; k < 4; ++k) waves.push_back({hz(random), phase(random), std::sqrt(2.0 / 4.0)});
  }
  double At(int axis, double seconds) const {
    double sum = 0;
    for (const Wave& w : axes[static_cast<std::size_t>(axis)]) sum += w.amplitude * std::sin(2 * std::numbers::pi * w.hz * seconds + w.phase);
    return sum;
  }
};

}  // namespace

void HandheldPathOptions::Check() const {
  if (frames < 2) throw InputError("<options>", "frames", "expected at least 2 frames");
  if (!(fps > 0)) throw InputError("<options>", "fps", "expected > 0");
  if (!(speed_deg_s >= 0 && speed_deg_s <= 360)) throw InputError("<options>", "speed_deg_s", "expected 0..360 degrees a second");
  if (!(wave_period_s > 0)) throw InputError("<options>", "wave_period_s", "expected > 0 s");
  if (!(fill > 0 && fill <= 1)) throw InputError("<options>", "fill", "expected 0 < fill <= 1");
  if (!(shake_mm >= 0 && shake_deg >= 0)) throw InputError("<options>", "shake_mm", "expected >= 0");
  if (!(exposure >= 0 && exposure <= 1)) throw InputError("<options>", "exposure", "expected 0..1 of the frame interval");
  if (blur_samples < 1 || blur_samples > 32) throw InputError("<options>", "blur_samples", "expected 1..32");
  for (int f : jerk_frames)
    if (f < 0 || f >= frames) throw InputError("<options>", "jerk_frames", "expected frames 0.." + std::to_string(frames - 1));
  for (const auto& [first, last] : occluded)
    if (first < 0 || last < first || last >= frames)
      throw InputError("<options>", "occluded", "expected ranges first <= last within 0.." + std::to_string(frames - 1));
}

SimulatedSequence SimulateSequence(const Assembly& nominal, const TrueScene& scene, const Camera& camera,
                                   const HandheldPathOptions& path, const SimCameraOptions& sensor) {
  path.Check();
  sensor.Check();
  SimulatedSequence out;
  out.camera = camera;
  const Eigen::Vector3d centre = nominal.WorldBoundingBox().center();
  const double distance = ViewingDistance(nominal, camera, path.fill);
  const Tremor tremor(path.seed);
  // The pose at a (fractional) frame time.
  auto pose_at = [&](double t) {
    const double seconds = t / path.fps;
    const double azimuth = (path.azimuth_deg + path.speed_deg_s * seconds) * kDegree;
    const double elevation =
        (path.elevation_deg + 6 * std::sin(2 * std::numbers::pi * seconds / path.wave_period_s)) * kDegree;
    const Eigen::Vector3d shake(tremor.At(0, seconds), tremor.At(1, seconds), tremor.At(2, seconds));
    const Eigen::Vector3d eye = centre + distance * Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                                                                    std::cos(elevation) * std::sin(azimuth),
                                                                    std::sin(elevation)) +
                                path.shake_mm * shake;
    const Rigid3 look = Rigid3::LookAt(eye, centre, Eigen::Vector3d::UnitZ());
    const Eigen::Vector3d turn = path.shake_deg * kDegree *
                                 Eigen::Vector3d(tremor.At(3, seconds), tremor.At(4, seconds), tremor.At(5, seconds));
    const Rigid3 shake_turn = turn.norm() > 0 ? Rigid3::AxisAngle(turn.normalized(), turn.norm()) : Rigid3();
    return shake_turn * look;  // a turn of the camera about its own centre
  };
  const SimCamera sim(scene, camera, sensor);
  for (int k = 0; k < path.frames; ++k) {
    out.cam_from_world.push_back(pose_at(k));
    const bool jerk = std::find(path.jerk_frames.begin(), path.jerk_frames.end(), k) != path.jerk_frames.end();
    const double span = path.exposure * (jerk ? 16.0 : 1.0);
    cv::Mat clean;
    const int samples = span > 0 ? (jerk ? std::max(path.blur_samples, 12) : path.blur_samples) : 1;
    for (int s = 0; s < samples; ++s) {
      const double t = samples == 1 ? k : k + span * (static_cast<double>(s) / (samples - 1) - 0.5);
      const cv::Mat render = sim.RenderClean(pose_at(t));
      if (clean.empty())
        clean = render / samples;
      else
        clean += render / samples;
    }
    for (const auto& [first, last] : path.occluded)
      if (k >= first && k <= last)  // a hand in front of the lens: dark, out of focus, most of the view
        cv::ellipse(clean, cv::Point(camera.width() * 2 / 5, camera.height() / 2),
                    cv::Size(camera.width() * 2 / 5, camera.height() * 3 / 5), 20, 0, 360, cv::Scalar(0.08), cv::FILLED);
    out.frames.push_back(ApplySensor(clean, sensor, static_cast<std::uint64_t>(k)));
  }
  return out;
}

void WriteSequenceFolder(const std::filesystem::path& folder, const std::string& name, const Assembly& nominal,
                         const TrueScene& scene, const SimulatedSequence& sequence, double fps,
                         const Rigid3& first_believed, bool overwrite) {
  WriteFolderAtomically(folder, overwrite, [&](const std::filesystem::path& staging) {
    WriteAssemblyFolder(nominal, staging);
    Json frames = Json::array();
    Json poses = Json::object();
    std::filesystem::create_directories(staging / "frames");
    for (std::size_t k = 0; k < sequence.frames.size(); ++k) {
      char file[32];
      std::snprintf(file, sizeof(file), "frames/%04zu.png", k);
      WriteImage(staging / file, sequence.frames[k]);
      frames.push_back(file);
      poses[std::to_string(k)] = PoseToJson(sequence.cam_from_world[k]);
    }
    WriteJsonFile(staging / "sequence.json", {{"format", kSequenceFormat},
                                              {"name", name},
                                              {"camera", CameraToJson(sequence.camera)},
                                              {"frames", frames},
                                              {"fps", fps},
                                              {"first_cam_from_world", PoseToJson(first_believed)}});
    const Json parts = TruthToJson(scene.PartsTruth(nominal))["parts"];
    WriteJsonFile(staging / "truth.json", {{"format", kSequenceTruthFormat},
                                           {"parts", parts},
                                           {"pose_source", "exact: cadinspect's simulated hand-held camera"},
                                           {"cam_from_world", poses}});
  });
}

}  // namespace cadinspect
