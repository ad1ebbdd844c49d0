"""The Python module `skinbank` on a real scan: the bank's contents as numpy arrays, reconstitution
identical to the command line's output, an index bank (links into another bank) read alike, landmarks
and the report as the command writes them, the fit, mesh files, and errors with the library's messages.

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


def test_an_index_bank_reads_as_the_bank_it_links_into(bank, tmp_path):
    # merge into a new bank links the subjects (an index, as skinbank-mpi and build --shard make).
    index = tmp_path / "index.h5"
    subprocess.run([EXE, "merge", str(index), bank.path], check=True, capture_output=True)
    linked = skinbank.Bank(str(index))
    assert linked.subjects() == bank.subjects()
    assert linked.info("m56")["source_hash"] == bank.info("m56")["source_hash"]
    assert np.array_equal(linked.skin("f26"), bank.skin("f26"))
    vertices, faces = linked.reconstitute(skin="m56")
    expected_vertices, expected_faces = bank.reconstitute(skin="m56")
    assert np.array_equal(vertices, expected_vertices) and np.array_equal(faces, expected_faces)


def test_landmarks_and_report_are_the_command_lines(bank, tmp_path):
    out = tmp_path / "f26.csv"
    subprocess.run([EXE, "landmarks", str(bank.path), "--subject", "f26", "--frame", "normalized", "-o", str(out)],
                   check=True, capture_output=True)
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    points = bank.landmarks("f26", frame="normalized")
    assert sorted(points) == sorted(r[0] for r in rows)
    for name, x, y, z in rows:
        assert np.allclose(points[name], (float(x), float(y), float(z)), rtol=0, atol=1e-5)
    assert bank.landmarks("f26") != points  # the scan frame is another
    with pytest.raises(skinbank.InvalidInput, match="scan or normalized"):
        bank.landmarks("f26", frame="sideways")
    r = bank.report(str(tmp_path / "r.html"), thumbnails=False)
    assert r["subjects"] == 2 and r["refused"] == 0
    assert "f26" in (tmp_path / "r.html").read_text()


def test_fit_and_mesh_round_trip(tmp_path):
    vertices, faces = skinbank.fit(str(DATA / "facefuns" / "f26.ply"))
    assert vertices.shape[1] == 3 and faces.shape[1] == 3
    path = tmp_path / "base.ply"
    skinbank.write_mesh(str(path), vertices, faces)
    v2, f2 = skinbank.read_mesh(str(path))
    assert np.array_equal(v2, vertices) and np.array_equal(f2, faces)


def test_errors_carry_the_librarys_messages(bank, tmp_path):
    with pytest.raises(skinbank.InvalidInput, match="outside: must be follow or crop, not 'inside'"):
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


@pytest.mark.parametrize("keywords, option", [
    ({"max_offset": float("nan")}, "max_offset: nan is not a finite number"),
    ({"max_offset": -1}, "max_offset: must be positive, not -1"),
    ({"max_offset": float("inf")}, "max_offset: inf is not a finite number"),
    ({"max_offset": 0}, "max_offset: must be positive, not 0"),
    ({"footprint": float("nan")}, "footprint: nan is not a finite number"),
    ({"replace": "yes"}, "replace: must be True or False, not str"),
    ({"stages": "2"}, "stages: must be an int, not str"),
    ({"stages": True}, "stages: must be an int, not bool"),
    ({"id": ""}, "id: '' is an invalid subject id"),
    ({"tolerance": 0}, "candidate_tolerance: must be positive, not 0"),  # the old name, an alias
    ({"max_ofset": 1}, "did you mean 'max_offset'"),
])
def test_keywords_are_checked_as_the_command_line_checks_flags(tmp_path, keywords, option):
    path = tmp_path / "new.h5"
    with pytest.raises(skinbank.InvalidInput, match=option.replace("(", r"\(").replace(")", r"\)")):
        skinbank.Bank(str(path)).add(str(DATA / "facefuns" / "f26.ply"), **keywords)
    assert not path.exists()  # refused before the bank was made


def test_bad_reconstitute_and_fit_keywords_are_skinbank_errors(bank):
    with pytest.raises(skinbank.InvalidInput, match="exaggerate: nan is not a finite number"):
        bank.reconstitute("f26", exaggerate=float("nan"))
    with pytest.raises(skinbank.InvalidInput, match="center: must be a str or a list of str, not int"):
        bank.reconstitute("f26", exaggerate=0.5, center=3)
    with pytest.raises(skinbank.InvalidInput, match="normal_agreement: must be 0 to 1, not 2"):
        skinbank.fit(str(DATA / "facefuns" / "f26.ply"), normal_agreement=2)


def test_docstrings_list_every_keyword_with_its_default():
    doc = skinbank.Bank.add.__doc__
    for line in ["max_offset (number, positive): Largest offset |d| a mapped vertex may have", "default 0.02",
                 "candidate_tolerance", "stages (integer, 1 or 2)", "unit (choice, mm, cm or m)"]:
        assert line in doc, line
    assert "exaggerate (number, finite)" in skinbank.Bank.reconstitute.__doc__
    assert "footprint (number, at least 0)" in skinbank.fit.__doc__
