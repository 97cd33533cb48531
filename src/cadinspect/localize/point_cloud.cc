#include "cadinspect/localize/point_cloud.h"

#include <pcl/features/fpfh_omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/features/vfh.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/ia_ransac.h>
#include <pcl/registration/icp.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <tbb/global_control.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include <cmath>
#include <limits>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

using XyzCloud = pcl::PointCloud<pcl::PointXYZ>;
using NormalCloud = pcl::PointCloud<pcl::PointNormal>;

XyzCloud::Ptr ToXyz(const PointCloud& cloud) {
  XyzCloud::Ptr out(new XyzCloud);
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) (*out)[i].getVector3fMap() = cloud.points[i];
  return out;
}

NormalCloud::Ptr ToPointNormal(const PointCloud& cloud) {
  CADINSPECT_CHECK(cloud.has_normals()) << "the cloud needs normals";
  NormalCloud::Ptr out(new NormalCloud);
  out->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    (*out)[i].getVector3fMap() = cloud.points[i];
    (*out)[i].getNormalVector3fMap() = cloud.normals[i];
    (*out)[i].curvature = 0;
  }
  return out;
}

// PCL's OpenMP stages use as many threads as oneTBB may (tbb::global_control), so one
// setting governs both; their per-point results do not depend on it.
unsigned Threads() {
  return static_cast<unsigned>(std::max<std::size_t>(1, tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
}

Rigid3 ToRigid(const Eigen::Matrix4f& m) {
  return Rigid3::FromNoisyRotation(m.topLeftCorner<3, 3>().cast<double>(), m.topRightCorner<3, 1>().cast<double>());
}

Eigen::Matrix4f ToMatrix(const Rigid3& t) { return t.matrix().cast<float>(); }

// FLANN's squared L2 under a type of our own, so that its kd-tree is instantiated here,
// in code built without OpenMP, and not shared with PCL's (see SerialKdTree).
struct SerialL2 : flann::L2_Simple<float> {};

// PCL's kd-tree search with one change: FLANN opens an OpenMP parallel region for each
// query, even for one thread, and PCL queries point by point (ICP, SAC-IA's error metric,
// the fit measures). That region costs about six times the search itself on a small
// tree (3.5 against 0.5 us per query here). This one builds the same FLANN single-index
// kd-tree (leaves of 15 points, exact search) and queries it without. PCL takes it
// wherever it takes its own (it is a pcl::search::KdTree); results are the same.
template <typename PointT>
class SerialKdTree : public pcl::search::KdTree<PointT> {
 public:
  using Ptr = std::shared_ptr<SerialKdTree<PointT>>;
  using Base = pcl::search::KdTree<PointT>;
  using typename Base::IndicesConstPtr;
  using typename Base::PointCloudConstPtr;

  SerialKdTree() : Base(true) {}

  void setInputCloud(const PointCloudConstPtr& cloud, const IndicesConstPtr& indices = IndicesConstPtr()) override {
    this->input_ = cloud;
    this->indices_ = indices;
    // As PCL's: the points of `indices` (all without), less those that are not finite;
    // results are indices into the cloud.
    xyz_.clear();
    cloud_index_.clear();
    const std::size_t n = indices ? indices->size() : cloud->size();
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = indices ? static_cast<std::size_t>((*indices)[k]) : k;
      const PointT& p = (*cloud)[i];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) continue;
      xyz_.insert(xyz_.end(), {p.x, p.y, p.z});
      cloud_index_.push_back(static_cast<pcl::index_t>(i));
    }
    index_.reset();
    if (cloud_index_.empty()) return;
    index_ = std::make_unique<flann::KDTreeSingleIndex<SerialL2>>(flann::Matrix<float>(xyz_.data(), cloud_index_.size(), 3),
                                                                  flann::KDTreeSingleIndexParams(15));
    index_->buildIndex();
  }

  int nearestKSearch(const PointT& point, int k, pcl::Indices& k_indices, std::vector<float>& k_sqr_distances) const override {
    k_indices.clear();
    k_sqr_distances.clear();
    if (!index_ || k <= 0) return 0;
    k = std::min<int>(k, static_cast<int>(cloud_index_.size()));
    float query[3] = {point.x, point.y, point.z};
    std::vector<std::size_t> found(static_cast<std::size_t>(k));
    k_sqr_distances.resize(static_cast<std::size_t>(k));
    flann::Matrix<std::size_t> found_m(found.data(), 1, static_cast<std::size_t>(k));
    flann::Matrix<float> distances_m(k_sqr_distances.data(), 1, static_cast<std::size_t>(k));
    const int n = index_->knnSearch(flann::Matrix<float>(query, 1, 3), found_m, distances_m, static_cast<std::size_t>(k),
                                    SearchParameters());
    for (int i = 0; i < n; ++i) k_indices.push_back(cloud_index_[found[static_cast<std::size_t>(i)]]);
    k_sqr_distances.resize(static_cast<std::size_t>(n));
    return n;
  }

  int radiusSearch(const PointT& point, double radius, pcl::Indices& k_indices, std::vector<float>& k_sqr_distances,
                   unsigned int max_nn = 0) const override {
    k_indices.clear();
    k_sqr_distances.clear();
    if (!index_) return 0;
    float query[3] = {point.x, point.y, point.z};
    std::vector<std::vector<std::size_t>> found(1);
    std::vector<std::vector<float>> distances(1);
    flann::SearchParams params = SearchParameters();
    params.max_neighbors = max_nn > 0 ? static_cast<int>(max_nn) : -1;
    index_->radiusSearch(flann::Matrix<float>(query, 1, 3), found, distances, static_cast<float>(radius * radius), params);
    for (const std::size_t i : found[0]) k_indices.push_back(cloud_index_[i]);
    k_sqr_distances = std::move(distances[0]);
    return static_cast<int>(k_indices.size());
  }

 private:
  static flann::SearchParams SearchParameters() {
    flann::SearchParams params(-1, 0.0f, true);  // exact, sorted by distance
    return params;
  }
  std::vector<float> xyz_;                  // the tree's points, x y z
  std::vector<pcl::index_t> cloud_index_;  // their indices in the cloud
  std::unique_ptr<flann::KDTreeSingleIndex<SerialL2>> index_;
};

}  // namespace

Eigen::Vector3d PointCloud::Centroid() const {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) sum += p.cast<double>();
  return points.empty() ? sum : Eigen::Vector3d(sum / static_cast<double>(points.size()));
}

PointCloud PointCloud::Transformed(const Rigid3& to_from_cloud) const {
  PointCloud out;
  out.points.reserve(points.size());
  for (const Eigen::Vector3f& p : points) out.points.push_back((to_from_cloud * p.cast<double>()).cast<float>());
  if (has_normals())
    for (const Eigen::Vector3f& n : normals) out.normals.push_back(to_from_cloud.Rotate(n.cast<double>()).cast<float>());
  return out;
}

PointCloud PointCloud::Subset(const std::vector<int>& indices) const {
  PointCloud out;
  out.points.reserve(indices.size());
  for (int i : indices) out.points.push_back(points[static_cast<std::size_t>(i)]);
  if (has_normals())
    for (int i : indices) out.normals.push_back(normals[static_cast<std::size_t>(i)]);
  return out;
}

PointCloud ReadPointCloud(const std::filesystem::path& path) {
  if (!std::filesystem::is_regular_file(path)) throw InputError(path.string(), "", "expected a point cloud file (.pcd or .ply)");
  std::string ext = path.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  XyzCloud cloud;
  int rc = -1;
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  if (ext == ".pcd") {
    pcl::PCDReader reader;
    rc = reader.read(path.string(), cloud);
  } else if (ext == ".ply") {
    pcl::PLYReader reader;
    rc = reader.read(path.string(), cloud);
  } else {
    throw InputError(path.string(), "", "expected a .pcd or .ply point cloud");
  }
  if (rc < 0) throw InputError(path.string(), "", "expected a readable " + ext.substr(1) + " point cloud with x, y, z");
  PointCloud out;
  out.points.reserve(cloud.size());
  for (const pcl::PointXYZ& p : cloud)
    if (std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)) out.points.push_back(p.getVector3fMap());
  if (out.empty()) throw InputError(path.string(), "points", "expected at least one finite point");
  return out;
}

void WritePointCloudPcd(const PointCloud& cloud, const std::filesystem::path& path) {
  // PCD v0.7, binary: the header, then x y z float32 per point.
  std::string bytes = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\n"
                      "COUNT 1 1 1\nWIDTH " + std::to_string(cloud.size()) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
                      std::to_string(cloud.size()) + "\nDATA binary\n";
  const std::size_t header = bytes.size();
  bytes.resize(header + 12 * cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) std::memcpy(&bytes[header + 12 * i], cloud.points[i].data(), 12);
  WriteFileAtomically(path, bytes);
}

PointCloud DepthToCloud(const cv::Mat& depth, const Camera& camera, const Rigid3& world_from_cam, int stride) {
  CADINSPECT_CHECK(depth.type() == CV_32F || depth.type() == CV_16U) << "depth must be CV_32F or CV_16U";
  CADINSPECT_CHECK(depth.cols == camera.width() && depth.rows == camera.height()) << "depth and camera sizes differ";
  CADINSPECT_CHECK(stride >= 1) << "stride must be >= 1";
  PointCloud out;
  for (int y = 0; y < depth.rows; y += stride)
    for (int x = 0; x < depth.cols; x += stride) {
      const double z = depth.type() == CV_32F ? depth.at<float>(y, x) : depth.at<std::uint16_t>(y, x);
      if (!(z > 0) || !std::isfinite(z)) continue;
      const Ray3 ray = camera.Unproject(Eigen::Vector2d(x, y));
      // Pinhole rays start at the centre with direction z = 1 in the camera frame.
      const Eigen::Vector3d in_cam = ray.origin + ray.direction * (z / ray.direction.z());
      out.points.push_back((world_from_cam * in_cam).cast<float>());
    }
  return out;
}

PointCloud CropToBox(const PointCloud& cloud, const Eigen::AlignedBox3f& box) {
  std::vector<int> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (box.contains(cloud.points[i])) keep.push_back(static_cast<int>(i));
  return cloud.Subset(keep);
}

PointCloud VoxelDownsample(const PointCloud& cloud, double leaf_mm) {
  CADINSPECT_CHECK(leaf_mm > 0) << "leaf must be > 0";
  if (cloud.empty()) return {};
  // PCL's grid indexes voxels with 32-bit integers and, for a cloud spanning more voxels,
  // returns it unfiltered (a room-sized recorded scene at 3 mm). Its voxels are aligned
  // to absolute multiples of the leaf, so halves split at such a multiple give the same
  // voxels: split along the longest side until each half fits.
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : cloud.points) box.extend(p);
  const Eigen::Array3d cells = (box.max().cast<double>().array() / leaf_mm).floor() - (box.min().cast<double>().array() / leaf_mm).floor() + 1;
  if (cells.prod() > 1e9) {
    int axis = 0;
    cells.maxCoeff(&axis);
    const double split = leaf_mm * std::floor(0.5 * (box.min()[axis] + box.max()[axis]) / leaf_mm);
    std::vector<int> low, high;
    for (std::size_t i = 0; i < cloud.size(); ++i) (cloud.points[i][axis] < split ? low : high).push_back(static_cast<int>(i));
    if (!low.empty() && !high.empty()) {
      PointCloud out = VoxelDownsample(cloud.Subset(low), leaf_mm);
      const PointCloud rest = VoxelDownsample(cloud.Subset(high), leaf_mm);
      out.points.insert(out.points.end(), rest.points.begin(), rest.points.end());
      return out;
    }
  }
  XyzCloud::Ptr xyz = ToXyz(cloud);
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  grid.setInputCloud(xyz);
  const float leaf = static_cast<float>(leaf_mm);
  grid.setLeafSize(leaf, leaf, leaf);
  XyzCloud filtered;
  grid.filter(filtered);
  PointCloud out;
  out.points.reserve(filtered.size());
  for (const pcl::PointXYZ& p : filtered) out.points.push_back(p.getVector3fMap());
  return out;
}

void EstimateNormals(PointCloud* cloud, double radius_mm, const Eigen::Vector3f& viewpoint) {
  CADINSPECT_CHECK(radius_mm > 0) << "radius must be > 0";
  cloud->normals.assign(cloud->size(), Eigen::Vector3f::UnitZ());
  if (cloud->empty()) return;
  XyzCloud::Ptr xyz = ToXyz(*cloud);
  pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> estimation(Threads());
  estimation.setInputCloud(xyz);
  estimation.setSearchMethod(std::make_shared<SerialKdTree<pcl::PointXYZ>>());
  estimation.setRadiusSearch(radius_mm);
  estimation.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  pcl::PointCloud<pcl::Normal> normals;
  estimation.compute(normals);
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    const Eigen::Vector3f n = normals[i].getNormalVector3fMap();
    if (n.allFinite() && n.norm() > 0.5f) {
      cloud->normals[i] = n.normalized();
    } else {
      cloud->normals[i] = (viewpoint - cloud->points[i]).normalized();  // too few neighbours: face the viewer
    }
  }
}

void PlaneOptions::Check() const {
  if (!(distance_mm > 0)) throw InputError("<options>", "plane.distance_mm", "expected > 0");
  if (max_iterations < 1) throw InputError("<options>", "plane.max_iterations", "expected >= 1");
  if (max_ransac_points != 0 && max_ransac_points < 100)
    throw InputError("<options>", "plane.max_ransac_points", "expected 0 (all) or >= 100");
}

PlaneFit FitPlaneRansac(const PointCloud& cloud, const PlaneOptions& options, const Eigen::Vector3d& up) {
  options.Check();
  PlaneFit fit;
  if (cloud.size() < 3) return fit;
  // RANSAC on an even subsample of a large cloud: each hypothesis is counted on every
  // point, and a few thousand points rank the planes as well as all of them.
  const std::size_t stride =
      options.max_ransac_points > 0 && cloud.size() > static_cast<std::size_t>(options.max_ransac_points)
          ? (cloud.size() + options.max_ransac_points - 1) / static_cast<std::size_t>(options.max_ransac_points)
          : 1;
  PointCloud subsample;
  for (std::size_t i = 0; i < cloud.size(); i += stride) subsample.points.push_back(cloud.points[i]);
  XyzCloud::Ptr xyz = ToXyz(stride == 1 ? cloud : subsample);
  pcl::SACSegmentation<pcl::PointXYZ> segmentation;
  segmentation.setOptimizeCoefficients(true);
  segmentation.setModelType(pcl::SACMODEL_PLANE);
  segmentation.setMethodType(pcl::SAC_RANSAC);
  segmentation.setDistanceThreshold(options.distance_mm);
  segmentation.setMaxIterations(options.max_iterations);
  segmentation.setInputCloud(xyz);
  pcl::PointIndices inliers;
  pcl::ModelCoefficients coefficients;
  segmentation.segment(inliers, coefficients);
  if (inliers.indices.empty() || coefficients.values.size() != 4) return fit;
  Eigen::Vector3d n(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  double d = coefficients.values[3];
  const double norm = n.norm();
  if (!(norm > 0)) return fit;
  n /= norm;
  d /= norm;
  if (stride > 1) {
    // The plane refitted (least squares) to every point of the cloud within the distance
    // of the subsample's, as PCL optimises it on its inliers.
    const auto within = [&](const Eigen::Vector3d& normal, double offset) {
      std::vector<int> in;
      for (std::size_t i = 0; i < cloud.size(); ++i)
        if (std::abs(normal.dot(cloud.points[i].cast<double>()) + offset) <= options.distance_mm)
          in.push_back(static_cast<int>(i));
      return in;
    };
    const std::vector<int> near = within(n, d);
    if (near.size() < 3) return fit;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const int i : near) mean += cloud.points[static_cast<std::size_t>(i)].cast<double>();
    mean /= static_cast<double>(near.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const int i : near) {
      const Eigen::Vector3d q = cloud.points[static_cast<std::size_t>(i)].cast<double>() - mean;
      scatter += q * q.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
    Eigen::Vector3d refined = solver.eigenvectors().col(0);
    if (refined.dot(n) < 0) refined = -refined;
    n = refined;
    d = -n.dot(mean);
    inliers.indices.clear();
    for (const int i : within(n, d)) inliers.indices.push_back(i);
  }
  if (n.dot(up) < 0) {
    n = -n;
    d = -d;
  }
  fit.found = true;
  fit.normal = n;
  fit.offset = d;
  fit.inliers.assign(inliers.indices.begin(), inliers.indices.end());
  return fit;
}

PointCloud AbovePlane(const PointCloud& cloud, const PlaneFit& plane, double distance_mm) {
  std::vector<int> keep;
  for (std::size_t i = 0; i < cloud.size(); ++i)
    if (plane.SignedDistance(cloud.points[i]) > distance_mm) keep.push_back(static_cast<int>(i));
  return cloud.Subset(keep);
}

void ClusterOptions::Check() const {
  if (!(tolerance_mm > 0)) throw InputError("<options>", "cluster.tolerance_mm", "expected > 0");
  if (min_points < 1 || max_points < min_points)
    throw InputError("<options>", "cluster.min_points", "expected 1 <= min_points <= max_points");
}

std::vector<std::vector<int>> EuclideanClusters(const PointCloud& cloud, const ClusterOptions& options) {
  options.Check();
  std::vector<std::vector<int>> out;
  if (cloud.empty()) return out;
  XyzCloud::Ptr xyz = ToXyz(cloud);
  const auto tree = std::make_shared<SerialKdTree<pcl::PointXYZ>>();
  tree->setInputCloud(xyz);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> extraction;
  extraction.setClusterTolerance(options.tolerance_mm);
  extraction.setMinClusterSize(options.min_points);
  extraction.setMaxClusterSize(options.max_points);
  extraction.setSearchMethod(tree);
  extraction.setInputCloud(xyz);
  std::vector<pcl::PointIndices> clusters;
  extraction.extract(clusters);
  for (const pcl::PointIndices& c : clusters) {
    std::vector<int> indices(c.indices.begin(), c.indices.end());
    std::sort(indices.begin(), indices.end());
    out.push_back(std::move(indices));
  }
  // Largest first; equal sizes by first index (PCL's order is already this, made explicit).
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return a.size() != b.size() ? a.size() > b.size() : a.front() < b.front();
  });
  return out;
}

std::vector<Fpfh> ComputeFpfh(const PointCloud& cloud, double radius_mm) {
  CADINSPECT_CHECK(radius_mm > 0) << "radius must be > 0";
  std::vector<Fpfh> out(cloud.size());
  if (cloud.empty()) return out;
  NormalCloud::Ptr points = ToPointNormal(cloud);
  pcl::FPFHEstimationOMP<pcl::PointNormal, pcl::PointNormal, pcl::FPFHSignature33> estimation(Threads());
  estimation.setInputCloud(points);
  estimation.setInputNormals(points);
  estimation.setSearchMethod(std::make_shared<SerialKdTree<pcl::PointNormal>>());
  estimation.setRadiusSearch(radius_mm);
  pcl::PointCloud<pcl::FPFHSignature33> features;
  estimation.compute(features);
  for (std::size_t i = 0; i < cloud.size(); ++i)
    for (int k = 0; k < 33; ++k) {
      const float v = features[i].histogram[k];
      out[i][static_cast<std::size_t>(k)] = std::isfinite(v) ? v : 0.0f;
    }
  return out;
}

Vfh ComputeVfh(const PointCloud& cloud, const Eigen::Vector3f& viewpoint) {
  Vfh out{};
  if (cloud.size() < 3) return out;
  NormalCloud::Ptr points = ToPointNormal(cloud);
  pcl::VFHEstimation<pcl::PointNormal, pcl::PointNormal, pcl::VFHSignature308> estimation;
  estimation.setInputCloud(points);
  estimation.setInputNormals(points);
  estimation.setSearchMethod(std::make_shared<SerialKdTree<pcl::PointNormal>>());
  estimation.setViewPoint(viewpoint.x(), viewpoint.y(), viewpoint.z());
  pcl::PointCloud<pcl::VFHSignature308> features;
  estimation.compute(features);
  if (features.empty()) return out;
  for (int k = 0; k < 308; ++k) {
    const float v = features[0].histogram[k];
    out[static_cast<std::size_t>(k)] = std::isfinite(v) ? v : 0.0f;
  }
  return out;
}

double VfhDistance(const Vfh& a, const Vfh& b) {
  double sa = 0, sb = 0;
  for (std::size_t k = 0; k < a.size(); ++k) sa += a[k], sb += b[k];
  if (!(sa > 0) || !(sb > 0)) return std::numeric_limits<double>::infinity();
  double chi2 = 0;
  for (std::size_t k = 0; k < a.size(); ++k) {
    const double x = a[k] / sa, y = b[k] / sb;
    if (x + y > 0) chi2 += (x - y) * (x - y) / (x + y);
  }
  return 0.5 * chi2;
}

void SacIaOptions::Check() const {
  if (!(min_sample_distance_mm >= 0)) throw InputError("<options>", "sac_ia.min_sample_distance_mm", "expected >= 0");
  if (!(max_correspondence_mm > 0)) throw InputError("<options>", "sac_ia.max_correspondence_mm", "expected > 0");
  if (samples < 3) throw InputError("<options>", "sac_ia.samples", "expected >= 3");
  if (correspondence_randomness < 1) throw InputError("<options>", "sac_ia.correspondence_randomness", "expected >= 1");
  if (max_iterations < 1) throw InputError("<options>", "sac_ia.max_iterations", "expected >= 1");
}

struct RegistrationTarget::Impl {
  XyzCloud::Ptr xyz;
  NormalCloud::Ptr with_normals;  // null without normals
  SerialKdTree<pcl::PointXYZ>::Ptr xyz_tree;
  SerialKdTree<pcl::PointNormal>::Ptr normal_tree;
};

RegistrationTarget::RegistrationTarget(PointCloud cloud) : cloud_(std::move(cloud)) {
  auto impl = std::make_shared<Impl>();
  impl->xyz = ToXyz(cloud_);
  impl->xyz_tree = std::make_shared<SerialKdTree<pcl::PointXYZ>>();
  if (!cloud_.empty()) impl->xyz_tree->setInputCloud(impl->xyz);
  if (cloud_.has_normals()) {
    impl->with_normals = ToPointNormal(cloud_);
    impl->normal_tree = std::make_shared<SerialKdTree<pcl::PointNormal>>();
    impl->normal_tree->setInputCloud(impl->with_normals);
  }
  impl_ = std::move(impl);
}

std::vector<char> WithinDistance(const PointCloud& source, const RegistrationTarget& target,
                                 const Rigid3& target_from_source, double max_distance_mm) {
  std::vector<char> out(source.size(), 0);
  if (source.empty() || target.cloud().empty()) return out;
  const auto& tree = *target.impl().xyz_tree;
  pcl::Indices index(1);
  std::vector<float> squared(1);
  for (std::size_t i = 0; i < source.size(); ++i) {
    pcl::PointXYZ q;
    q.getVector3fMap() = (target_from_source * source.points[i].cast<double>()).cast<float>();
    if (!q.getVector3fMap().allFinite()) continue;
    out[i] = tree.nearestKSearch(q, 1, index, squared) > 0 && squared[0] <= max_distance_mm * max_distance_mm;
  }
  return out;
}

std::vector<char> WithinDistance(const PointCloud& source, const PointCloud& target, const Rigid3& target_from_source,
                                 double max_distance_mm) {
  return WithinDistance(source, RegistrationTarget(target), target_from_source, max_distance_mm);
}

Registration MeasureFit(const PointCloud& source, const RegistrationTarget& target, const Rigid3& target_from_source,
                        double max_distance_mm) {
  Registration r;
  r.target_from_source = target_from_source;
  if (source.empty() || target.cloud().empty()) return r;
  const auto& tree = *target.impl().xyz_tree;
  pcl::Indices index(1);
  std::vector<float> squared(1);
  double sum = 0;
  int inliers = 0;
  const double max_squared = max_distance_mm * max_distance_mm;
  for (const Eigen::Vector3f& p : source.points) {
    pcl::PointXYZ q;
    q.getVector3fMap() = (target_from_source * p.cast<double>()).cast<float>();
    if (!q.getVector3fMap().allFinite() || tree.nearestKSearch(q, 1, index, squared) < 1) continue;
    if (squared[0] <= max_squared) {
      sum += squared[0];
      ++inliers;
    }
  }
  r.converged = true;
  r.inlier_fraction = static_cast<double>(inliers) / static_cast<double>(source.size());
  r.rms_mm = inliers > 0 ? std::sqrt(sum / inliers) : std::numeric_limits<double>::infinity();
  return r;
}

Registration MeasureFit(const PointCloud& source, const PointCloud& target, const Rigid3& target_from_source,
                        double max_distance_mm) {
  return MeasureFit(source, RegistrationTarget(target), target_from_source, max_distance_mm);
}

// PCL's SampleConsensusInitialAlignment (the paper's).
static Registration SacIaPcl(const PointCloud& source, const std::vector<Fpfh>& source_fpfh, const PointCloud& target,
                      const std::vector<Fpfh>& target_fpfh, const SacIaOptions& options) {
  Registration r;
  if (source.size() < 3 || target.size() < 3) return r;
  XyzCloud::Ptr src = ToXyz(source), tgt = ToXyz(target);
  pcl::PointCloud<pcl::FPFHSignature33>::Ptr fs(new pcl::PointCloud<pcl::FPFHSignature33>), ft(new pcl::PointCloud<pcl::FPFHSignature33>);
  fs->resize(source.size());
  ft->resize(target.size());
  for (std::size_t i = 0; i < source.size(); ++i) std::copy(source_fpfh[i].begin(), source_fpfh[i].end(), (*fs)[i].histogram);
  for (std::size_t i = 0; i < target.size(); ++i) std::copy(target_fpfh[i].begin(), target_fpfh[i].end(), (*ft)[i].histogram);
  pcl::SampleConsensusInitialAlignment<pcl::PointXYZ, pcl::PointXYZ, pcl::FPFHSignature33> sac;
  sac.setInputSource(src);
  sac.setSourceFeatures(fs);
  sac.setInputTarget(tgt);
  sac.setSearchMethodTarget(std::make_shared<SerialKdTree<pcl::PointXYZ>>());  // its error metric queries point by point
  sac.setTargetFeatures(ft);
  sac.setMinSampleDistance(static_cast<float>(options.min_sample_distance_mm));
  sac.setMaxCorrespondenceDistance(options.max_correspondence_mm * options.max_correspondence_mm);
  sac.setMaximumIterations(options.max_iterations);
  sac.setNumberOfSamples(options.samples);
  sac.setCorrespondenceRandomness(options.correspondence_randomness);
  XyzCloud aligned;
  {
    // SAC-IA samples with rand(): seed it and keep other threads out while it runs.
    static std::mutex rand_lock;
    const std::lock_guard<std::mutex> lock(rand_lock);
    std::srand(static_cast<unsigned>(options.seed * 2654435761u + 1u));
    sac.align(aligned);
  }
  if (!sac.hasConverged() || !sac.getFinalTransformation().allFinite()) return r;
  const Rigid3 t = ToRigid(sac.getFinalTransformation());
  r = MeasureFit(source, target, t, options.max_correspondence_mm);
  return r;
}

namespace {

// SplitMix64: a small, fast generator with a 64-bit state; one per call, so that calls on
// different threads neither share nor lock anything.
struct SplitMix {
  std::uint64_t state;
  std::uint64_t Next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t Below(std::size_t n) { return static_cast<std::size_t>(Next() % n); }
};

// The rigid motion taking `from` onto `to` in the least-squares sense (Kabsch/Umeyama,
// no scale); false when degenerate.
bool RigidFromPairs(const std::vector<Eigen::Vector3d>& from, const std::vector<Eigen::Vector3d>& to, Rigid3* out) {
  const std::size_t n = from.size();
  Eigen::Vector3d mf = Eigen::Vector3d::Zero(), mt = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    mf += from[i];
    mt += to[i];
  }
  mf /= static_cast<double>(n);
  mt /= static_cast<double>(n);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) h += (from[i] - mf) * (to[i] - mt).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (!(svd.singularValues()(1) > 1e-9)) return false;  // collinear
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d rotation = svd.matrixV() * d * svd.matrixU().transpose();
  if (!rotation.allFinite()) return false;
  *out = Rigid3::FromNoisyRotation(rotation, mt - rotation * mf);
  return true;
}

}  // namespace

// SAC-IA (Rusu et al. 2009) as PCL runs it, with a generator of its own: each iteration
// draws `samples` source points at least min_sample_distance_mm apart, gives each one of
// its correspondence_randomness nearest target points in FPFH space at random, takes the
// rigid motion of those pairs, and scores it by the truncated squared distance of every
// moved source point to its nearest target point (min(d^2, t^2) / t^2, t =
// max_correspondence_mm); the lowest score wins. The sum stops as soon as it exceeds the
// best so far (the same winner, sooner).
static Registration SacIaOwn(const PointCloud& source, const std::vector<Fpfh>& source_fpfh, const PointCloud& target,
                      const std::vector<Fpfh>& target_fpfh, const SacIaOptions& options) {
  Registration r;
  const std::size_t n_source = source.size(), n_target = target.size();
  if (n_source < static_cast<std::size_t>(options.samples) || n_target < 3) return r;
  // The target's features in a kd-tree; each source point's nearest ones, on demand.
  constexpr int kBins = 33;
  std::vector<float> features(n_target * kBins);
  for (std::size_t i = 0; i < n_target; ++i) std::copy(target_fpfh[i].begin(), target_fpfh[i].end(), &features[i * kBins]);
  flann::KDTreeSingleIndex<SerialL2> feature_index(flann::Matrix<float>(features.data(), n_target, kBins),
                                                   flann::KDTreeSingleIndexParams(15));
  feature_index.buildIndex();
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(options.correspondence_randomness), n_target);
  std::vector<std::vector<std::size_t>> similar(n_source);
  auto similar_to = [&](std::size_t i) -> const std::vector<std::size_t>& {
    if (similar[i].empty()) {
      std::vector<float> query(source_fpfh[i].begin(), source_fpfh[i].end());
      std::vector<std::size_t> found(k);
      std::vector<float> distances(k);
      flann::Matrix<std::size_t> found_m(found.data(), 1, k);
      flann::Matrix<float> distances_m(distances.data(), 1, k);
      feature_index.knnSearch(flann::Matrix<float>(query.data(), 1, kBins), found_m, distances_m, k,
                              flann::SearchParams(-1, 0.0f, true));
      similar[i] = found;
    }
    return similar[i];
  };
  SerialKdTree<pcl::PointXYZ> tree;
  tree.setInputCloud(ToXyz(target));
  SplitMix random{options.seed * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull};
  const double threshold = options.max_correspondence_mm * options.max_correspondence_mm;
  double best_error = std::numeric_limits<double>::infinity();
  Rigid3 best;
  std::vector<std::size_t> picked;
  std::vector<Eigen::Vector3d> from, to;
  pcl::Indices index(1);
  std::vector<float> squared(1);
  double min_distance = options.min_sample_distance_mm;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    // Samples far enough apart (the spacing halves after 3 n fruitless draws, as PCL's).
    picked.clear();
    std::size_t fruitless = 0;
    while (picked.size() < static_cast<std::size_t>(options.samples)) {
      const std::size_t candidate = random.Below(n_source);
      bool valid = true;
      for (const std::size_t p : picked)
        if (p == candidate || (source.points[p] - source.points[candidate]).norm() < min_distance) {
          valid = false;
          break;
        }
      if (valid) {
        picked.push_back(candidate);
        fruitless = 0;
      } else if (++fruitless >= 3 * n_source) {
        min_distance *= 0.5;
        fruitless = 0;
      }
    }
    from.clear();
    to.clear();
    for (const std::size_t p : picked) {
      const std::vector<std::size_t>& near = similar_to(p);
      from.push_back(source.points[p].cast<double>());
      to.push_back(target.points[near[random.Below(near.size())]].cast<double>());
    }
    Rigid3 motion;
    if (!RigidFromPairs(from, to, &motion)) continue;
    double error = 0;
    for (std::size_t i = 0; i < n_source && error < best_error; ++i) {
      pcl::PointXYZ q;
      q.getVector3fMap() = (motion * source.points[i].cast<double>()).cast<float>();
      tree.nearestKSearch(q, 1, index, squared);
      error += std::min(1.0, static_cast<double>(squared[0]) / threshold);
    }
    if (error < best_error) {
      best_error = error;
      best = motion;
    }
  }
  if (!std::isfinite(best_error)) return r;
  r = MeasureFit(source, target, best, options.max_correspondence_mm);
  return r;
}

Registration SacIa(const PointCloud& source, const std::vector<Fpfh>& source_fpfh, const PointCloud& target,
                   const std::vector<Fpfh>& target_fpfh, const SacIaOptions& options) {
  options.Check();
  CADINSPECT_CHECK(source_fpfh.size() == source.size() && target_fpfh.size() == target.size())
      << "one FPFH per point";
  return options.pcl ? SacIaPcl(source, source_fpfh, target, target_fpfh, options)
                     : SacIaOwn(source, source_fpfh, target, target_fpfh, options);
}

void IcpOptions::Check() const {
  if (max_iterations < 1) throw InputError("<options>", "icp.max_iterations", "expected >= 1");
  if (!(max_correspondence_mm > 0)) throw InputError("<options>", "icp.max_correspondence_mm", "expected > 0");
  if (!(transformation_epsilon >= 0)) throw InputError("<options>", "icp.transformation_epsilon", "expected >= 0");
}

// PCL's IterativeClosestPoint(WithNormals), one iteration a call.
static Registration IcpPcl(const PointCloud& source, const RegistrationTarget& target, const Rigid3& initial,
                    const IcpOptions& options) {
  Registration r;
  r.target_from_source = initial;
  if (source.size() < 3 || target.cloud().size() < 3 || !initial.matrix().allFinite()) return r;
  // One PCL iteration at a time on the kept tree: PCL's linear point-to-plane step can
  // return NaN on a degenerate set of correspondences, and the next iteration would feed
  // NaN points to FLANN. Such a step ends the loop at the last finite pose.
  Eigen::Matrix4f current = ToMatrix(initial);
  bool converged = false;
  const auto run = [&](auto& icp, auto& aligned) {
    icp.setMaxCorrespondenceDistance(options.max_correspondence_mm);
    icp.setMaximumIterations(1);
    for (int it = 0; it < options.max_iterations; ++it) {
      icp.align(aligned, current);
      const Eigen::Matrix4f next = icp.getFinalTransformation();
      if (!next.allFinite() || !icp.hasConverged()) break;
      const double step = (next - current).norm();
      current = next;
      if (step * step < options.transformation_epsilon) {
        converged = true;
        break;
      }
      converged = it + 1 == options.max_iterations;  // ran out of iterations: PCL calls that converged too
    }
  };
  if (options.point_to_plane) {
    CADINSPECT_CHECK(target.impl().with_normals) << "point-to-plane ICP needs target normals";
    NormalCloud::Ptr src = ToPointNormal(source);
    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
    icp.setInputSource(src);
    icp.setInputTarget(target.impl().with_normals);
    icp.setSearchMethodTarget(target.impl().normal_tree, true);
    NormalCloud aligned;
    run(icp, aligned);
  } else {
    XyzCloud::Ptr src = ToXyz(source);
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    icp.setInputSource(src);
    icp.setInputTarget(target.impl().xyz);
    icp.setSearchMethodTarget(target.impl().xyz_tree, true);
    XyzCloud aligned;
    run(icp, aligned);
  }
  r = MeasureFit(source, target, ToRigid(current), options.max_correspondence_mm);
  r.converged = converged;
  return r;
}

// ICP of our own: each iteration pairs every moved source point with its nearest target
// point within max_correspondence_mm and takes the step that minimises the pairs'
// point-to-plane distances (the linearised least squares PCL's point-to-plane estimation
// solves: small rotation angles, then the exact rotation of that vector) or, point to
// point, their distances (Kabsch). It stops when the step's matrix changes by less than
// transformation_epsilon (squared Frobenius norm, as PCL), or when a step is degenerate
// (the last finite pose is kept).
static Registration IcpOwn(const PointCloud& source, const RegistrationTarget& target, const Rigid3& initial,
                    const IcpOptions& options) {
  Registration r;
  r.target_from_source = initial;
  if (source.size() < 3 || target.cloud().size() < 3 || !initial.matrix().allFinite()) return r;
  if (options.point_to_plane) CADINSPECT_CHECK(target.impl().with_normals) << "point-to-plane ICP needs target normals";
  const auto& tree = *target.impl().xyz_tree;
  const PointCloud& to = target.cloud();
  const double max_squared = options.max_correspondence_mm * options.max_correspondence_mm;
  Rigid3 current = initial;
  bool converged = false;
  pcl::Indices index(1);
  std::vector<float> squared(1);
  std::vector<Eigen::Vector3d> from_points, to_points;
  for (int it = 0; it < options.max_iterations; ++it) {
    Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
    from_points.clear();
    to_points.clear();
    int pairs = 0;
    for (const Eigen::Vector3f& p0 : source.points) {
      const Eigen::Vector3d p = current * p0.cast<double>();
      pcl::PointXYZ query;
      query.getVector3fMap() = p.cast<float>();
      if (!query.getVector3fMap().allFinite() || tree.nearestKSearch(query, 1, index, squared) < 1 || squared[0] > max_squared)
        continue;
      const Eigen::Vector3d q = to.points[static_cast<std::size_t>(index[0])].cast<double>();
      ++pairs;
      if (options.point_to_plane) {
        const Eigen::Vector3d n = to.normals[static_cast<std::size_t>(index[0])].cast<double>();
        Eigen::Matrix<double, 6, 1> a;
        a << p.cross(n), n;
        ata += a * a.transpose();
        atb += a * (n.dot(q - p));
      } else {
        from_points.push_back(p);
        to_points.push_back(q);
      }
    }
    if (pairs < 3) break;
    Rigid3 step;
    if (options.point_to_plane) {
      const Eigen::Matrix<double, 6, 1> x = ata.ldlt().solve(atb);
      if (!x.allFinite()) break;
      const Eigen::Vector3d w = x.head<3>();
      const double angle = w.norm();
      const Eigen::Matrix3d rotation =
          angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
      step = Rigid3(rotation, x.tail<3>());
    } else if (!RigidFromPairs(from_points, to_points, &step)) {
      break;
    }
    const Rigid3 next = step * current;
    if (!next.matrix().allFinite()) break;
    const double change = (next.matrix() - current.matrix()).squaredNorm();
    current = next;
    if (change < options.transformation_epsilon) {
      converged = true;
      break;
    }
    converged = it + 1 == options.max_iterations;  // ran out of iterations: PCL calls that converged too
  }
  r = MeasureFit(source, target, current, options.max_correspondence_mm);
  r.converged = converged;
  return r;
}

Registration Icp(const PointCloud& source, const RegistrationTarget& target, const Rigid3& initial,
                 const IcpOptions& options) {
  options.Check();
  return options.pcl ? IcpPcl(source, target, initial, options) : IcpOwn(source, target, initial, options);
}

Registration Icp(const PointCloud& source, const PointCloud& target, const Rigid3& initial, const IcpOptions& options) {
  return Icp(source, RegistrationTarget(target), initial, options);
}

}  // namespace cadinspect
