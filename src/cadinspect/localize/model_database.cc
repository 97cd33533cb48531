#include "cadinspect/localize/model_database.h"

#include <tbb/parallel_for.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "cadinspect/geometry/assembly.h"
#include "cadinspect/geometry/primitives.h"
#include "cadinspect/render/renderer.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/files.h"

namespace cadinspect {
namespace {

constexpr char kMagic[] = "CIMODELDB";
constexpr std::uint32_t kVersion = 1;

std::uint64_t Fnv1a(const char* data, std::size_t size, std::uint64_t h = 1469598103934665603ull) {
  for (std::size_t i = 0; i < size; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// A deterministic uniform in [0, 1) from an index (SplitMix64).
double UnitHash(std::uint64_t i) {
  std::uint64_t z = i * 0x9E3779B97F4A7C15ull + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  return static_cast<double>(z >> 11) * 0x1.0p-53;
}

class Writer {
 public:
  template <typename T>
  void Put(const T& v) {
    bytes_.append(reinterpret_cast<const char*>(&v), sizeof(T));
  }
  void PutString(const std::string& s) {
    Put(static_cast<std::uint32_t>(s.size()));
    bytes_.append(s);
  }
  void PutFloats(const float* data, std::size_t n) { bytes_.append(reinterpret_cast<const char*>(data), 4 * n); }
  void PutCloud(const PointCloud& c) {
    Put(static_cast<std::uint32_t>(c.size()));
    for (std::size_t i = 0; i < c.size(); ++i) {
      PutFloats(c.points[i].data(), 3);
      PutFloats(c.normals[i].data(), 3);
    }
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

class Reader {
 public:
  Reader(const std::string& bytes, std::string file) : bytes_(bytes), file_(std::move(file)) {}
  template <typename T>
  T Get(const std::string& key) {
    Need(sizeof(T), key);
    T v;
    std::memcpy(&v, bytes_.data() + at_, sizeof(T));
    at_ += sizeof(T);
    return v;
  }
  std::uint32_t Count(const std::string& key, std::uint32_t max) {
    const auto n = Get<std::uint32_t>(key);
    if (n > max) throw InputError(file_, key, "expected a count up to " + std::to_string(max) + ", got " + std::to_string(n));
    return n;
  }
  std::string GetString(const std::string& key) {
    const std::uint32_t n = Count(key, 4096);
    Need(n, key);
    std::string s = bytes_.substr(at_, n);
    at_ += n;
    return s;
  }
  void GetFloats(float* out, std::size_t n, const std::string& key) {
    Need(4 * n, key);
    std::memcpy(out, bytes_.data() + at_, 4 * n);
    at_ += 4 * n;
    for (std::size_t i = 0; i < n; ++i)
      if (!std::isfinite(out[i])) throw InputError(file_, key, "expected finite numbers");
  }
  PointCloud GetCloud(const std::string& key) {
    PointCloud c;
    const std::uint32_t n = Count(key + ".points", 50000000);
    Need(24ull * n, key);
    c.points.resize(n);
    c.normals.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      GetFloats(c.points[i].data(), 3, key);
      GetFloats(c.normals[i].data(), 3, key);
    }
    return c;
  }
  std::size_t at() const { return at_; }

 private:
  void Need(std::size_t n, const std::string& key) const {
    if (at_ + n > bytes_.size()) throw InputError(file_, key, "expected more data: the file is truncated");
  }
  const std::string& bytes_;
  std::string file_;
  std::size_t at_ = 0;
};

}  // namespace

void ModelDatabaseOptions::Check() const {
  if (icosphere_subdivisions < 0 || icosphere_subdivisions > 4)
    throw InputError("<options>", "icosphere_subdivisions", "expected 0..4");
  if (!(distance_mm > 0)) throw InputError("<options>", "distance_mm", "expected > 0");
  if (!(voxel_mm > 0 && normal_radius_mm > 0 && fpfh_radius_mm > 0 && surface_spacing_mm > 0))
    throw InputError("<options>", "voxel_mm", "expected positive voxel, radii and spacing");
  if (min_view_points < 3) throw InputError("<options>", "min_view_points", "expected >= 3");
}

Camera DatabaseCamera() { return Camera::Pinhole(512, 424, 365.0, 365.0, 255.5, 211.5); }

std::uint64_t HashMesh(const Mesh& mesh) {
  std::uint64_t h = Fnv1a(reinterpret_cast<const char*>(mesh.vertices().data()), mesh.vertices().size() * sizeof(Eigen::Vector3f));
  return Fnv1a(reinterpret_cast<const char*>(mesh.triangles().data()), mesh.triangles().size() * sizeof(Triangle), h);
}

PointCloud SampleSurface(const Mesh& mesh, double spacing_mm) {
  CADINSPECT_CHECK(spacing_mm > 0) << "spacing must be > 0";
  PointCloud out;
  const double per_point = spacing_mm * spacing_mm;
  double carry = 0;
  std::uint64_t draw = 0;
  for (std::size_t t = 0; t < mesh.triangles().size(); ++t) {
    const Triangle& tri = mesh.triangles()[t];
    const Eigen::Vector3d a = mesh.vertices()[tri[0]].cast<double>(), b = mesh.vertices()[tri[1]].cast<double>(),
                          c = mesh.vertices()[tri[2]].cast<double>();
    const double area = 0.5 * (b - a).cross(c - a).norm();
    carry += area / per_point;
    const Eigen::Vector3f n = mesh.face_normals()[t];
    while (carry >= 1.0) {
      carry -= 1.0;
      double u = UnitHash(draw++), v = UnitHash(draw++);
      if (u + v > 1) u = 1 - u, v = 1 - v;
      out.points.push_back((a + u * (b - a) + v * (c - a)).cast<float>());
      out.normals.push_back(n);
    }
  }
  return out;
}

ModelDatabase BuildModelDatabase(const std::vector<NamedMesh>& models, const ModelDatabaseOptions& options) {
  options.Check();
  ModelDatabase db;
  db.options = options;
  const Mesh sphere = MakeIcosphere(1.0, options.icosphere_subdivisions);
  const Camera camera = DatabaseCamera();
  for (std::size_t m = 0; m < models.size(); ++m) {
    CADINSPECT_CHECK(models[m].mesh) << "model without a mesh";
    const Mesh& mesh = *models[m].mesh;
    DatabaseModel entry;
    entry.name = models[m].name;
    entry.mesh_hash = HashMesh(mesh);
    entry.surface = SampleSurface(mesh, options.surface_spacing_mm);
    for (const Eigen::Vector3f& v : mesh.vertices()) entry.radius_mm = std::max(entry.radius_mm, static_cast<double>(v.norm()));
    db.models.push_back(std::move(entry));
    Assembly alone;
    alone.name = models[m].name;
    Part part;
    part.name = "model";
    part.mesh = models[m].mesh;
    part.mesh_source = "<model>";
    alone.AddPart(part);
    const Raycaster raycaster(alone);
    const Eigen::Vector3d centre = mesh.bounding_box().center();
    std::vector<ModelView> views(sphere.vertices().size());
    std::vector<char> keep(views.size(), 0);
    tbb::parallel_for(std::size_t{0}, views.size(), [&](std::size_t i) {
      const Eigen::Vector3d direction = sphere.vertices()[i].cast<double>().normalized();
      const Eigen::Vector3d eye = centre + options.distance_mm * direction;
      const Eigen::Vector3d up = std::abs(direction.z()) > 0.95 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitZ();
      ModelView view;
      view.model = static_cast<int>(m);
      view.cam_from_model = Rigid3::LookAt(eye, centre, up);
      const cv::Mat depth = Render(raycaster, camera, view.cam_from_model, RenderOptions::DepthOnly()).depth;
      view.cloud = VoxelDownsample(DepthToCloud(depth, camera, view.cam_from_model.Inverse()), options.voxel_mm);
      if (static_cast<int>(view.cloud.size()) < options.min_view_points) return;
      EstimateNormals(&view.cloud, options.normal_radius_mm, eye.cast<float>());
      view.fpfh = ComputeFpfh(view.cloud, options.fpfh_radius_mm);
      view.vfh = ComputeVfh(view.cloud, eye.cast<float>());
      views[i] = std::move(view);
      keep[i] = 1;
    });
    for (std::size_t i = 0; i < views.size(); ++i)
      if (keep[i]) db.views.push_back(std::move(views[i]));
  }
  return db;
}

void WriteModelDatabase(const ModelDatabase& db, const std::filesystem::path& path) {
  Writer w;
  w.bytes().append(kMagic, sizeof(kMagic) - 1);
  w.Put(kVersion);
  const ModelDatabaseOptions& o = db.options;
  w.Put(static_cast<std::int32_t>(o.icosphere_subdivisions));
  for (double v : {o.distance_mm, o.voxel_mm, o.normal_radius_mm, o.fpfh_radius_mm, o.surface_spacing_mm}) w.Put(v);
  w.Put(static_cast<std::int32_t>(o.min_view_points));
  w.Put(static_cast<std::uint32_t>(db.models.size()));
  for (const DatabaseModel& m : db.models) {
    w.PutString(m.name);
    w.Put(m.mesh_hash);
    w.Put(m.radius_mm);
    w.PutCloud(m.surface);
  }
  w.Put(static_cast<std::uint32_t>(db.views.size()));
  for (const ModelView& v : db.views) {
    w.Put(static_cast<std::int32_t>(v.model));
    const Eigen::Matrix4d t = v.cam_from_model.matrix();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) w.Put(t(r, c));
    w.PutCloud(v.cloud);
    for (const Fpfh& f : v.fpfh) w.PutFloats(f.data(), f.size());
    w.PutFloats(v.vfh.data(), v.vfh.size());
  }
  const std::uint64_t sum = Fnv1a(w.bytes().data(), w.bytes().size());
  w.Put(sum);
  WriteFileAtomically(path, w.bytes());
}

ModelDatabase ReadModelDatabase(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(file, "", "expected a readable model database (written by cadinspect locate --database)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  const std::string bytes = buffer.str();
  const std::size_t magic = sizeof(kMagic) - 1;
  if (bytes.size() < magic + 12 || bytes.compare(0, magic, kMagic) != 0)
    throw InputError(file, "", "expected a cadinspect model database (it starts with " + std::string(kMagic) + ")");
  std::uint64_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 8, 8);
  if (Fnv1a(bytes.data(), bytes.size() - 8) != stored)
    throw InputError(file, "checksum", "expected the stored checksum: the file is damaged or truncated");
  const std::string body = bytes.substr(0, bytes.size() - 8);
  Reader r(body, file);
  for (std::size_t i = 0; i < magic; ++i) r.Get<char>("magic");
  const auto version = r.Get<std::uint32_t>("version");
  if (version != kVersion)
    throw InputError(file, "version", "expected version " + std::to_string(kVersion) + ", got " + std::to_string(version));
  ModelDatabase db;
  ModelDatabaseOptions& o = db.options;
  o.icosphere_subdivisions = r.Get<std::int32_t>("options");
  o.distance_mm = r.Get<double>("options");
  o.voxel_mm = r.Get<double>("options");
  o.normal_radius_mm = r.Get<double>("options");
  o.fpfh_radius_mm = r.Get<double>("options");
  o.surface_spacing_mm = r.Get<double>("options");
  o.min_view_points = r.Get<std::int32_t>("options");
  try {
    o.Check();
  } catch (const InputError& e) {
    throw InputError(file, "options", std::string("expected valid build options: ") + e.what());
  }
  const std::uint32_t models = r.Count("models", 10000);
  for (std::uint32_t i = 0; i < models; ++i) {
    const std::string key = "models[" + std::to_string(i) + "]";
    DatabaseModel m;
    m.name = r.GetString(key + ".name");
    m.mesh_hash = r.Get<std::uint64_t>(key + ".mesh_hash");
    m.radius_mm = r.Get<double>(key + ".radius");
    m.surface = r.GetCloud(key + ".surface");
    db.models.push_back(std::move(m));
  }
  const std::uint32_t views = r.Count("views", 1000000);
  for (std::uint32_t i = 0; i < views; ++i) {
    const std::string key = "views[" + std::to_string(i) + "]";
    ModelView v;
    v.model = r.Get<std::int32_t>(key + ".model");
    if (v.model < 0 || v.model >= static_cast<int>(models)) throw InputError(file, key + ".model", "expected a model index");
    Eigen::Matrix3d rotation;
    Eigen::Vector3d translation;
    for (int row = 0; row < 3; ++row) {
      for (int c = 0; c < 3; ++c) rotation(row, c) = r.Get<double>(key + ".pose");
      translation(row) = r.Get<double>(key + ".pose");
    }
    if (!rotation.allFinite() || !translation.allFinite() ||
        (rotation * rotation.transpose() - Eigen::Matrix3d::Identity()).norm() > 1e-6)
      throw InputError(file, key + ".pose", "expected an orthonormal rotation");
    v.cam_from_model = Rigid3::FromNoisyRotation(rotation, translation);
    v.cloud = r.GetCloud(key + ".cloud");
    v.fpfh.resize(v.cloud.size());
    for (Fpfh& f : v.fpfh) r.GetFloats(f.data(), f.size(), key + ".fpfh");
    r.GetFloats(v.vfh.data(), v.vfh.size(), key + ".vfh");
    db.views.push_back(std::move(v));
  }
  if (r.at() != body.size()) throw InputError(file, "", "expected the end of the database after the views");
  return db;
}

void CheckModels(const ModelDatabase& db, const std::vector<NamedMesh>& models, const std::filesystem::path& path) {
  const std::string hint = "; delete it and run cadinspect locate --database again to rebuild it";
  if (db.models.size() != models.size())
    throw InputError(path.string(), "models", "expected " + std::to_string(models.size()) + " models, the database has " +
                                                  std::to_string(db.models.size()) + hint);
  for (std::size_t i = 0; i < models.size(); ++i) {
    const std::string key = "models[" + std::to_string(i) + "]";
    if (db.models[i].name != models[i].name)
      throw InputError(path.string(), key, "expected model \"" + models[i].name + "\", the database has \"" +
                                               db.models[i].name + "\"" + hint);
    if (db.models[i].mesh_hash != HashMesh(*models[i].mesh))
      throw InputError(path.string(), key, "expected the mesh of \"" + models[i].name + "\" it was built from" + hint);
  }
}

}  // namespace cadinspect
