"""A dataset builder's session from Python, the evidence of the module's reach: shared scans (igea and
the facefuns faces, f26 given vertex colours) built into a bank, verified, their base models stacked and
a PCA of the stack, whose first mode is shape in the template's normalized frame where in the scan frame
it is igea's scale (its units are about 0.1 tall, the faces' millimetres), and f26's colours kept
through reconstitute.

Run by ctest (tests/python/CMakeLists.txt) on all 13 scans, labelled large; in the default suite
test_skinbank.py checks each step on a bank of two. SKINBANK_SESSION_SCANS chooses other scans (ids,
comma-separated; igea and f26 among them). Prints the PCA's figures (docs/python.md quotes the 13 scans').
"""
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import skinbank
from coloured import coloured_copy

DATA = Path(os.environ.get("SKINBANK_DATA") or os.environ["SKINBANK_DEFAULT_DATA"])
ALL = ["igea", "f18", "f26", "f36", "f46", "f56", "f66", "m18", "m26", "m36", "m46", "m56", "m66"]


def explained(stack):
    """The fraction of the variance on each principal mode of a stack of shapes (n x v x 3)."""
    x = stack.reshape(len(stack), -1).astype(np.float64)
    x -= x.mean(axis=0)
    s = np.linalg.svd(x, compute_uv=False)
    return s**2 / (s**2).sum()


def main():
    ids = os.environ.get("SKINBANK_SESSION_SCANS", ",".join(ALL)).split(",")
    first_mode_limit = float(os.environ.get("SKINBANK_SESSION_FIRST_MODE", "0.8"))
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scans = {id: DATA / ("igea.ply" if id == "igea" else f"facefuns/{id}.ply") for id in ids}
        colours = coloured_copy(scans["f26"], tmp / "f26.ply")
        scans["f26"] = tmp / "f26.ply"
        bank = skinbank.Bank(str(tmp / "bank.h5"))
        start = time.monotonic()
        built = bank.build(scans={id: str(p) for id, p in scans.items()})
        print(f"built {built['added']} subjects in {time.monotonic() - start:.1f} s ({built['jobs']} at once)")
        assert built["added"] == len(ids) and built["failed"] == 0, built["rows"]
        assert bank.subjects() == sorted(ids)

        verified = bank.verify()
        assert verified["ok"], verified["problems"]
        assert verified["subjects_reconstituted"] == len(ids)

        stack, faces = bank.bases()  # the template's normalized frame
        assert stack.shape == (len(ids), 1833, 3) and stack.dtype == np.float32 and faces.shape == (3592, 3)
        normalized = explained(stack)
        scan = explained(bank.bases(frame="scan")[0])
        print("PCA of the base models, variance on the first modes:")
        print("  normalized frame: " + " / ".join(f"{100 * r:.1f}%" for r in normalized[:3]))
        print("  scan frame:       " + " / ".join(f"{100 * r:.1f}%" for r in scan[:3]))
        assert normalized[0] < first_mode_limit, normalized[:3]
        assert scan[0] > 0.95, scan[:3]  # igea's scale against the faces' millimetres

        names, landmarks = bank.landmarks()
        assert landmarks.shape == (len(ids), len(names), 3)

        mesh = bank.reconstitute("f26")
        assert np.array_equal(mesh.colors, colours)
        assert np.array_equal(mesh.vertices.shape, (30204, 3))
        print(f"f26 reconstituted with its {len(mesh.colors)} vertex colours")


if __name__ == "__main__":
    sys.exit(main())
