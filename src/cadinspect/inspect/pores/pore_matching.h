// Pore-wise matching (paper 003 §4.3.3): the designed pores (extracted from the rendered
// reference) against the captured pores (extracted from the camera image). The printer
// prints no pore that is not designed and displaces a pore by at most its diameter, so a
// captured pore can only be a designed pore within one diameter: the gate.
//
// Problem solved: among the matchings that pair designed and captured pores at most
// `gate_px` apart, one of maximum cardinality, and of those one of minimum total
// distance (px). Designed pores left unmatched are clogged; captured pores left
// unmatched (which the printer's guarantee says should not exist: debris, a pore moved
// further than the gate, a bad pose) are reported too.
//
// Solved sparse: the bipartite gate graph (a grid of gate-sized cells finds the pairs)
// splits into connected components, and each component is solved on its own dense
// sub-matrix by SolveAssignment (compare/shape_context.h, the deterministic Hungarian
// method), the smaller side as rows. Pairs beyond the gate get the cost
// B = gate_px * (rows + 1), more than any matching of allowed pairs can cost, so the
// optimum uses as few forbidden pairs as it can (maximum cardinality) and then the least
// distance; the forbidden pairs it must still use are dropped afterwards. The same
// problem is the dense rectangular assignment that scipy.optimize.linear_sum_assignment
// solves on the whole matrix with the same B (bench/pore_matching_bench.cc).
#pragma once

#include <Eigen/Core>

#include <vector>

namespace cadinspect {

struct PoreMatchingOptions {
  double gate_px = 20;  // pairs farther apart (px) are never matched: one pore diameter in the image
  void Check() const;   // InputError("<options>", field, ...)
};

struct PoreMatch {
  int designed = -1;
  int captured = -1;
  double distance_px = 0;
};

struct PoreMatchingResult {
  std::vector<PoreMatch> matches;         // ordered by designed index
  std::vector<int> captured_of_designed;  // per designed pore, -1 when unmatched (clogged)
  std::vector<int> designed_of_captured;  // per captured pore, -1 when unmatched
  std::vector<int> clogged;               // designed pores left unmatched, ascending
  std::vector<int> unmatched_captured;    // captured pores left unmatched, ascending
  double total_distance_px = 0;           // of the matches
  int gate_pairs = 0;                     // edges of the gate graph
  int components = 0;                     // its connected components with at least one edge
  int largest_component = 0;              // most pores (both sides) in one component
};

PoreMatchingResult MatchPores(const std::vector<Eigen::Vector2d>& designed,
                              const std::vector<Eigen::Vector2d>& captured,
                              const PoreMatchingOptions& options = {});

}  // namespace cadinspect
