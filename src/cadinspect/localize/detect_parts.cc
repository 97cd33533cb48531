#include "cadinspect/localize/detect_parts.h"

#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <limits>
#include <numeric>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kHalfTurn = 3.14159265358979323846;
double Since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct Candidate {
  bool ok = false;
  int model = -1, view = -1;
  Rigid3 world_from_object;
  double rms = 0, scene = 0, model_share = 0;
  PointCloud visible;  // the model's points the depth camera would see at the pose (model_share's)
  double score() const { return std::min(scene, model_share); }
};

// The model at its pose seen from the sensor's centre: the database's camera looking at
// the object's origin (its rays are the sensor's), and the model's depth there.
struct SensorView {
  Rigid3 cam_from_world;
  Camera camera;
  cv::Mat depth;  // CV_32F, 0 off the model
};
SensorView ViewFromSensor(const Raycaster& model, const Rigid3& world_from_object, const Eigen::Vector3d& viewpoint) {
  const Eigen::Vector3d centre = world_from_object.translation();
  const Eigen::Vector3d dir = (centre - viewpoint).normalized();
  const Eigen::Vector3d up = std::abs(dir.z()) > 0.95 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
  SensorView view{Rigid3::LookAt(viewpoint, centre, up), DatabaseCamera(), {}};
  view.depth = Render(model, view.camera, view.cam_from_world * world_from_object, RenderOptions::DepthOnly()).depth;
  return view;
}

// The model's points the depth camera would see at this pose (the model rendered on the
// table plane), less those within `above` of the table plane (the detection removed them
// from the scene).
PointCloud VisibleModelPoints(const Raycaster& model, const Rigid3& world_from_object, const Eigen::Vector3d& viewpoint,
                              const PlaneFit& table, double above, double voxel_mm, double edge_jump_mm,
                              int edge_dropout_px) {
  const SensorView view = ViewFromSensor(model, world_from_object, viewpoint);
  const Rigid3& cam_from_world = view.cam_from_world;
  const Camera& camera = view.camera;
  const cv::Mat& depth = view.depth;
  // What the sensor sees around the model: the table plane (n_c . X + d_c = 0 in the
  // camera's frame; along pixel ray (x', y', 1) its depth is -d_c / n_c . (x', y', 1)), 0
  // where the ray misses it. Without it the model's outline, where the sensor loses the
  // pixels against the table far behind, would be kept.
  // Only the model's pixels and their neighbours are read: the table is filled in over
  // the model's bounding box grown by one pixel.
  cv::Mat seen = depth.clone();
  const cv::Rect box = cv::boundingRect(depth > 0);
  if (table.found && !box.empty()) {
    const cv::Rect grown = (box + cv::Size(2, 2) - cv::Point(1, 1)) & cv::Rect(0, 0, depth.cols, depth.rows);
    const Eigen::Vector3d n_cam = cam_from_world.Rotate(table.normal);
    const double d_cam = table.normal.dot(viewpoint) + table.offset;
    for (int y = grown.y; y < grown.y + grown.height; ++y)
      for (int x = grown.x; x < grown.x + grown.width; ++x) {
        const double along = n_cam.dot(Eigen::Vector3d((x - camera.cx()) / camera.fx(), (y - camera.cy()) / camera.fy(), 1.0));
        const double z_table = along != 0 ? -d_cam / along : -1;
        float& z = seen.at<float>(y, x);
        if (z_table > 0 && (z <= 0 || z > z_table)) z = static_cast<float>(z_table);
      }
  }
  // As a depth camera loses the pixels at depth steps (and, over a table, next to pixels
  // with no return), so does this view of the model.
  cv::Mat lost(depth.size(), CV_8U, cv::Scalar(0));
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth.at<float>(y, x);
      if (z <= 0 || seen.at<float>(y, x) != z) continue;  // no model here, or the model under the table
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int k = 0; k < 4; ++k) {
        if (nx[k] < 0 || ny[k] < 0 || nx[k] >= depth.cols || ny[k] >= depth.rows) continue;
        const float zn = seen.at<float>(ny[k], nx[k]);
        if (zn > 0 ? std::abs(zn - z) > edge_jump_mm : table.found) lost.at<std::uint8_t>(y, x) = 1;
      }
    }
  // Real sensors lose a band wider than the step's pixel (edge_dropout_px around it).
  if (edge_dropout_px > 0)
    cv::dilate(lost, lost,
               cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * edge_dropout_px + 1, 2 * edge_dropout_px + 1)));
  cv::Mat kept_depth(depth.size(), CV_32F, cv::Scalar(0));
  for (int y = 0; y < depth.rows; ++y)
    for (int x = 0; x < depth.cols; ++x) {
      const float z = depth.at<float>(y, x);
      if (z <= 0 || seen.at<float>(y, x) != z || lost.at<std::uint8_t>(y, x)) continue;
      kept_depth.at<float>(y, x) = z;
    }
  const PointCloud in_world = DepthToCloud(kept_depth, camera, cam_from_world.Inverse());
  PointCloud kept;
  for (const Eigen::Vector3f& p : in_world.points)
    if (!table.found || table.SignedDistance(p) > above) kept.points.push_back(p);
  return VoxelDownsample(kept, voxel_mm);
}

// Why a cluster cannot be one of the parts, "" when it can: "cut by the work area: ...",
// "floating: ...", "too tall: ..." (the word before the colon is the outcome).
std::string Inadmissible(const PointCloud& cluster, const PlaneFit& table, const DetectionOptions& options,
                         double tallest_mm) {
  char text[200];
  if (options.work_area_edge_mm > 0) {
    const Eigen::AlignedBox3f& area = options.crop;
    const float band = static_cast<float>(options.work_area_edge_mm);
    int near_side = 0;
    for (const Eigen::Vector3f& p : cluster.points)
      near_side += p.x() < area.min().x() + band || p.x() > area.max().x() - band || p.y() < area.min().y() + band ||
                   p.y() > area.max().y() - band;
    if (near_side > 0) {
      std::snprintf(text, sizeof text, "cut by the work area: %d of its %zu points within %.0f mm of the work area's sides",
                    near_side, cluster.size(), options.work_area_edge_mm);
      return text;
    }
  }
  if (!table.found) return "";
  double low = std::numeric_limits<double>::infinity(), high = -low;
  for (const Eigen::Vector3f& p : cluster.points) {
    low = std::min(low, table.SignedDistance(p));
    high = std::max(high, table.SignedDistance(p));
  }
  if (options.max_float_mm > 0 && low > options.max_float_mm) {
    std::snprintf(text, sizeof text, "floating: its lowest point is %.0f mm above the table (a part rests on it: at most %.0f mm)",
                  low, options.max_float_mm);
    return text;
  }
  const double max_height = options.max_height_mm != 0 ? options.max_height_mm : tallest_mm + options.inlier_mm;
  if (max_height > 0 && high > max_height) {
    std::snprintf(text, sizeof text, "too tall: it reaches %.0f mm above the table, higher than any model can stand (%.0f mm)",
                  high, max_height);
    return text;
  }
  return "";
}

}  // namespace

// The share of the model's pixels, seen from the sensor at this pose, through which the
// sensor saw something more than `tolerance_mm` farther than the model's surface: the
// scene's nearest point on each pixel's ray (both cameras share the sensor's centre, so a
// pixel is a sensor ray) behind the model. Pixels without a scene point do not count;
// nor do those where the scene is nearer (an occluder in front), nor those within
// margin_mm of the model's outline. 0 when fewer than 20 pixels can be judged.
double SeenThroughShare(const Raycaster& model, const Rigid3& world_from_object, const Eigen::Vector3d& viewpoint,
                        const PointCloud& scene, double tolerance_mm, double margin_mm) {
  const SensorView view = ViewFromSensor(model, world_from_object, viewpoint);
  const Rigid3& cam_from_world = view.cam_from_world;
  const Camera& camera = view.camera;
  const cv::Mat& depth = view.depth;
  // Away from the outline by margin_mm (at the object's distance): a pose a few
  // millimetres off grazes past the real outline to the table behind.
  cv::Mat inside = depth > 0;
  const double distance = (world_from_object.translation() - viewpoint).norm();
  const int margin_px = static_cast<int>(std::ceil(margin_mm * camera.fx() / std::max(1.0, distance)));
  if (margin_px > 0)
    cv::erode(inside, inside, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin_px + 1, 2 * margin_px + 1)));
  const cv::Rect box = cv::boundingRect(inside);
  if (box.empty()) return 0;
  cv::Mat nearest(box.size(), CV_32F, cv::Scalar(std::numeric_limits<float>::infinity()));
  for (const Eigen::Vector3f& p : scene.points) {
    const Eigen::Vector3d q = cam_from_world * p.cast<double>();
    if (!(q.z() > 0)) continue;
    const int x = static_cast<int>(std::lround(camera.fx() * q.x() / q.z() + camera.cx())) - box.x;
    const int y = static_cast<int>(std::lround(camera.fy() * q.y() / q.z() + camera.cy())) - box.y;
    if (x < 0 || y < 0 || x >= box.width || y >= box.height) continue;
    float& z = nearest.at<float>(y, x);
    z = std::min(z, static_cast<float>(q.z()));
  }
  int judged = 0, through = 0;
  for (int y = 0; y < box.height; ++y)
    for (int x = 0; x < box.width; ++x) {
      const float d = depth.at<float>(y + box.y, x + box.x), z = nearest.at<float>(y, x);
      if (!inside.at<std::uint8_t>(y + box.y, x + box.x) || !std::isfinite(z)) continue;
      ++judged;
      through += z > d + tolerance_mm;
    }
  return judged >= 20 ? static_cast<double>(through) / judged : 0.0;
}

void DetectionOptions::Check() const {
  plane.Check();
  cluster.Check();
  sac_ia.Check();
  icp.Check();
  if (!(above_plane_mm >= 0)) throw InputError("<options>", "above_plane_mm", "expected >= 0");
  if (vfh_candidates < 1) throw InputError("<options>", "vfh_candidates", "expected >= 1");
  if (!(inlier_mm > 0)) throw InputError("<options>", "inlier_mm", "expected > 0");
  if (!(min_score > 0 && min_score <= 1)) throw InputError("<options>", "min_score", "expected 0 < min_score <= 1");
  if (!(polish_below >= 0 && polish_below <= 1)) throw InputError("<options>", "polish_below", "expected 0..1");
  if (!(polish_within >= 0 && polish_within <= 1)) throw InputError("<options>", "polish_within", "expected 0..1");
  if (!(max_rms_mm > 0)) throw InputError("<options>", "max_rms_mm", "expected > 0");
  if (!(max_rms_noise > 0)) throw InputError("<options>", "max_rms_noise", "expected > 0");
  if (!(touching_scene_share > 0 && touching_scene_share <= 1))
    throw InputError("<options>", "touching_scene_share", "expected 0..1");
  if (roll_starts < 0 || roll_starts > 72) throw InputError("<options>", "roll_starts", "expected 0..72");
  if (yaw_starts < 0 || yaw_starts > 72) throw InputError("<options>", "yaw_starts", "expected 0..72");
  if (!(quick_correspondence_mm > 0)) throw InputError("<options>", "quick_correspondence_mm", "expected > 0");
  if (quick_points < 10) throw InputError("<options>", "quick_points", "expected >= 10");
  if (quick_icp_iterations < 1) throw InputError("<options>", "quick_icp_iterations", "expected >= 1");
  if (sensor_edge_dropout_px < 0 || sensor_edge_dropout_px > 10)
    throw InputError("<options>", "sensor_edge_dropout_px", "expected 0..10 px");
  if (!(half_turn_margin >= 0 && half_turn_margin <= 1)) throw InputError("<options>", "half_turn_margin", "expected 0..1");
  if (full_evaluation_batch < 0) throw InputError("<options>", "full_evaluation_batch", "expected >= 0 (0: all at once)");
  if (max_full_evaluations < 1) throw InputError("<options>", "max_full_evaluations", "expected >= 1");
  if (perturb_steps < 0 || perturb_steps > 10) throw InputError("<options>", "perturb_steps", "expected 0..10");
  if (reverse_icp_rounds < 0 || reverse_icp_rounds > 20) throw InputError("<options>", "reverse_icp_rounds", "expected 0..20");
  if (!(perturb_yaw_deg > 0 && perturb_yaw_deg <= 45)) throw InputError("<options>", "perturb_yaw_deg", "expected 0..45 degrees");
  if (!(work_area_edge_mm >= 0)) throw InputError("<options>", "work_area_edge_mm", "expected >= 0");
  if (!(max_float_mm >= 0)) throw InputError("<options>", "max_float_mm", "expected >= 0");
  if (!std::isfinite(max_height_mm)) throw InputError("<options>", "max_height_mm", "expected a number");
  if (!(max_rest_gap_mm >= 0)) throw InputError("<options>", "max_rest_gap_mm", "expected >= 0");
  if (!(free_space_mm > 0)) throw InputError("<options>", "free_space_mm", "expected > 0");
  if (!(free_space_margin_mm >= 0)) throw InputError("<options>", "free_space_margin_mm", "expected >= 0");
  if (!(max_seen_through_share >= 0 && max_seen_through_share <= 1))
    throw InputError("<options>", "max_seen_through_share", "expected 0..1 (1: off)");
  if (max_objects_per_cluster < 1) throw InputError("<options>", "max_objects_per_cluster", "expected >= 1");
  if (!(absorb_share > 0 && absorb_share <= 1)) throw InputError("<options>", "absorb_share", "expected 0..1");
}

DetectionResult DetectParts(const PointCloud& scene, const ModelDatabase& db, const std::vector<NamedMesh>& meshes,
                            const Eigen::Vector3d& viewpoint, const DetectionOptions& options) {
  options.Check();
  CADINSPECT_CHECK(meshes.size() == db.models.size()) << "one mesh per database model";
  DetectionResult out;
  for (const char* stage : {"crop", "plane", "cluster", "features", "match", "match: SAC-IA", "match: starts' short ICP",
                            "match: full ICP and scores", "match: half turns", "match: polish and restarts"})
    out.seconds[stage] = 0;
  out.scene_points = static_cast<int>(scene.size());
  auto t = Clock::now();
  const PointCloud cropped = CropToBox(scene, options.crop);
  out.cropped_points = static_cast<int>(cropped.size());
  out.seconds["crop"] = Since(t);
  t = Clock::now();
  out.table = FitPlaneRansac(cropped, options.plane, Eigen::Vector3d::UnitZ());
  const PointCloud above = out.table.found ? AbovePlane(cropped, out.table, options.above_plane_mm) : cropped;
  // The same density as the database's views.
  const PointCloud objects = VoxelDownsample(above, db.options.voxel_mm);
  // The sensor's noise where the objects are: the RMS distance of the table's points (at
  // the same density) to its plane. A fit is judged against it.
  if (out.table.found) {
    const PointCloud table_points = VoxelDownsample(cropped.Subset(out.table.inliers), db.options.voxel_mm);
    double sum = 0;
    for (const Eigen::Vector3f& p : table_points.points) sum += out.table.SignedDistance(p) * out.table.SignedDistance(p);
    out.noise_mm = table_points.empty() ? 0 : std::sqrt(sum / static_cast<double>(table_points.size()));
  }
  out.object_points = static_cast<int>(objects.size());
  out.seconds["plane"] = Since(t);
  t = Clock::now();
  std::vector<std::vector<int>> clusters = EuclideanClusters(objects, options.cluster);
  out.clusters = static_cast<int>(clusters.size());
  out.seconds["cluster"] = Since(t);
  std::vector<std::unique_ptr<Raycaster>> model_raycasters;
  for (const NamedMesh& m : meshes) {
    Assembly alone;
    alone.name = m.name;
    Part part;
    part.name = "model";
    part.mesh = m.mesh;
    part.mesh_source = "<model>";
    alone.AddPart(part);
    model_raycasters.push_back(std::make_unique<Raycaster>(alone));
  }
  // The tallest a part can stand: the largest model's diameter (its box's diagonal).
  double tallest_mm = 0;
  for (const DatabaseModel& m : db.models) {
    Eigen::AlignedBox3f box;
    for (const Eigen::Vector3f& q : m.surface.points) box.extend(q);
    if (!box.isEmpty()) tallest_mm = std::max(tallest_mm, static_cast<double>(box.diagonal().norm()));
  }
  const Eigen::Vector3f eye = viewpoint.cast<float>();
  std::vector<RegistrationTarget> surfaces;
  for (const DatabaseModel& m : db.models) surfaces.emplace_back(m.surface);
  // The model-explained score looks for the model's points among all object points: a
  // part cut in pieces by the depth camera's lost pixels is still one part.
  const RegistrationTarget all_objects(objects);
  for (std::size_t c = 0; c < clusters.size(); ++c) {
    PointCloud remaining = objects.Subset(clusters[c]);
    // A piece of an object already found (a part whose low floor was cut with the table
    // leaves its walls and ears as separate clusters) is that object's.
    bool absorbed = false;
    for (DetectedObject& o : out.objects) {
      if (!o.recognised) continue;
      const std::vector<char> on = WithinDistance(remaining, surfaces[static_cast<std::size_t>(o.model)],
                                                  o.world_from_object.Inverse(), options.inlier_mm);
      const auto count = std::count(on.begin(), on.end(), 1);
      if (count >= static_cast<long>(options.absorb_share * static_cast<double>(remaining.size()))) {
        o.points += static_cast<int>(count);
        absorbed = true;
        break;
      }
    }
    if (absorbed) continue;
    // What cannot be a part is not matched (issue 19): a cluster cut by the work area's
    // sides (an object standing beyond it; the cut leaves a flat face that fits a box),
    // one that floats above the table, one taller than any model.
    if (const std::string why = Inadmissible(remaining, out.table, options, tallest_mm); !why.empty()) {
      DetectedObject object;
      object.cluster = static_cast<int>(c);
      object.points = static_cast<int>(remaining.size());
      object.centroid = remaining.Centroid();
      object.cloud = remaining;
      object.outcome = why.substr(0, why.find(':'));
      object.message = "unknown: " + why;
      out.objects.push_back(object);
      continue;
    }
    for (int round = 0; round < options.max_objects_per_cluster && static_cast<int>(remaining.size()) >= options.cluster.min_points; ++round) {
      t = Clock::now();
      PointCloud cluster = remaining;
      EstimateNormals(&cluster, db.options.normal_radius_mm, eye);
      const std::vector<Fpfh> fpfh = ComputeFpfh(cluster, db.options.fpfh_radius_mm);
      const Vfh vfh = ComputeVfh(cluster, eye);
      out.seconds["features"] += Since(t);
      t = Clock::now();
      // The nearest views by VFH, vfh_candidates of each model (a global ranking would
      // let one model's views crowd out the other's).
      std::vector<std::pair<double, int>> nearest;
      for (std::size_t m = 0; m < db.models.size(); ++m) {
        std::vector<std::pair<double, int>> of_model;
        for (std::size_t v = 0; v < db.views.size(); ++v)
          if (db.views[v].model == static_cast<int>(m)) of_model.emplace_back(VfhDistance(vfh, db.views[v].vfh), static_cast<int>(v));
        const std::size_t take = std::min<std::size_t>(static_cast<std::size_t>(options.vfh_candidates), of_model.size());
        std::partial_sort(of_model.begin(), of_model.begin() + static_cast<long>(take), of_model.end());
        nearest.insert(nearest.end(), of_model.begin(), of_model.begin() + static_cast<long>(take));
      }
      const std::size_t k = nearest.size();
      // Both scores of a model at a pose.
      const auto score = [&](int model_index, const Rigid3& world_from_object, int view_index) {
        const RegistrationTarget& surface = surfaces[static_cast<std::size_t>(model_index)];
        Candidate candidate;
        candidate.model = model_index;
        candidate.view = view_index;
        candidate.world_from_object = world_from_object;
        const Registration scene_fit = MeasureFit(cluster, surface, world_from_object.Inverse(), options.inlier_mm);
        candidate.visible = VisibleModelPoints(*model_raycasters[static_cast<std::size_t>(model_index)], world_from_object,
                                               viewpoint, out.table, options.above_plane_mm, db.options.voxel_mm,
                                               options.sensor_edge_jump_mm, options.sensor_edge_dropout_px);
        const Registration model_fit = MeasureFit(candidate.visible, all_objects, Rigid3::Identity(), options.inlier_mm);
        candidate.ok = std::isfinite(scene_fit.rms_mm);
        candidate.rms = scene_fit.rms_mm;
        candidate.scene = scene_fit.inlier_fraction;
        candidate.model_share = candidate.visible.empty() ? 0 : model_fit.inlier_fraction;
        return candidate;
      };
      // ICP of the cluster onto the model's dense surface from a start, and both scores.
      const auto evaluate = [&](int model_index, const Rigid3& start_world_from_object, int view_index) {
        const Registration refined = Icp(cluster, surfaces[static_cast<std::size_t>(model_index)],
                                         start_world_from_object.Inverse(), options.icp);
        return score(model_index, refined.target_from_source.Inverse(), view_index);
      };
      // Beyond the paper: a pose that explains the cluster but not the model (a part whose
      // walls the sensor half lost fits its cluster as well a few millimetres off) gets
      // rounds of the reverse ICP, the model's visible points onto the scene's objects,
      // each followed by the forward ICP again; the best-scoring pose is kept.
      const auto polish = [&](const Candidate& start) {
        Candidate candidate = start;
        if (!start.ok) return candidate;
        const RegistrationTarget& surface = surfaces[static_cast<std::size_t>(start.model)];
        IcpOptions reverse = options.icp;
        reverse.point_to_plane = false;  // the scene's points carry no normals here
        Candidate at = start;  // the pose of this round and its visible points
        for (int round = 0; round < options.reverse_icp_rounds && at.visible.size() >= 3; ++round) {
          const Registration back = Icp(at.visible, all_objects, Rigid3::Identity(), reverse);
          const Registration forward =
              Icp(cluster, surface, (back.target_from_source * at.world_from_object).Inverse(), options.icp);
          at = score(start.model, forward.target_from_source.Inverse(), start.view);
          if (at.ok && at.score() > candidate.score() + 1e-9) candidate = at;
        }
        return candidate;
      };
      // Independent pose trials run on all threads, each into its own slot; they are
      // considered in their order, so the result does not depend on the thread count.
      const auto each = [](std::size_t n, const auto& trial) {
        std::vector<Candidate> results(n);
        tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) { results[i] = trial(i); });
        return results;
      };
      Candidate best;
      const auto consider = [&](const Candidate& candidate) {
        if (!candidate.ok) return;
        if (!best.ok || candidate.score() > best.score() + 1e-9 ||
            (std::abs(candidate.score() - best.score()) <= 1e-9 && candidate.rms < best.rms))
          best = candidate;
      };
      // Starts: SAC-IA from each candidate view (the paper), and beyond it the view's own
      // orientation turned about the line of sight in roll_starts steps (VFH does not
      // see that roll), centred on the cluster. Each start gets a short ICP and its
      // scene share; the best max_full_evaluations get the full ICP and both scores.
      struct Start {
        int model, view;
        Rigid3 world_from_object;
        double scene = 0, rms = 0;
      };
      const Eigen::Vector3d centroid = cluster.Centroid();
      const Eigen::Vector3d sight = (centroid - viewpoint).normalized();
      const Eigen::Vector3d up = std::abs(sight.z()) > 0.95 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
      const Rigid3 world_from_scene_cam = Rigid3::LookAt(viewpoint, centroid, up).Inverse();
      auto phase = Clock::now();
      const auto lap = [&](const char* stage) {
        out.seconds[stage] += Since(phase);
        phase = Clock::now();
      };
      IcpOptions quick = options.icp;
      quick.max_iterations = options.quick_icp_iterations;
      quick.max_correspondence_mm = options.quick_correspondence_mm;  // starts may be a few cm off
      const int stride = std::max(1, static_cast<int>(cluster.size()) / options.quick_points);
      std::vector<int> picked;
      for (int i = 0; i < static_cast<int>(cluster.size()); i += stride) picked.push_back(i);
      const PointCloud sample = cluster.Subset(picked);
      const RegistrationTarget cluster_target(cluster);
      std::vector<Start> resting;
      // Beyond the paper: the object rests on the table, so also start from each model
      // lying on each face of its box (upright, upside down, on its four sides) at
      // yaw_starts turns about the table's normal, over the cluster's centroid.
      if (options.yaw_starts > 0 && out.table.found) {
        const Eigen::Vector3d n = out.table.normal;
        const Eigen::Quaterniond to_table = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), n);
        const Eigen::Matrix3d faces[6] = {
            Eigen::Matrix3d::Identity(),
            Eigen::AngleAxisd(kHalfTurn, Eigen::Vector3d::UnitX()).toRotationMatrix(),
            Eigen::AngleAxisd(kHalfTurn / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
            Eigen::AngleAxisd(-kHalfTurn / 2, Eigen::Vector3d::UnitY()).toRotationMatrix(),
            Eigen::AngleAxisd(kHalfTurn / 2, Eigen::Vector3d::UnitX()).toRotationMatrix(),
            Eigen::AngleAxisd(-kHalfTurn / 2, Eigen::Vector3d::UnitX()).toRotationMatrix()};
        // The cluster's top above the table (a high quantile: flying pixels above it), which
        // a model resting on a face must reach (within rest_height_tolerance_mm: the
        // sensor's noise and bias, a top it sees only in part).
        std::vector<double> heights;
        for (const Eigen::Vector3f& p : cluster.points) heights.push_back(out.table.SignedDistance(p));
        double top = 0;
        if (!heights.empty()) {
          const std::size_t q = std::min(heights.size() - 1, static_cast<std::size_t>(0.99 * static_cast<double>(heights.size())));
          std::nth_element(heights.begin(), heights.begin() + static_cast<long>(q), heights.end());
          top = heights[q];
        }
        for (std::size_t m = 0; m < db.models.size(); ++m)
          for (const Eigen::Matrix3d& face : faces) {
            if (options.rest_height_tolerance_mm > 0) {
              double low = std::numeric_limits<double>::infinity(), high = -low;
              for (const Eigen::Vector3f& q : db.models[m].surface.points) {
                const double h = n.dot(to_table * face * q.cast<double>());
                low = std::min(low, h);
                high = std::max(high, h);
              }
              if (std::abs(high - low - top) > options.rest_height_tolerance_mm) continue;
            }
            for (int yaw = 0; yaw < options.yaw_starts; ++yaw) {
              const Eigen::Matrix3d rotation =
                  to_table * Eigen::AngleAxisd(2 * kHalfTurn * yaw / options.yaw_starts, Eigen::Vector3d::UnitZ()) * face;
              // Lowest surface point on the plane, the surface's centre over the centroid.
              double low = std::numeric_limits<double>::infinity();
              Eigen::Vector3d mean = Eigen::Vector3d::Zero();
              const PointCloud& surface = db.models[m].surface;
              for (const Eigen::Vector3f& q : surface.points) {
                const Eigen::Vector3d r = rotation * q.cast<double>();
                low = std::min(low, n.dot(r));
                mean += r;
              }
              mean /= static_cast<double>(std::max<std::size_t>(1, surface.size()));
              Eigen::Vector3d t = centroid - mean;
              t -= n * (n.dot(t) + out.table.offset + low);  // rest on the plane: n.(R q + t) + offset = 0 at the lowest q
              resting.push_back({static_cast<int>(m), -1, Rigid3(rotation, t)});
            }
          }
      }
      // Rank the starts after a short ICP of a subsample of the cluster, by the smaller of
      // the scene share and the share of the model's points facing the camera (above the
      // table) that have a cluster point near them (no occlusion test: cheap, and
      // consistent between poses).
      // A start's short ICP on the subsample, and its quick share: the smaller of the scene
      // share and the share of the model's points facing the camera (above the table)
      // that have a cluster point near them (no occlusion test: cheap, and consistent
      // between poses), on an even subsample of quick_points x 4 of the model's surface
      // points (a share needs no more).
      const auto quick_measure = [&](Start* start) {
        const DatabaseModel& model = db.models[static_cast<std::size_t>(start->model)];
        const Registration r = Icp(sample, surfaces[static_cast<std::size_t>(start->model)], start->world_from_object.Inverse(), quick);
        start->world_from_object = r.target_from_source.Inverse();
        PointCloud facing;
        const std::size_t step =
            std::max<std::size_t>(1, model.surface.size() / (4 * static_cast<std::size_t>(options.quick_points)));
        for (std::size_t q = 0; q < model.surface.size(); q += step) {
          const Eigen::Vector3d p = start->world_from_object * model.surface.points[q].cast<double>();
          const Eigen::Vector3d nq = start->world_from_object.Rotate(model.surface.normals[q].cast<double>());
          if (nq.dot(viewpoint - p) <= 0) continue;
          if (out.table.found && out.table.SignedDistance(p.cast<float>()) <= options.above_plane_mm) continue;
          facing.points.push_back(p.cast<float>());
        }
        const Registration seen = MeasureFit(facing, cluster_target, Rigid3::Identity(), options.inlier_mm);
        start->scene = std::min(r.inlier_fraction, facing.empty() ? 0.0 : seen.inlier_fraction);
        start->rms = r.rms_mm;
      };
      const auto try_starts = [&](std::vector<Start> starts) {
      tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t s) { quick_measure(&starts[s]); });
      lap("match: starts' short ICP");
      std::stable_sort(starts.begin(), starts.end(), [](const Start& a, const Start& b) {
        return a.scene != b.scene ? a.scene > b.scene : a.rms < b.rms;
      });
      // The best few distinct poses of each model go on (many starts end in one pose).
      std::map<int, std::vector<Rigid3>> taken;
      std::vector<const Start*> chosen;
      for (const Start& start : starts) {
        std::vector<Rigid3>& kept = taken[start.model];
        if (static_cast<int>(kept.size()) >= options.max_full_evaluations) continue;
        bool same = false;
        for (const Rigid3& k : kept)
          same = same || ((k.translation() - start.world_from_object.translation()).norm() < 5.0 &&
                          Eigen::AngleAxisd(k.rotation().transpose() * start.world_from_object.rotation()).angle() < 0.09);
        if (same) continue;
        kept.push_back(start.world_from_object);
        chosen.push_back(&start);
      }
      // In rank order, full_evaluation_batch at a time (a fixed number: the same answer
      // at any thread count), until one scores polish_below or more: the right pose of
      // the right model is then found, and the later starts only repeat it worse.
      const std::size_t batch =
          options.full_evaluation_batch > 0 ? static_cast<std::size_t>(options.full_evaluation_batch) : std::max<std::size_t>(1, chosen.size());
      for (std::size_t from = 0; from < chosen.size(); from += batch) {
        const std::size_t n = std::min(batch, chosen.size() - from);
        for (const Candidate& candidate : each(n, [&](std::size_t i) {
               const Start& start = *chosen[from + i];
               return evaluate(start.model, start.world_from_object, start.view);
             }))
          consider(candidate);
        if (options.full_evaluation_batch > 0 && best.ok && best.score() >= options.polish_below) break;
      }
      };
      // SAC-IA from each candidate view (the paper), and the view's own orientation turned
      // about the line of sight in roll_starts steps, centred on the cluster.
      const auto sac_ia_starts = [&] {
        std::vector<std::vector<Start>> of_view(k);
        tbb::parallel_for(std::size_t{0}, k, [&](std::size_t i) {
          const int v = nearest[i].second;
          const ModelView& view = db.views[static_cast<std::size_t>(v)];
          SacIaOptions sac = options.sac_ia;
          sac.seed = options.sac_ia.seed + 7919 * static_cast<std::uint64_t>(v);
          const Registration initial = SacIa(view.cloud, view.fpfh, cluster, fpfh, sac);
          if (initial.converged) of_view[i].push_back({view.model, v, initial.target_from_source});
          const Eigen::Vector3d view_centroid = view.cloud.Centroid();
          for (int r = 0; r < options.roll_starts; ++r) {
            const Rigid3 roll = Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), 2 * kHalfTurn * r / options.roll_starts);
            Rigid3 world_from_object = world_from_scene_cam * roll * view.cam_from_model;
            world_from_object = Rigid3::Translation(centroid - world_from_object * view_centroid) * world_from_object;
            of_view[i].push_back({view.model, v, world_from_object});
          }
        });
        std::vector<Start> starts;
        for (const std::vector<Start>& some : of_view) starts.insert(starts.end(), some.begin(), some.end());
        lap("match: SAC-IA");
        return starts;
      };
      // The resting starts first (a part lies on the table); SAC-IA's only when they
      // recognise nothing (a part fallen on an edge, leaning on another). Without
      // sac_ia_fallback, all starts together (SAC-IA's first), as before issue 19.
      if (options.sac_ia_fallback && !resting.empty()) {
        try_starts(std::move(resting));
        if (!(best.ok && best.score() >= options.min_score)) {
          lap("match: full ICP and scores");
          try_starts(sac_ia_starts());
        }
      } else {
        std::vector<Start> starts = sac_ia_starts();
        starts.insert(starts.end(), resting.begin(), resting.end());
        try_starts(std::move(starts));
      }
      lap("match: full ICP and scores");
      // Nearly symmetric parts: the best pose turned half a turn about each of the
      // object's axes (through the cluster's centroid) may fit better. `turned` holds the
      // best pose and its half turns.
      std::vector<Candidate> turned = {best};
      if (best.ok && options.try_half_turns) {
        const Candidate found = best;
        const Eigen::Vector3d centroid = cluster.Centroid();
        // A short, wide ICP first (the turned pose can be centimetres off) and its quick
        // share. When the best scores polish_below or more (nothing will be polished), a
        // turn whose quick share falls short of the best pose's own by half_turn_margin
        // is not worth the full evaluation.
        std::vector<Start> turns(4, Start{found.model, found.view, found.world_from_object});
        tbb::parallel_for(std::size_t{0}, turns.size(), [&](std::size_t i) {
          if (i > 0) {
            const Eigen::Vector3d direction = found.world_from_object.rotation().col(static_cast<int>(i - 1));
            turns[i].world_from_object = Rigid3::Translation(centroid) * Rigid3::AxisAngle(direction, kHalfTurn) *
                                         Rigid3::Translation(-centroid) * found.world_from_object;
          }
          quick_measure(&turns[i]);
        });
        const bool screen = found.score() >= options.polish_below;
        std::vector<std::size_t> kept;
        for (std::size_t i = 1; i < turns.size(); ++i)
          if (!screen || turns[i].scene >= turns[0].scene - options.half_turn_margin) kept.push_back(i);
        for (const Candidate& candidate : each(kept.size(), [&](std::size_t k) {
               const Start& t = turns[kept[k]];
               return evaluate(found.model, t.world_from_object, found.view);
             }))
          turned.push_back(candidate);
      }
      for (std::size_t i = 1; i < turned.size(); ++i) consider(turned[i]);
      lap("match: half turns");
      // A best pose short of polish_below may sit in a local minimum of the ICP a few
      // millimetres or degrees off the truth (part B with its pocket walls half lost: the
      // ICP from the true pose stays there, from 4 mm / 4 degrees off it ends at 0.75); so
      // may its half turns (the forward ICP slides the turned walls along themselves: all
      // the scene explained, half the model). Polish them all; if the best is still short
      // of min_score, restart from it turned about the table's normal through the cluster's
      // centroid.
      // Only a near miss: a pose explaining far less (another object) has no local minimum
      // of the right model to leave.
      const bool near_miss = best.ok && best.score() >= options.min_score - options.polish_within;
      if (near_miss && best.score() < options.polish_below)
        for (const Candidate& candidate : each(turned.size(), [&](std::size_t i) { return polish(turned[i]); }))
          consider(candidate);
      if (options.perturb_steps > 0 && near_miss && best.score() < options.min_score && out.table.found) {
        const Candidate found = best;
        const Eigen::Vector3d centroid = cluster.Centroid();
        // Trial i: step i / 2 + 1, negative for even i.
        for (const Candidate& candidate : each(2 * static_cast<std::size_t>(options.perturb_steps), [&](std::size_t i) {
               const double angle = (i % 2 ? 1 : -1) * static_cast<double>(i / 2 + 1) * options.perturb_yaw_deg * kHalfTurn / 180;
               const Rigid3 turn = Rigid3::Translation(centroid) * Rigid3::AxisAngle(out.table.normal, angle) *
                                   Rigid3::Translation(-centroid);
               return polish(evaluate(found.model, turn * found.world_from_object, found.view));
             }))
          consider(candidate);
      }
      lap("match: polish and restarts");
      out.seconds["match"] += Since(t);
      DetectedObject object;
      object.cluster = static_cast<int>(c);
      object.points = static_cast<int>(cluster.size());
      object.centroid = cluster.Centroid();
      object.cloud = PointCloud();
      object.cloud.points = cluster.points;
      if (!best.ok) {
        object.outcome = "no alignment";
        object.message = "not recognised: no initial alignment converged";
        out.objects.push_back(object);
        break;
      }
      object.model = best.model;
      object.name = db.models[static_cast<std::size_t>(best.model)].name;
      object.world_from_object = best.world_from_object;
      object.rms_mm = best.rms;
      object.scene_explained = best.scene;
      object.model_explained = best.model_share;
      object.view = best.view;
      const double max_rms = out.noise_mm > 0 ? std::min(options.max_rms_mm, options.max_rms_noise * out.noise_mm) : options.max_rms_mm;
      const bool fits = best.score() >= options.min_score && best.rms <= max_rms;
      // A part rests on the table: the model's lowest point at the pose lies on its plane
      // (within max_rest_gap_mm: the sensor's bias and the plane's noise).
      double gap = 0;
      if (out.table.found && options.max_rest_gap_mm > 0) {
        double low = std::numeric_limits<double>::infinity();
        const PointCloud& surface = db.models[static_cast<std::size_t>(best.model)].surface;
        for (const Eigen::Vector3f& q : surface.points)
          low = std::min(low, static_cast<double>(
                                  out.table.SignedDistance((best.world_from_object * q.cast<double>()).cast<float>())));
        if (!surface.empty()) gap = low;
      }
      const bool rests = std::abs(gap) <= options.max_rest_gap_mm || options.max_rest_gap_mm == 0 || !out.table.found;
      // Free space: where the sensor saw through the model's surface at this pose to
      // something farther, the model is not there.
      const double seen_through =
          fits && rests && options.max_seen_through_share < 1
              ? SeenThroughShare(*model_raycasters[static_cast<std::size_t>(best.model)], best.world_from_object, viewpoint,
                                 scene, options.free_space_mm, options.free_space_margin_mm)
              : 0.0;
      const bool free = seen_through <= options.max_seen_through_share;
      object.recognised = fits && rests && free;
      object.outcome = object.recognised ? "recognised" : !fits ? "poor fit" : !rests ? "not resting" : "in free space";
      char figures[220];
      std::snprintf(figures, sizeof figures, "scene explained %.2f, model explained %.2f, RMS %.2f mm", best.scene,
                    best.model_share, best.rms);
      std::string why;
      if (fits && !rests) {
        char text[120];
        std::snprintf(text, sizeof text, "; its lowest point %.0f mm %s the table (at most %.0f mm)", std::abs(gap),
                      gap > 0 ? "above" : "below", options.max_rest_gap_mm);
        why = text;
      } else if (fits && !free) {
        char text[160];
        std::snprintf(text, sizeof text, "; the sensor sees through %.0f %% of its surface at that pose (at most %.0f %%)",
                      100 * seen_through, 100 * options.max_seen_through_share);
        why = text;
      }
      object.message =
          (object.recognised ? std::string("") : std::string("not recognised (best: ") + object.name + "): ") + figures + why;
      if (!object.recognised) {
        out.objects.push_back(object);
        break;
      }
      // Touching objects: keep the points this model does not explain and go on with them.
      const Rigid3 object_from_world = best.world_from_object.Inverse();
      std::vector<int> rest, mine;
      const std::vector<char> explained =
          WithinDistance(cluster, surfaces[static_cast<std::size_t>(best.model)], object_from_world, options.inlier_mm);
      for (std::size_t i = 0; i < cluster.size(); ++i) (explained[i] ? mine : rest).push_back(static_cast<int>(i));
      object.points = static_cast<int>(mine.size());
      object.cloud = PointCloud();
      for (const int i : mine) object.cloud.points.push_back(cluster.points[static_cast<std::size_t>(i)]);
      object.centroid = object.cloud.Centroid();
      out.objects.push_back(object);
      if (best.scene >= options.touching_scene_share) break;
      // Only the largest piece of what is left goes on (the rest is noise or another cluster's edge).
      PointCloud left;
      for (int i : rest) left.points.push_back(cluster.points[static_cast<std::size_t>(i)]);
      const std::vector<std::vector<int>> pieces = EuclideanClusters(left, options.cluster);
      if (pieces.empty()) break;
      remaining = left.Subset(pieces.front());
    }
  }
  return out;
}

}  // namespace cadinspect
