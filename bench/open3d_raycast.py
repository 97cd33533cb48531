#!/usr/bin/python3
"""Casts render_bench's rays through Open3D's RaycastingScene and compares.

Usage: /usr/bin/python3 bench/open3d_raycast.py RAYS.npy [--runs N] [--warmup N]

Reads RAYS.npy (N x 6 float32, written by `render_bench --dump-rays RAYS.npy`) and its
siblings RAYS.vertices.npy, RAYS.triangles.npy and RAYS.t_hit.npy (our hit distances);
times open3d.t.geometry.RaycastingScene.cast_rays on all cores (median of --runs after
--warmup) and prints key=value lines: the median, and the fraction of rays whose hit
distance agrees with ours within 1e-3 relative (both missing counts as agreeing).
Run with Debian's /usr/bin/python3 (python3-open3d), under LD_PRELOAD of
bench/open3d_mask_shim.c (see there: without it Debian's Open3D 0.16 hits nothing).
"""
import argparse
import os
import statistics
import time

import numpy as np
import open3d as o3d


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("rays")
    parser.add_argument("--runs", type=int, default=15)
    parser.add_argument("--warmup", type=int, default=3)
    args = parser.parse_args()
    stem = os.path.splitext(args.rays)[0]
    rays = np.load(args.rays)
    vertices = np.load(stem + ".vertices.npy")
    triangles = np.load(stem + ".triangles.npy")
    ours = np.load(stem + ".t_hit.npy")

    build_start = time.perf_counter()
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(vertices), o3d.core.Tensor(triangles.astype(np.uint32)))
    rays_tensor = o3d.core.Tensor(rays)
    result = scene.cast_rays(rays_tensor)  # the first cast also builds the BVH
    build_s = time.perf_counter() - build_start
    for _ in range(args.warmup):
        result = scene.cast_rays(rays_tensor)
    times, cpu_times = [], []
    for _ in range(args.runs):
        cpu_start = time.process_time()
        start = time.perf_counter()
        result = scene.cast_rays(rays_tensor)
        times.append(time.perf_counter() - start)
        cpu_times.append(time.process_time() - cpu_start)
    theirs = result["t_hit"].numpy()

    both_miss = np.isinf(ours) & np.isinf(theirs)
    both_hit = np.isfinite(ours) & np.isfinite(theirs)
    close = np.zeros_like(both_hit)
    scale = np.maximum(np.abs(ours[both_hit]), np.abs(theirs[both_hit]))
    close[both_hit] = np.abs(ours[both_hit] - theirs[both_hit]) <= 1e-3 * scale
    agree = both_miss | close
    print(f"open3d_version={o3d.__version__}")
    print(f"open3d_rays={rays.shape[0]}")
    print(f"open3d_first_cast_s={build_s:.4f}")
    print(f"open3d_median_s={statistics.median(times):.4f}")
    print(f"open3d_min_s={min(times):.4f}")
    print(f"open3d_cpu_median_s={statistics.median(cpu_times):.4f}")
    print(f"agree_fraction={agree.mean():.6f}")
    print(f"hit_mismatch={(np.isfinite(ours) != np.isfinite(theirs)).sum()}")
    print(f"open3d_hit_fraction={np.isfinite(theirs).mean():.4f}")


if __name__ == "__main__":
    main()
