#!/usr/bin/python3
"""SciPy side of bench/pore_matching_bench.cc.

Reads DIR/pores.txt (gate, designed and captured pores) and DIR/cadinspect_pairs.txt
(cadinspect's matched pairs), solves the same problem with
scipy.optimize.linear_sum_assignment on the dense cost matrix (distance within the gate,
the forbidden cost gate * (rows + 1) beyond it, rows = the smaller side, as
cadinspect's MatchPores gives each component), drops the forbidden pairs it had to use
and compares the matched pairs with cadinspect's. Prints key=value lines.

Run with Debian's interpreter: /usr/bin/python3 bench/pore_matching_scipy.py DIR [--runs N]
"""
import argparse
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dir")
    parser.add_argument("--runs", type=int, default=15)
    args = parser.parse_args()
    with open(f"{args.dir}/pores.txt") as f:
        gate, m, n = f.readline().split()
        gate, m, n = float(gate), int(m), int(n)
        points = np.loadtxt(f, dtype=np.float64).reshape(-1, 2)
    designed, captured = points[:m], points[m:m + n]
    ours = set()
    with open(f"{args.dir}/cadinspect_pairs.txt") as f:
        for line in f:
            i, j = line.split()
            ours.add((int(i), int(j)))

    def solve():
        distance = cdist(designed, captured)
        designed_rows = m <= n
        cost = distance if designed_rows else distance.T
        rows = cost.shape[0]
        forbidden = gate * (rows + 1)
        cost = np.where(cost <= gate, cost, forbidden)
        r, c = linear_sum_assignment(cost)
        keep = cost[r, c] < forbidden
        r, c = r[keep], c[keep]
        if designed_rows:
            return set(zip(r.tolist(), c.tolist()))
        return set(zip(c.tolist(), r.tolist()))

    pairs = solve()  # warm-up
    times_total, times_solve = [], []
    for _ in range(args.runs):
        t0 = time.perf_counter()
        pairs = solve()
        times_total.append(time.perf_counter() - t0)
    # The solver alone on a prepared matrix.
    distance = cdist(designed, captured)
    cost = distance if m <= n else distance.T
    forbidden = gate * (cost.shape[0] + 1)
    cost = np.where(cost <= gate, cost, forbidden)
    for _ in range(args.runs):
        t0 = time.perf_counter()
        linear_sum_assignment(cost)
        times_solve.append(time.perf_counter() - t0)
    total = sum(float(np.hypot(*(designed[i] - captured[j]))) for i, j in pairs)
    import scipy
    print(f"scipy_version={scipy.__version__} numpy_version={np.__version__}")
    print(f"scipy_matches={len(pairs)} total_distance_px={total:.6f}")
    print(f"scipy_s_median={np.median(times_total):.6f} min={min(times_total):.6f} max={max(times_total):.6f} "
          f"(matrix + solve) solve_only_median={np.median(times_solve):.6f} runs={args.runs}")
    same = pairs == ours
    print(f"identical_pairs={'yes' if same else 'no'} only_cadinspect={len(ours - pairs)} only_scipy={len(pairs - ours)}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
