"""The Python module `skinbank` on a real scan: the bank's contents as numpy arrays, reconstitution
identical to the command line's output, the fit, mesh files, and errors with the library's messages.

Run by ctest (tests/python/CMakeLists.txt) with the module's folder on PYTHONPATH, SKINBANK_EXE set to the command line tool
and SKINBANK_DEFAULT_DATA to the data folder configured at build time.
"""
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import skinbank

DATA = Path(os.environ.get("SKINBANK_DATA") or os.environ["SKINBANK_DEFAULT_DATA"])
EXE = os.environ["SKINBANK_EXE"]


@pytest.fixture(scope="module")
def bank(tmp_path_factory):
    path = tmp_path_factory.mktemp("bank") / "bank.h5"
    b = skinbank.Bank(str(path))
    info = b.add(str(DATA / "facefuns" / "f26.ply"), id="f26")
    assert info["id"] == "f26"
    subprocess.run([EXE, "add", str(path), str(DATA / "facefuns" / "m56.ply"), "--id", "m56", "--stages", "2"],
                   check=True, capture_output=True)
    return b


def test_subjects_and_info(bank):
    assert bank.subjects() == ["f26", "m56"]
    info = bank.info("f26")
    assert info["vertex_count"] == 30204
    assert info["triangle_count"] == 59697
    assert info["source_file"] == "f26.ply"
    assert info["parameters"]["stages"] == 1


def test_base_and_skin_arrays(bank):
    vertices, faces = bank.base("f26")
    assert vertices.dtype == np.float32 and vertices.shape[1] == 3
    assert faces.dtype == np.uint32 and faces.shape[1] == 3
    assert faces.max() < len(vertices)
    skin = bank.skin("f26")
    assert skin.dtype.names == ("triangle", "u", "v", "d")
    assert len(skin) == 30204
    mapped = skin["triangle"] != 0xFFFFFFFF
    assert mapped.sum() == bank.info("f26")["mapped_count"]


@pytest.mark.parametrize("args,kwargs", [
    (["--skin", "f26"], dict(skin="f26")),
    (["--skin", "m56", "--outside", "crop"], dict(skin="m56", outside="crop")),
    (["--skin", "f26", "--shape", "m56", "--exaggerate", "0.5", "--weights", "nose=2"],
     dict(skin="f26", shape="m56", exaggerate=0.5, weights={"nose": 2.0})),
])
def test_reconstitute_is_the_command_lines_output(bank, tmp_path, args, kwargs):
    out = tmp_path / "cli.ply"
    subprocess.run([EXE, "reconstitute", bank.path, "-o", str(out), *args], check=True, capture_output=True)
    cli_vertices, cli_faces = skinbank.read_mesh(str(out))
    vertices, faces = bank.reconstitute(**kwargs)
    assert vertices.dtype == np.float32 and faces.dtype == np.uint32
    assert np.array_equal(vertices, cli_vertices)
    assert np.array_equal(faces, cli_faces)


def test_fit_and_mesh_round_trip(tmp_path):
    vertices, faces = skinbank.fit(str(DATA / "facefuns" / "f26.ply"))
    assert vertices.shape[1] == 3 and faces.shape[1] == 3
    path = tmp_path / "base.ply"
    skinbank.write_mesh(str(path), vertices, faces)
    v2, f2 = skinbank.read_mesh(str(path))
    assert np.array_equal(v2, vertices) and np.array_equal(f2, faces)


def test_errors_carry_the_librarys_messages(bank, tmp_path):
    with pytest.raises(skinbank.InvalidInput, match="--outside must be follow or crop, not 'inside'"):
        bank.reconstitute("f26", outside="inside")
    with pytest.raises(skinbank.StoreError):
        bank.reconstitute("nobody")
    with pytest.raises(skinbank.FormatError, match="no-such.ply"):
        skinbank.read_mesh(str(tmp_path / "no-such.ply"))
    with pytest.raises(skinbank.InvalidInput, match="unknown option 'colour'"):
        bank.add(str(DATA / "facefuns" / "f26.ply"), id="x", colour=1)
    assert issubclass(skinbank.InvalidInput, skinbank.Error)
    with pytest.raises(skinbank.InvalidInput, match="n x 3"):
        skinbank.write_mesh(str(tmp_path / "bad.ply"), np.zeros((4, 2)), np.zeros((1, 3)))
