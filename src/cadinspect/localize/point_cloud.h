// Point clouds for locating parts with a 3D camera (paper 001 §3.1), on PCL. The clouds
// at this interface are plain arrays (PCL stays inside the .cc files, so its templates
// are compiled once); the stages are the paper's:
//   depth image -> points in the world (the depth camera's calibrated pose) -> crop to
//   the table's bounds -> RANSAC plane (eq. 2-4) -> drop its inliers and what lies below
//   -> Euclidean clusters (region growing on distance), small ones dropped
// and the descriptors and registrations of §3.1.4: FPFH (local), VFH (global), SAC-IA
// on FPFH, ICP.
//
// Determinism: PCL's SAC-IA draws its samples with the C library's rand(); SacIa seeds it
// with the options' seed and holds a process-wide lock while it runs, so its answer is
// the same for a seed whatever the thread count. The other stages have no randomness
// (RANSAC plane: PCL's fixed-seed generator).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <vector>

#include "cadinspect/camera/camera.h"
#include "cadinspect/geometry/rigid3.h"

namespace cadinspect {

struct PointCloud {
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;  // empty, or one unit normal per point

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool has_normals() const { return !points.empty() && normals.size() == points.size(); }
  Eigen::Vector3d Centroid() const;
  PointCloud Transformed(const Rigid3& to_from_cloud) const;
  PointCloud Subset(const std::vector<int>& indices) const;
};

// Reads a PCD (any PCL encoding) or PLY point cloud (x, y, z; NaN points dropped).
// InputError(path, ...) when it cannot be read or holds no point.
PointCloud ReadPointCloud(const std::filesystem::path& path);
// Writes a binary PCD (atomically).
void WritePointCloudPcd(const PointCloud& cloud, const std::filesystem::path& path);

// The points of a depth image (CV_32F or CV_16U, mm along the optical axis, 0 = none)
// in the world frame; every `stride`-th pixel in x and y.
PointCloud DepthToCloud(const cv::Mat& depth, const Camera& camera, const Rigid3& world_from_cam, int stride = 1);

PointCloud CropToBox(const PointCloud& cloud, const Eigen::AlignedBox3f& box);
PointCloud VoxelDownsample(const PointCloud& cloud, double leaf_mm);
// Normals from the neighbours within radius_mm, turned towards `viewpoint`.
void EstimateNormals(PointCloud* cloud, double radius_mm, const Eigen::Vector3f& viewpoint);

struct PlaneOptions {
  double distance_mm = 6.0;   // Δ of eq. 4: inlier distance
  int max_iterations = 1000;  // RANSAC iterations
  int max_ransac_points = 8000;  // a larger cloud's RANSAC runs on an even subsample this large, the plane then refitted to all (0: all)
  void Check() const;
};

struct PlaneFit {
  bool found = false;
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit, towards `up`
  double offset = 0;                                   // normal . p + offset = 0 on the plane
  std::vector<int> inliers;
  double SignedDistance(const Eigen::Vector3f& p) const { return normal.dot(p.cast<double>()) + offset; }
};

// The dominant plane (PCL's SACSegmentation, RANSAC), its normal turned towards `up`.
PlaneFit FitPlaneRansac(const PointCloud& cloud, const PlaneOptions& options,
                        const Eigen::Vector3d& up = Eigen::Vector3d::UnitZ());
// The points more than distance_mm above the plane (its inliers and what lies below dropped).
PointCloud AbovePlane(const PointCloud& cloud, const PlaneFit& plane, double distance_mm);

struct ClusterOptions {
  double tolerance_mm = 12.0; // points nearer than this are in one cluster (4 Kinect pixels at 1 m: bridges lost pixels)
  int min_points = 80;        // smaller clusters are noise
  int max_points = 10000000;
  void Check() const;
};
// Euclidean clusters (pcl::EuclideanClusterExtraction), largest first.
std::vector<std::vector<int>> EuclideanClusters(const PointCloud& cloud, const ClusterOptions& options);

using Fpfh = std::array<float, 33>;
using Vfh = std::array<float, 308>;
// One FPFH per point (the cloud needs normals); NaN-free (empty neighbourhoods give zeros).
std::vector<Fpfh> ComputeFpfh(const PointCloud& cloud, double radius_mm);
// The cloud's VFH seen from `viewpoint` (the cloud needs normals).
Vfh ComputeVfh(const PointCloud& cloud, const Eigen::Vector3f& viewpoint);
// Distance between two VFH (chi-squared over the normalised histograms).
double VfhDistance(const Vfh& a, const Vfh& b);

struct Registration {
  bool converged = false;
  Rigid3 target_from_source;
  double rms_mm = 0;          // of the source points that have a target point within max_correspondence_mm
  double inlier_fraction = 0; // those points / all source points
};

struct SacIaOptions {
  double min_sample_distance_mm = 15;
  double max_correspondence_mm = 10;
  int samples = 3;
  int correspondence_randomness = 5;  // k nearest features to draw from
  int max_iterations = 500;
  std::uint64_t seed = 1;
  // PCL's SampleConsensusInitialAlignment (the paper's); it draws with rand(), so its
  // calls take turns under a process-wide lock. false: the same algorithm with a
  // generator per call (no lock: calls run in parallel, each the same at any thread
  // count), its error sum cut short once above the best.
  bool pcl = false;
  void Check() const;
};
// Initial alignment of source onto target by FPFH correspondences (SAC-IA).
Registration SacIa(const PointCloud& source, const std::vector<Fpfh>& source_fpfh, const PointCloud& target,
                   const std::vector<Fpfh>& target_fpfh, const SacIaOptions& options);

// A cloud prepared once for use as a registration target: its k-d trees are built here
// and kept (PCL's ICP would rebuild them on every call).
class RegistrationTarget {
 public:
  explicit RegistrationTarget(PointCloud cloud);
  const PointCloud& cloud() const { return cloud_; }
  struct Impl;
  const Impl& impl() const { return *impl_; }

 private:
  PointCloud cloud_;
  std::shared_ptr<const Impl> impl_;
};

struct IcpOptions {
  int max_iterations = 60;
  double max_correspondence_mm = 8;
  bool point_to_plane = true;        // both clouds need normals
  double transformation_epsilon = 1e-8;
  // PCL's IterativeClosestPoint(WithNormals), one iteration a call (it rebuilds its
  // correspondence estimation each time); false: the same iteration of our own on the
  // kept tree, without that setup (docs/LOCATING.md).
  bool pcl = false;
  void Check() const;
};
// ICP from an initial target_from_source.
Registration Icp(const PointCloud& source, const PointCloud& target, const Rigid3& initial_target_from_source,
                 const IcpOptions& options);

Registration Icp(const PointCloud& source, const RegistrationTarget& target, const Rigid3& initial_target_from_source,
                 const IcpOptions& options);

// Per source point (placed by target_from_source): is a target point within max_distance_mm?
std::vector<char> WithinDistance(const PointCloud& source, const PointCloud& target, const Rigid3& target_from_source,
                                 double max_distance_mm);
std::vector<char> WithinDistance(const PointCloud& source, const RegistrationTarget& target,
                                 const Rigid3& target_from_source, double max_distance_mm);

// How well `source`, placed by target_from_source, lies on `target`: RMS distance and
// share of source points within max_distance_mm of a target point.
Registration MeasureFit(const PointCloud& source, const PointCloud& target, const Rigid3& target_from_source,
                        double max_distance_mm);
Registration MeasureFit(const PointCloud& source, const RegistrationTarget& target, const Rigid3& target_from_source,
                        double max_distance_mm);

}  // namespace cadinspect
