#!/usr/bin/env python3
"""The peer of `skinbank add`'s mapping step, written the way an Open3D user would script it.

Reads the scan, Loop-subdivides the fitted base model twice into the domain (the same 57,472-triangle
domain `skinbank add` maps onto, up to Open3D's Loop weights and vertex order), builds a
RaycastingScene over it and asks for the closest domain point of every scan vertex. It does the
nearest-point query only: no (u, v, d) tuple, no Newton refinement, no heuristics, no storage, so it
is a lower bound on what the same capture costs with off-the-shelf tools.

    open3d_peer.py SCAN.ply BASE.ply [--json]

BASE.ply comes from `skinbank fit SCAN.ply -o BASE.ply`. Prints the phase times (seconds) and the
mean closest-point distance relative to the scan's bounding-box diagonal (a sanity check that the
query did the work).
"""
import argparse
import json
import sys
import time


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scan")
    parser.add_argument("base")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args()

    try:
        import numpy as np
        import open3d as o3d
    except ImportError as e:
        print(f"open3d_peer: {e} (install python3-open3d)", file=sys.stderr)
        return 2

    # Open3D's C++ warnings go to stdout and would corrupt the JSON.
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    t0 = time.perf_counter()
    # Open3D 0.16 does not read PLY triangle strips (igea.ply): the scan then has vertices only, which is
    # all the query needs.
    scan = o3d.io.read_triangle_mesh(args.scan)
    if len(scan.vertices) == 0:
        print(f"open3d_peer: could not read {args.scan}", file=sys.stderr)
        return 1
    t1 = time.perf_counter()

    base = o3d.io.read_triangle_mesh(args.base)
    domain = base.subdivide_loop(number_of_iterations=2)
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(domain))
    t2 = time.perf_counter()

    points = np.asarray(scan.vertices, dtype=np.float32)
    result = scene.compute_closest_points(o3d.core.Tensor(points))
    closest = result["points"].numpy()
    t3 = time.perf_counter()

    diagonal = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    mean_distance = float(np.linalg.norm(closest - points, axis=1).mean())
    summary = {
        "vertices": len(scan.vertices),
        "triangles": len(scan.triangles),
        "domain_triangles": len(domain.triangles),
        "read_seconds": t1 - t0,
        "domain_seconds": t2 - t1,
        "closest_points_seconds": t3 - t2,
        "mean_distance_relative": mean_distance / diagonal,
        "open3d_version": o3d.__version__,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(
            f"open3d {summary['open3d_version']}: {summary['vertices']} scan vertices onto "
            f"{summary['domain_triangles']} domain triangles; read {summary['read_seconds']:.2f} s, "
            f"domain + scene {summary['domain_seconds']:.2f} s, closest points "
            f"{summary['closest_points_seconds']:.2f} s; mean distance "
            f"{summary['mean_distance_relative']:.3g} of the diagonal"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
