#include "cadinspect/inspect/pores/pore_matching.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "cadinspect/compare/shape_context.h"
#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {

void PoreMatchingOptions::Check() const {
  if (!(gate_px > 0 && std::isfinite(gate_px))) throw InputError("<options>", "gate_px", "expected > 0 px");
}

namespace {

class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(static_cast<std::size_t>(n)) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int i) {
    while (parent_[static_cast<std::size_t>(i)] != i) {
      parent_[static_cast<std::size_t>(i)] = parent_[static_cast<std::size_t>(parent_[static_cast<std::size_t>(i)])];
      i = parent_[static_cast<std::size_t>(i)];
    }
    return i;
  }
  void Join(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[static_cast<std::size_t>(std::max(a, b))] = std::min(a, b);  // root: the smallest node
  }

 private:
  std::vector<int> parent_;
};

struct Edge {
  int designed, captured;
  double distance;
};

std::int64_t CellKey(std::int64_t cx, std::int64_t cy) { return (cx << 32) ^ (cy & 0xffffffffll); }

}  // namespace

PoreMatchingResult MatchPores(const std::vector<Eigen::Vector2d>& designed, const std::vector<Eigen::Vector2d>& captured,
                              const PoreMatchingOptions& options) {
  options.Check();
  const int m = static_cast<int>(designed.size());
  const int n = static_cast<int>(captured.size());
  PoreMatchingResult result;
  result.captured_of_designed.assign(static_cast<std::size_t>(m), -1);
  result.designed_of_captured.assign(static_cast<std::size_t>(n), -1);
  const double gate = options.gate_px;

  // Gate graph: captured pores hashed into gate-sized cells; each designed pore looks at
  // the 3 x 3 cells around its own. Edges in (designed, captured) order.
  std::unordered_map<std::int64_t, std::vector<int>> cells;
  auto cell_of = [gate](double v) { return static_cast<std::int64_t>(std::floor(v / gate)); };
  for (int j = 0; j < n; ++j) {
    const auto& c = captured[static_cast<std::size_t>(j)];
    CADINSPECT_CHECK(std::isfinite(c.x()) && std::isfinite(c.y())) << "captured pore " << j << " not finite";
    cells[CellKey(cell_of(c.x()), cell_of(c.y()))].push_back(j);
  }
  std::vector<Edge> edges;
  std::vector<int> neighbours;
  for (int i = 0; i < m; ++i) {
    const auto& d = designed[static_cast<std::size_t>(i)];
    CADINSPECT_CHECK(std::isfinite(d.x()) && std::isfinite(d.y())) << "designed pore " << i << " not finite";
    const std::int64_t cx = cell_of(d.x()), cy = cell_of(d.y());
    neighbours.clear();
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const auto it = cells.find(CellKey(cx + dx, cy + dy));
        if (it != cells.end()) neighbours.insert(neighbours.end(), it->second.begin(), it->second.end());
      }
    std::sort(neighbours.begin(), neighbours.end());
    for (int j : neighbours) {
      const double distance = (d - captured[static_cast<std::size_t>(j)]).norm();
      if (distance <= gate) edges.push_back({i, j, distance});
    }
  }
  result.gate_pairs = static_cast<int>(edges.size());

  // Components: nodes 0..m-1 designed, m..m+n-1 captured.
  DisjointSets sets(m + n);
  for (const Edge& e : edges) sets.Join(e.designed, m + e.captured);
  // Group edges by component root (roots are the smallest node, a designed pore as every
  // component with an edge has one); components in ascending root order.
  std::vector<int> component_of_root(static_cast<std::size_t>(m), -1);
  std::vector<std::vector<int>> component_edges;
  for (std::size_t k = 0; k < edges.size(); ++k) {
    const int root = sets.Find(edges[k].designed);
    if (component_of_root[static_cast<std::size_t>(root)] < 0) {
      component_of_root[static_cast<std::size_t>(root)] = static_cast<int>(component_edges.size());
      component_edges.emplace_back();
    }
    component_edges[static_cast<std::size_t>(component_of_root[static_cast<std::size_t>(root)])].push_back(static_cast<int>(k));
  }
  result.components = static_cast<int>(component_edges.size());

  std::vector<int> local_designed(static_cast<std::size_t>(m), -1), local_captured(static_cast<std::size_t>(n), -1);
  std::vector<int> designed_ids, captured_ids;
  std::vector<double> cost;
  for (const auto& list : component_edges) {
    designed_ids.clear();
    captured_ids.clear();
    for (int k : list) {
      const Edge& e = edges[static_cast<std::size_t>(k)];
      if (local_designed[static_cast<std::size_t>(e.designed)] < 0) {
        local_designed[static_cast<std::size_t>(e.designed)] = 0;
        designed_ids.push_back(e.designed);
      }
      if (local_captured[static_cast<std::size_t>(e.captured)] < 0) {
        local_captured[static_cast<std::size_t>(e.captured)] = 0;
        captured_ids.push_back(e.captured);
      }
    }
    std::sort(designed_ids.begin(), designed_ids.end());
    std::sort(captured_ids.begin(), captured_ids.end());
    for (std::size_t a = 0; a < designed_ids.size(); ++a) local_designed[static_cast<std::size_t>(designed_ids[a])] = static_cast<int>(a);
    for (std::size_t b = 0; b < captured_ids.size(); ++b) local_captured[static_cast<std::size_t>(captured_ids[b])] = static_cast<int>(b);
    const int md = static_cast<int>(designed_ids.size()), nc = static_cast<int>(captured_ids.size());
    result.largest_component = std::max(result.largest_component, md + nc);
    // Rows: the smaller side.
    const bool designed_rows = md <= nc;
    const int rows = designed_rows ? md : nc, columns = designed_rows ? nc : md;
    const double forbidden = gate * (rows + 1);
    cost.assign(static_cast<std::size_t>(rows) * static_cast<std::size_t>(columns), forbidden);
    std::vector<char> allowed(cost.size(), 0);
    for (int k : list) {
      const Edge& e = edges[static_cast<std::size_t>(k)];
      const int a = local_designed[static_cast<std::size_t>(e.designed)], b = local_captured[static_cast<std::size_t>(e.captured)];
      const std::size_t index = designed_rows ? static_cast<std::size_t>(a * columns + b) : static_cast<std::size_t>(b * columns + a);
      cost[index] = e.distance;
      allowed[index] = 1;
    }
    const std::vector<int> column_of = SolveAssignment(cost, rows, columns);
    for (int r = 0; r < rows; ++r) {
      const int c = column_of[static_cast<std::size_t>(r)];
      if (c < 0 || !allowed[static_cast<std::size_t>(r * columns + c)]) continue;
      const int i = designed_ids[static_cast<std::size_t>(designed_rows ? r : c)];
      const int j = captured_ids[static_cast<std::size_t>(designed_rows ? c : r)];
      result.captured_of_designed[static_cast<std::size_t>(i)] = j;
      result.designed_of_captured[static_cast<std::size_t>(j)] = i;
    }
    for (int i : designed_ids) local_designed[static_cast<std::size_t>(i)] = -1;
    for (int j : captured_ids) local_captured[static_cast<std::size_t>(j)] = -1;
  }

  for (int i = 0; i < m; ++i) {
    const int j = result.captured_of_designed[static_cast<std::size_t>(i)];
    if (j < 0) {
      result.clogged.push_back(i);
      continue;
    }
    const double distance = (designed[static_cast<std::size_t>(i)] - captured[static_cast<std::size_t>(j)]).norm();
    result.matches.push_back({i, j, distance});
    result.total_distance_px += distance;
  }
  for (int j = 0; j < n; ++j)
    if (result.designed_of_captured[static_cast<std::size_t>(j)] < 0) result.unmatched_captured.push_back(j);
  return result;
}

}  // namespace cadinspect
