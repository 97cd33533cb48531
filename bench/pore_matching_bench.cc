// Pore-wise matching (paper 003 §4.3.3) of 2,000 designed pores against the captured
// ones, side by side with SciPy. Designed pores lie on a smoothly non-uniform grid
// (pitch about 33 px, --pitch: the paper's pores are about 20 px across, 1 mm apart at
// 0.6 mm diameter), captured pores are the designed ones displaced by a seeded jitter (normal,
// sigma 3 px) with 10 % removed (clogged). The gate is one pore diameter, 20 px.
//
// It times MatchPores (gate graph, components, SolveAssignment per component) over N
// runs, writes the inputs and its matched pairs to a folder, and with --scipy runs
// bench/pore_matching_scipy.py on them: scipy.optimize.linear_sum_assignment on the
// whole dense matrix with the same forbidden cost, which solves the same problem
// (maximum gated matching, then least distance); the script compares the matched pairs
// and prints its own times. --dense also times SolveAssignment on the whole dense matrix.
#include <sys/stat.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "cadinspect/compare/shape_context.h"
#include "cadinspect/inspect/pores/pore_matching.h"
#include "cadinspect/sim/random.h"
#include "cadinspect/util/memory.h"

#ifndef CADINSPECT_BENCH_DIR
#define CADINSPECT_BENCH_DIR "bench"
#endif

using namespace cadinspect;

namespace {

double Now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  KeepLargeBlocksForReuse();  // as the cadinspect program does (util/memory.h)
  int pores = 2000, runs = 15;
  double removed = 0.1, gate = 20, pitch = 33, sigma = 3;
  std::uint64_t seed = 1;
  std::string out = "pore-matching-bench";
  bool scipy = false, dense = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "pore_matching_bench: %s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--pores") pores = std::atoi(next());
    else if (a == "--runs") runs = std::atoi(next());
    else if (a == "--removed") removed = std::atof(next());
    else if (a == "--gate") gate = std::atof(next());
    else if (a == "--sigma") sigma = std::atof(next());
    else if (a == "--pitch") pitch = std::atof(next());
    else if (a == "--seed") seed = std::strtoull(next(), nullptr, 10);
    else if (a == "--out") out = next();
    else if (a == "--scipy") scipy = true;
    else if (a == "--dense") dense = true;
    else {
      std::fprintf(stderr,
                   "usage: pore_matching_bench [--pores N] [--removed F] [--gate PX] [--pitch PX] [--sigma PX] [--seed S] "
                   "[--runs N] [--out DIR] [--scipy] [--dense]\n");
      return 2;
    }
  }
  if (pores < 1 || runs < 1 || !(removed >= 0 && removed < 1) || !(gate > 0) || !(pitch > 0) || !(sigma >= 0)) {
    std::fprintf(stderr, "pore_matching_bench: bad option value\n");
    return 2;
  }
  // Inputs.
  Random random(seed);
  const int columns = static_cast<int>(std::ceil(std::sqrt(pores * 1.3)));
  std::vector<Eigen::Vector2d> designed, captured;
  std::vector<int> truth;  // designed index of each captured pore
  for (int k = 0; k < pores; ++k) {
    const int x = k % columns, y = k / columns;
    const double u = x * pitch + 3 * std::sin(0.21 * y + 0.05 * x), v = y * pitch + 3 * std::cos(0.17 * x);
    designed.emplace_back(u + random.Uniform(-1.5, 1.5), v + random.Uniform(-1.5, 1.5));
  }
  for (int k = 0; k < pores; ++k) {
    if (random.Uniform() < removed) continue;
    Eigen::Vector2d jitter(random.Normal(0, sigma), random.Normal(0, sigma));
    if (jitter.norm() > 0.9 * gate) jitter *= 0.9 * gate / jitter.norm();
    captured.push_back(designed[static_cast<std::size_t>(k)] + jitter);
    truth.push_back(k);
  }
  // The same order for both solvers: shuffle the captured pores (deterministically).
  for (std::size_t j = captured.size(); j > 1; --j) {
    const std::size_t r = static_cast<std::size_t>(random.Below(j));
    std::swap(captured[j - 1], captured[r]);
    std::swap(truth[j - 1], truth[r]);
  }
  PoreMatchingOptions options;
  options.gate_px = gate;

  PoreMatchingResult result = MatchPores(designed, captured, options);  // warm-up
  std::vector<double> times;
  for (int r = 0; r < runs; ++r) {
    const double t = Now();
    result = MatchPores(designed, captured, options);
    times.push_back(Now() - t);
  }
  int correct = 0;
  for (const PoreMatch& m : result.matches) correct += truth[static_cast<std::size_t>(m.captured)] == m.designed;
  std::printf("designed=%zu captured=%zu gate_px=%.1f pitch_px=%.1f sigma_px=%.1f\n", designed.size(), captured.size(), gate, pitch, sigma);
  std::printf("cadinspect_matches=%zu clogged=%zu unmatched_captured=%zu correct=%d total_distance_px=%.6f\n",
              result.matches.size(), result.clogged.size(), result.unmatched_captured.size(), correct,
              result.total_distance_px);
  std::printf("cadinspect_gate_pairs=%d components=%d largest_component=%d\n", result.gate_pairs, result.components,
              result.largest_component);
  std::printf("cadinspect_s_median=%.6f min=%.6f max=%.6f runs=%d\n", Median(times),
              *std::min_element(times.begin(), times.end()), *std::max_element(times.begin(), times.end()), runs);

  if (dense) {
    // The whole matrix through the same Hungarian solver, rows = the smaller side.
    const bool designed_rows = designed.size() <= captured.size();
    const int rows = static_cast<int>(designed_rows ? designed.size() : captured.size());
    const int cols = static_cast<int>(designed_rows ? captured.size() : designed.size());
    const double forbidden = gate * (rows + 1);
    std::vector<double> cost(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
    const double t = Now();
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const auto& a = designed_rows ? designed[static_cast<std::size_t>(r)] : designed[static_cast<std::size_t>(c)];
        const auto& b = designed_rows ? captured[static_cast<std::size_t>(c)] : captured[static_cast<std::size_t>(r)];
        const double d = (a - b).norm();
        cost[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)] = d <= gate ? d : forbidden;
      }
    const std::vector<int> column_of = SolveAssignment(cost, rows, cols);
    const double dense_s = Now() - t;
    int same = 0, kept = 0;
    for (int r = 0; r < rows; ++r) {
      const int c = column_of[static_cast<std::size_t>(r)];
      if (cost[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)] >= forbidden) continue;
      ++kept;
      const int i = designed_rows ? r : c, j = designed_rows ? c : r;
      same += result.captured_of_designed[static_cast<std::size_t>(i)] == j;
    }
    std::printf("dense_hungarian_s=%.3f matches=%d same_as_sparse=%d\n", dense_s, kept, same);
  }

  // Inputs and pairs for the SciPy side.
  mkdir(out.c_str(), 0755);
  const std::string inputs = out + "/pores.txt", pairs = out + "/cadinspect_pairs.txt";
  FILE* f = std::fopen(inputs.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "pore_matching_bench: cannot write %s\n", inputs.c_str());
    return 1;
  }
  std::fprintf(f, "%.17g %zu %zu\n", gate, designed.size(), captured.size());
  for (const auto& p : designed) std::fprintf(f, "%.17g %.17g\n", p.x(), p.y());
  for (const auto& p : captured) std::fprintf(f, "%.17g %.17g\n", p.x(), p.y());
  std::fclose(f);
  f = std::fopen(pairs.c_str(), "w");
  if (!f) return 1;
  for (const PoreMatch& m : result.matches) std::fprintf(f, "%d %d\n", m.designed, m.captured);
  std::fclose(f);
  std::printf("wrote %s %s\n", inputs.c_str(), pairs.c_str());
  std::fflush(stdout);
  if (scipy) {
    const std::string command = std::string("/usr/bin/python3 ") + CADINSPECT_BENCH_DIR + "/pore_matching_scipy.py " + out +
                                " --runs " + std::to_string(runs);
    return std::system(command.c_str()) == 0 ? 0 : 1;
  }
  return 0;
}
