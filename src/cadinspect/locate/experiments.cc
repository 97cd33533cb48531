#include "cadinspect/locate/experiments.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include "cadinspect/geometry/mesh_io.h"
#include "cadinspect/io/json_pose.h"
#include "cadinspect/locate/recorded_scene.h"
#include "cadinspect/sim/depth_camera.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/sim/sim_camera.h"
#include "cadinspect/sim/table_scene.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"
#include "cadinspect/util/json.h"

namespace cadinspect {
namespace {

constexpr double kPi = std::numbers::pi;

double WrapDeg(double a) {
  while (a > 180) a -= 360;
  while (a <= -180) a += 360;
  return a;
}

// The located object nearest to the true one of index `i` (by position), or null.
const LocatedObject* Match(const LocateResult& r, const TableScene& scene, std::size_t i) {
  const LocatedObject* best = nullptr;
  double nearest = 40;  // mm
  for (const LocatedObject& o : r.objects) {
    const double d = (o.rough.world_from_object.translation() - scene.world_from_object[i].translation()).head<2>().norm();
    if (d < nearest) nearest = d, best = &o;
  }
  return best;
}

ExperimentRecord Score(const LocatedObject* o, const TableScene& scene, std::size_t i, const std::string& model) {
  ExperimentRecord rec;
  rec.model = model;
  const Rigid3& exact = scene.world_from_object[i];
  rec.true_x_mm = exact.translation().x();
  rec.true_y_mm = exact.translation().y();
  rec.true_angle_deg = std::atan2(exact.rotation()(1, 0), exact.rotation()(0, 0)) * 180 / kPi;
  if (!o || !o->rough.recognised || o->rough.name != model) return rec;
  rec.recognised = true;
  rec.rough_dx_mm = o->rough.world_from_object.translation().x() - rec.true_x_mm;
  rec.rough_dy_mm = o->rough.world_from_object.translation().y() - rec.true_y_mm;
  rec.rough_error_mm = std::hypot(rec.rough_dx_mm, rec.rough_dy_mm);
  rec.refined = o->refined;
  if (o->refined) {
    rec.refined_error_mm = (o->world_from_object.translation() - exact.translation()).norm();
    rec.refined_error_deg =
        Eigen::AngleAxisd(o->world_from_object.rotation().transpose() * exact.rotation()).angle() * 180 / kPi;
  }
  return rec;
}

}  // namespace

Camera CellWebcam() { return Camera::Pinhole(1920, 1080, 1400, 1400, 959.5, 539.5); }

Rigid3 CellDepthCamFromWorld() {
  return Rigid3::LookAt(Eigen::Vector3d(0, -850, 700), Eigen::Vector3d::Zero(), Eigen::Vector3d::UnitZ());
}

SimulatedCell::SimulatedCell(const std::vector<TableModel>& models, const std::vector<TablePlacement>& placements,
                             std::uint64_t seed) {
  scene = MakeTableScene(models, placements);
  DepthCameraOptions depth;
  depth.seed = seed;
  const SimDepthCamera kinect(scene.assembly, KinectOneDepthCamera(), depth);
  const Rigid3 cam_from_world = CellDepthCamFromWorld();
  this->depth = kinect.Capture(cam_from_world);
  cloud = DepthToCloud(this->depth, kinect.camera(), cam_from_world.Inverse());
  SimCameraOptions o;
  o.seed = seed;
  eye = std::make_unique<SimCamera>(MakeTrueScene(scene.assembly, {}), CellWebcam(), o);
}

LocateResult SimulatedCell::Locate(const PartLocator& locator) {
  return locator.Locate(cloud, CellDepthCamFromWorld().Inverse().translation(),
                        [&](const Rigid3& pose) { return eye->Capture(pose, shots++); });
}

std::vector<LocateModel> ToLocateModels(const std::vector<TableModel>& models) {
  std::vector<LocateModel> out;
  for (const TableModel& m : models) out.push_back({m.name, m.mesh, m.material});
  return out;
}

void ExperimentOptions::Check() const {
  if (experiment < 1 || experiment > 3) throw InputError("<options>", "--simulate", "expected 1, 2 or 3");
  if (runs < 1 || runs > 1000) throw InputError("<options>", "--runs", "expected 1..1000");
  if (assemblies < 1 || assemblies > 1000) throw InputError("<options>", "--assemblies", "expected 1..1000");
  locate.Check();
}

ExperimentResult RunLocateExperiment(const ExperimentOptions& options) {
  options.Check();
  const auto start = std::chrono::steady_clock::now();
  const std::vector<TableModel> models = LocateSampleModels();
  const PartLocator locator(ToLocateModels(models), CellWebcam(), options.locate);
  ExperimentResult out;
  out.experiment = options.experiment;
  Random random(options.seed);
  const auto add = [&](const ExperimentRecord& rec) {
    out.records.push_back(rec);
    if (!rec.recognised || !rec.refined) {
      ++out.missed;
      return;
    }
    out.rough_max_error_mm = std::max(out.rough_max_error_mm, rec.rough_error_mm);
    out.refined_max_error_mm = std::max(out.refined_max_error_mm, rec.refined_error_mm);
    out.refined_max_error_deg = std::max(out.refined_max_error_deg, rec.refined_error_deg);
  };
  if (options.experiment == 1) {
    for (std::size_t m = 0; m < models.size(); ++m)
      for (int position = 0; position < 16; ++position)
        for (int run = 0; run < options.runs; ++run) {
          TablePlacement p;
          p.model = static_cast<int>(m);
          p.x_mm = -75 + 50 * (position % 4);
          p.y_mm = -75 + 50 * (position / 4);
          p.angle_rad = random.Uniform(-kPi, kPi);
          SimulatedCell cell(models, {p}, random.Next());
          const LocateResult r = cell.Locate(locator);
          ExperimentRecord rec = Score(Match(r, cell.scene, 0), cell.scene, 0, models[m].name);
          rec.position = position;
          rec.run = run;
          add(rec);
        }
  } else if (options.experiment == 2) {
    for (std::size_t m = 0; m < models.size(); ++m)
      for (const double angle_deg : {0.0, 90.0}) {
        TablePlacement p;
        p.model = static_cast<int>(m);
        p.angle_rad = angle_deg * kPi / 180;
        SimulatedCell cell(models, {p}, random.Next());
        // The camera centred above the part, as the paper's experiment aligns it.
        const TopViewReference& reference = locator.reference(static_cast<int>(m));
        const Rigid3 cam_from_world = DownwardCameraFromTable(0, 0, reference.camera_height_mm, p.angle_rad);
        double low = 1e9, high = -1e9;
        for (int point = 0; point < options.runs; ++point) {
          double sum = 0;
          int n = 0;
          for (int k = 0; k < 10; ++k) {
            const TopViewResult t = EstimateTopView(cell.eye->Capture(cam_from_world, cell.shots++), locator.eye_camera(),
                                                    cam_from_world, reference, options.locate.top_view);
            if (!t.success) continue;
            sum += WrapDeg(t.angle_rad * 180 / kPi - angle_deg);
            ++n;
          }
          ExperimentRecord rec;
          rec.model = models[m].name;
          rec.position = static_cast<int>(angle_deg);
          rec.run = point;
          rec.true_angle_deg = angle_deg;
          rec.recognised = rec.refined = n > 0;
          rec.measured_angle_deg = n > 0 ? angle_deg + sum / n : std::nan("");
          rec.refined_error_deg = n > 0 ? std::abs(sum / n) : 0;
          if (n > 0) low = std::min(low, rec.measured_angle_deg), high = std::max(high, rec.measured_angle_deg);
          add(rec);
        }
        out.angle_spread_deg.emplace_back(models[m].name + " " + std::to_string(static_cast<int>(angle_deg)),
                                          high >= low ? high - low : std::nan(""));
      }
  } else {
    for (int a = 0; a < options.assemblies; ++a) {
      RandomTableOptions placement;
      placement.seed = random.Next();
      SimulatedCell cell(models, RandomPlacements(models, placement), placement.seed);
      const LocateResult r = cell.Locate(locator);
      bool success = true;
      for (std::size_t i = 0; i < cell.scene.world_from_object.size(); ++i) {
        ExperimentRecord rec = Score(Match(r, cell.scene, i), cell.scene, i,
                                     models[static_cast<std::size_t>(cell.scene.model_of_object[i])].name);
        rec.position = a;
        success = success && rec.refined && rec.refined_error_mm < 1.0 && rec.refined_error_deg < 1.0;
        add(rec);
      }
      ++out.assemblies_total;
      out.assemblies_succeeded += success;
    }
  }
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

void WriteSimulatedRecording(const std::filesystem::path& folder, std::uint64_t seed, double fallen_share, bool overwrite) {
  const std::vector<TableModel> models = LocateSampleModels();
  RandomTableOptions random;
  random.seed = seed;
  random.fallen_share = fallen_share;
  random.Check();
  const std::vector<TablePlacement> placements = RandomPlacements(models, random);
  PrepareOutputFolder(folder, overwrite);
  const SimulatedCell cell(models, placements, seed);
  std::filesystem::create_directories(folder / "models");
  for (const TableModel& m : models) WriteStlBinary(*m.mesh, folder / "models" / (m.name + ".stl"));
  DepthCameraFile sensor;
  sensor.camera = KinectOneDepthCamera();
  sensor.depth_unit_mm = 1.0;  // the simulated sensor's own step
  WriteDepthPng(cell.depth, sensor.depth_unit_mm, folder / "depth.png");
  WriteJsonFile(folder / "depth_camera.json", DepthCameraToJson(sensor));
  WritePointCloudPcd(DepthToCloud(cell.depth, sensor.camera, Rigid3::Identity()), folder / "cloud.pcd");
  const Rigid3 sensor_from_world = CellDepthCamFromWorld();
  Json objects = Json::array();
  for (std::size_t i = 0; i < cell.scene.world_from_object.size(); ++i) {
    const Rigid3& world_from_object = cell.scene.world_from_object[i];
    objects.push_back({{"model", models[static_cast<std::size_t>(cell.scene.model_of_object[i])].name},
                       {"fallen", placements[i].resting != Resting::kUpright},
                       {"sensor_from_object", PoseToJson(sensor_from_world * world_from_object)},
                       {"world_from_object", PoseToJson(world_from_object)}});
  }
  WriteJsonFile(folder / "truth.json", {{"format", "cadinspect.locate_truth/1"},
                                         {"seed", seed},
                                         {"world_from_sensor", PoseToJson(sensor_from_world.Inverse())},
                                         {"objects", objects}});
}

}  // namespace cadinspect
