#!/usr/bin/env python3
"""Files skinbank writes, opened by Open3D (a user's tool, not ours): Open3D's own PLY (double normals,
8-bit colours) and a textured OBJ Open3D wrote (vertex colours, texture coordinates, its material and
PNG) go through `skinbank add` and `reconstitute`, and Open3D finds the colours, normals and texture in
what comes out. Exits 77 (skipped) when Open3D cannot be imported.

Usage: open3d_check.py  (SKINBANK_EXE: the command; SKINBANK_DATA or SKINBANK_DEFAULT_DATA: the data)
"""
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    import open3d as o3d
except ImportError as e:
    print(f"skipped: Open3D cannot be imported ({e}); apt-get install python3-open3d")
    sys.exit(77)

EXE = os.environ["SKINBANK_EXE"]
DATA = os.environ.get("SKINBANK_DATA") or os.environ["SKINBANK_DEFAULT_DATA"]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def skinbank(*args):
    r = subprocess.run([EXE, *map(str, args)], capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit(f"skinbank {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stdout}{r.stderr}")
    return r.stdout + r.stderr


def main():
    work = tempfile.mkdtemp(prefix="skinbank-open3d-")
    scans, out = os.path.join(work, "scans"), os.path.join(work, "out")
    os.makedirs(scans)
    os.makedirs(out)
    bank = os.path.join(work, "bank.h5")

    face = o3d.io.read_triangle_mesh(os.path.join(DATA, "facefuns", "f26.ply"))
    v = np.asarray(face.vertices)
    face.compute_vertex_normals()
    lo, hi = v.min(0), v.max(0)
    colours = (v - lo) / (hi - lo)
    face.vertex_colors = o3d.utility.Vector3dVector(colours)

    # Open3D's PLY: double x y z nx ny nz, uchar red green blue. Everything kept, nothing named lost.
    ply = os.path.join(scans, "o3d.ply")
    o3d.io.write_triangle_mesh(ply, face)
    said = skinbank("add", bank, ply, "--id", "ply")
    check("not kept" not in said, "add keeps all of Open3D's PLY: " + said.strip().splitlines()[-1])
    want_rgb = np.round(colours * 255) / 255
    tree = o3d.geometry.KDTreeFlann(face)
    for ext in ("ply", "obj"):
        path = os.path.join(out, "ply_back." + ext)
        skinbank("reconstitute", bank, "--skin", "ply", "-o", path)
        got = o3d.io.read_triangle_mesh(path)
        # Open3D orders an OBJ's vertices as its faces reach them: each is matched to the scan's by
        # position (the round trip puts it within 1e-5 of the diagonal).
        match = np.array([tree.search_knn_vector_3d(p, 1)[1][0] for p in np.asarray(got.vertices)])
        check(len(got.vertices) == len(v), f"{ext}: {len(got.vertices)} vertices")
        check(got.has_vertex_colors(), f"{ext}: Open3D reads the vertex colours")
        if got.has_vertex_colors():
            err = np.abs(np.asarray(got.vertex_colors) - want_rgb[match]).max()
            check(err < 1e-6, f"{ext}: colours as the scan's 8-bit values (max error {err:.2g})")
        check(got.has_vertex_normals(), f"{ext}: Open3D reads the normals")
        if got.has_vertex_normals():
            err = np.abs(np.asarray(got.vertex_normals) - np.asarray(face.vertex_normals)[match]).max()
            check(err < 1e-6, f"{ext}: normals as the scan's, in float (max error {err:.2g})")

    # A textured OBJ as Open3D writes it: v x y z r g b, vt per corner, tex.mtl naming tex_0.png.
    uv = (v[:, :2] - lo[:2]) / (hi[:2] - lo[:2])
    tris = np.asarray(face.triangles)
    face.triangle_uvs = o3d.utility.Vector2dVector(uv[tris.reshape(-1)])
    image = np.zeros((128, 128, 3), np.uint8)
    image[..., 0] = np.arange(128)[:, None] * 2
    image[..., 1] = np.arange(128)[None, :] * 2
    face.textures = [o3d.geometry.Image(image)]
    face.triangle_material_ids = o3d.utility.IntVector(np.zeros(len(tris), np.int32))
    obj = os.path.join(scans, "tex.obj")
    o3d.io.write_triangle_mesh(obj, face)
    skinbank("add", bank, obj, "--id", "tex")
    back = os.path.join(out, "textured", "tex_back.obj")
    os.makedirs(os.path.dirname(back))
    skinbank("reconstitute", bank, "--skin", "tex", "-o", back)
    got = o3d.io.read_triangle_mesh(back, True)
    check(got.has_vertex_colors(), "textured obj: Open3D reads the vertex colours")
    check(got.has_textures(), "textured obj: Open3D finds the texture image beside it")
    if got.has_textures():
        check(np.array_equal(np.asarray(got.textures[0]), image), "textured obj: the image is the scan's")
    got_uv = np.asarray(got.triangle_uvs)
    check(got_uv.shape == (3 * len(tris), 2), f"textured obj: a texture coordinate per corner ({got_uv.shape})")
    if got_uv.shape == (3 * len(tris), 2):
        err = np.abs(got_uv - uv[tris.reshape(-1)]).max()
        check(err < 1e-6, f"textured obj: texture coordinates as the scan's (max error {err:.2g})")
    vt = sum(1 for line in open(back) if line.startswith("vt "))
    check(vt <= len(v), f"textured obj: {vt} vt for {len(v)} vertices, shared per vertex as Open3D's")

    if failures:
        sys.exit(f"{len(failures)} checks failed (files kept in {work})")
    subprocess.run(["rm", "-rf", work])


if __name__ == "__main__":
    main()
