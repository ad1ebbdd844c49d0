#!/usr/bin/env python3
"""A 3MF file `skinbank print` writes, opened by Savitar, the 3MF library of the Cura slicer (a user's
tool, not ours): one mesh node, unit millimetre, the triangle count the command reported, and a part
60 mm tall. Exits 77 (skipped) when Savitar cannot be imported.

Usage: savitar_check.py  (SKINBANK_EXE: the command; SKINBANK_DATA or SKINBANK_DEFAULT_DATA: the data)
"""
import json
import os
import shutil
import struct
import subprocess
import sys
import tempfile
import zipfile

try:
    import Savitar
except ImportError as e:
    print(f"skipped: Savitar cannot be imported ({e}); apt-get install python3-savitar")
    sys.exit(77)

EXE = os.environ["SKINBANK_EXE"]
DATA = os.environ.get("SKINBANK_DATA") or os.environ["SKINBANK_DEFAULT_DATA"]
failures = []


def check(condition, what):
    print(("ok   " if condition else "FAIL ") + what)
    if not condition:
        failures.append(what)


def main():
    work = tempfile.mkdtemp(prefix="skinbank-savitar-")
    try:
        part = os.path.join(work, "f26.3mf")
        r = subprocess.run([EXE, "print", os.path.join(DATA, "facefuns", "f26.ply"), "-o", part,
                            "--height", "60mm", "--voxel", "0.5mm", "--json"], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"skinbank print failed ({r.returncode}):\n{r.stdout}{r.stderr}")
        summary = json.loads(r.stdout)
        # As Cura's 3MF reader does: the package's model part, parsed by Savitar.
        with zipfile.ZipFile(part) as package:
            scene = Savitar.ThreeMFParser().parse(package.read("3D/3dmodel.model"))
        check(scene.getUnit() == "millimeter", f"unit {scene.getUnit()!r} is millimeter")
        nodes = scene.getSceneNodes()
        check(len(nodes) == 1, f"{len(nodes)} scene node")
        mesh = nodes[0].getMeshData()
        faces = len(mesh.getFacesAsBytes()) // 12  # three 32-bit indices each
        check(faces == summary["triangle_count"], f"{faces} triangles, as reported ({summary['triangle_count']})")
        flat = mesh.getVerticesAsBytes()
        ys = [struct.unpack_from("<f", flat, o + 4)[0] for o in range(0, len(flat), 12)]
        height = max(ys) - min(ys)
        check(abs(height - 60.0) < 0.05, f"height {height:.3f} mm within 0.05 mm of 60")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    if failures:
        sys.exit(f"{len(failures)} checks failed")


if __name__ == "__main__":
    main()
