#include "cadinspect/plan/set_cover.h"

#include <glpk.h>

#include <algorithm>
#include <mutex>

#include "cadinspect/util/check.h"
#include "cadinspect/util/error.h"

namespace cadinspect {
namespace {

void CheckProblem(const CoverProblem& p) {
  CADINSPECT_CHECK(static_cast<int>(p.serves.size()) == p.views && static_cast<int>(p.demand.size()) == p.elements)
      << "cover problem sizes";
  for (const auto& s : p.serves)
    for (const auto& [e, score] : s) CADINSPECT_CHECK(e >= 0 && e < p.elements) << "element " << e;
}

// GLPK prints to the terminal by default; library code does not print.
int Silent(void*, const char*) { return 1; }

}  // namespace

void IlpOptions::Check() const {
  if (max_views < 0) throw InputError("<options>", "ilp_max_views", "expected >= 0");
  if (!(time_limit_s > 0 && time_limit_s <= 3600)) throw InputError("<options>", "ilp_time_limit_s", "expected 0..3600 s");
}

CoverSolution GreedyCover(const CoverProblem& p) {
  CheckProblem(p);
  std::vector<int> need = p.demand;
  std::vector<char> taken(static_cast<std::size_t>(p.views), 0);
  CoverSolution out;
  for (;;) {
    int best = -1;
    double best_gain = 0;
    for (int v = 0; v < p.views; ++v) {
      if (taken[static_cast<std::size_t>(v)]) continue;
      double gain = 0;
      for (const auto& [e, score] : p.serves[static_cast<std::size_t>(v)])
        if (need[static_cast<std::size_t>(e)] > 0) gain += score;
      if (gain > best_gain + 1e-12) {
        best_gain = gain;
        best = v;
      }
    }
    if (best < 0) break;
    taken[static_cast<std::size_t>(best)] = 1;
    out.views.push_back(best);
    for (const auto& [e, score] : p.serves[static_cast<std::size_t>(best)])
      if (need[static_cast<std::size_t>(e)] > 0) --need[static_cast<std::size_t>(e)];
  }
  out.complete = std::all_of(need.begin(), need.end(), [](int n) { return n <= 0; });
  out.status = out.complete ? "complete" : "incomplete";
  return out;
}

std::optional<CoverSolution> IlpCover(const CoverProblem& p, const IlpOptions& options) {
  CheckProblem(p);
  if (p.views > options.max_views || p.views == 0) return std::nullopt;
  static std::mutex mutex;  // GLPK's terminal hook is global
  std::lock_guard lock(mutex);
  glp_term_hook(Silent, nullptr);
  glp_prob* lp = glp_create_prob();
  glp_set_obj_dir(lp, GLP_MIN);
  glp_add_cols(lp, p.views);
  for (int v = 1; v <= p.views; ++v) {
    glp_set_col_kind(lp, v, GLP_BV);
    glp_set_obj_coef(lp, v, 1.0);
  }
  // One row per element with a demand: sum of x_v over the views serving it >= demand.
  std::vector<std::vector<int>> columns(static_cast<std::size_t>(p.elements));
  for (int v = 0; v < p.views; ++v)
    for (const auto& [e, score] : p.serves[static_cast<std::size_t>(v)]) columns[static_cast<std::size_t>(e)].push_back(v + 1);
  std::vector<int> ia = {0}, ja = {0};
  std::vector<double> ar = {0};
  int rows = 0;
  for (int e = 0; e < p.elements; ++e) {
    if (p.demand[static_cast<std::size_t>(e)] <= 0) continue;
    ++rows;
    glp_add_rows(lp, 1);
    glp_set_row_bnds(lp, rows, GLP_LO, p.demand[static_cast<std::size_t>(e)], 0.0);
    for (int column : columns[static_cast<std::size_t>(e)]) {
      ia.push_back(rows);
      ja.push_back(column);
      ar.push_back(1.0);
    }
  }
  if (ia.size() > 1) glp_load_matrix(lp, static_cast<int>(ia.size()) - 1, ia.data(), ja.data(), ar.data());
  glp_iocp parameters;
  glp_init_iocp(&parameters);
  parameters.presolve = GLP_ON;
  parameters.msg_lev = GLP_MSG_OFF;
  parameters.tm_lim = static_cast<int>(options.time_limit_s * 1000);
  const int code = glp_intopt(lp, &parameters);
  const int status = glp_mip_status(lp);
  CoverSolution out;
  if (code == 0 || code == GLP_ETMLIM) {
    for (int v = 1; v <= p.views; ++v)
      if (glp_mip_col_val(lp, v) > 0.5) out.views.push_back(v - 1);
  }
  out.status = status == GLP_OPT ? "optimal" : status == GLP_FEAS ? "feasible (time limit)" : "no solution";
  out.complete = status == GLP_OPT || status == GLP_FEAS;
  glp_delete_prob(lp);
  glp_term_hook(nullptr, nullptr);
  return out;
}

}  // namespace cadinspect
