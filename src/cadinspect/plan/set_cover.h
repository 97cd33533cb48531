// Choosing few views that give every element k good views (a set multicover).
//
// Greedy (weighted): repeatedly take the view with the largest sum of scores over the
// elements it serves that still need views; ties go to the lower index. Its size is
// within a factor H(max elements per view) of the optimum. The ILP (GLPK) gives the
// optimum on small instances: minimise the number of views subject to every element's
// demand, binary variables.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace cadinspect {

struct CoverProblem {
  int views = 0;
  int elements = 0;
  // serves[v]: (element, score) pairs the view v is good for.
  std::vector<std::vector<std::pair<int, double>>> serves;
  std::vector<int> demand;  // views wanted per element (already capped by what is possible)
};

struct CoverSolution {
  std::vector<int> views;     // chosen view indices, in the order chosen
  bool complete = false;      // every demand met
  std::string status;         // ILP: "optimal", "time limit", ...
};

CoverSolution GreedyCover(const CoverProblem& problem);

struct IlpOptions {
  int max_views = 400;         // larger instances are not solved (nullopt)
  double time_limit_s = 10.0;  // GLPK branch and cut limit

  void Check() const;
};

// nullopt when the instance is larger than max_views.
std::optional<CoverSolution> IlpCover(const CoverProblem& problem, const IlpOptions& options = {});

}  // namespace cadinspect
