#!/usr/bin/env python3
"""Reads a skinbank bank with h5py alone (no skinbank code), as docs/bank-format.md shows, and prints
a summary the C++ test (bank_format_test.cpp) compares with what it wrote.
Usage: read_bank_h5py.py BANK SUBJECT_ID"""
import json
import sys

import h5py
import numpy as np

def text(value):
    """A string attribute as str: fixed-length ones come back from h5py as numpy.bytes_."""
    return value.decode("utf-8") if isinstance(value, bytes) else value


path, subject_id = sys.argv[1], sys.argv[2]
with h5py.File(path, "r") as f:
    assert text(f.attrs["format"]) == "skinbank-bank", f.attrs["format"]
    assert int(f.attrs["layout_version"]) == 1
    subject_ids = sorted(f["subjects"])  # /staging is not part of the bank's content
    s = f["subjects"][subject_id]
    info = dict(s.attrs)
    params = json.loads(text(s.attrs["parameters"]))
    triangle = s["skin/triangle"][:]          # (V,) uint32, 0xffffffff = unmapped
    uvd = s["skin/uvd"][:]                    # (V, 3) float32: u, v, d
    mapped = s["skin/mapped"][:].astype(bool) # (V,)
    unmapped_vertex = s["unmapped/vertex"][:]      # (K,) scan vertex indices
    unmapped_position = s["unmapped/position"][:]  # (K, 3) float32, scan frame
    faces = s["faces"][:]                     # (F, 3) uint32
    base_vertices = s["base/vertices"][:]     # (N, 3) float32, scan frame
    rotation = s.attrs["to_scan_rotation"]    # (3, 3) float64, row-major
    template_vertices = f["template/vertices"][:]
    landmark_names = f["template/landmark_names"].asstr()[:]

    assert triangle.dtype == np.uint32 and uvd.dtype == np.float32 and faces.dtype == np.uint32
    assert np.array_equal(mapped, triangle != 0xFFFFFFFF)
    print("subjects=" + ",".join(subject_ids))
    print(f"vertex_count={int(info['vertex_count'])} mapped_count={int(info['mapped_count'])} "
          f"triangle_count={int(info['triangle_count'])} rows={len(triangle)},{len(faces)}")
    print("source_file=" + text(info["source_file"]) + " note=" + params["note"])
    print("rotation=" + ",".join(repr(float(x)) for x in rotation.ravel()))
    print(f"triangle_sum={int(triangle[mapped].astype(np.uint64).sum())}")
    print(f"uvd_bits_sum={int(uvd.view(np.uint32).astype(np.uint64).sum())}")
    print(f"unmapped={len(unmapped_vertex)} vertex_sum={int(unmapped_vertex.astype(np.uint64).sum())} "
          f"position_bits_sum={int(unmapped_position.view(np.uint32).astype(np.uint64).sum())}")
    print(f"faces_sum={int(faces.astype(np.uint64).sum())}")
    print(f"base_vertices={len(base_vertices)} template_vertices={len(template_vertices)}")
    print("landmarks=" + ",".join(landmark_names))
