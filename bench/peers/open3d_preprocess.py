#!/usr/bin/env python3
"""Open3D 0.16 side of bench/peers/preprocess: voxel_down_sample + remove_statistical_outlier.
usage: open3d_preprocess.py SCAN.pcd LEAF_MM K STD  -> one JSON line (compute seconds, counts)"""
import json, sys, time
import open3d as o3d

path, leaf, k, std = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4])
pcd = o3d.io.read_point_cloud(path)
t0 = time.perf_counter()
down = pcd.voxel_down_sample(leaf)
t1 = time.perf_counter()
# nb_neighbors counts the point itself in Open3D (it is its own nearest neighbour).
_, kept = down.remove_statistical_outlier(nb_neighbors=k, std_ratio=std)
t2 = time.perf_counter()
print(json.dumps({"points": len(pcd.points), "voxel_s": t1 - t0, "voxel_out": len(down.points),
                  "sor_s": t2 - t1, "sor_out": len(kept)}))
