// Locating parts (paper 001): the 3D part detection and the eye-in-hand 2D refinement on
// the simulated cell, side by side with Open3D's standard global registration on the
// same clusters.
//
// Offline: the two sample models' database (BuildModelDatabase: 42 views each) and the
// locator's reference top views, each timed once. Then --scenes seeded scenes (scene i:
// seed S + i for the placements and the sensors, as locate_test builds them) with parts
// A and B upright at random places (RandomPlacements); per scene PartLocator::Locate
// with an eye-in-hand capture that is timed apart, so that:
//   - detection time per scene = from Locate's start to its first capture (DetectParts,
//     with its per-stage seconds);
//   - refinement time per object = its captures' processing (EstimateTopView, moves),
//     without the simulated camera's rendering of the images;
// errors against the truth (scene.world_from_object, scene.model_of_object): the rough
// (3D) pose's xy position and rotation angle, the refined pose's.
//
// Determinism: DetectParts again on each scene under ThreadLimit(1); its poses must
// equal the 2-thread run's bit for bit (--no-thread-check skips it).
//
// The peer (--open3d): the clusters our detection started from are recomputed with the
// public stages and DetectParts' options (CropToBox, FitPlaneRansac, AbovePlane,
// VoxelDownsample at the database's voxel, EuclideanClusters; checked against
// DetectionResult::clusters), written to --out as PCD with each model's surface cloud
// (with normals) and locate.json (parameters, truth); bench/open3d_locate.py runs
// Open3D's FPFH + RANSAC on feature matching + point-to-plane ICP per cluster and model
// under OMP_NUM_THREADS=<all cores> and then =1, and this program reads both answers and
// prints the side-by-side tables.
#include <nlohmann/json.hpp>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <numbers>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cadinspect/locate/experiments.h"
#include "cadinspect/localize/detect_parts.h"
#include "cadinspect/localize/model_database.h"
#include "cadinspect/localize/point_cloud.h"
#include "cadinspect/sim/table_scene.h"
#include "cadinspect/util/parallel.h"
#include "cadinspect/util/memory.h"

#ifndef CADINSPECT_BENCH_DIR
#define CADINSPECT_BENCH_DIR "bench"
#endif

using namespace cadinspect;
namespace fs = std::filesystem;
using Json = nlohmann::json;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;
constexpr double kGoodMm = 5.0, kGoodDeg = 5.0;  // a rough pose this close counts as found

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double XyError(const Rigid3& a, const Rigid3& b) { return (a.translation() - b.translation()).head<2>().norm(); }
double AngleError(const Rigid3& a, const Rigid3& b) { return a.RotationAngleTo(b) * kDeg; }

bool SamePose(const Rigid3& a, const Rigid3& b) { return a.rotation() == b.rotation() && a.translation() == b.translation(); }

Json RowMajor(const Rigid3& pose) {
  Json j = Json::array();
  for (double v : pose.ToRowMajor()) j.push_back(v);
  return j;
}

// Binary PCD with normals (WritePointCloudPcd writes x y z only).
void WritePcdWithNormals(const PointCloud& cloud, const fs::path& path) {
  std::string bytes = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
                      "FIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 1\n"
                      "WIDTH " + std::to_string(cloud.size()) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
                      std::to_string(cloud.size()) + "\nDATA binary\n";
  const std::size_t header = bytes.size();
  bytes.resize(header + 24 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    std::memcpy(&bytes[header + 24 * i], cloud.points[i].data(), 12);
    std::memcpy(&bytes[header + 24 * i + 12], cloud.normals[i].data(), 12);
  }
  std::ofstream f(path, std::ios::binary);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!f) throw std::runtime_error("cannot write " + path.string());
}

struct Stats {
  std::vector<double> v;
  void Add(double x) { v.push_back(x); }
  double Mean() const {
    double s = 0;
    for (double x : v) s += x;
    return v.empty() ? 0 : s / static_cast<double>(v.size());
  }
  double Max() const { return v.empty() ? 0 : *std::max_element(v.begin(), v.end()); }
  double Median() const {
    if (v.empty()) return 0;
    std::vector<double> s = v;
    std::sort(s.begin(), s.end());
    return s.size() % 2 ? s[s.size() / 2] : 0.5 * (s[s.size() / 2 - 1] + s[s.size() / 2]);
  }
};

// One true object of one scene: our figures and (later) Open3D's on the same cluster.
struct Row {
  int scene = 0, object = 0;
  std::string truth_model;
  Rigid3 truth;
  int cluster = -1;  // the cluster our detection started this object from (-1: none)
  int cluster_points = 0;
  std::string cluster_id;
  // Ours.
  bool ours_recognised = false;  // recognised and the right model
  std::string ours_model, ours_message;
  double ours_mm = NAN, ours_deg = NAN;
  bool refined = false;
  int moves = 0;
  double refine_s = NAN, capture_s = 0, refined_mm = NAN, refined_deg = NAN;
  // Open3D, per run (tag).
  struct Peer {
    bool present = false;
    std::string model;
    double fitness = 0, rmse = 0, seconds = 0, mm = NAN, deg = NAN;
    Rigid3 pose;
    std::vector<double> raw;  // the script's world_from_object, row-major, as written
  };
  Peer o3d, o3d_one;  // all threads, one thread
};

struct SceneFigures {
  int scene = 0;
  int clusters = 0, objects = 0;
  double detect_s = 0, detect_one_thread_s = NAN;
  std::map<std::string, double> stages;
  bool thread_identical = true;
  double open3d_s = 0;  // Open3D's time on this scene's clusters (all threads)
};

std::optional<Json> ReadJson(const fs::path& path) {
  std::ifstream f(path);
  if (!f) return std::nullopt;
  try {
    return Json::parse(f);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "locate_bench: %s: %s\n", path.c_str(), e.what());
    return std::nullopt;
  }
}

std::string Fmt(double v, const char* format = "%.2f") {
  if (!std::isfinite(v)) return "-";
  char b[32];
  std::snprintf(b, sizeof b, format, v);
  return b;
}

void Usage() {
  std::fprintf(stderr,
               "usage: locate_bench [--scenes N] [--seed S] [--out DIR] [--open3d] [--no-thread-check]\n"
               "  --scenes N         seeded scenes of parts A and B upright at random places (default 10)\n"
               "  --seed S           scene i uses seed S + i (default 1)\n"
               "  --out DIR          where the clusters, model clouds and JSON go (default: a folder in $TMPDIR)\n"
               "  --open3d           run bench/open3d_locate.py (/usr/bin/python3, Open3D) on the same clusters,\n"
               "                     with all threads and with one, and print the side-by-side tables\n"
               "  --no-thread-check  skip the 1-thread DetectParts run that checks our poses do not change\n");
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int scenes = 10;
  std::uint64_t seed = 1;
  std::string out;
  bool open3d = false, thread_check = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "locate_bench: error: %s needs a value\n", a.c_str());
        Usage();
        std::exit(2);
      }
      return argv[++i];
    };
    auto integer = [&](const std::string& text, long long low, long long high) -> long long {
      char* end = nullptr;
      errno = 0;
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno != 0 || v < low || v > high) {
        std::fprintf(stderr, "locate_bench: error: %s: expected an integer in %lld..%lld, got '%s'\n", a.c_str(), low,
                     high, text.c_str());
        std::exit(2);
      }
      return v;
    };
    if (a == "--scenes") scenes = static_cast<int>(integer(next(), 1, 1000));
    else if (a == "--seed") seed = static_cast<std::uint64_t>(integer(next(), 0, 1LL << 62));
    else if (a == "--out") out = next();
    else if (a == "--open3d") open3d = true;
    else if (a == "--no-thread-check") thread_check = false;
    else if (a == "--help" || a == "-h") {
      Usage();
      return 0;
    } else {
      std::fprintf(stderr, "locate_bench: error: unknown option '%s'\n", a.c_str());
      Usage();
      return 2;
    }
  }
  if (out.empty()) out = (fs::temp_directory_path() / ("cadinspect-locate-bench-" + std::to_string(getpid()))).string();
  std::error_code ec;
  fs::create_directories(out, ec);
  if (ec) {
    std::fprintf(stderr, "locate_bench: error: --out %s: %s\n", out.c_str(), ec.message().c_str());
    return 2;
  }
  const unsigned hardware = std::max(1u, std::thread::hardware_concurrency());
  double load[3] = {0, 0, 0};
  if (FILE* f = std::fopen("/proc/loadavg", "r")) {
    if (std::fscanf(f, "%lf %lf %lf", &load[0], &load[1], &load[2]) != 3) load[0] = load[1] = load[2] = -1;
    std::fclose(f);
  }
  std::printf("machine: %u hardware threads, load %.2f %.2f %.2f at the start\n", hardware, load[0], load[1], load[2]);
  std::printf("scenes=%d seed=%llu out=%s\n", scenes, static_cast<unsigned long long>(seed), out.c_str());

  // Offline: the database and the reference top views.
  const std::vector<TableModel> models = LocateSampleModels();
  std::vector<NamedMesh> meshes;
  for (const TableModel& m : models) meshes.push_back({m.name, m.mesh});
  double t = Now();
  const ModelDatabase database = BuildModelDatabase(meshes);
  const double database_s = Now() - t;
  t = Now();
  const PartLocator locator(ToLocateModels(models), CellWebcam(), LocateOptions{}, &database);
  const double references_s = Now() - t;
  std::printf("offline: database_build_s=%.3f (%zu models, %zu views) reference_top_views_s=%.3f\n", database_s,
              database.models.size(), database.views.size(), references_s);
  const DetectionOptions& detection = locator.options().detection;
  const Eigen::Vector3d viewpoint = CellDepthCamFromWorld().Inverse().translation();

  // The models' surfaces for the peer.
  for (std::size_t m = 0; m < database.models.size(); ++m)
    WritePcdWithNormals(database.models[m].surface, fs::path(out) / ("model_" + std::to_string(m) + ".pcd"));
  Json spec;
  spec["parameters"] = {{"voxel_mm", database.options.voxel_mm},
                        {"normal_radius_mm", database.options.normal_radius_mm},
                        {"fpfh_radius_mm", database.options.fpfh_radius_mm},
                        {"inlier_mm", detection.inlier_mm},
                        {"icp_max_correspondence_mm", detection.icp.max_correspondence_mm},
                        {"icp_iterations", detection.icp.max_iterations}};
  spec["models"] = Json::array();
  for (std::size_t m = 0; m < database.models.size(); ++m)
    spec["models"].push_back({{"name", database.models[m].name}, {"file", "model_" + std::to_string(m) + ".pcd"}});
  spec["clusters"] = Json::array();

  std::vector<Row> rows;
  std::vector<SceneFigures> figures;
  int false_recognitions = 0;  // recognised objects on a cluster of no true object
  double simulate_s = 0;
  for (int s = 0; s < scenes; ++s) {
    const std::uint64_t scene_seed = seed + static_cast<std::uint64_t>(s);
    t = Now();
    RandomTableOptions random;
    random.seed = scene_seed;
    SimulatedCell cell(models, RandomPlacements(models, random), scene_seed);
    simulate_s += Now() - t;

    // Both stages, with the captures timed apart.
    struct Shot {
      double start, end;
    };
    std::vector<Shot> shots;
    const double locate_start = Now();
    const LocateResult result = locator.Locate(cell.cloud, viewpoint, [&](const Rigid3& pose) {
      Shot shot{Now(), 0};
      cv::Mat image = cell.eye->Capture(pose, cell.shots++);
      shot.end = Now();
      shots.push_back(shot);
      return image;
    });
    const double locate_end = Now();
    SceneFigures fig;
    fig.scene = s;
    fig.clusters = result.detection.clusters;
    fig.objects = static_cast<int>(result.detection.objects.size());
    fig.detect_s = (shots.empty() ? locate_end : shots.front().start) - locate_start;
    fig.stages = result.detection.seconds;
    // Refinement per located object: its captures are consecutive (objects in order).
    std::vector<double> refine_s(result.objects.size(), NAN), capture_s(result.objects.size(), 0);
    {
      std::size_t shot = 0;
      for (std::size_t k = 0; k < result.objects.size(); ++k) {
        const int moves = result.objects[k].moves;
        if (moves == 0) continue;
        const double begin = shots[shot].start;
        double captured = 0;
        for (int m = 0; m < moves; ++m, ++shot) captured += shots[shot].end - shots[shot].start;
        const double end = shot < shots.size() ? shots[shot].start : locate_end;
        refine_s[k] = end - begin - captured;
        capture_s[k] = captured;
      }
    }

    // Our detection again with one thread: the same poses?
    if (thread_check) {
      const ThreadLimit one(1);
      t = Now();
      const DetectionResult single = DetectParts(cell.cloud, database, meshes, viewpoint, detection);
      fig.detect_one_thread_s = Now() - t;
      fig.thread_identical = single.objects.size() == result.detection.objects.size() && single.clusters == result.detection.clusters;
      for (std::size_t k = 0; fig.thread_identical && k < single.objects.size(); ++k) {
        const DetectedObject& a = single.objects[k];
        const DetectedObject& b = result.detection.objects[k];
        fig.thread_identical = a.recognised == b.recognised && a.model == b.model && a.cluster == b.cluster &&
                               SamePose(a.world_from_object, b.world_from_object) && a.rms_mm == b.rms_mm;
      }
    }

    // The clusters DetectParts started from, with its own stages and options.
    const PointCloud cropped = CropToBox(cell.cloud, detection.crop);
    const PlaneFit table = FitPlaneRansac(cropped, detection.plane, Eigen::Vector3d::UnitZ());
    const PointCloud above = table.found ? AbovePlane(cropped, table, detection.above_plane_mm) : cropped;
    const PointCloud objects = VoxelDownsample(above, database.options.voxel_mm);
    const std::vector<std::vector<int>> clusters = EuclideanClusters(objects, detection.cluster);
    if (static_cast<int>(clusters.size()) != result.detection.clusters) {
      std::fprintf(stderr, "locate_bench: scene %d: recomputed %zu clusters, DetectParts had %d\n", s, clusters.size(),
                   result.detection.clusters);
      return 1;
    }
    // Which true object each cluster is: the one whose model (at the true pose) has most of its points.
    const std::size_t truths = cell.scene.world_from_object.size();
    std::vector<int> truth_of_cluster(clusters.size(), -1);
    for (std::size_t c = 0; c < clusters.size(); ++c) {
      const PointCloud cloud = objects.Subset(clusters[c]);
      double best = 0.5;  // at least half of the cluster on it
      for (std::size_t o = 0; o < truths; ++o) {
        const int m = cell.scene.model_of_object[o];
        const std::vector<char> on = WithinDistance(cloud, database.models[static_cast<std::size_t>(m)].surface,
                                                    cell.scene.world_from_object[o].Inverse(), detection.inlier_mm);
        const double share = static_cast<double>(std::count(on.begin(), on.end(), 1)) / static_cast<double>(cloud.size());
        if (share > best) best = share, truth_of_cluster[c] = static_cast<int>(o);
      }
    }
    for (const DetectedObject& d : result.detection.objects)
      if (d.recognised && (d.cluster < 0 || truth_of_cluster[static_cast<std::size_t>(d.cluster)] < 0)) ++false_recognitions;

    for (std::size_t o = 0; o < truths; ++o) {
      Row row;
      row.scene = s;
      row.object = static_cast<int>(o);
      row.truth = cell.scene.world_from_object[o];
      row.truth_model = models[static_cast<std::size_t>(cell.scene.model_of_object[o])].name;
      // Our object on this true object's cluster: the first recognised one, else the first.
      int pick = -1;
      for (std::size_t k = 0; k < result.objects.size(); ++k) {
        const DetectedObject& d = result.objects[k].rough;
        if (d.cluster < 0 || truth_of_cluster[static_cast<std::size_t>(d.cluster)] != static_cast<int>(o)) continue;
        if (pick < 0 || (d.recognised && !result.objects[static_cast<std::size_t>(pick)].rough.recognised))
          pick = static_cast<int>(k);
      }
      if (pick >= 0) {
        const LocatedObject& located = result.objects[static_cast<std::size_t>(pick)];
        const DetectedObject& d = located.rough;
        row.cluster = d.cluster;
        row.cluster_points = static_cast<int>(clusters[static_cast<std::size_t>(d.cluster)].size());
        row.ours_model = d.name;
        row.ours_message = d.message;
        row.ours_recognised = d.recognised && d.name == row.truth_model;
        if (d.recognised && d.name == row.truth_model) {
          row.ours_mm = XyError(d.world_from_object, row.truth);
          row.ours_deg = AngleError(d.world_from_object, row.truth);
        }
        row.refined = located.refined;
        row.moves = located.moves;
        row.refine_s = refine_s[static_cast<std::size_t>(pick)];
        row.capture_s = capture_s[static_cast<std::size_t>(pick)];
        if (located.refined && row.ours_recognised) {
          row.refined_mm = (located.world_from_object.translation() - row.truth.translation()).norm();
          row.refined_deg = AngleError(located.world_from_object, row.truth);
        }
        // The same cluster for the peer.
        char id[32];
        std::snprintf(id, sizeof id, "s%02d_c%d", s, d.cluster);
        row.cluster_id = id;
        const std::string file = std::string(id) + ".pcd";
        WritePointCloudPcd(objects.Subset(clusters[static_cast<std::size_t>(d.cluster)]), fs::path(out) / file);
        spec["clusters"].push_back({{"id", id},
                                    {"file", file},
                                    {"scene", s},
                                    {"scene_seed", scene_seed},
                                    {"cluster", d.cluster},
                                    {"points", row.cluster_points},
                                    {"viewpoint", {viewpoint.x(), viewpoint.y(), viewpoint.z()}},
                                    {"truth_model", row.truth_model},
                                    {"truth_world_from_object", RowMajor(row.truth)},
                                    {"ours_model", d.name},
                                    {"ours_recognised", d.recognised},
                                    {"ours_world_from_object", RowMajor(d.world_from_object)}});
      }
      rows.push_back(row);
    }
    figures.push_back(fig);
    std::printf("scene %d (seed %llu): %d clusters, detection %.2f s%s, refinement %s s\n", s,
                static_cast<unsigned long long>(scene_seed), fig.clusters, fig.detect_s,
                thread_check ? (fig.thread_identical ? ", 1 thread: same poses" : ", 1 thread: POSES DIFFER") : "",
                [&] {
                  std::string text;
                  for (const Row& r : rows)
                    if (r.scene == s) text += (text.empty() ? "" : " / ") + Fmt(r.refine_s, "%.3f");
                  return text;
                }().c_str());
    std::fflush(stdout);
  }
  {
    std::ofstream f(fs::path(out) / "locate.json");
    f << spec.dump(1);
  }

  // The peer.
  std::string open3d_version;
  double open3d_offline_s = NAN;
  bool open3d_identical = true;
  int open3d_compared = 0, open3d_differ = 0;
  double open3d_max_mm_diff = 0, open3d_max_deg_diff = 0;
  if (open3d) {
    const std::string script = std::string(CADINSPECT_BENCH_DIR) + "/open3d_locate.py";
    const std::string tags[2] = {"t" + std::to_string(hardware), "t1"};
    const unsigned threads[2] = {hardware, 1};
    for (int k = 0; k < 2; ++k) {
      const std::string command = "OMP_NUM_THREADS=" + std::to_string(threads[k]) + " /usr/bin/python3 " + script + " " +
                                  out + " --seed " + std::to_string(seed) + " --tag " + tags[k];
      std::printf("running: %s\n", command.c_str());
      std::fflush(stdout);
      if (std::system(command.c_str()) != 0) {
        std::fprintf(stderr, "locate_bench: the Open3D script failed: %s\n", command.c_str());
        return 1;
      }
      const std::optional<Json> answer = ReadJson(fs::path(out) / ("open3d_" + tags[k] + ".json"));
      if (!answer) {
        std::fprintf(stderr, "locate_bench: no answer from the Open3D script in %s\n", out.c_str());
        return 1;
      }
      if (k == 0) {
        open3d_version = answer->value("open3d_version", "?");
        open3d_offline_s = answer->value("offline_s", NAN);
      }
      for (const Json& c : (*answer)["clusters"]) {
        const std::string id = c["id"];
        for (Row& row : rows) {
          if (row.cluster_id != id) continue;
          Row::Peer& p = k == 0 ? row.o3d : row.o3d_one;
          p.present = true;
          p.model = c["model"];
          p.fitness = c["fitness"];
          p.rmse = c["rmse_mm"];
          p.seconds = c["seconds"];
          std::vector<double> m = c["world_from_object"].get<std::vector<double>>();
          p.raw = m;
          p.pose = Rigid3::FromNoisyRotation((Eigen::Matrix3d() << m[0], m[1], m[2], m[4], m[5], m[6], m[8], m[9], m[10]).finished(),
                                             Eigen::Vector3d(m[3], m[7], m[11]));
          if (p.model == row.truth_model) {
            p.mm = XyError(p.pose, row.truth);
            p.deg = AngleError(p.pose, row.truth);
          }
        }
      }
    }
    for (const Row& row : rows) {
      if (!row.o3d.present || !row.o3d_one.present) continue;
      ++open3d_compared;
      const bool same = row.o3d.model == row.o3d_one.model && row.o3d.raw == row.o3d_one.raw;
      if (!same) {
        ++open3d_differ;
        open3d_identical = false;
      }
      open3d_max_mm_diff = std::max(open3d_max_mm_diff, (row.o3d.pose.translation() - row.o3d_one.pose.translation()).norm());
      open3d_max_deg_diff = std::max(open3d_max_deg_diff, AngleError(row.o3d.pose, row.o3d_one.pose));
    }
    for (SceneFigures& fig : figures)
      for (const Row& row : rows)
        if (row.scene == fig.scene && row.o3d.present) fig.open3d_s += row.o3d.seconds;
  }

  // Tables.
  std::printf("\nper object (xy error mm / rotation angle error deg of the rough 3D pose; '-' = not found or wrong model)\n");
  std::printf("| scene | part | cluster pts | ours: model | ours: xy mm | ours: deg | refine s (moves) | refined mm | refined deg |%s\n",
              open3d ? " Open3D: model | Open3D: fitness | Open3D: xy mm | Open3D: deg | Open3D s |" : "");
  std::printf("|---|---|---|---|---|---|---|---|---|%s\n", open3d ? "---|---|---|---|---|" : "");
  Stats ours_mm, ours_deg, refine, refined_mm, refined_deg, o3d_mm, o3d_deg, o3d_s;
  int ours_right = 0, ours_good = 0, ours_not = 0, ours_wrong = 0, o3d_right = 0, o3d_good = 0, o3d_wrong = 0;
  for (const Row& r : rows) {
    std::string ours_model = r.cluster < 0 ? "no cluster" : r.ours_model;
    if (r.cluster >= 0 && !r.ours_message.empty() && r.ours_message.rfind("not recognised", 0) == 0) ours_model = "not recognised (" + r.ours_model + ")";
    std::printf("| %d | %s | %d | %s | %s | %s | %s (%d) | %s | %s |", r.scene, r.truth_model.c_str(), r.cluster_points,
                ours_model.c_str(), Fmt(r.ours_mm).c_str(), Fmt(r.ours_deg).c_str(), Fmt(r.refine_s, "%.3f").c_str(), r.moves,
                Fmt(r.refined_mm, "%.3f").c_str(), Fmt(r.refined_deg, "%.3f").c_str());
    if (open3d) {
      if (r.o3d.present)
        std::printf(" %s | %.2f | %s | %s | %.2f |", r.o3d.model.c_str(), r.o3d.fitness, Fmt(r.o3d.mm).c_str(),
                    Fmt(r.o3d.deg).c_str(), r.o3d.seconds);
      else
        std::printf(" - | - | - | - | - |");
    }
    std::printf("\n");
    if (r.ours_recognised) {
      ++ours_right;
      ours_mm.Add(r.ours_mm);
      ours_deg.Add(r.ours_deg);
      ours_good += r.ours_mm < kGoodMm && r.ours_deg < kGoodDeg;
    } else if (r.cluster >= 0 && r.ours_message.rfind("not recognised", 0) == 0) {
      ++ours_not;
    } else if (r.cluster >= 0) {
      ++ours_wrong;
    } else {
      ++ours_not;
    }
    if (std::isfinite(r.refine_s)) refine.Add(r.refine_s);
    if (std::isfinite(r.refined_mm)) refined_mm.Add(r.refined_mm), refined_deg.Add(r.refined_deg);
    if (r.o3d.present) {
      o3d_s.Add(r.o3d.seconds);
      if (r.o3d.model == r.truth_model) {
        ++o3d_right;
        o3d_mm.Add(r.o3d.mm);
        o3d_deg.Add(r.o3d.deg);
        o3d_good += r.o3d.mm < kGoodMm && r.o3d.deg < kGoodDeg;
      } else {
        ++o3d_wrong;
      }
    }
  }

  std::printf("\nper scene (seconds; ours: DetectParts inside Locate, 2 threads; features + match is the part Open3D also does)\n");
  std::printf("| scene | clusters | crop | plane | cluster | features | match | detection total | 1 thread | features + match |%s\n",
              open3d ? " Open3D (same clusters) |" : "");
  std::printf("|---|---|---|---|---|---|---|---|---|---|%s\n", open3d ? "---|" : "");
  Stats detect, detect_one, recognition, o3d_scene;
  std::map<std::string, Stats> stage;
  bool all_identical = true;
  for (const SceneFigures& f : figures) {
    const auto at = [&](const char* k) {
      const auto it = f.stages.find(k);
      return it == f.stages.end() ? 0.0 : it->second;
    };
    const double fm = at("features") + at("match");
    std::printf("| %d | %d | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s | %.3f |", f.scene, f.clusters, at("crop"), at("plane"),
                at("cluster"), at("features"), at("match"), f.detect_s, Fmt(f.detect_one_thread_s, "%.3f").c_str(), fm);
    if (open3d) std::printf(" %.3f |", f.open3d_s);
    std::printf("\n");
    detect.Add(f.detect_s);
    if (std::isfinite(f.detect_one_thread_s)) detect_one.Add(f.detect_one_thread_s);
    recognition.Add(fm);
    o3d_scene.Add(f.open3d_s);
    for (const auto& [k, seconds] : f.stages) stage[k].Add(seconds);
    all_identical = all_identical && f.thread_identical;
  }
  std::printf("| mean | | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s | %.3f |", stage["crop"].Mean(), stage["plane"].Mean(),
              stage["cluster"].Mean(), stage["features"].Mean(), stage["match"].Mean(), detect.Mean(),
              detect_one.v.empty() ? "-" : Fmt(detect_one.Mean(), "%.3f").c_str(), recognition.Mean());
  if (open3d) std::printf(" %.3f |", o3d_scene.Mean());
  std::printf("\n| max | | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %s | %.3f |", stage["crop"].Max(), stage["plane"].Max(),
              stage["cluster"].Max(), stage["features"].Max(), stage["match"].Max(), detect.Max(),
              detect_one.v.empty() ? "-" : Fmt(detect_one.Max(), "%.3f").c_str(), recognition.Max());
  if (open3d) std::printf(" %.3f |", o3d_scene.Max());
  std::printf("\n");
  // The match stage's parts (DetectionResult::seconds' "match: ..." entries), mean per scene.
  std::printf("\nmatch, by part (seconds per scene, mean)\n| part | seconds |\n|---|---|\n");
  for (const auto& [k, s] : stage)
    if (k.rfind("match: ", 0) == 0) std::printf("| %s | %.3f |\n", k.substr(7).c_str(), s.Mean());

  std::printf("\nsummary\n");
  std::printf("offline: database_build_s=%.3f reference_top_views_s=%.3f%s\n", database_s, references_s,
              open3d ? (" open3d_model_features_s=" + Fmt(open3d_offline_s, "%.3f")).c_str() : "");
  std::printf("scene_simulation_s=%.2f (depth camera, %d scenes; not counted below)\n", simulate_s, scenes);
  std::printf("objects=%zu\n", rows.size());
  std::printf("ours: recognised_right_model=%d not_recognised=%d wrong_model=%d false_recognitions=%d within_%.0fmm_%.0fdeg=%d\n",
              ours_right, ours_not, ours_wrong, false_recognitions, kGoodMm, kGoodDeg, ours_good);
  std::printf("ours: rough_xy_mm mean=%.2f max=%.2f; rough_deg mean=%.2f max=%.2f\n", ours_mm.Mean(), ours_mm.Max(), ours_deg.Mean(),
              ours_deg.Max());
  std::printf("ours: detection_s_per_scene mean=%.3f median=%.3f max=%.3f; features+match mean=%.3f; 1_thread mean=%s\n",
              detect.Mean(), detect.Median(), detect.Max(), recognition.Mean(),
              detect_one.v.empty() ? "-" : Fmt(detect_one.Mean(), "%.3f").c_str());
  std::printf("ours: refinement_s_per_object mean=%.3f max=%.3f (%zu objects; simulated captures excluded); refined_mm mean=%.3f "
              "max=%.3f; refined_deg mean=%.3f max=%.3f\n",
              refine.Mean(), refine.Max(), refine.v.size(), refined_mm.Mean(), refined_mm.Max(), refined_deg.Mean(),
              refined_deg.Max());
  if (thread_check)
    std::printf("ours: 1_thread_vs_%u_threads identical_poses=%s\n", hardware, all_identical ? "yes" : "NO");
  if (open3d) {
    std::printf("open3d %s: right_model=%d wrong_model=%d within_%.0fmm_%.0fdeg=%d\n", open3d_version.c_str(), o3d_right, o3d_wrong,
                kGoodMm, kGoodDeg, o3d_good);
    std::printf("open3d: xy_mm mean=%.2f max=%.2f; deg mean=%.2f max=%.2f (right model only)\n", o3d_mm.Mean(), o3d_mm.Max(),
                o3d_deg.Mean(), o3d_deg.Max());
    std::printf("open3d: seconds_per_cluster mean=%.3f max=%.3f; per_scene mean=%.3f\n", o3d_s.Mean(), o3d_s.Max(), o3d_scene.Mean());
    std::printf("open3d: OMP_NUM_THREADS=1_vs_%u identical_poses=%s (%d of %d clusters differ; max difference %.3f mm, %.3f deg)\n",
                hardware, open3d_identical ? "yes" : "no", open3d_differ, open3d_compared, open3d_max_mm_diff, open3d_max_deg_diff);
    if (recognition.Mean() > 0 && o3d_scene.Mean() > 0)
      std::printf("ratio: open3d / ours (features + match per scene) = %.2f; open3d / ours (whole detection) = %.2f\n",
                  o3d_scene.Mean() / recognition.Mean(), o3d_scene.Mean() / detect.Mean());
  }
  return 0;
}
