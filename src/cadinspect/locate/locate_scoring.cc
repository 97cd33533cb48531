#include "cadinspect/locate/locate_scoring.h"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "cadinspect/io/json_pose.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/json.h"

namespace cadinspect {

std::vector<LocateTruthObject> ReadLocateTruth(const std::filesystem::path& path) {
  const JsonNode root = JsonNode::Load(path);
  root.ExpectFormat(kLocateTruthFormat);
  const JsonNode objects = root["objects"];
  std::vector<LocateTruthObject> out;
  for (std::size_t i = 0; i < objects.Size(); ++i) {
    const JsonNode object = objects.At(i);
    LocateTruthObject o;
    o.model = object["model"].AsString();
    if (o.model.empty()) object["model"].Fail("expected a model's file or name");
    if (const auto pose = object.Find("cam_from_object"))
      o.sensor_from_object = ParsePose(*pose);
    else if (const auto sensor = object.Find("sensor_from_object"))
      o.sensor_from_object = ParsePose(*sensor);
    else
      object["cam_from_object"].Fail("expected the object's pose in the sensor's frame (16 numbers)");
    out.push_back(o);
  }
  return out;
}

std::string TruthModelName(const std::string& model) {
  const std::filesystem::path path(model);
  return path.has_extension() ? path.stem().string() : path.filename().string();
}

double ModelDiameterMm(const Mesh& mesh) {
  // The farthest pair lies among the extreme vertices along many directions (a golden-
  // spiral set over the sphere): exact for a polytope's corners, within a hair otherwise.
  const auto& vertices = mesh.vertices();
  if (vertices.size() < 2) return 0;
  std::vector<std::size_t> extreme;
  constexpr int kDirections = 256;
  for (int i = 0; i < kDirections; ++i) {
    const double z = 1 - (2 * i + 1) / static_cast<double>(kDirections), r = std::sqrt(1 - z * z);
    const double phi = i * 2.39996322972865332;  // the golden angle
    const Eigen::Vector3f d(static_cast<float>(r * std::cos(phi)), static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
    std::size_t best = 0;
    for (std::size_t v = 1; v < vertices.size(); ++v)
      if (vertices[v].dot(d) > vertices[best].dot(d)) best = v;
    extreme.push_back(best);
  }
  std::sort(extreme.begin(), extreme.end());
  extreme.erase(std::unique(extreme.begin(), extreme.end()), extreme.end());
  double diameter = 0;
  for (std::size_t a = 0; a < extreme.size(); ++a)
    for (std::size_t b = a + 1; b < extreme.size(); ++b)
      diameter = std::max(diameter, static_cast<double>((vertices[extreme[a]] - vertices[extreme[b]]).norm()));
  return diameter;
}

int LocateScore::found() const {
  return static_cast<int>(std::count_if(objects.begin(), objects.end(), [](const ScoredObject& o) { return o.found; }));
}

double AddSDistanceMm(const std::vector<Eigen::Vector3f>& points, const Rigid3& found, const Rigid3& truth) {
  if (points.empty()) return std::numeric_limits<double>::infinity();
  pcl::PointCloud<pcl::PointXYZ>::Ptr at_truth(new pcl::PointCloud<pcl::PointXYZ>);
  for (const Eigen::Vector3f& q : points) {
    const Eigen::Vector3d p = truth * q.cast<double>();
    at_truth->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
  }
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(at_truth);
  std::vector<int> index(1);
  std::vector<float> squared(1);
  double sum = 0;
  for (const Eigen::Vector3f& q : points) {
    const Eigen::Vector3d p = found * q.cast<double>();
    tree.nearestKSearch(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())), 1,
                        index, squared);
    sum += std::sqrt(static_cast<double>(squared[0]));
  }
  return sum / static_cast<double>(points.size());
}

LocateScore ScoreLocate(const std::vector<LocateTruthObject>& truth, const std::vector<LocatedForScoring>& located,
                        const std::vector<NamedMesh>& meshes, const LocateScoreOptions& options) {
  LocateScore score;
  std::vector<char> matched(located.size(), 0);
  for (const LocateTruthObject& t : truth) {
    const std::string name = TruthModelName(t.model);
    const auto mesh = std::find_if(meshes.begin(), meshes.end(), [&](const NamedMesh& m) { return m.name == name; });
    if (mesh == meshes.end()) throw InputError("<truth>", "objects.model", "no model named \"" + name + "\" was given");
    const PointCloud surface = SampleSurface(*mesh->mesh, options.sample_mm);
    ScoredObject o;
    o.model = name;
    o.diameter_mm = ModelDiameterMm(*mesh->mesh);
    o.add_s_mm = std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < located.size(); ++k) {
      if (located[k].model != name) continue;
      const double d = AddSDistanceMm(surface.points, located[k].sensor_from_object, t.sensor_from_object);
      if (d < o.add_s_mm) {
        o.add_s_mm = d;
        o.located = static_cast<int>(k);
      }
    }
    o.found = o.located >= 0 && o.add_s_mm < options.max_add_s_share * o.diameter_mm;
    if (o.found) matched[static_cast<std::size_t>(o.located)] = 1;
    score.objects.push_back(o);
  }
  for (std::size_t k = 0; k < located.size(); ++k)
    if (!matched[k]) {
      ++score.false_recognitions;
      score.false_indices.push_back(static_cast<int>(k));
    }
  return score;
}

}  // namespace cadinspect
