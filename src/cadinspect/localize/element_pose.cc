#include "cadinspect/localize/element_pose.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <numbers>
#include <tuple>
#include <unordered_map>

#include "cadinspect/localize/tukey_system.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"
#include "cadinspect/util/rounding.h"
#include "cadinspect/util/statistics.h"

namespace cadinspect {
namespace {

constexpr double kDegree = std::numbers::pi / 180.0;

// The considered edgelets of one view at one placement, in the part frame.
struct ViewSamples {
  std::vector<Eigen::Vector3d> point_in_part;
  std::vector<Eigen::Vector3d> direction_in_part;
};

double Units(const ElementPoseContext& context) {
  return UnitsPerEdgelet(context.view_edgelets.spacing_px, context.evidence);
}

// Projected, filtered edgelets of the element at a placement in one view.
struct ViewProjection {
  std::vector<Edgelet> edgelets;
  std::vector<ProjectedEdgelet> projected;
  std::vector<EdgeletStatus> status;
};

// keep: which of the view's edgelets to project (all when empty).
ViewProjection ProjectAt(const ElementPoseContext& context, const ElementPoseView& view, const Rigid3& world_from_part,
                         double parasitic_search_px, const std::function<bool(const Edgelet&)>& keep = {}) {
  ViewProjection out;
  out.edgelets = SelectViewEdgelets(*context.model, *context.mesh, world_from_part, *view.camera, view.cam_from_world,
                                    context.view_edgelets);
  if (keep) std::erase_if(out.edgelets, [&](const Edgelet& e) { return !keep(e); });
  out.projected = ProjectEdgelets(out.edgelets, world_from_part, *view.camera, view.cam_from_world, context.filter);
  const Rigid3 moved_from_nominal = world_from_part * context.nominal_world_from_part.Inverse();
  out.status = FilterEdgeletsAtPose(*context.raycaster, *view.camera, view.cam_from_world, context.part,
                                    moved_from_nominal, out.projected, parasitic_search_px, context.filter, view.context);
  return out;
}

ViewSamples SamplesAt(const ElementPoseContext& context, const ElementPoseView& view, const Rigid3& world_from_part,
                      double parasitic_search_px, int max_samples) {
  const ViewProjection p = ProjectAt(context, view, world_from_part, parasitic_search_px);
  ViewSamples all;
  for (std::size_t i = 0; i < p.edgelets.size(); ++i) {
    if (p.status[i] != EdgeletStatus::kConsidered) continue;
    all.point_in_part.push_back(p.edgelets[i].point.cast<double>());
    all.direction_in_part.push_back(p.edgelets[i].direction.cast<double>());
  }
  const std::size_t n = all.point_in_part.size(), m = static_cast<std::size_t>(max_samples);
  if (n <= m) return all;
  ViewSamples thinned;
  for (std::size_t i = 0; i < m; ++i) {
    thinned.point_in_part.push_back(all.point_in_part[i * n / m]);
    thinned.direction_in_part.push_back(all.direction_in_part[i * n / m]);
  }
  return thinned;
}

// Magnitude of the gradient along the normal at a sub-pixel position (bilinear).
double AlongNormal(const GradientEvidence& e, const Eigen::Vector2d& q, const Eigen::Vector2d& normal) {
  const int width = e.width(), height = e.height();
  const double x = std::clamp(q.x(), 0.0, width - 1.001), y = std::clamp(q.y(), 0.0, height - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  auto bilinear = [&](const cv::Mat& m) {
    return (1 - fy) * ((1 - fx) * m.at<float>(y0, x0) + fx * m.at<float>(y0, x0 + 1)) +
           fy * ((1 - fx) * m.at<float>(y0 + 1, x0) + fx * m.at<float>(y0 + 1, x0 + 1));
  };
  return std::abs(bilinear(e.gx) * normal.x() + bilinear(e.gy) * normal.y());
}

// A placement moved by a twist xi = (t, w) about the world point `centre`:
// x' = R(w) (x - c) + c + t.
Rigid3 MoveAbout(const Rigid3& world_from_part, const Eigen::Matrix<double, 6, 1>& xi, const Eigen::Vector3d& centre) {
  const Eigen::Vector3d w = xi.tail<3>();
  const double angle = w.norm();
  const Rigid3 turn = angle > 1e-12 ? Rigid3::AxisAngle(w / angle, angle) : Rigid3();
  return Rigid3::Translation(centre + xi.head<3>()) * turn * Rigid3::Translation(-centre) * world_from_part;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

struct FitResult {
  Rigid3 world_from_part;
  bool ok = false;
  double scale_px = 0;
  double median_px = 0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
};

FitResult Fit(const ElementPoseContext& context, const std::vector<ElementPoseView>& views, const Rigid3& start,
              const ElementPoseOptions& options) {
  FitResult fit;
  Rigid3 pose = start;
  const Eigen::Vector3d centre_in_part = context.mesh->bounding_box().center();
  const double cos_tol = std::cos(options.orientation_tolerance_deg * kDegree);
  std::vector<ViewSamples> samples(views.size());
  auto refresh = [&]() {
    for (std::size_t v = 0; v < views.size(); ++v)
      samples[v] = SamplesAt(context, views[v], pose, options.final_search_px, options.max_edgelets_per_view);
  };
  refresh();
  std::vector<double> residuals;
  std::vector<Eigen::Matrix<double, 1, 6>> rows;
  for (int iteration = 0; iteration < options.iterations; ++iteration) {
    if (iteration > 0 && iteration == options.wide_iterations) refresh();  // visibility at the moved placement
    const double search = iteration < options.wide_iterations ? options.search_px : options.final_search_px;
    const Eigen::Vector3d centre = pose * centre_in_part;
    residuals.clear();
    rows.clear();
    for (std::size_t v = 0; v < views.size(); ++v) {
      const Camera& camera = *views[v].camera;
      const GradientEvidence& evidence = *views[v].evidence;
      const Rigid3& cam_from_world = views[v].cam_from_world;
      const ViewSamples& s = samples[v];
      for (std::size_t i = 0; i < s.point_in_part.size(); ++i) {
        const Eigen::Vector3d x = pose * s.point_in_part[i];
        const Eigen::Vector3d d = pose.Rotate(s.direction_in_part[i]);
        const Eigen::Vector3d p_cam = cam_from_world * x;
        Eigen::Vector2d pixel, a, b;
        if (!camera.Project(p_cam, &pixel) || !camera.Project(cam_from_world * (x - 0.05 * d), &a) ||
            !camera.Project(cam_from_world * (x + 0.05 * d), &b))
          continue;
        if (!camera.IsInside(pixel, 1.0) || (b - a).norm() < 1e-9) continue;
        const Eigen::Vector2d u = (b - a).normalized();
        const Eigen::Vector2d normal(-u.y(), u.x());
        const double k = SupportOffset(evidence, pixel, normal, search, cos_tol);
        if (std::isnan(k)) continue;
        double offset = k;
        const double g0 = AlongNormal(evidence, pixel + (k - 1) * normal, normal);
        const double g1 = AlongNormal(evidence, pixel + k * normal, normal);
        const double g2 = AlongNormal(evidence, pixel + (k + 1) * normal, normal);
        const double curvature = g0 - 2 * g1 + g2;
        if (curvature < 0 && g1 >= g0 && g1 >= g2) offset += std::clamp(0.5 * (g0 - g2) / curvature, -0.5, 0.5);
        Eigen::Matrix<double, 3, 6> dx;
        dx.leftCols<3>() = Eigen::Matrix3d::Identity();
        dx.rightCols<3>() = -Skew(x - centre);
        residuals.push_back(-offset);
        rows.push_back(normal.transpose() * camera.ProjectJacobian(p_cam) * cam_from_world.rotation() * dx);
      }
    }
    if (static_cast<int>(residuals.size()) < options.min_edgelets) return fit;
    TukeySystem system = BuildTukeySystem(residuals, rows, options.min_scale_px);
    fit.median_px = system.median_abs;
    const double scale = system.scale;
    Eigen::Matrix<double, 6, 6>& h = system.h;
    const Eigen::Matrix<double, 6, 1>& g = system.g;
    const int inliers = system.inliers;
    if (inliers < options.min_edgelets) return fit;
    fit.scale_px = scale;
    fit.information = h;
    h.diagonal().array() += 1e-6 * h.trace() / 6.0 + 1e-12;
    const Eigen::Matrix<double, 6, 1> xi = -h.ldlt().solve(g);
    if (!xi.allFinite()) return fit;
    const Rigid3 before = pose;
    pose = MoveAbout(pose, xi, centre);
    if (options.bound_mm > 0 || options.bound_deg > 0) {
      // Back inside the bounds: the start's centre and rotation, moved by the clamped
      // translation and rotation from the start.
      const Eigen::Vector3d start_centre = start * centre_in_part;
      Eigen::Vector3d t = pose * centre_in_part - start_centre;
      Eigen::AngleAxisd turn(pose.rotation() * start.rotation().transpose());
      if (options.bound_mm > 0 && t.norm() > options.bound_mm) t *= options.bound_mm / t.norm();
      if (options.bound_deg > 0 && turn.angle() > options.bound_deg * kDegree) turn.angle() = options.bound_deg * kDegree;
      Eigen::Matrix<double, 6, 1> clamped;
      clamped.head<3>() = t;
      clamped.tail<3>() = turn.angle() * turn.axis();
      pose = MoveAbout(start, clamped, start_centre);
    }
    // Converged when the placement stops moving (a bounded fit pressed against its bound
    // keeps asking for the same step, which the bound takes back).
    if ((pose * centre_in_part - before * centre_in_part).norm() < 1e-3 && pose.RotationAngleTo(before) < 1e-5) break;
  }
  fit.world_from_part = pose;
  fit.ok = true;
  return fit;
}

// Mean distance from each edge point at `a` to the nearest edge point at `b` (ADD-S).
double SymmetricDistance(const EdgeletModel& model, const Rigid3& a, const Rigid3& b) {
  std::vector<Eigen::Vector3d> points;
  const std::size_t n = model.static_edgelets.size(), m = std::min<std::size_t>(n, 600);
  for (std::size_t i = 0; i < m; ++i) points.push_back(model.static_edgelets[i * n / m].point.cast<double>());
  if (points.empty()) return 0;
  std::vector<Eigen::Vector3d> pa, pb;
  for (const auto& p : points) {
    pa.push_back(a * p);
    pb.push_back(b * p);
  }
  // The nearest point by a sweep along x: `pb` sorted by x, searched outwards from p's x
  // until the x gap alone exceeds the best distance (the same minimum as a full scan).
  std::sort(pb.begin(), pb.end(), [](const Eigen::Vector3d& u, const Eigen::Vector3d& v) { return u.x() < v.x(); });
  double sum = 0;
  for (const auto& p : pa) {
    double best = std::numeric_limits<double>::infinity();
    const auto start = std::lower_bound(pb.begin(), pb.end(), p.x(),
                                        [](const Eigen::Vector3d& q, double x) { return q.x() < x; });
    for (auto q = start; q != pb.end(); ++q) {
      const double dx = q->x() - p.x();
      if (dx * dx >= best) break;
      best = std::min(best, (p - *q).squaredNorm());
    }
    for (auto q = start; q != pb.begin();) {
      --q;
      const double dx = p.x() - q->x();
      if (dx * dx >= best) break;
      best = std::min(best, (p - *q).squaredNorm());
    }
    sum += std::sqrt(best);
  }
  return sum / static_cast<double>(pa.size());
}

}  // namespace

void ElementPoseOptions::Check() const {
  if (iterations < 1 || iterations > 200) throw InputError("<options>", "element_pose.iterations", "expected 1..200");
  if (wide_iterations < 0 || wide_iterations > iterations)
    throw InputError("<options>", "element_pose.wide_iterations", "expected 0..iterations");
  if (!(search_px >= 1 && final_search_px >= 1)) throw InputError("<options>", "element_pose.search_px", "expected >= 1 px");
  if (!(orientation_tolerance_deg > 0 && orientation_tolerance_deg < 90))
    throw InputError("<options>", "element_pose.orientation_tolerance_deg", "expected 0 < angle < 90");
  if (!(min_scale_px > 0)) throw InputError("<options>", "element_pose.min_scale_px", "expected > 0");
  if (min_edgelets < 6) throw InputError("<options>", "element_pose.min_edgelets", "expected >= 6");
  for (double t : start_turns_deg)
    if (!(t > 0 && t <= 180)) throw InputError("<options>", "element_pose.start_turns_deg", "expected each in (0, 180]");
  for (double s : start_shifts_mm)
    if (!(s > 0)) throw InputError("<options>", "element_pose.start_shifts_mm", "expected each > 0");
  if (!(max_translation_mm > 0)) throw InputError("<options>", "element_pose.max_translation_mm", "expected > 0");
  if (!(bound_mm >= 0 && bound_deg >= 0 && bound_deg <= 180))
    throw InputError("<options>", "element_pose.bound_mm", "expected bounds >= 0 (degrees <= 180)");
  if (max_edgelets_per_view < 10) throw InputError("<options>", "element_pose.max_edgelets_per_view", "expected >= 10");
}

namespace {

// An edgelet's side of the element's box along one of its axes.
bool InHalf(const Edgelet& e, const Eigen::Vector3f& centre, int axis, int side) {
  return (e.point[axis] > centre[axis]) == (side == 1);
}

}  // namespace

SupportCount PoolCounts(const std::vector<SupportCount>& counts) {
  SupportCount pooled;
  double chance = 0;
  for (const SupportCount& k : counts) {
    pooled.tested += k.tested;
    pooled.supported += k.supported;
    chance += k.chance * k.tested;
  }
  pooled.chance = pooled.tested > 0 ? chance / pooled.tested : 1.0;
  return pooled;
}

std::array<SupportCount, 8> PoolOctantsOverViews(const std::vector<std::array<SupportCount, 8>>& views) {
  std::array<SupportCount, 8> pooled{};
  std::vector<SupportCount> cell_views(views.size());
  for (int cell = 0; cell < 8; ++cell) {
    for (std::size_t v = 0; v < views.size(); ++v) cell_views[v] = views[v][cell];
    pooled[cell] = PoolCounts(cell_views);
  }
  return pooled;
}

PlacementSupport SupportAtPlacement(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                    const Rigid3& world_from_part, std::array<SupportCount, 8>* octants) {
  PlacementSupport support;
  double chance_weighted = 0;
  std::vector<std::array<SupportCount, 8>> view_octants;
  const Eigen::Vector3f centre = context.mesh->bounding_box().center().cast<float>();
  for (const ElementPoseView& view : views) {
    const ViewProjection p = ProjectAt(context, view, world_from_part, context.evidence.search_px);
    std::vector<std::uint8_t> use(p.projected.size());
    for (std::size_t i = 0; i < use.size(); ++i) use[i] = p.status[i] == EdgeletStatus::kConsidered;
    const std::vector<EdgeletSupport> each = SupportOfEdgelets(*view.evidence, p.projected, use, context.evidence);
    const SupportCount count = PoolSupport(each, use, context.evidence);
    support.tested += count.tested;
    support.supported += count.supported;
    chance_weighted += count.chance * count.tested;
    if (octants) view_octants.push_back(PoolByOctant(p.edgelets, use, each, centre, context.evidence));
  }
  support.chance = support.tested > 0 ? chance_weighted / support.tested : 1.0;
  support.log10_nfa =
      Log10Nfa(support.tested, support.supported, support.chance, Units(context), context.tests);
  if (octants) *octants = PoolOctantsOverViews(view_octants);
  return support;
}

std::array<SupportCount, 8> SupportByOctant(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                            const Rigid3& world_from_part, int half_axis, int half_side) {
  CADINSPECT_CHECK(half_axis >= -1 && half_axis < 3 && (half_side == 0 || half_side == 1))
      << "a box half: axis 0..2 (or -1: the whole box), side 0 or 1";
  std::vector<std::array<SupportCount, 8>> view_octants;
  const Eigen::Vector3f centre = context.mesh->bounding_box().center().cast<float>();
  std::function<bool(const Edgelet&)> in_half;
  if (half_axis >= 0) in_half = [&](const Edgelet& e) { return InHalf(e, centre, half_axis, half_side); };
  for (const ElementPoseView& view : views) {
    const ViewProjection p = ProjectAt(context, view, world_from_part, context.evidence.search_px, in_half);
    std::vector<std::uint8_t> use(p.projected.size());
    for (std::size_t i = 0; i < use.size(); ++i) use[i] = p.status[i] == EdgeletStatus::kConsidered;
    const std::vector<EdgeletSupport> each = SupportOfEdgelets(*view.evidence, p.projected, use, context.evidence);
    view_octants.push_back(PoolByOctant(p.edgelets, use, each, centre, context.evidence, half_axis, half_side));
  }
  return PoolOctantsOverViews(view_octants);
}

std::array<SupportCount, 8> PoolByOctant(const std::vector<Edgelet>& edgelets, const std::vector<std::uint8_t>& use,
                                         const std::vector<EdgeletSupport>& each, const Eigen::Vector3f& centre_in_part,
                                         const EvidenceOptions& options, int half_axis, int half_side) {
  CADINSPECT_CHECK(edgelets.size() == use.size() && use.size() == each.size()) << "one use flag and result per edgelet";
  std::vector<int> octant(edgelets.size(), -1);
  for (std::size_t i = 0; i < octant.size(); ++i) {
    if (!use[i]) continue;
    const Eigen::Vector3f d = edgelets[i].point - centre_in_part;
    octant[i] = (d.x() > 0) | (d.y() > 0) << 1 | (d.z() > 0) << 2;
  }
  std::array<SupportCount, 8> cells{};
  std::vector<std::uint8_t> in_cell(octant.size());
  for (int cell = 0; cell < 8; ++cell) {
    if (half_axis >= 0 && ((cell >> half_axis) & 1) != half_side) continue;
    for (std::size_t i = 0; i < in_cell.size(); ++i) in_cell[i] = octant[i] == cell;
    cells[cell] = PoolSupport(each, in_cell, options);
  }
  return cells;
}

double FinestMmPerPixel(const std::vector<ElementPoseView>& views, const Eigen::Vector3d& point_in_world) {
  double mm_per_px = std::numeric_limits<double>::infinity();
  for (const ElementPoseView& view : views) {
    const double depth = std::max(1.0, (view.cam_from_world * point_in_world).z());
    mm_per_px = std::min(mm_per_px, view.camera->model() == CameraModel::kTelecentric ? 1.0 / view.camera->fx()
                                                                                      : depth / view.camera->fx());
  }
  return mm_per_px;
}

SupportCount SupportOfHalf(const std::array<SupportCount, 8>& octants, int axis, int side) {
  std::vector<SupportCount> cells;
  for (int cell = 0; cell < 8; ++cell)
    if (((cell >> axis) & 1) == side) cells.push_back(octants[static_cast<std::size_t>(cell)]);
  return PoolCounts(cells);
}

HalfShift BestHalfShift(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                        const Rigid3& world_from_part, int axis, int side, double min_shift_mm, double max_fraction,
                        int candidates) {
  CADINSPECT_CHECK(axis >= 0 && axis < 3 && (side == 0 || side == 1)) << "a box half: axis 0..2, side 0 or 1";
  HalfShift out;
  out.axis = axis;
  out.side = side;
  const Eigen::AlignedBox3d& box = context.mesh->bounding_box();
  const Eigen::Vector3f centre = box.center().cast<float>();
  const double extent = box.sizes()[axis];
  const double cos_tol = std::cos(context.evidence.orientation_tolerance_deg * kDegree);
  auto in_half = [&](const Edgelet& e) { return InHalf(e, centre, axis, side); };
  // Bins of the support distance at the element's nearest view.
  const double mm_per_px = FinestMmPerPixel(views, world_from_part * box.center());
  const double bin_mm = std::max(1e-3, mm_per_px * std::max(1.0, context.evidence.search_px));
  const Eigen::Vector3d axis_world = world_from_part.Rotate(Eigen::Vector3d::Unit(axis));
  std::unordered_map<int, int> votes;
  double chance_weighted = 0;
  for (const ElementPoseView& view : views) {
    const ViewProjection p = ProjectAt(context, view, world_from_part, context.evidence.search_px);
    std::vector<std::uint8_t> use(p.projected.size(), 0);
    for (std::size_t i = 0; i < use.size(); ++i) use[i] = p.status[i] == EdgeletStatus::kConsidered && in_half(p.edgelets[i]);
    const SupportCount count = CountSupport(*view.evidence, p.projected, use, context.evidence);
    out.here.tested += count.tested;
    out.here.supported += count.supported;
    chance_weighted += count.chance * count.tested;
    const GradientEvidence& evidence = *view.evidence;
    for (std::size_t i = 0; i < use.size(); ++i) {
      if (!use[i]) continue;
      const ProjectedEdgelet& e = p.projected[i];
      const Eigen::Vector3d p_cam = view.cam_from_world * e.point_in_world;
      const double px_per_mm =
          e.normal.dot(view.camera->ProjectJacobian(p_cam) * (view.cam_from_world.rotation() * axis_world));
      if (std::abs(px_per_mm) * bin_mm < 0.25) continue;  // the edge slides along itself
      const int reach = static_cast<int>(std::min(400.0, std::abs(px_per_mm) * max_fraction * extent));
      for (int t = -reach; t <= reach; ++t) {
        const double shift = t / px_per_mm;
        if (std::abs(shift) < min_shift_mm) continue;
        const int x = static_cast<int>(RoundHalfAway(e.pixel.x() + t * e.normal.x()));
        const int y = static_cast<int>(RoundHalfAway(e.pixel.y() + t * e.normal.y()));
        if (x < 0 || y < 0 || x >= evidence.width() || y >= evidence.height() || !evidence.IsEdge(x, y)) continue;
        const Eigen::Vector2d g(evidence.gx.at<float>(y, x), evidence.gy.at<float>(y, x));
        const double norm = g.norm();
        if (norm <= 0 || std::abs(g.dot(e.normal)) < cos_tol * norm) continue;
        ++votes[static_cast<int>(RoundHalfAway(shift / bin_mm))];
      }
    }
  }
  out.here.chance = out.here.tested > 0 ? chance_weighted / out.here.tested : 1.0;
  out.there = out.here;
  // The most voted bins (a bin's votes with its neighbours', so that a shift between two
  // bins is not split), counted at the shifted placement.
  std::vector<std::pair<int, int>> ranked;
  for (const auto& [bin, n] : votes) {
    int sum = n;
    for (int d : {-1, 1})
      if (const auto it = votes.find(bin + d); it != votes.end()) sum += it->second;
    ranked.push_back({sum, bin});
  }
  std::sort(ranked.begin(), ranked.end(),
            [](const auto& a, const auto& b) { return a.first != b.first ? a.first > b.first : a.second < b.second; });
  std::vector<int> taken;
  double best_share = -1;
  for (const auto& entry : ranked) {
    const int bin = entry.second;
    if (static_cast<int>(taken.size()) >= candidates) break;
    if (std::any_of(taken.begin(), taken.end(), [&](int b) { return std::abs(b - bin) <= 1; })) continue;
    taken.push_back(bin);
    const double shift = bin * bin_mm;
    const std::array<SupportCount, 8> cells = SupportByOctant(
        context, views, world_from_part * Rigid3::Translation(shift * Eigen::Vector3d::Unit(axis)), axis, side);
    const SupportCount c = SupportOfHalf(cells, axis, side);
    ++out.candidates;
    const double share = ShareBeyondChance(c);
    if (share > best_share) {
      best_share = share;
      out.there = c;
      out.shift_mm = shift;
    }
  }
  return out;
}

PlacementContrast ContrastPlacements(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                     const Rigid3& a_world_from_part, const Rigid3& b_world_from_part,
                                     double distance_px) {
  PlacementContrast out;
  const double cos_orientation = std::cos(30 * kDegree);
  double chance_a = 0, chance_b = 0;
  for (const ElementPoseView& view : views) {
    const ViewProjection a = ProjectAt(context, view, a_world_from_part, context.evidence.search_px);
    const ViewProjection b = ProjectAt(context, view, b_world_from_part, context.evidence.search_px);
    // use[i] = 1 for the considered edgelets of `from` that have no near twin in `other`.
    auto only = [&](const ViewProjection& from, const ViewProjection& other) {
      // A grid of the other's considered pixels, cells of distance_px.
      const double cell = std::max(1.0, distance_px);
      std::unordered_map<std::int64_t, std::vector<std::size_t>> grid;
      auto key = [&](int cx, int cy) { return (static_cast<std::int64_t>(cx) << 32) ^ static_cast<std::uint32_t>(cy); };
      for (std::size_t j = 0; j < other.projected.size(); ++j) {
        if (other.status[j] != EdgeletStatus::kConsidered) continue;
        const Eigen::Vector2d& q = other.projected[j].pixel;
        grid[key(static_cast<int>(std::floor(q.x() / cell)), static_cast<int>(std::floor(q.y() / cell)))].push_back(j);
      }
      std::vector<std::uint8_t> use(from.projected.size(), 0);
      for (std::size_t i = 0; i < from.projected.size(); ++i) {
        if (from.status[i] != EdgeletStatus::kConsidered) continue;
        const ProjectedEdgelet& e = from.projected[i];
        const int cx = static_cast<int>(std::floor(e.pixel.x() / cell)), cy = static_cast<int>(std::floor(e.pixel.y() / cell));
        bool twin = false;
        for (int dy = -1; dy <= 1 && !twin; ++dy)
          for (int dx = -1; dx <= 1 && !twin; ++dx) {
            const auto it = grid.find(key(cx + dx, cy + dy));
            if (it == grid.end()) continue;
            for (std::size_t j : it->second) {
              const ProjectedEdgelet& f = other.projected[j];
              if ((f.pixel - e.pixel).norm() <= distance_px && std::abs(f.normal.dot(e.normal)) >= cos_orientation) {
                twin = true;
                break;
              }
            }
          }
        use[i] = !twin;
      }
      return use;
    };
    const SupportCount ca = CountSupport(*view.evidence, a.projected, only(a, b), context.evidence);
    const SupportCount cb = CountSupport(*view.evidence, b.projected, only(b, a), context.evidence);
    for (auto [count, total, chance] : {std::tuple{&ca, &out.a_only, &chance_a}, std::tuple{&cb, &out.b_only, &chance_b}}) {
      total->tested += count->tested;
      total->supported += count->supported;
      total->chance_tested += count->chance_tested;
      total->chance_supported += count->chance_supported;
      *chance += count->chance * count->tested;
    }
  }
  out.a_only.chance = out.a_only.tested > 0 ? chance_a / out.a_only.tested : 1.0;
  out.b_only.chance = out.b_only.tested > 0 ? chance_b / out.b_only.tested : 1.0;
  return out;
}

ElementPoseResult MeasureElementPose(const ElementPoseContext& context, const std::vector<ElementPoseView>& views,
                                     const ElementPoseOptions& options) {
  options.Check();
  CADINSPECT_CHECK(context.raycaster && context.model && context.mesh && context.part >= 0)
      << "an element pose context with its raycaster, model, mesh and part";
  ElementPoseResult result;
  result.world_from_part = context.nominal_world_from_part;
  result.nominal = context.nominal_support ? *context.nominal_support
                                           : SupportAtPlacement(context, views, context.nominal_world_from_part);
  result.best = result.nominal;
  if (!options.enabled || views.empty()) {
    result.stop_reason = options.enabled ? "no view" : "disabled";
    return result;
  }
  const Rigid3& nominal = context.nominal_world_from_part;
  const Eigen::Vector3d centre_in_part = context.mesh->bounding_box().center();
  const Eigen::Vector3d nominal_centre = nominal * centre_in_part;
  // Starts: the nominal placement, then turns and shifts about and along the box axes.
  std::vector<Rigid3> starts = {nominal};
  if (options.global_search) {
    std::vector<Rigid3> turns = {Rigid3()};
    for (int axis = 0; axis < 3; ++axis) {
      const Eigen::Vector3d a = nominal.Rotate(Eigen::Vector3d::Unit(axis));
      for (double t : options.start_turns_deg) {
        turns.push_back(Rigid3::AxisAngle(a, t * kDegree));
        if (t < 180) turns.push_back(Rigid3::AxisAngle(a, -t * kDegree));
      }
    }
    std::vector<Eigen::Vector3d> shifts = {Eigen::Vector3d::Zero()};
    for (int axis = 0; axis < 3; ++axis)
      for (double s : options.start_shifts_mm)
        for (double sign : {-1.0, 1.0}) shifts.push_back(sign * s * nominal.Rotate(Eigen::Vector3d::Unit(axis)));
    for (const Rigid3& turn : turns)
      for (const Eigen::Vector3d& shift : shifts) {
        if (turn.RotationAngleTo(Rigid3()) < 1e-9 && shift.norm() < 1e-9) continue;  // the nominal start
        Eigen::Matrix<double, 6, 1> xi;
        xi.head<3>() = shift;
        xi.tail<3>() = Eigen::AngleAxisd(turn.rotation()).angle() * Eigen::AngleAxisd(turn.rotation()).axis();
        starts.push_back(MoveAbout(nominal, xi, nominal_centre));
      }
  }
  result.starts = static_cast<int>(starts.size());
  std::vector<FitResult> fits(starts.size());
  std::vector<PlacementSupport> scores(starts.size());
  std::vector<std::array<SupportCount, 8>> octants(starts.size());
  tbb::parallel_for(std::size_t{0}, starts.size(), [&](std::size_t s) {
    fits[s] = Fit(context, views, starts[s], options);
    if (!fits[s].ok) return;
    const double moved = (fits[s].world_from_part * centre_in_part - nominal_centre).norm();
    if (moved > options.max_translation_mm) {
      fits[s].ok = false;
      return;
    }
    scores[s] = SupportAtPlacement(context, views, fits[s].world_from_part, &octants[s]);
  });
  // The fit with the fewest false alarms; in order, so that ties keep the earlier start.
  int best = -1;
  for (std::size_t s = 0; s < starts.size(); ++s) {
    if (!fits[s].ok) continue;
    if (best < 0 || scores[s].log10_nfa < scores[static_cast<std::size_t>(best)].log10_nfa - 1e-9)
      best = static_cast<int>(s);
  }
  if (best < 0) {
    result.stop_reason = "too few matched edgelets at every start";
    return result;
  }
  const FitResult& fit = fits[static_cast<std::size_t>(best)];
  result.measured = true;
  result.best_start = best;
  result.best = scores[static_cast<std::size_t>(best)];
  result.best_octants = octants[static_cast<std::size_t>(best)];
  result.world_from_part = fit.world_from_part;
  result.median_residual_px = fit.median_px;
  result.offset_mm = (fit.world_from_part * centre_in_part - nominal_centre).norm();
  result.offset_deg = fit.world_from_part.RotationAngleTo(nominal) / kDegree;
  result.symmetric_offset_mm = SymmetricDistance(*context.model, fit.world_from_part, nominal);
  // Covariance sigma^2 H^-1, inflated for the dependence of neighbouring edgelets.
  Eigen::Matrix<double, 6, 6> h = fit.information;
  h.diagonal().array() += 1e-9 * h.trace() + 1e-12;
  const Eigen::Matrix<double, 6, 6> covariance =
      fit.scale_px * fit.scale_px / Units(context) * h.ldlt().solve(Eigen::Matrix<double, 6, 6>::Identity());
  result.sigma_mm = std::sqrt(std::max(0.0, covariance.topLeftCorner<3, 3>().trace()));
  result.sigma_deg = std::sqrt(std::max(0.0, covariance.bottomRightCorner<3, 3>().trace())) / kDegree;
  result.stop_reason = best == 0 ? "fitted from the nominal placement" : "fitted from start " + std::to_string(best);
  return result;
}

}  // namespace cadinspect
