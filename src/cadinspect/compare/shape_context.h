// Shape Context similarity (Belongie et al.; paper 000 §4.5) between two 2D point sets.
//
// Written here rather than taken from OpenCV: cv::ShapeContextDistanceExtractor has open
// assertion failures on small sets, depends on point order and gives different results
// across platforms. This one is deterministic: log-polar histograms of every point's
// neighbours (radii normalised by set A's mean pairwise distance, so that both sets are
// measured at the same scale: they are in the same image), the chi-square cost between
// histograms, and an optimal one-to-one assignment (Hungarian method) of the smaller set
// into the larger.
//
// Similarity = 1 - mean chi-square cost of the assigned pairs, on a 0..1 scale: 1 for
// identical sets, about 0.5 or less for unrelated ones. A subset of a shape stays
// similar to it (each point's histogram describes the whole set around it): counting
// what was not found is the matched ratio's job.
#pragma once

#include <Eigen/Core>

#include <vector>

namespace cadinspect {

struct ShapeContextOptions {
  int radial_bins = 5;         // log-spaced rings
  int angular_bins = 12;       // sectors
  double inner_radius = 0.125; // of the mean pairwise distance
  double outer_radius = 2.0;
  int max_points = 120;        // the larger set is subsampled to about this many, the other with the same stride

  void Check() const;
};

struct ShapeComparison {
  double similarity = 0.0;  // 0..1
  int points_a = 0, points_b = 0;
};

// Fewer than 3 points in either set: similarity 0.
ShapeComparison CompareShapes(const std::vector<Eigen::Vector2d>& a, const std::vector<Eigen::Vector2d>& b,
                              const ShapeContextOptions& options = {});

// Minimum-cost assignment of rows to distinct columns (rows <= columns), cost row-major
// rows x columns. Returns the column of each row.
std::vector<int> SolveAssignment(const std::vector<double>& cost, int rows, int columns);

}  // namespace cadinspect
