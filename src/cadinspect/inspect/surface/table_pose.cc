#include "cadinspect/inspect/surface/table_pose.h"

#include <Eigen/Dense>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <utility>

#include "cadinspect/util/error.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

struct Pose {
  double x = 0;
  double y = 0;
  double theta = 0;  // radians
};

// The part in the rest frame (table_from_rest applied): vertices, faces, sharp vertices
// and the edges with their faces.
struct Model {
  struct Edge {
    int a = 0, b = 0;      // vertices
    int f0 = -1, f1 = -1;  // faces; f1 = -1 for a boundary edge
  };
  std::vector<Eigen::Vector3d> vertices;
  std::vector<Triangle> triangles;
  std::vector<Eigen::Vector3d> normals;
  std::vector<int> sharp_vertices;
  std::vector<Edge> edges;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
};

Model BuildModel(const Mesh& mesh, const Rigid3& table_from_rest, double sharp_angle_deg) {
  Model model;
  model.vertices.reserve(mesh.vertex_count());
  for (const Eigen::Vector3f& v : mesh.vertices()) {
    model.vertices.push_back(table_from_rest * v.cast<double>());
    model.centroid += model.vertices.back();
  }
  model.centroid /= static_cast<double>(model.vertices.size());
  model.triangles = mesh.triangles();
  for (const Eigen::Vector3f& n : mesh.face_normals()) {
    model.normals.push_back(table_from_rest.Rotate(n.cast<double>()));
  }
  const double cos_sharp = std::cos(sharp_angle_deg * kDegToRad);
  std::vector<std::vector<int>> faces_at(model.vertices.size());
  std::map<std::pair<int, int>, Model::Edge> edges;
  for (int f = 0; f < static_cast<int>(model.triangles.size()); ++f) {
    const Triangle& t = model.triangles[f];
    for (int k = 0; k < 3; ++k) {
      faces_at[t[k]].push_back(f);
      const int a = static_cast<int>(std::min(t[k], t[(k + 1) % 3]));
      const int b = static_cast<int>(std::max(t[k], t[(k + 1) % 3]));
      auto [it, inserted] = edges.try_emplace({a, b});
      Model::Edge& edge = it->second;
      if (inserted) {
        edge.a = a;
        edge.b = b;
        edge.f0 = f;
      } else if (edge.f1 < 0) {
        edge.f1 = f;
      } else {
        edge.f1 = -1;  // non-manifold: treat as a boundary (always a candidate)
      }
    }
  }
  for (const auto& [key, edge] : edges) model.edges.push_back(edge);
  for (int v = 0; v < static_cast<int>(model.vertices.size()); ++v) {
    const std::vector<int>& faces = faces_at[v];
    bool sharp = false;
    for (std::size_t i = 0; i < faces.size() && !sharp; ++i) {
      for (std::size_t j = i + 1; j < faces.size() && !sharp; ++j) {
        sharp = model.normals[faces[i]].dot(model.normals[faces[j]]) < cos_sharp;
      }
    }
    if (sharp) model.sharp_vertices.push_back(v);
  }
  return model;
}

// Projection of rest-frame points at a pose (eq. 3) and its derivatives.
class Projector {
 public:
  Projector(const Camera& camera, const Rigid3& cam_from_table)
      : camera_(camera), cam_from_table_(cam_from_table) {}

  Eigen::Vector3d InTable(const Eigen::Vector3d& rest, const Pose& pose) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    return {c * rest.x() - s * rest.y() + pose.x, s * rest.x() + c * rest.y() + pose.y, rest.z()};
  }
  Eigen::Vector3d RotateNormal(const Eigen::Vector3d& n, const Pose& pose) const {
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    return {c * n.x() - s * n.y(), s * n.x() + c * n.y(), n.z()};
  }

  bool Project(const Eigen::Vector3d& rest, const Pose& pose, Eigen::Vector2d* pixel) const {
    return camera_.Project(cam_from_table_ * InTable(rest, pose), pixel);
  }
  // Pixel and d pixel / d (x, y, theta).
  bool Project(const Eigen::Vector3d& rest, const Pose& pose, Eigen::Vector2d* pixel,
               Eigen::Matrix<double, 2, 3>* jacobian) const {
    const Eigen::Vector3d in_cam = cam_from_table_ * InTable(rest, pose);
    if (!camera_.Project(in_cam, pixel)) return false;
    const double c = std::cos(pose.theta), s = std::sin(pose.theta);
    Eigen::Matrix3d d_table;
    d_table.col(0) = Eigen::Vector3d::UnitX();
    d_table.col(1) = Eigen::Vector3d::UnitY();
    d_table.col(2) = Eigen::Vector3d(-s * rest.x() - c * rest.y(), c * rest.x() - s * rest.y(), 0);
    *jacobian = camera_.ProjectJacobian(in_cam) * cam_from_table_.rotation() * d_table;
    return true;
  }
  // d pixel / d (x, y) at a rest-frame point.
  Eigen::Matrix2d PlaneJacobian(const Eigen::Vector3d& rest, const Pose& pose) const {
    const Eigen::Vector3d in_cam = cam_from_table_ * InTable(rest, pose);
    return camera_.ProjectJacobian(in_cam) * cam_from_table_.rotation().leftCols<2>();
  }
  // Direction of the viewing ray through a table point, table frame.
  Eigen::Vector3d ViewDirection(const Eigen::Vector3d& in_table) const {
    if (camera_.model() == CameraModel::kTelecentric) {
      return cam_from_table_.rotation().transpose() * Eigen::Vector3d::UnitZ();
    }
    const Eigen::Vector3d centre = cam_from_table_.Inverse().translation();
    return in_table - centre;
  }
  const Camera& camera() const { return camera_; }

 private:
  const Camera& camera_;
  Rigid3 cam_from_table_;
};

// The model's projected silhouette at a pose: projected vertices and the filled mask of
// all projected triangles on a canvas around them (not clipped to the image).
struct View {
  bool ok = false;
  std::vector<Eigen::Vector2d> pixels;               // per vertex
  cv::Mat mask;                                      // CV_8U, 255 inside
  Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // pixel of mask(0, 0)

  bool Inside(const Eigen::Vector2d& pixel) const {
    const int col = static_cast<int>(std::lround(pixel.x() - origin.x()));
    const int row = static_cast<int>(std::lround(pixel.y() - origin.y()));
    if (row < 0 || col < 0 || row >= mask.rows || col >= mask.cols) return false;
    return mask.at<std::uint8_t>(row, col) != 0;
  }
  // Fraction of `samples` points on a circle around `pixel` that are inside.
  double RingFraction(const Eigen::Vector2d& pixel, double radius, int samples) const {
    int inside = 0;
    for (int k = 0; k < samples; ++k) {
      const double a = 2.0 * std::numbers::pi * (k + 0.5) / samples;
      if (Inside(pixel + radius * Eigen::Vector2d(std::cos(a), std::sin(a)))) ++inside;
    }
    return static_cast<double>(inside) / samples;
  }
};

View RenderView(const Model& model, const Projector& projector, const Pose& pose, int margin) {
  View view;
  view.pixels.resize(model.vertices.size());
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (std::size_t v = 0; v < model.vertices.size(); ++v) {
    if (!projector.Project(model.vertices[v], pose, &view.pixels[v])) return view;
    if (!view.pixels[v].allFinite()) return view;
    lo = lo.cwiseMin(view.pixels[v]);
    hi = hi.cwiseMax(view.pixels[v]);
  }
  const Camera& camera = projector.camera();
  const double limit = 8.0 * std::max(camera.width(), camera.height());
  if ((hi - lo).maxCoeff() > limit || lo.cwiseAbs().maxCoeff() > 4 * limit) return view;
  view.origin = Eigen::Vector2d(std::floor(lo.x()) - margin, std::floor(lo.y()) - margin);
  const int cols = static_cast<int>(std::ceil(hi.x() - view.origin.x())) + margin + 1;
  const int rows = static_cast<int>(std::ceil(hi.y() - view.origin.y())) + margin + 1;
  view.mask = cv::Mat::zeros(rows, cols, CV_8U);
  constexpr int kShift = 3;
  constexpr double kScale = 1 << kShift;
  cv::Point corners[3];
  for (const Triangle& t : model.triangles) {
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector2d p = (view.pixels[t[k]] - view.origin) * kScale;
      corners[k] =
          cv::Point(static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y())));
    }
    cv::fillConvexPoly(view.mask, corners, 3, cv::Scalar(255), cv::LINE_8, kShift);
  }
  view.ok = true;
  return view;
}

struct ModelCorner {
  int vertex = 0;
  Eigen::Vector2d pixel;
};

// Sharp vertices on the projected outline at a turn of at least min_turn_deg.
std::vector<ModelCorner> ModelCorners(const Model& model, const View& view,
                                      const TablePoseOptions& options) {
  std::vector<ModelCorner> corners;
  for (int v : model.sharp_vertices) {
    const Eigen::Vector2d& p = view.pixels[v];
    const double f = view.RingFraction(p, options.turn_radius_px, 72);
    if (f <= 0.0 || f >= 1.0) continue;
    if (std::abs(180.0 - 360.0 * f) < options.min_turn_deg) continue;
    bool duplicate = false;
    for (const ModelCorner& c : corners) duplicate = duplicate || (c.pixel - p).norm() < 1.0;
    if (!duplicate) corners.push_back({v, p});
  }
  return corners;
}

struct Match {
  int image = 0;   // index into the detected corners
  int vertex = 0;  // model vertex
};

std::vector<Match> MatchCorners(const std::vector<Eigen::Vector2d>& image,
                                const std::vector<ModelCorner>& model, double gate) {
  std::vector<Match> matches;
  if (image.empty() || model.empty()) return matches;
  const double gate2 = gate * gate;
  std::vector<int> nearest_image(model.size(), -1);
  for (std::size_t k = 0; k < model.size(); ++k) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < image.size(); ++j) {
      const double d2 = (image[j] - model[k].pixel).squaredNorm();
      if (d2 < best) {
        best = d2;
        nearest_image[k] = static_cast<int>(j);
      }
    }
  }
  for (std::size_t j = 0; j < image.size(); ++j) {
    double best = std::numeric_limits<double>::infinity();
    int nearest = -1;
    for (std::size_t k = 0; k < model.size(); ++k) {
      const double d2 = (image[j] - model[k].pixel).squaredNorm();
      if (d2 < best) {
        best = d2;
        nearest = static_cast<int>(k);
      }
    }
    if (nearest >= 0 && best < gate2 && nearest_image[nearest] == static_cast<int>(j)) {
      matches.push_back({static_cast<int>(j), model[nearest].vertex});
    }
  }
  return matches;
}

// Symmetric nearest-neighbour cost truncated at the gate: compares starts.
double TruncatedCost(const std::vector<Eigen::Vector2d>& image,
                     const std::vector<ModelCorner>& model, double gate) {
  if (image.empty() || model.empty()) return std::numeric_limits<double>::infinity();
  const double gate2 = gate * gate;
  double sum = 0;
  for (const Eigen::Vector2d& p : image) {
    double best = gate2;
    for (const ModelCorner& c : model) best = std::min(best, (p - c.pixel).squaredNorm());
    sum += best;
  }
  for (const ModelCorner& c : model) {
    double best = gate2;
    for (const Eigen::Vector2d& p : image) best = std::min(best, (p - c.pixel).squaredNorm());
    sum += best;
  }
  return sum / static_cast<double>(image.size() + model.size());
}

// Sum of squared corner residuals of fixed matches at a pose; infinity when a point
// does not project.
double MatchCost(const Model& model, const Projector& projector, const Pose& pose,
                 const std::vector<Eigen::Vector2d>& image, const std::vector<Match>& matches) {
  double sum = 0;
  Eigen::Vector2d q;
  for (const Match& m : matches) {
    if (!projector.Project(model.vertices[m.vertex], pose, &q)) {
      return std::numeric_limits<double>::infinity();
    }
    sum += (q - image[m.image]).squaredNorm();
  }
  return sum;
}

Pose Step(const Pose& pose, const Eigen::Vector3d& delta) {
  return {pose.x + delta.x(), pose.y + delta.y(), pose.theta + delta.z()};
}

bool SmallStep(const Eigen::Vector3d& delta) {
  return std::abs(delta.x()) < 1e-6 && std::abs(delta.y()) < 1e-6 && std::abs(delta.z()) < 1e-8;
}

// One Levenberg-Marquardt step on fixed residuals (cost(pose) evaluates them):
// damping adapts; returns false when no damped step lowers the cost.
template <typename CostFn>
bool DampedStep(const Eigen::Matrix3d& jtj, const Eigen::Vector3d& jtr, double cost,
                const CostFn& cost_at, double* lambda, Pose* pose, Eigen::Vector3d* step) {
  for (int attempt = 0; attempt < 12; ++attempt) {
    Eigen::Matrix3d a = jtj;
    for (int k = 0; k < 3; ++k) a(k, k) += *lambda * std::max(jtj(k, k), 1e-12);
    const Eigen::Vector3d delta = a.ldlt().solve(-jtr);
    if (!delta.allFinite()) return false;
    const Pose candidate = Step(*pose, delta);
    const double new_cost = cost_at(candidate);
    if (new_cost <= cost) {
      *pose = candidate;
      *step = delta;
      *lambda = std::max(*lambda * 0.1, 1e-9);
      return true;
    }
    *lambda *= 10.0;
    if (SmallStep(delta)) {
      *step = delta;
      return false;
    }
  }
  return false;
}

struct CornerFit {
  bool ok = false;
  Pose pose;
  int iterations = 0;
  double score = std::numeric_limits<double>::infinity();  // TruncatedCost at the end
  std::vector<Match> matches;
  double mean_sq = 0;  // E of eq. 2 over the matches at the end
};

int Margin(const TablePoseOptions& options) {
  return static_cast<int>(std::ceil(options.turn_radius_px)) + 4;
}

// Minimises eq. 2 from `start`, re-associating every iteration.
CornerFit FitCorners(const Model& model, const Projector& projector, const Pose& start,
                     const std::vector<Eigen::Vector2d>& image, const TablePoseOptions& options) {
  CornerFit fit;
  fit.pose = start;
  const int margin = Margin(options);
  double lambda = 1e-3;
  std::vector<Match> previous;
  for (int it = 0; it < options.max_iterations; ++it) {
    const View view = RenderView(model, projector, fit.pose, margin);
    if (!view.ok) return fit;
    const std::vector<Match> matches =
        MatchCorners(image, ModelCorners(model, view, options), options.match_gate_px);
    if (static_cast<int>(matches.size()) < 2) return fit;
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    double cost = 0;
    for (const Match& m : matches) {
      Eigen::Vector2d q;
      Eigen::Matrix<double, 2, 3> j;
      if (!projector.Project(model.vertices[m.vertex], fit.pose, &q, &j)) return fit;
      const Eigen::Vector2d r = q - image[m.image];
      jtj += j.transpose() * j;
      jtr += j.transpose() * r;
      cost += r.squaredNorm();
    }
    ++fit.iterations;
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    const bool moved = DampedStep(
        jtj, jtr, cost,
        [&](const Pose& p) { return MatchCost(model, projector, p, image, matches); }, &lambda,
        &fit.pose, &step);
    const bool same = [&] {
      if (matches.size() != previous.size()) return false;
      for (std::size_t k = 0; k < matches.size(); ++k) {
        if (matches[k].image != previous[k].image || matches[k].vertex != previous[k].vertex) {
          return false;
        }
      }
      return true;
    }();
    previous = matches;
    if ((!moved || SmallStep(step)) && same) break;
  }
  const View view = RenderView(model, projector, fit.pose, margin);
  if (!view.ok) return fit;
  const std::vector<ModelCorner> corners = ModelCorners(model, view, options);
  fit.matches = MatchCorners(image, corners, options.match_gate_px);
  if (static_cast<int>(fit.matches.size()) < 2) return fit;
  fit.mean_sq = MatchCost(model, projector, fit.pose, image, fit.matches) /
                static_cast<double>(fit.matches.size());
  fit.score = TruncatedCost(image, corners, options.match_gate_px);
  fit.ok = true;
  return fit;
}

// Sets (x, y) so that the projected model silhouette's centroid falls on `target`.
bool AlignCentroid(const Model& model, const Projector& projector, const Eigen::Vector2d& target,
                   const TablePoseOptions& options, Pose* pose) {
  for (int it = 0; it < 3; ++it) {
    const View view = RenderView(model, projector, *pose, Margin(options));
    if (!view.ok) return false;
    const cv::Moments m = cv::moments(view.mask, true);
    if (m.m00 <= 0) return false;
    const Eigen::Vector2d centroid = view.origin + Eigen::Vector2d(m.m10 / m.m00, m.m01 / m.m00);
    const Eigen::Matrix2d j = projector.PlaneJacobian(model.centroid, *pose);
    if (std::abs(j.determinant()) < 1e-9 * j.squaredNorm()) return false;
    const Eigen::Vector2d delta = j.inverse() * (target - centroid);
    if (!delta.allFinite()) return false;
    pose->x += delta.x();
    pose->y += delta.y();
    if (delta.norm() < 1e-4) break;
  }
  return true;
}

// Signed distance to the silhouette's outline, pixels: negative inside, zero halfway
// between an inside and an outside pixel centre.
cv::Mat SignedDistance(const cv::Mat& silhouette) {
  cv::Mat inside, outside, outside_mask;
  cv::distanceTransform(silhouette, inside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::bitwise_not(silhouette, outside_mask);
  cv::distanceTransform(outside_mask, outside, cv::DIST_L2, cv::DIST_MASK_PRECISE);
  cv::Mat sdf(silhouette.size(), CV_32F);
  for (int r = 0; r < sdf.rows; ++r) {
    const std::uint8_t* s = silhouette.ptr<std::uint8_t>(r);
    const float* in = inside.ptr<float>(r);
    const float* out = outside.ptr<float>(r);
    float* d = sdf.ptr<float>(r);
    for (int c = 0; c < sdf.cols; ++c) d[c] = s[c] ? -(in[c] - 0.5f) : (out[c] - 0.5f);
  }
  return sdf;
}

// Bilinear value and gradient of a CV_32F image at a pixel; false outside.
bool SampleBilinear(const cv::Mat& image, const Eigen::Vector2d& p, double* value,
                    Eigen::Vector2d* gradient) {
  if (!(p.x() >= 0 && p.y() >= 0 && p.x() <= image.cols - 1 && p.y() <= image.rows - 1)) {
    return false;
  }
  const int c0 = std::min(static_cast<int>(p.x()), image.cols - 2);
  const int r0 = std::min(static_cast<int>(p.y()), image.rows - 2);
  const double fx = p.x() - c0, fy = p.y() - r0;
  const double v00 = image.at<float>(r0, c0), v01 = image.at<float>(r0, c0 + 1);
  const double v10 = image.at<float>(r0 + 1, c0), v11 = image.at<float>(r0 + 1, c0 + 1);
  *value = (1 - fy) * ((1 - fx) * v00 + fx * v01) + fy * ((1 - fx) * v10 + fx * v11);
  *gradient = Eigen::Vector2d((1 - fy) * (v01 - v00) + fy * (v11 - v10),
                              (1 - fx) * (v10 - v00) + fx * (v11 - v01));
  return true;
}

// Points on the mesh edges that lie on the model's projected outline at a pose.
std::vector<Eigen::Vector3d> OutlinePoints(const Model& model, const Projector& projector,
                                           const View& view, const Pose& pose,
                                           const TablePoseOptions& options) {
  std::vector<Eigen::Vector3d> points;
  const Camera& camera = projector.camera();
  const double margin = options.border_margin_px;
  for (const Model::Edge& edge : model.edges) {
    const Eigen::Vector3d& a = model.vertices[edge.a];
    const Eigen::Vector3d& b = model.vertices[edge.b];
    if (edge.f1 >= 0) {
      const Eigen::Vector3d view_dir =
          projector.ViewDirection(projector.InTable(0.5 * (a + b), pose));
      const double s0 = projector.RotateNormal(model.normals[edge.f0], pose).dot(view_dir);
      const double s1 = projector.RotateNormal(model.normals[edge.f1], pose).dot(view_dir);
      if (s0 * s1 > 0) continue;  // not a contour generator
    }
    const double length = (view.pixels[edge.b] - view.pixels[edge.a]).norm();
    const int n = std::max(1, static_cast<int>(std::ceil(length / options.outline_step_px)));
    for (int k = 0; k < n; ++k) {
      const double t = (k + 0.5) / n;
      const Eigen::Vector2d p = (1 - t) * view.pixels[edge.a] + t * view.pixels[edge.b];
      if (p.x() < margin || p.y() < margin || p.x() > camera.width() - 1 - margin ||
          p.y() > camera.height() - 1 - margin) {
        continue;
      }
      const double f = view.RingFraction(p, 2.0, 16);
      if (f <= 0.0 || f >= 1.0) continue;
      points.push_back((1 - t) * a + t * b);
    }
  }
  return points;
}

struct OutlineFit {
  bool ok = false;
  Pose pose;
  int iterations = 0;
  int points = 0;
  double rms = 0;
};

OutlineFit FitOutline(const Model& model, const Projector& projector, const Pose& start,
                      const cv::Mat& sdf, const TablePoseOptions& options) {
  OutlineFit fit;
  fit.pose = start;
  const int margin = Margin(options);
  double lambda = 1e-4;
  const double gate = options.outline_gate_px;
  // Residuals of fixed points at a pose: their count and sum of squares (points that
  // leave the image or the gate count at the gate).
  auto cost_at = [&](const std::vector<Eigen::Vector3d>& points, const Pose& pose) {
    double sum = 0;
    Eigen::Vector2d q, g;
    double r;
    for (const Eigen::Vector3d& x : points) {
      if (!projector.Project(x, pose, &q) || !SampleBilinear(sdf, q, &r, &g) ||
          std::abs(r) > gate) {
        sum += gate * gate;
      } else {
        sum += r * r;
      }
    }
    return sum;
  };
  for (int it = 0; it <= options.outline_iterations; ++it) {
    const View view = RenderView(model, projector, fit.pose, margin);
    if (!view.ok) return fit;
    std::vector<Eigen::Vector3d> all = OutlinePoints(model, projector, view, fit.pose, options);
    std::vector<Eigen::Vector3d> points;
    Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
    Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
    double cost = 0;
    for (const Eigen::Vector3d& x : all) {
      Eigen::Vector2d q, g;
      Eigen::Matrix<double, 2, 3> jq;
      double r;
      if (!projector.Project(x, fit.pose, &q, &jq) || !SampleBilinear(sdf, q, &r, &g)) continue;
      if (std::abs(r) > gate) continue;
      const Eigen::RowVector3d j = g.transpose() * jq;
      jtj += j.transpose() * j;
      jtr += j.transpose() * r;
      cost += r * r;
      points.push_back(x);
    }
    fit.points = static_cast<int>(points.size());
    if (fit.points < 10) return fit;
    fit.rms = std::sqrt(cost / fit.points);
    if (it == options.outline_iterations) break;  // the last pass only measures
    ++fit.iterations;
    Eigen::Vector3d step = Eigen::Vector3d::Zero();
    const bool moved = DampedStep(
        jtj, jtr, cost, [&](const Pose& p) { return cost_at(points, p); }, &lambda, &fit.pose,
        &step);
    if (!moved || SmallStep(step)) {
      // Measure once more at the final pose.
      const View last = RenderView(model, projector, fit.pose, margin);
      if (!last.ok) return fit;
      const std::vector<Eigen::Vector3d> final_points =
          OutlinePoints(model, projector, last, fit.pose, options);
      double sum = 0;
      int count = 0;
      for (const Eigen::Vector3d& x : final_points) {
        Eigen::Vector2d q, g;
        double r;
        if (!projector.Project(x, fit.pose, &q) || !SampleBilinear(sdf, q, &r, &g)) continue;
        if (std::abs(r) > gate) continue;
        sum += r * r;
        ++count;
      }
      if (count < 10) return fit;
      fit.points = count;
      fit.rms = std::sqrt(sum / count);
      break;
    }
  }
  fit.ok = true;
  return fit;
}

TablePoseResult NotFound(TablePoseResult result, std::string why) {
  result.found = false;
  result.why = std::move(why);
  return result;
}

std::string Str(double value) {
  std::ostringstream out;
  out.precision(3);
  out << value;
  return out.str();
}

}  // namespace

void TablePoseOptions::Check() const {
  auto finite_positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (threshold < -1 || threshold > 254) {
    throw InputError("<options>", "threshold", "expected -1 (Otsu) or a grey level 0..254");
  }
  if (!(std::isfinite(min_contrast) && min_contrast >= 0)) {
    throw InputError("<options>", "min_contrast", "expected a finite value >= 0");
  }
  if (morphology_radius_px < 0 || morphology_radius_px > 50) {
    throw InputError("<options>", "morphology_radius_px", "expected 0..50");
  }
  if (!(std::isfinite(min_silhouette_area_px) && min_silhouette_area_px >= 1)) {
    throw InputError("<options>", "min_silhouette_area_px", "expected a finite value >= 1");
  }
  if (!(max_silhouette_fraction > 0 && max_silhouette_fraction <= 1)) {
    throw InputError("<options>", "max_silhouette_fraction", "expected a value in (0, 1]");
  }
  if (border_margin_px < 0) throw InputError("<options>", "border_margin_px", "expected >= 0");
  if (max_corners < 2) throw InputError("<options>", "max_corners", "expected >= 2");
  if (!(corner_quality > 0 && corner_quality < 1)) {
    throw InputError("<options>", "corner_quality", "expected a value in (0, 1)");
  }
  if (!(std::isfinite(corner_min_distance_px) && corner_min_distance_px >= 0)) {
    throw InputError("<options>", "corner_min_distance_px", "expected a finite value >= 0");
  }
  if (harris_block_size < 3 || harris_block_size % 2 == 0 || harris_block_size > 31) {
    throw InputError("<options>", "harris_block_size", "expected an odd value 3..31");
  }
  if (!(harris_k > 0 && harris_k < 0.25)) {
    throw InputError("<options>", "harris_k", "expected a value in (0, 0.25)");
  }
  if (!(std::isfinite(corner_blur_sigma_px) && corner_blur_sigma_px >= 0 &&
        corner_blur_sigma_px <= 20)) {
    throw InputError("<options>", "corner_blur_sigma_px", "expected a value in [0, 20]");
  }
  if (subpix_half_window_px < 0 || subpix_half_window_px > 30) {
    throw InputError("<options>", "subpix_half_window_px", "expected 0..30");
  }
  if (!(sharp_angle_deg > 0 && sharp_angle_deg < 180)) {
    throw InputError("<options>", "sharp_angle_deg", "expected a value in (0, 180)");
  }
  if (!(turn_radius_px >= 1 && turn_radius_px <= 50)) {
    throw InputError("<options>", "turn_radius_px", "expected a value in [1, 50]");
  }
  if (!(min_turn_deg > 0 && min_turn_deg < 180)) {
    throw InputError("<options>", "min_turn_deg", "expected a value in (0, 180)");
  }
  if (!finite_positive(match_gate_px)) {
    throw InputError("<options>", "match_gate_px", "expected a finite value > 0");
  }
  if (max_iterations < 1) throw InputError("<options>", "max_iterations", "expected >= 1");
  if (!(std::isfinite(scan_range_deg) && scan_range_deg >= 0 && scan_range_deg <= 180)) {
    throw InputError("<options>", "scan_range_deg", "expected a value in [0, 180]");
  }
  if (!finite_positive(scan_step_deg)) {
    throw InputError("<options>", "scan_step_deg", "expected a finite value > 0");
  }
  if (scan_range_deg / scan_step_deg > 360) {
    throw InputError("<options>", "scan_step_deg", "expected at most 360 steps per side");
  }
  if (min_matched_corners < 2) {
    throw InputError("<options>", "min_matched_corners", "expected >= 2");
  }
  if (!finite_positive(outline_step_px)) {
    throw InputError("<options>", "outline_step_px", "expected a finite value > 0");
  }
  if (!finite_positive(outline_gate_px)) {
    throw InputError("<options>", "outline_gate_px", "expected a finite value > 0");
  }
  if (outline_iterations < 1) {
    throw InputError("<options>", "outline_iterations", "expected >= 1");
  }
  if (!finite_positive(max_corner_median_px)) {
    throw InputError("<options>", "max_corner_median_px", "expected a finite value > 0");
  }
  if (!finite_positive(max_outline_rms_px)) {
    throw InputError("<options>", "max_outline_rms_px", "expected a finite value > 0");
  }
}

Rigid3 TableFromPart(double x_mm, double y_mm, double theta_deg, const Rigid3& table_from_rest) {
  const Rigid3 table_from_placed =
      Rigid3(Rigid3::AxisAngle(Eigen::Vector3d::UnitZ(), theta_deg * kDegToRad).rotation(),
             Eigen::Vector3d(x_mm, y_mm, 0.0));
  return table_from_placed * table_from_rest;
}

TablePoseResult EstimateTablePose(const cv::Mat& image, const Mesh& part, const Camera& camera,
                                  const Rigid3& cam_from_table, const Rigid3& table_from_rest,
                                  double x0_mm, double y0_mm, double theta0_deg,
                                  const TablePoseOptions& options) {
  options.Check();
  if (!camera.valid()) throw InputError("<camera>", "", "expected a valid camera");
  if (part.empty()) throw InputError("<part>", "", "expected a non-empty mesh");
  if (image.empty()) throw InputError("<image>", "", "expected a non-empty image");
  if (image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3 && image.channels() != 4)) {
    throw InputError("<image>", "type", "expected an 8-bit grey or colour image");
  }
  if (image.cols != camera.width() || image.rows != camera.height()) {
    throw InputError("<image>", "size",
                     "expected the camera's size " + std::to_string(camera.width()) + "x" +
                         std::to_string(camera.height()));
  }
  if (!(std::isfinite(x0_mm) && std::isfinite(y0_mm) && std::isfinite(theta0_deg))) {
    throw InputError("<guess>", "x0_mm/y0_mm/theta0_deg", "expected finite values");
  }

  TablePoseResult result;
  result.x_mm = x0_mm;
  result.y_mm = y0_mm;
  result.theta_deg = theta0_deg;
  result.table_from_part = TableFromPart(x0_mm, y0_mm, theta0_deg, table_from_rest);

  // Binarise.
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    grey = image;
  }
  cv::Mat binary;
  if (options.threshold < 0) {
    cv::threshold(grey, binary, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  } else {
    cv::threshold(grey, binary, options.threshold, 255, cv::THRESH_BINARY);
  }
  const int bright = cv::countNonZero(binary);
  if (bright == 0 || bright == static_cast<int>(binary.total())) {
    return NotFound(result, "no part: the binarised image is uniform");
  }
  cv::Mat dark;
  cv::bitwise_not(binary, dark);
  const double contrast = cv::mean(grey, binary)[0] - cv::mean(grey, dark)[0];
  if (contrast < options.min_contrast) {
    return NotFound(result, "no part: part and table grey differ by " + Str(contrast) +
                                " < min_contrast " + Str(options.min_contrast));
  }

  // Denoise: closing then opening.
  if (options.morphology_radius_px > 0) {
    const int size = 2 * options.morphology_radius_px + 1;
    const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(size, size));
    cv::morphologyEx(binary, binary, cv::MORPH_CLOSE, kernel);
    cv::morphologyEx(binary, binary, cv::MORPH_OPEN, kernel);
  }

  // Blob analysis: the largest outer contour, filled (holes filled).
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(binary, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  int largest = -1;
  double largest_area = 0;
  for (int k = 0; k < static_cast<int>(contours.size()); ++k) {
    const double area = cv::contourArea(contours[k]);
    if (area > largest_area) {
      largest_area = area;
      largest = k;
    }
  }
  if (largest < 0) return NotFound(result, "no part: no blob after denoising");
  cv::Mat silhouette = cv::Mat::zeros(grey.size(), CV_8U);
  cv::drawContours(silhouette, contours, largest, cv::Scalar(255), cv::FILLED);
  result.silhouette_area_px = cv::countNonZero(silhouette);
  if (result.silhouette_area_px < options.min_silhouette_area_px) {
    return NotFound(result, "no part: the largest blob has " + Str(result.silhouette_area_px) +
                                " px < min_silhouette_area_px");
  }
  if (result.silhouette_area_px > options.max_silhouette_fraction * silhouette.total()) {
    return NotFound(result, "no part: the largest blob covers " +
                                Str(result.silhouette_area_px / silhouette.total() * 100) +
                                " % of the image > max_silhouette_fraction");
  }

  // Corners p_i: Harris on the blurred silhouette, refined to sub-pixel.
  cv::Mat smooth;
  silhouette.convertTo(smooth, CV_32F, 1.0 / 255.0);
  if (options.corner_blur_sigma_px > 0) {
    cv::GaussianBlur(smooth, smooth, cv::Size(0, 0), options.corner_blur_sigma_px);
  }
  std::vector<cv::Point2f> found_corners;
  cv::goodFeaturesToTrack(smooth, found_corners, options.max_corners, options.corner_quality,
                          options.corner_min_distance_px, cv::noArray(), options.harris_block_size,
                          true, options.harris_k);
  if (!found_corners.empty() && options.subpix_half_window_px > 0) {
    cv::cornerSubPix(smooth, found_corners,
                     cv::Size(options.subpix_half_window_px, options.subpix_half_window_px),
                     cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-3));
  }
  const double margin = options.border_margin_px;
  for (const cv::Point2f& c : found_corners) {
    if (c.x < margin || c.y < margin || c.x > grey.cols - 1 - margin ||
        c.y > grey.rows - 1 - margin) {
      continue;
    }
    result.corners_px.emplace_back(c.x, c.y);
  }
  result.image_corners = static_cast<int>(result.corners_px.size());
  if (result.image_corners < options.min_matched_corners) {
    return NotFound(result,
                    "only " + std::to_string(result.image_corners) + " corners on the silhouette");
  }

  // Coarse start: theta offsets, centroids aligned, eq. 2 minimised; the lowest cost wins.
  const Model model = BuildModel(part, table_from_rest, options.sharp_angle_deg);
  if (model.sharp_vertices.empty()) return NotFound(result, "the part mesh has no sharp vertex");
  const Projector projector(camera, cam_from_table);
  const cv::Moments moments = cv::moments(silhouette, true);
  const Eigen::Vector2d image_centroid(moments.m10 / moments.m00, moments.m01 / moments.m00);
  const int steps =
      static_cast<int>(std::floor(options.scan_range_deg / options.scan_step_deg + 1e-9));
  CornerFit best;
  for (int k = 0; k <= 2 * steps; ++k) {
    // 0, +1, -1, +2, -2, ... steps: ties keep the offset closer to the guess.
    const int signed_step = (k % 2 == 1) ? (k + 1) / 2 : -(k / 2);
    Pose start{x0_mm, y0_mm, (theta0_deg + signed_step * options.scan_step_deg) * kDegToRad};
    if (!AlignCentroid(model, projector, image_centroid, options, &start)) continue;
    CornerFit fit = FitCorners(model, projector, start, result.corners_px, options);
    if (fit.ok && fit.score < best.score) best = std::move(fit);
  }
  if (!best.ok) {
    return NotFound(result, "no start matched at least 2 model corners");
  }
  Pose pose = best.pose;
  result.iterations = best.iterations;

  // Outline refinement.
  if (options.refine_outline) {
    const cv::Mat sdf = SignedDistance(silhouette);
    const OutlineFit outline = FitOutline(model, projector, pose, sdf, options);
    result.outline_iterations = outline.iterations;
    result.outline_points = outline.points;
    result.outline_rms_px = outline.rms;
    if (!outline.ok) {
      return NotFound(result, "too few model outline points near the image outline");
    }
    pose = outline.pose;
  }

  result.x_mm = pose.x;
  result.y_mm = pose.y;
  result.theta_deg = pose.theta / kDegToRad;
  result.table_from_part =
      TableFromPart(result.x_mm, result.y_mm, result.theta_deg, table_from_rest);

  // Eq. 2 at the final pose.
  const View view = RenderView(model, projector, pose, Margin(options));
  if (!view.ok) return NotFound(result, "the final pose does not project");
  const std::vector<Match> matches =
      MatchCorners(result.corners_px, ModelCorners(model, view, options), options.match_gate_px);
  result.matched_corners = static_cast<int>(matches.size());
  if (!matches.empty()) {
    result.rms_px = std::sqrt(MatchCost(model, projector, pose, result.corners_px, matches) /
                              static_cast<double>(matches.size()));
  }
  if (result.matched_corners < options.min_matched_corners) {
    return NotFound(result, "only " + std::to_string(result.matched_corners) +
                                " corners matched at the final pose");
  }
  if (options.refine_outline && result.outline_rms_px > options.max_outline_rms_px) {
    return NotFound(
        result, "poor outline fit: rms " + Str(result.outline_rms_px) + " px > max_outline_rms_px");
  }
  // The median corner distance, so that one corner matched to the wrong model corner
  // does not refuse a good pose.
  {
    std::vector<double> distances;
    Eigen::Vector2d q;
    for (const Match& m : matches) {
      if (projector.Project(model.vertices[m.vertex], pose, &q)) distances.push_back((q - result.corners_px[m.image]).norm());
    }
    result.median_corner_px = Median(distances);
  }
  if (!(result.median_corner_px <= options.max_corner_median_px)) {
    return NotFound(result, "poor corner fit (eq. 2): median corner distance " + Str(result.median_corner_px) +
                                " px > max_corner_median_px");
  }
  result.found = true;
  return result;
}

}  // namespace cadinspect
