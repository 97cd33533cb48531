#include "cadinspect/plan/path.h"

#include <algorithm>
#include <limits>

#include "cadinspect/util/error.h"

namespace cadinspect {

void PathOptions::Check() const {
  if (!(speed_mm_s > 0)) throw InputError("<options>", "speed_mm_s", "expected > 0");
  if (!(dwell_s >= 0)) throw InputError("<options>", "dwell_s", "expected >= 0");
  if (!(safe_height_mm >= 0)) throw InputError("<options>", "safe_height_mm", "expected >= 0");
  if (!(up_in_world.norm() > 0.5)) throw InputError("<options>", "up", "expected a non-zero direction");
}

double LegLength(const Raycaster& raycaster, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                 const PathOptions& options) {
  const double straight = (b - a).norm();
  if (straight < 1e-9) return 0;
  RayQuery query;
  query.t_max = static_cast<float>(straight);
  const Ray3 ray{a, b - a};
  if (!raycaster.Occluded(std::span<const Ray3>(&ray, 1), query)[0]) return straight;
  // Up to the safe height (measured along `up` above the assembly's highest corner), across, down.
  const Eigen::Vector3d up = options.up_in_world.normalized();
  const Eigen::AlignedBox3d& box = raycaster.world_bounds();
  double top = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < 8; ++c) top = std::max(top, up.dot(box.corner(static_cast<Eigen::AlignedBox3d::CornerType>(c))));
  const double height = top + options.safe_height_mm;
  const double rise_a = std::max(0.0, height - up.dot(a)), rise_b = std::max(0.0, height - up.dot(b));
  const Eigen::Vector3d a_up = a + rise_a * up, b_up = b + rise_b * up;
  return rise_a + (b_up - a_up).norm() + rise_b;
}

PathResult PlanPath(const Raycaster& raycaster, const std::vector<Eigen::Vector3d>& positions,
                    const PathOptions& options) {
  options.Check();
  PathResult out;
  const int n = static_cast<int>(positions.size());
  if (n == 0) return out;
  std::vector<double> d(static_cast<std::size_t>(n * n), 0.0);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      d[i * n + j] = d[j * n + i] = LegLength(raycaster, positions[i], positions[j], options);
  auto length = [&](const std::vector<int>& order) {
    double sum = 0;
    for (std::size_t k = 1; k < order.size(); ++k) sum += d[order[k - 1] * n + order[k]];
    if (options.closed && order.size() > 1) sum += d[order.back() * n + order.front()];
    return sum;
  };
  // Nearest neighbour from view 0.
  std::vector<char> used(static_cast<std::size_t>(n), 0);
  out.order = {0};
  used[0] = 1;
  for (int k = 1; k < n; ++k) {
    const int last = out.order.back();
    int next = -1;
    for (int j = 0; j < n; ++j)
      if (!used[j] && (next < 0 || d[last * n + j] < d[last * n + next])) next = j;
    used[next] = 1;
    out.order.push_back(next);
  }
  out.nearest_neighbour_length_mm = length(out.order);
  // 2-opt: reverse order[i..j] while that shortens the path (the first view stays first).
  bool improved = true;
  while (improved) {
    improved = false;
    for (int i = 1; i + 1 < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const int a = out.order[i - 1], b = out.order[i], c = out.order[j];
        const bool has_next = j + 1 < n || options.closed;
        const int e = j + 1 < n ? out.order[j + 1] : out.order[0];
        const double before = d[a * n + b] + (has_next ? d[c * n + e] : 0);
        const double after = d[a * n + c] + (has_next ? d[b * n + e] : 0);
        if (after < before - 1e-9) {
          std::reverse(out.order.begin() + i, out.order.begin() + j + 1);
          improved = true;
        }
      }
  }
  out.length_mm = length(out.order);
  out.cycle_time_s = out.length_mm / options.speed_mm_s + options.dwell_s * n;
  return out;
}

}  // namespace cadinspect
