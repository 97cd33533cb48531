// Hand-held mode per frame (issue 18: tracking plus inspection <= 33 ms a 1920x1080 frame
// on 2 cores). Times EdgeTracker::Track on every frame of the real cube sequence (640 x
// 480, when ../shared is there) and, on a simulated 1920 x 1080 sequence of the sample
// assembly with 10 elements (8 deg/s, tremor, motion blur), the tracking alone and
// TrackAndInspect (tracking and one frame in five inspected) per frame. Frames are
// decoded before timing.
//
// The designs beside ours (the photometric term with the edges, docs/HANDHELD.md), on
// the same frames in the same run: the edges alone (--photometric-weight 0), and on the
// real sequence the photometric term alone, frame to frame (TrackPhotometricAlone).
//
// The peer (issue 18): built with ViSP (Debian's libvisp-dev, found at configure time:
// CADINSPECT_HAVE_VISP), the real sequence is also tracked by ViSP's model-based edge
// tracker, vpMbEdgeTracker (bench/track_bench_visp.cc), on the same decoded frames, one
// tracker after the other in the same run. Both trackers' poses are compared with the
// sequence's reference poses (truth.json): per frame, the RMS pixel distance of the
// model's vertices projected with the two poses. ViSP's tracker is single-threaded; ours
// runs on --threads.
//
// Usage: track_bench [--sequence DIR] [--frames N] [--threads N] [--real-only] [--per-frame]
//   --frames: frames of the simulated sequence (the real one is tracked whole)
//   --real-only: skip the simulated 1920 x 1080 part
//   --per-frame: print our error against the reference on every frame, and how far each
//     trajectory jumps there (from the mean of the frame and its neighbours)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <sstream>
#include <thread>
#include <vector>

#include "cadinspect/compare/image_edges.h"
#include "cadinspect/inspect/handheld/handheld.h"
#include "cadinspect/localize/photometric_term.h"
#include "cadinspect/sim/sample_models.h"
#include "cadinspect/sim/sequence_sim.h"
#include "cadinspect/sim/station.h"
#include "cadinspect/util/memory.h"
#include "cadinspect/util/parallel.h"

#ifdef CADINSPECT_HAVE_VISP
#include "track_bench_visp.h"
#endif

using namespace cadinspect;

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point since) { return std::chrono::duration<double>(Clock::now() - since).count(); }

// One tracker over a sequence's decoded frames.
struct Run {
  double ms = 0;         // wall time a frame, of the tracking calls alone
  double cpu_share = 0;  // process CPU time over wall time, over the whole loop
  int lost = 0;
  std::vector<Rigid3> poses;  // cam_from_world a frame (mm)
};

// EdgeTracker::Track on `frames` (decoded) from `first`.
Run TrackOurs(const Assembly& assembly, const Camera& camera, const Rigid3& first, const std::vector<cv::Mat>& frames,
              const TrackerOptions& options = {}) {
  EdgeTracker tracker(assembly, camera, first, options);
  Run run;
  double tracking = 0;
  const std::clock_t cpu = std::clock();
  const auto loop = Clock::now();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const auto start = Clock::now();
    const TrackedFrame frame = tracker.Track(frames[k], static_cast<int>(k));
    tracking += Seconds(start);
    run.lost += frame.state == TrackState::kLost;
    run.poses.push_back(frame.cam_from_world);
  }
  run.cpu_share = (std::clock() - cpu) / static_cast<double>(CLOCKS_PER_SEC) / Seconds(loop);
  run.ms = 1000 * tracking / frames.size();
  return run;
}

// The photometric term alone (no edges), frame to frame: each frame aligned to the last
// one's grey levels on the CAD at the last pose, from the constant-velocity prediction;
// the dense tracker's own drift, measured beside ours.
Run TrackPhotometricAlone(const Assembly& assembly, const Camera& camera, const Rigid3& first,
                          const std::vector<cv::Mat>& frames, const PhotometricOptions& options) {
  const Raycaster raycaster(assembly);
  Run run;
  Rigid3 last = first, before_last = first;
  PhotometricTemplate keyframe;
  const auto loop = Clock::now();
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const std::vector<cv::Mat> pyramid = HalvingPyramid(frames[k], options.levels);
    Rigid3 pose = k >= 2 ? last * before_last.Inverse() * last : last;
    if (!keyframe.empty()) {
      const PhotometricTerm term(keyframe, pyramid, assembly, camera, pose, raycaster, options);
      pose = AlignPhotometric(term, pose, options.levels, true);
    }
    keyframe = BuildPhotometricTemplate(pyramid, assembly.WorldBoundingBox(), camera, pose, raycaster, options);
    before_last = last;
    last = pose;
    run.poses.push_back(pose);
  }
  run.ms = 1000 * Seconds(loop) / frames.size();
  return run;
}

// Median and maximum over the frames with a reference pose of the RMS pixel distance
// between the model's vertices projected with `poses` and with the reference.
struct Accuracy {
  double median_px = 0, max_px = 0;
  int frames = 0;
  struct Frame {
    int index = 0;
    double px = 0;                 // RMS over the model's vertices
    Eigen::Vector3d moved_mm;      // ours against the reference, in the reference's camera frame
    double turned_deg = 0;
    // How far each pose lies from the mean of itself and its two neighbours (RMS px): a
    // frame-to-frame jump of that trajectory, ours or the reference's.
    double ours_jump_px = 0, reference_jump_px = 0;
  };
  std::vector<Frame> per_frame;  // in frame order
};

// The mean (on se(3), about pose k) of poses k - 1, k, k + 1 of those present.
Rigid3 LocalMean(const std::vector<const Rigid3*>& poses, std::size_t k) {
  Eigen::Matrix<double, 6, 1> sum = Eigen::Matrix<double, 6, 1>::Zero();
  int n = 0;
  for (std::size_t j = k == 0 ? 0 : k - 1; j <= std::min(poses.size() - 1, k + 1); ++j)
    if (poses[j]) {
      sum += (*poses[j] * poses[k]->Inverse()).Log();
      ++n;
    }
  return Rigid3::Exp(sum / n) * *poses[k];
}

Accuracy AgainstReference(const Sequence& sequence, const std::vector<Rigid3>& poses) {
  Accuracy accuracy;
  if (!sequence.truth) return accuracy;
  std::vector<double> errors;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto reference = sequence.truth->cam_from_world.find(static_cast<int>(k));
    if (reference == sequence.truth->cam_from_world.end()) continue;
    errors.push_back(ReprojectionErrorPx(sequence.assembly, sequence.camera, poses[k], reference->second));
    const Rigid3 delta = poses[k] * reference->second.Inverse();
    accuracy.per_frame.push_back({static_cast<int>(k), errors.back(), delta.translation(),
                                  delta.RotationAngleTo(Rigid3()) * 180 / 3.14159265358979});
  }
  std::vector<const Rigid3*> ours, references;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto reference = sequence.truth->cam_from_world.find(static_cast<int>(k));
    ours.push_back(&poses[k]);
    references.push_back(reference == sequence.truth->cam_from_world.end() ? nullptr : &reference->second);
  }
  for (Accuracy::Frame& f : accuracy.per_frame) {
    const std::size_t k = static_cast<std::size_t>(f.index);
    f.ours_jump_px = ReprojectionErrorPx(sequence.assembly, sequence.camera, poses[k], LocalMean(ours, k));
    f.reference_jump_px =
        ReprojectionErrorPx(sequence.assembly, sequence.camera, *references[k], LocalMean(references, k));
  }
  if (errors.empty()) return accuracy;
  std::sort(errors.begin(), errors.end());
  accuracy.median_px = errors[errors.size() / 2];
  accuracy.max_px = errors.back();
  accuracy.frames = static_cast<int>(errors.size());
  return accuracy;
}

#ifdef CADINSPECT_HAVE_VISP

// The assembly as a ViSP .cao model (ViSP's text format, read by loadModel) in the world
// frame, in metres. A part whose mesh has at most 12 distinct planes (the cube) becomes
// faces from 3D points, counter-clockwise seen from outside: ViSP's visibility test takes
// a face's normal from its point order. Any other part (the cylinder) becomes a .cao
// cylinder, its axis the longest side of the mesh's bounding box through the box's
// centre, its radius the farthest vertex from that axis; ViSP tracks its two limbs. Made
// for the cube sequence, not a general CAD-to-.cao converter.
std::string CaoModel(const Assembly& assembly) {
  std::vector<Eigen::Vector3d> points;  // world frame, metres
  std::vector<std::vector<int>> faces;
  struct Cylinder {
    int a, b;
    double radius;
  };
  std::vector<Cylinder> cylinders;
  const auto add_point = [&](const Part& part, const Eigen::Vector3d& in_part) {
    points.push_back(part.world_from_part * in_part / 1000.0);
    return static_cast<int>(points.size()) - 1;
  };
  for (const Part& part : assembly.parts) {
    const Mesh& mesh = *part.mesh;
    const double outward = mesh.SignedVolume() < 0 ? -1.0 : 1.0;
    struct Plane {
      Eigen::Vector3d normal;
      double offset;
      std::vector<std::uint32_t> vertices;
    };
    std::vector<Plane> planes;
    for (std::size_t t = 0; t < mesh.triangle_count(); ++t) {
      const Eigen::Vector3d normal = outward * mesh.face_normals()[t].cast<double>().normalized();
      const Triangle& triangle = mesh.triangles()[t];
      const double offset = normal.dot(mesh.vertices()[triangle[0]].cast<double>());
      auto plane = std::find_if(planes.begin(), planes.end(), [&](const Plane& p) {
        return p.normal.dot(normal) > 1 - 1e-6 && std::abs(p.offset - offset) < 1e-3;
      });
      if (plane == planes.end()) plane = planes.insert(planes.end(), Plane{normal, offset, {}});
      for (const std::uint32_t v : triangle)
        if (std::find(plane->vertices.begin(), plane->vertices.end(), v) == plane->vertices.end())
          plane->vertices.push_back(v);
    }
    if (planes.size() <= 12) {
      std::vector<int> index(mesh.vertex_count(), -1);
      for (const Plane& plane : planes) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (const std::uint32_t v : plane.vertices) centre += mesh.vertices()[v].cast<double>();
        centre /= static_cast<double>(plane.vertices.size());
        const Eigen::Vector3d u = (mesh.vertices()[plane.vertices[0]].cast<double>() - centre).normalized();
        const Eigen::Vector3d w = plane.normal.cross(u);
        std::vector<std::pair<double, std::uint32_t>> around;  // angle about the outward normal
        for (const std::uint32_t v : plane.vertices) {
          const Eigen::Vector3d d = mesh.vertices()[v].cast<double>() - centre;
          around.emplace_back(std::atan2(d.dot(w), d.dot(u)), v);
        }
        std::sort(around.begin(), around.end());
        std::vector<int> face;
        for (const auto& [angle, v] : around) {
          if (index[v] < 0) index[v] = add_point(part, mesh.vertices()[v].cast<double>());
          face.push_back(index[v]);
        }
        faces.push_back(face);
      }
    } else {
      const Eigen::AlignedBox3d& box = mesh.bounding_box();
      int axis = 0;
      box.sizes().maxCoeff(&axis);
      const Eigen::Vector3d direction = Eigen::Vector3d::Unit(axis), centre = box.center();
      double radius = 0;
      for (const auto& v : mesh.vertices()) {
        const Eigen::Vector3d d = v.cast<double>() - centre;
        radius = std::max(radius, (d - d.dot(direction) * direction).norm());
      }
      const double half = box.sizes()[axis] / 2;
      const int a = add_point(part, centre - half * direction), b = add_point(part, centre + half * direction);
      cylinders.push_back({a, b, radius / 1000.0});
    }
  }
  std::ostringstream cao;
  cao.precision(9);
  cao << "V1\n# 3D points\n" << points.size() << "\n";
  for (const auto& p : points) cao << p.x() << " " << p.y() << " " << p.z() << "\n";
  cao << "# 3D lines\n0\n# Faces from 3D lines\n0\n# Faces from 3D points\n" << faces.size() << "\n";
  for (const auto& face : faces) {
    cao << face.size();
    for (const int i : face) cao << " " << i;
    cao << "\n";
  }
  cao << "# 3D cylinders\n" << cylinders.size() << "\n";
  for (const auto& c : cylinders) cao << c.a << " " << c.b << " " << c.radius << "\n";
  cao << "# 3D circles\n0\n";
  return cao.str();
}

// A pose as ViSP takes it: row-major, translation in metres; and back.
bench::RowMajor4 ToMetres(const Rigid3& mm) {
  bench::RowMajor4 m = mm.ToRowMajor();
  for (int i = 0; i < 3; ++i) m[4 * i + 3] /= 1000.0;
  return m;
}

Rigid3 FromMetres(const bench::RowMajor4& metres) {
  Eigen::Matrix3d rotation;
  Eigen::Vector3d translation;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) rotation(i, j) = metres[4 * i + j];
    translation(i) = metres[4 * i + 3] * 1000.0;
  }
  return Rigid3::FromNoisyRotation(rotation, translation);
}

// ViSP's vpMbEdgeTracker on the same decoded frames (bench/track_bench_visp.h), its poses
// back in mm.
Run TrackViSP(const Sequence& sequence, const std::vector<cv::Mat>& frames) {
  bench::VispPeerInput input;
  input.cao_model = CaoModel(sequence.assembly);
  input.fx = sequence.camera.fx();
  input.fy = sequence.camera.fy();
  input.cx = sequence.camera.cx();
  input.cy = sequence.camera.cy();
  input.first_cam_from_object = ToMetres(sequence.first_cam_from_world);
  input.frames = &frames;
  const bench::VispPeerRun peer = bench::RunVispPeer(input);
  Run run;
  run.ms = peer.ms;
  run.cpu_share = peer.cpu_share;
  run.lost = peer.lost;
  for (const auto& pose : peer.cam_from_object) run.poses.push_back(FromMetres(pose));
  return run;
}

#endif  // CADINSPECT_HAVE_VISP

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();
  std::string sequence_dir = "../shared/data/video-dev/cube_seq";
  int frames = 60, threads = 0;
  bool real_only = false, per_frame = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--sequence") && i + 1 < argc) sequence_dir = argv[++i];
    else if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--real-only")) real_only = true;
    else if (!std::strcmp(argv[i], "--per-frame")) per_frame = true;
    else {
      std::fprintf(stderr,
                   "usage: track_bench [--sequence DIR] [--frames N] [--threads N] [--real-only] [--per-frame]\n");
      return 2;
    }
  }
  ThreadLimit limit(threads);
  const int used_threads = threads > 0 ? threads : static_cast<int>(std::thread::hardware_concurrency());
  if (std::filesystem::exists(sequence_dir)) {
    SequenceReadOptions read;
    read.read_truth = true;
    const Sequence sequence = ReadSequence(sequence_dir, read);
    FrameReader reader(sequence);
    std::vector<cv::Mat> decoded;
    cv::Mat grey;
    int index = 0;
    while (reader.Next(&grey, &index)) decoded.push_back(grey.clone());
    const Run ours = TrackOurs(sequence.assembly, sequence.camera, sequence.first_cam_from_world, decoded);
    const Accuracy ours_accuracy = AgainstReference(sequence, ours.poses);
    std::printf("real %s: %zu frames %dx%d, tracking %.1f ms a frame, %d lost (%d threads, CPU %.2f x wall)\n",
                sequence.name.c_str(), decoded.size(), sequence.camera.width(), sequence.camera.height(), ours.ms,
                ours.lost, used_threads, ours.cpu_share);
    if (ours_accuracy.frames > 0)
      std::printf("real %s: against the reference poses (%s), %d frames: median %.2f px, max %.2f px\n",
                  sequence.name.c_str(), sequence.truth->pose_source.c_str(), ours_accuracy.frames,
                  ours_accuracy.median_px, ours_accuracy.max_px);
    {
      // The designs beside each other on the same frames: the edges alone (the
      // photometric term off), and the photometric term alone, frame to frame.
      TrackerOptions edges_alone;
      edges_alone.photometric.weight = 0;
      const Run edges = TrackOurs(sequence.assembly, sequence.camera, sequence.first_cam_from_world, decoded, edges_alone);
      const Accuracy edges_accuracy = AgainstReference(sequence, edges.poses);
      std::printf("real %s, the edges alone (--photometric-weight 0): %.1f ms a frame, %d lost, median %.2f px, max %.2f px\n",
                  sequence.name.c_str(), edges.ms, edges.lost, edges_accuracy.median_px, edges_accuracy.max_px);
      const Run alone = TrackPhotometricAlone(sequence.assembly, sequence.camera, sequence.first_cam_from_world, decoded,
                                              TrackerOptions().photometric);
      const Accuracy alone_accuracy = AgainstReference(sequence, alone.poses);
      std::printf("real %s, the photometric term alone, frame to frame: %.1f ms a frame, median %.2f px, max %.2f px\n",
                  sequence.name.c_str(), alone.ms, alone_accuracy.median_px, alone_accuracy.max_px);
      if (per_frame)
        for (const auto& f : alone_accuracy.per_frame) std::printf("term alone, frame %d: %.2f px\n", f.index, f.px);
    }
    if (per_frame)
      for (const auto& f : ours_accuracy.per_frame)
        std::printf("frame %d: %.2f px (moved %+.2f %+.2f %+.2f mm, turned %.2f deg in the reference's camera frame; "
                    "jump from the 3-frame mean: ours %.2f px, reference %.2f px)\n",
                    f.index, f.px, f.moved_mm.x(), f.moved_mm.y(), f.moved_mm.z(), f.turned_deg, f.ours_jump_px,
                    f.reference_jump_px);
#ifdef CADINSPECT_HAVE_VISP
    if (sequence.camera.HasDistortion() || ours_accuracy.frames == 0) {
      std::printf("peer ViSP: skipped (needs a camera without distortion and reference poses)\n");
    } else {
      const Run visp = TrackViSP(sequence, decoded);
      const Accuracy visp_accuracy = AgainstReference(sequence, visp.poses);
      std::printf("peer ViSP settings: %s; single-threaded (CPU %.2f x wall), %d frames lost (track() threw)\n",
                  bench::VispPeerSettings().c_str(), visp.cpu_share, visp.lost);
      std::printf("peer ViSP vpMbEdgeTracker %s: %.1f ms a frame, median %.2f px, max %.2f px; ours: %.1f ms a "
                  "frame, median %.2f px, max %.2f px; ratio ours/ViSP %.2f\n",
                  bench::VispPeerVersion().c_str(), visp.ms, visp_accuracy.median_px, visp_accuracy.max_px,
                  ours.ms, ours_accuracy.median_px, ours_accuracy.max_px, ours.ms / visp.ms);
    }
#else
    std::printf("peer ViSP: not built (configure with Debian's libvisp-dev installed: "
                "scripts/setup-deps.sh --bench)\n");
#endif
  } else {
    std::printf("real sequence: %s not found, skipped\n", sequence_dir.c_str());
  }
  if (real_only) return 0;
  SampleAssemblyOptions sample;
  sample.elements = 10;
  const Assembly nominal = MakeSampleAssembly(sample);
  const TrueScene scene = MakeTrueScene(nominal, {});
  const Camera camera = Camera::Pinhole(1920, 1080, 2400, 2400, 959.5, 539.5);
  HandheldPathOptions path;
  path.frames = frames;
  const SimulatedSequence simulated = SimulateSequence(nominal, scene, camera, path, {});
  {
    // First, so that any warming up of the process counts against the edges alone.
    TrackerOptions edges_alone;
    edges_alone.photometric.weight = 0;
    const Run edges = TrackOurs(nominal, camera, simulated.cam_from_world[0], simulated.frames, edges_alone);
    std::printf("simulated: the edges alone (--photometric-weight 0): tracking %.1f ms a frame, %d lost\n", edges.ms,
                edges.lost);
  }
  const Run tracked = TrackOurs(nominal, camera, simulated.cam_from_world[0], simulated.frames);
  std::printf("simulated: %d frames 1920x1080, 10 elements, tracking %.1f ms a frame, %d lost\n", frames, tracked.ms,
              tracked.lost);
  // Tracking and inspection together, through a sequence folder's frames in memory.
  const std::filesystem::path folder = std::filesystem::temp_directory_path() / "cadinspect_track_bench";
  WriteSequenceFolder(folder, "bench", nominal, scene, simulated, path.fps, simulated.cam_from_world[0], true);
  const Sequence sequence = ReadSequence(folder);
  const auto start = std::chrono::steady_clock::now();
  const HandheldResult result = TrackAndInspect(sequence, {});
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("simulated: track and inspect %.1f ms a frame with PNG decoding (tracking %.1f, inspected frames' views "
              "%.1f, final decisions %.1f ms a frame; %zu frames inspected)\n",
              1000 * total / frames, 1000 * result.tracking_seconds / frames, 1000 * result.view_seconds / frames,
              1000 * result.decision_seconds / frames, result.inspected_frames.size());
  std::filesystem::remove_all(folder);
  return 0;
}
