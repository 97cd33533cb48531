#include "cadinspect/compare/shape_context.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

// Keeps every `stride`-th point (both sets get the same stride, so that their sizes
// keep their ratio: the similarity counts unpartnered points).
std::vector<Eigen::Vector2d> Subsample(const std::vector<Eigen::Vector2d>& points, std::size_t stride) {
  if (stride <= 1) return points;
  std::vector<Eigen::Vector2d> out;
  out.reserve(points.size() / stride + 1);
  for (std::size_t i = 0; i < points.size(); i += stride) out.push_back(points[i]);
  return out;
}

double MeanPairwiseDistance(const std::vector<Eigen::Vector2d>& points) {
  double sum = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < points.size(); ++i)
    for (std::size_t j = i + 1; j < points.size(); ++j) {
      sum += (points[i] - points[j]).norm();
      ++count;
    }
  return count ? sum / static_cast<double>(count) : 0.0;
}

// Normalised histograms, one row of radial*angular bins per point.
std::vector<double> Histograms(const std::vector<Eigen::Vector2d>& points, double scale,
                               const ShapeContextOptions& options) {
  const int bins = options.radial_bins * options.angular_bins;
  std::vector<double> h(points.size() * static_cast<std::size_t>(bins), 0.0);
  const double log_inner = std::log(options.inner_radius), log_outer = std::log(options.outer_radius);
  for (std::size_t i = 0; i < points.size(); ++i) {
    double* row = &h[i * static_cast<std::size_t>(bins)];
    double total = 0;
    for (std::size_t j = 0; j < points.size(); ++j) {
      if (i == j) continue;
      const Eigen::Vector2d d = (points[j] - points[i]) / scale;
      const double r = d.norm();
      if (r <= 0 || r >= options.outer_radius) continue;
      int ring = 0;
      if (r > options.inner_radius)
        ring = std::min(options.radial_bins - 1,
                        static_cast<int>((std::log(r) - log_inner) / (log_outer - log_inner) * (options.radial_bins - 1)) + 1);
      double angle = std::atan2(d.y(), d.x());
      if (angle < 0) angle += 2 * std::numbers::pi;
      const int sector = std::min(options.angular_bins - 1, static_cast<int>(angle / (2 * std::numbers::pi) * options.angular_bins));
      row[ring * options.angular_bins + sector] += 1;
      total += 1;
    }
    if (total > 0)
      for (int b = 0; b < bins; ++b) row[b] /= total;
  }
  return h;
}

}  // namespace

void ShapeContextOptions::Check() const {
  if (radial_bins < 1 || angular_bins < 1) throw InputError("<options>", "shape_context_bins", "expected >= 1");
  if (!(inner_radius > 0 && outer_radius > inner_radius))
    throw InputError("<options>", "shape_context_radius", "expected 0 < inner < outer");
  if (max_points < 3) throw InputError("<options>", "shape_context_max_points", "expected >= 3");
}

std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int columns) {
  CADINSPECT_CHECK(rows <= columns && static_cast<int>(cost.size()) == rows * columns);
  // Hungarian method with potentials (O(rows^2 columns)), 1-based internally.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(static_cast<std::size_t>(rows) + 1, 0), v(static_cast<std::size_t>(columns) + 1, 0);
  std::vector<int> p(static_cast<std::size_t>(columns) + 1, 0), way(static_cast<std::size_t>(columns) + 1, 0);
  for (int i = 1; i <= rows; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(static_cast<std::size_t>(columns) + 1, inf);
    std::vector<char> used(static_cast<std::size_t>(columns) + 1, 0);
    do {
      used[static_cast<std::size_t>(j0)] = 1;
      const int i0 = p[static_cast<std::size_t>(j0)];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= columns; ++j) {
        if (used[static_cast<std::size_t>(j)]) continue;
        const double current = cost[static_cast<std::size_t>((i0 - 1) * columns + (j - 1))] - u[static_cast<std::size_t>(i0)] - v[static_cast<std::size_t>(j)];
        if (current < minv[static_cast<std::size_t>(j)]) {
          minv[static_cast<std::size_t>(j)] = current;
          way[static_cast<std::size_t>(j)] = j0;
        }
        if (minv[static_cast<std::size_t>(j)] < delta) {
          delta = minv[static_cast<std::size_t>(j)];
          j1 = j;
        }
      }
      for (int j = 0; j <= columns; ++j) {
        if (used[static_cast<std::size_t>(j)]) {
          u[static_cast<std::size_t>(p[static_cast<std::size_t>(j)])] += delta;
          v[static_cast<std::size_t>(j)] -= delta;
        } else {
          minv[static_cast<std::size_t>(j)] -= delta;
        }
      }
      j0 = j1;
    } while (p[static_cast<std::size_t>(j0)] != 0);
    do {
      const int j1 = way[static_cast<std::size_t>(j0)];
      p[static_cast<std::size_t>(j0)] = p[static_cast<std::size_t>(j1)];
      j0 = j1;
    } while (j0);
  }
  std::vector<int> column_of(static_cast<std::size_t>(rows), -1);
  for (int j = 1; j <= columns; ++j)
    if (p[static_cast<std::size_t>(j)] > 0) column_of[static_cast<std::size_t>(p[static_cast<std::size_t>(j)] - 1)] = j - 1;
  return column_of;
}

ShapeComparison CompareShapes(const std::vector<Eigen::Vector2d>& a_in, const std::vector<Eigen::Vector2d>& b_in,
                              const ShapeContextOptions& options) {
  options.Check();
  ShapeComparison result;
  const std::size_t larger = std::max(a_in.size(), b_in.size());
  const std::size_t max_points = static_cast<std::size_t>(options.max_points);
  const std::size_t stride = (larger + max_points - 1) / max_points;
  const auto a = Subsample(a_in, stride);
  const auto b = Subsample(b_in, stride);
  result.points_a = static_cast<int>(a.size());
  result.points_b = static_cast<int>(b.size());
  if (a.size() < 3 || b.size() < 3) return result;
  const double scale = MeanPairwiseDistance(a);
  if (scale <= 0) return result;
  const auto ha = Histograms(a, scale, options);
  const auto hb = Histograms(b, scale, options);
  const int bins = options.radial_bins * options.angular_bins;
  // Rows: the smaller set.
  const bool a_rows = a.size() <= b.size();
  const auto& hr = a_rows ? ha : hb;
  const auto& hc = a_rows ? hb : ha;
  const int rows = static_cast<int>(a_rows ? a.size() : b.size());
  const int columns = static_cast<int>(a_rows ? b.size() : a.size());
  std::vector<double> cost(static_cast<std::size_t>(rows) * static_cast<std::size_t>(columns));
  for (int i = 0; i < rows; ++i)
    for (int j = 0; j < columns; ++j) {
      double chi = 0;
      const double* x = &hr[static_cast<std::size_t>(i * bins)];
      const double* y = &hc[static_cast<std::size_t>(j * bins)];
      // Branch-free so that it vectorises: an empty bin in both (s = 0) has d = 0 and adds
      // 0 / tiny = 0; a non-empty bin's s >= 1 / (points - 1) is unchanged by the tiny.
      for (int k = 0; k < bins; ++k) {
        const double d = x[k] - y[k], s = x[k] + y[k];
        chi += d * d / (s + 1e-300);
      }
      cost[static_cast<std::size_t>(i * columns + j)] = 0.5 * chi;  // in [0, 1]
    }
  const std::vector<int> assignment = SolveAssignment(cost, rows, columns);
  double total = 0;
  for (int i = 0; i < rows; ++i) total += cost[static_cast<std::size_t>(i * columns + assignment[static_cast<std::size_t>(i)])];
  result.similarity = std::clamp(1.0 - total / rows, 0.0, 1.0);
  return result;
}

}  // namespace cadinspect
