// Real table-top clouds from PCL's test data (../shared/data/pointclouds, SOURCES.md):
// the detection's stages on data we did not make. The clouds are in metres.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "cadinspect/localize/point_cloud.h"
#include "cadinspect/testing/testing.h"

namespace cadinspect {
namespace {

std::filesystem::path CloudFolder() { return std::filesystem::path(CADINSPECT_SHARED_DIR) / "data" / "pointclouds"; }

PointCloud InMillimetres(const PointCloud& metres) {
  PointCloud out = metres;
  for (Eigen::Vector3f& p : out.points) p *= 1000.0f;
  return out;
}

Eigen::AlignedBox3d Box(const PointCloud& c) {
  Eigen::AlignedBox3d b;
  for (const Eigen::Vector3f& p : c.points) b.extend(p.cast<double>());
  return b;
}

TEST(RealCloudsTest, MugSceneTablePlaneRemovedAndTheMugIsTheLargestCluster) {
  const std::filesystem::path file = CloudFolder() / "table_scene_mug_stereo_textured.pcd";
  if (!std::filesystem::exists(file)) GTEST_SKIP() << "shared data absent: " << file;
  // The working range first (the paper's first step; PCL's own tutorials on this cloud
  // keep z < 1.5 m): the room behind the table is dropped.
  const PointCloud scene = CropToBox(VoxelDownsample(InMillimetres(ReadPointCloud(file)), 3.0),
                                     Eigen::AlignedBox3f(Eigen::Vector3f(-2000, -2000, 0), Eigen::Vector3f(2000, 2000, 1500)));
  PlaneOptions plane_options;
  plane_options.distance_mm = 8;  // stereo depth is noisier than the simulated Kinect
  // The camera looks along +z: the table's normal is turned towards it.
  const PlaneFit table = FitPlaneRansac(scene, plane_options, -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(table.found);
  // The paper crops to the table's bounds; here they come from the plane's own points
  // (their extent in the plane, 1st to 99th percentile) and a 300 mm height: the wall and
  // shelves behind the table are dropped.
  const Eigen::Vector3d n = table.normal;
  const Eigen::Vector3d u = n.unitOrthogonal(), v = n.cross(u);
  std::vector<double> us, vs;
  for (int i : table.inliers) {
    us.push_back(u.dot(scene.points[static_cast<std::size_t>(i)].cast<double>()));
    vs.push_back(v.dot(scene.points[static_cast<std::size_t>(i)].cast<double>()));
  }
  std::sort(us.begin(), us.end());
  std::sort(vs.begin(), vs.end());
  const auto pct = [](const std::vector<double>& x, double q) { return x[static_cast<std::size_t>(q * (x.size() - 1))]; };
  std::vector<int> on_table;
  const PointCloud raised = AbovePlane(scene, table, 10.0);
  for (std::size_t i = 0; i < raised.size(); ++i) {
    const Eigen::Vector3d p = raised.points[i].cast<double>();
    const double pu = u.dot(p), pv = v.dot(p);
    if (pu >= pct(us, 0.01) && pu <= pct(us, 0.99) && pv >= pct(vs, 0.01) && pv <= pct(vs, 0.99) &&
        table.SignedDistance(raised.points[i]) < 300)
      on_table.push_back(static_cast<int>(i));
  }
  const PointCloud above = raised.Subset(on_table);
  ClusterOptions cluster;
  cluster.min_points = 50;
  const auto clusters = EuclideanClusters(above, cluster);
  ASSERT_FALSE(clusters.empty());
  const PointCloud mug = above.Subset(clusters[0]);
  // Its height above the table and its width.
  double height = 0;
  for (const Eigen::Vector3f& p : mug.points) height = std::max(height, table.SignedDistance(p));
  const Eigen::Vector3d size = Box(mug).sizes();
  std::printf("mug scene: %zu points at 3 mm, table %zu (%.0f %%), normal (%.3f %.3f %.3f); %zu clusters above it, "
              "largest %zu points, %.0f mm high, box %.0f x %.0f x %.0f mm; next %zu points\n",
              scene.size(), table.inliers.size(), 100.0 * table.inliers.size() / scene.size(), table.normal.x(),
              table.normal.y(), table.normal.z(), clusters.size(), mug.size(), height, size.x(), size.y(), size.z(),
              clusters.size() > 1 ? clusters[1].size() : 0);
  ::testing::Test::RecordProperty("mug_points", static_cast<int>(mug.size()));
  EXPECT_GT(table.inliers.size(), scene.size() / 3);  // the table is the largest plane
  // A mug: some 8-15 cm high and at most ~15 cm across, much bigger than anything else.
  EXPECT_GT(height, 60.0);
  EXPECT_LT(height, 160.0);
  EXPECT_LT(std::max(size.x(), size.y()), 180.0);
  if (clusters.size() > 1) {
    EXPECT_GT(clusters[0].size(), 3 * clusters[1].size());
  }
}

TEST(RealCloudsTest, MilkCartonModelFoundInItsScene) {
  const std::filesystem::path model_file = CloudFolder() / "milk.pcd";
  const std::filesystem::path scene_file = CloudFolder() / "milk_cartoon_all_small_clorox.pcd";
  if (!std::filesystem::exists(model_file) || !std::filesystem::exists(scene_file))
    GTEST_SKIP() << "shared data absent: " << scene_file;
  PointCloud model = VoxelDownsample(InMillimetres(ReadPointCloud(model_file)), 4.0);
  PointCloud scene = VoxelDownsample(InMillimetres(ReadPointCloud(scene_file)), 4.0);
  const Eigen::Vector3f camera = Eigen::Vector3f::Zero();  // PCL's organised clouds are in the camera frame
  PlaneOptions plane_options;
  plane_options.distance_mm = 8;
  const PlaneFit table = FitPlaneRansac(scene, plane_options, -Eigen::Vector3d::UnitZ());
  ASSERT_TRUE(table.found);
  PointCloud above = AbovePlane(scene, table, 10.0);
  ClusterOptions cluster;
  cluster.min_points = 60;
  const auto clusters = EuclideanClusters(above, cluster);
  ASSERT_FALSE(clusters.empty());
  EstimateNormals(&model, 12.0, model.Centroid().cast<float>() + Eigen::Vector3f(0, 0, -1000));
  const std::vector<Fpfh> model_fpfh = ComputeFpfh(model, 25.0);
  const RegistrationTarget model_target(model);
  int best = -1;
  Registration best_fit;
  for (std::size_t c = 0; c < clusters.size() && c < 6; ++c) {
    PointCloud object = above.Subset(clusters[c]);
    EstimateNormals(&object, 12.0, camera);
    const std::vector<Fpfh> fpfh = ComputeFpfh(object, 25.0);
    SacIaOptions sac;
    sac.max_iterations = 1000;
    sac.min_sample_distance_mm = 20;
    // The cluster (what the camera saw) onto the model: every seen point should lie on it.
    const Registration initial = SacIa(object, fpfh, model, model_fpfh, sac);
    if (!initial.converged) continue;
    IcpOptions icp;
    icp.point_to_plane = false;
    const Registration fit = Icp(object, model_target, initial.target_from_source, icp);
    const Registration scored = MeasureFit(object, model_target, fit.target_from_source, 6.0);
    std::printf("milk scene cluster %zu: %zu points, box %.0f mm: on the model %.2f, RMS %.2f mm\n", c, object.size(),
                Box(object).sizes().norm(), scored.inlier_fraction, scored.rms_mm);
    if (best < 0 || scored.inlier_fraction > best_fit.inlier_fraction) {
      best = static_cast<int>(c);
      best_fit = scored;
    }
  }
  ASSERT_GE(best, 0);
  std::printf("milk carton: cluster %d, %.2f of its points within 6 mm of the model, RMS %.2f mm\n", best,
              best_fit.inlier_fraction, best_fit.rms_mm);
  EXPECT_GT(best_fit.inlier_fraction, 0.8);
  EXPECT_LT(best_fit.rms_mm, 4.0);
}

}  // namespace
}  // namespace cadinspect
