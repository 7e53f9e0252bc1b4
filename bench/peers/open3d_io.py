#!/usr/bin/python3
"""Peer timing: Open3D 0.16's read_point_cloud / write_point_cloud on the same files.
Usage: open3d_io.py FILE...   prints: file, points, best read s, best write s (of 3)"""
import sys, time
import open3d as o3d

for f in sys.argv[1:]:
    best_r = best_w = 1e30
    n = 0
    for _ in range(3):
        t0 = time.perf_counter()
        pc = o3d.io.read_point_cloud(f)
        t1 = time.perf_counter()
        n = len(pc.points)
        out = "/tmp/cleanpath-bench-io/o3d-out" + f[-4:]
        t2 = time.perf_counter()
        o3d.io.write_point_cloud(out, pc, write_ascii=False, compressed=False)
        t3 = time.perf_counter()
        best_r, best_w = min(best_r, t1 - t0), min(best_w, t3 - t2)
    print(f"{f} {n} {best_r:.4f} {best_w:.4f}")
