#!/usr/bin/python3
"""Open3D side of bench/locate_bench.cc: the same clusters, Open3D's standard pipeline.

Reads DIR/locate.json (written by `locate_bench`): the parameters (voxel, normal and
FPFH radii, the inlier distance, ICP settings), each model's surface cloud (PCD, model
frame, with normals) and each cluster our detection used (PCD, world frame, already at
the database's 3 mm voxels) with the depth camera's position. Per cluster and model it
runs Open3D's pipeline of its "global registration" tutorial:

  normals (KDTreeSearchParamHybrid, oriented towards the depth camera)
  -> FPFH (o3d.pipelines.registration.compute_fpfh_feature)
  -> registration_ransac_based_on_feature_matching (mutual filter, point-to-point,
     ransac_n 3, edge-length 0.9 and distance checkers, 100,000 iterations, 0.999)
  -> registration_icp point-to-plane onto the model's dense surface
  -> evaluate_registration at the inlier distance (fitness = share of the cluster on
     the model)

and keeps the model with the best fitness (ties: lower inlier RMSE). The source is the
cluster and the target the model, so the transformation is object_from_world. Models'
downsampling, normals and FPFH are computed once (the offline step, timed apart).
o3d.utility.random.seed(--seed) is called before every RANSAC, so with one thread the
answer is a function of the seed; run it under OMP_NUM_THREADS=1 and =2 to see whether
the thread count changes it.

Writes DIR/open3d_<tag>.json (per cluster: model, world_from_object row-major,
fitness, RMSE, seconds) and prints key=value lines.

Run with Debian's interpreter:
  OMP_NUM_THREADS=2 /usr/bin/python3 bench/open3d_locate.py DIR [--seed S] [--tag NAME]
"""
import argparse
import json
import os
import sys
import time

import numpy as np
import open3d as o3d

reg = o3d.pipelines.registration


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("dir")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--tag", default=os.environ.get("OMP_NUM_THREADS", "default"))
    parser.add_argument("--icp-mm", type=float, default=None,
                        help="ICP correspondence distance (default: the bench's, as our ICP)")
    parser.add_argument("--max-iterations", type=int, default=100000, help="RANSAC iterations")
    args = parser.parse_args()
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    with open(os.path.join(args.dir, "locate.json")) as f:
        spec = json.load(f)
    p = spec["parameters"]
    voxel = p["voxel_mm"]
    normal_param = o3d.geometry.KDTreeSearchParamHybrid(radius=p["normal_radius_mm"], max_nn=30)
    fpfh_param = o3d.geometry.KDTreeSearchParamHybrid(radius=p["fpfh_radius_mm"], max_nn=100)
    ransac_mm = 1.5 * voxel  # the tutorial's distance_threshold
    icp_mm = args.icp_mm if args.icp_mm is not None else p["icp_max_correspondence_mm"]
    inlier_mm = p["inlier_mm"]

    # Offline: each model's surface downsampled to the voxel, its normals and FPFH.
    t0 = time.perf_counter()
    models = []
    for m in spec["models"]:
        surface = o3d.io.read_point_cloud(os.path.join(args.dir, m["file"]))
        if not surface.has_normals() or len(surface.points) == 0:
            print(f"open3d_locate: {m['file']}: no points or no normals", file=sys.stderr)
            return 1
        down = surface.voxel_down_sample(voxel)
        down.normalize_normals()
        fpfh = reg.compute_fpfh_feature(down, fpfh_param)
        models.append({"name": m["name"], "surface": surface, "down": down, "fpfh": fpfh})
    offline_s = time.perf_counter() - t0

    results = []
    for c in spec["clusters"]:
        cloud = o3d.io.read_point_cloud(os.path.join(args.dir, c["file"]))
        start = time.perf_counter()
        # The cluster is at the database's voxels already (our detection downsampled the
        # scene); the tutorial's downsampling step would only merge a few more points.
        cloud.estimate_normals(normal_param)
        cloud.orient_normals_towards_camera_location(np.asarray(c["viewpoint"], dtype=np.float64))
        fpfh = reg.compute_fpfh_feature(cloud, fpfh_param)
        best = None
        per_model = []
        for k, m in enumerate(models):
            o3d.utility.random.seed(args.seed)
            ransac = reg.registration_ransac_based_on_feature_matching(
                cloud, m["down"], fpfh, m["fpfh"], True, ransac_mm,
                reg.TransformationEstimationPointToPoint(False), 3,
                [reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
                 reg.CorrespondenceCheckerBasedOnDistance(ransac_mm)],
                reg.RANSACConvergenceCriteria(args.max_iterations, 0.999))
            icp = reg.registration_icp(
                cloud, m["surface"], icp_mm, ransac.transformation,
                reg.TransformationEstimationPointToPlane(),
                reg.ICPConvergenceCriteria(max_iteration=p["icp_iterations"]))
            fit = reg.evaluate_registration(cloud, m["surface"], inlier_mm, icp.transformation)
            entry = {"model": m["name"], "fitness": fit.fitness, "rmse_mm": fit.inlier_rmse,
                     "ransac_fitness": ransac.fitness,
                     "object_from_world": np.asarray(icp.transformation)}
            per_model.append(entry)
            if best is None or fit.fitness > best["fitness"] + 1e-12 or (
                    abs(fit.fitness - best["fitness"]) <= 1e-12 and fit.inlier_rmse < best["rmse_mm"]):
                best = entry
        seconds = time.perf_counter() - start
        world_from_object = np.linalg.inv(best["object_from_world"])
        results.append({
            "id": c["id"], "model": best["model"], "fitness": best["fitness"], "rmse_mm": best["rmse_mm"],
            "world_from_object": [float(v) for v in world_from_object.reshape(-1)],
            "seconds": seconds,
            "per_model": [{"model": e["model"], "fitness": e["fitness"], "rmse_mm": e["rmse_mm"],
                           "ransac_fitness": e["ransac_fitness"]} for e in per_model],
        })
    out = {"open3d_version": o3d.__version__, "tag": args.tag, "seed": args.seed,
           "omp_num_threads": os.environ.get("OMP_NUM_THREADS", ""),
           "offline_s": offline_s, "ransac_mm": ransac_mm, "icp_mm": icp_mm,
           "max_iterations": args.max_iterations, "clusters": results}
    path = os.path.join(args.dir, f"open3d_{args.tag}.json")
    with open(path, "w") as f:
        json.dump(out, f, indent=1)
    total = sum(r["seconds"] for r in results)
    print(f"open3d_version={o3d.__version__} tag={args.tag} omp_num_threads={out['omp_num_threads']} seed={args.seed}")
    print(f"open3d_offline_s={offline_s:.3f} clusters={len(results)} total_s={total:.3f} "
          f"mean_s={total / max(1, len(results)):.3f} wrote={path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
