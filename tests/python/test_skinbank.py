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
from coloured import coloured_copy

DATA = Path(os.environ.get("SKINBANK_DATA") or os.environ["SKINBANK_DEFAULT_DATA"])
EXE = os.environ["SKINBANK_EXE"]


@pytest.fixture(scope="module")
def coloured_f26(tmp_path_factory):
    """f26 with vertex colours: (its path, the colours)."""
    path = tmp_path_factory.mktemp("scans") / "f26.ply"
    return path, coloured_copy(DATA / "facefuns" / "f26.ply", path)


@pytest.fixture(scope="module")
def bank(tmp_path_factory, coloured_f26):
    path = tmp_path_factory.mktemp("bank") / "bank.h5"
    b = skinbank.Bank(str(path))
    info = b.add(str(coloured_f26[0]), id="f26")
    assert info["id"] == "f26"
    subprocess.run([EXE, "add", str(path), str(DATA / "facefuns" / "m56.ply"), "--id", "m56", "--stages", "2"],
                   check=True, capture_output=True)
    return b


def cli_header(ply):
    """The header lines of a PLY file."""
    with open(ply, "rb") as f:
        head = f.read(1 << 16)
    return head[:head.index(b"end_header")].decode("utf-8", "replace").splitlines()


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
    cli = skinbank.read_mesh(str(out))
    mesh = bank.reconstitute(**kwargs)
    assert mesh.vertices.dtype == np.float32 and mesh.faces.dtype == np.uint32
    assert np.array_equal(mesh.vertices, cli.vertices)
    assert np.array_equal(mesh.faces, cli.faces)
    comments = [line[len("comment "):] for line in cli_header(out) if line.startswith("comment ")]
    assert comments[0] == "written by skinbank" and mesh.provenance == comments[1:]


def test_an_index_bank_reads_as_the_bank_it_links_into(bank, tmp_path):
    # merge into a new bank links the subjects (an index, as skinbank-mpi and build --shard make).
    index = tmp_path / "index.h5"
    subprocess.run([EXE, "merge", str(index), bank.path], check=True, capture_output=True)
    linked = skinbank.Bank(str(index))
    assert linked.subjects() == bank.subjects()
    assert linked.info("m56")["source_hash"] == bank.info("m56")["source_hash"]
    assert np.array_equal(linked.skin("f26"), bank.skin("f26"))
    mesh = linked.reconstitute(skin="m56")
    expected = bank.reconstitute(skin="m56")
    assert np.array_equal(mesh.vertices, expected.vertices) and np.array_equal(mesh.faces, expected.faces)


def test_landmarks_and_report_are_the_command_lines(bank, tmp_path):
    out = tmp_path / "f26.csv"
    subprocess.run([EXE, "landmarks", str(bank.path), "--subject", "f26", "--frame", "normalized", "-o", str(out)],
                   check=True, capture_output=True)
    rows = [line.split(",") for line in out.read_text().splitlines()[1:]]
    points = bank.subject_landmarks("f26", frame="normalized")
    assert sorted(points) == sorted(r[0] for r in rows)
    for name, x, y, z in rows:
        assert np.allclose(points[name], (float(x), float(y), float(z)), rtol=0, atol=1e-5)
    assert bank.subject_landmarks("f26") != points  # the scan frame is another
    with pytest.raises(skinbank.OptionError, match="frame: must be scan or normalized, not 'sideways'"):
        bank.subject_landmarks("f26", frame="sideways")
    r = bank.report(str(tmp_path / "r.html"), thumbnails=False)
    assert r["subjects"] == 2 and r["refused"] == 0
    assert "f26" in (tmp_path / "r.html").read_text()


def test_fit_and_mesh_round_trip(tmp_path):
    vertices, faces = skinbank.fit(str(DATA / "facefuns" / "f26.ply"))
    assert vertices.shape[1] == 3 and faces.shape[1] == 3
    path = tmp_path / "base.ply"
    skinbank.write_mesh(str(path), vertices, faces)
    back = skinbank.read_mesh(str(path))
    assert np.array_equal(back.vertices, vertices) and np.array_equal(back.faces, faces)
    assert back.colors is None and back.normals is None and back.uvs is None and back.texture is None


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


def test_colours_survive_a_round_trip_from_python(bank, coloured_f26):
    mesh = bank.reconstitute("f26")
    assert mesh.colors is not None and mesh.colors.dtype == np.uint8
    assert np.array_equal(mesh.colors, coloured_f26[1])  # vertices in scan order, colours as stored
    assert mesh.normals is None and mesh.uvs is None and mesh.texture is None
    exaggerated = bank.reconstitute("f26", exaggerate=0.5)
    assert np.array_equal(exaggerated.colors, coloured_f26[1])


def test_write_mesh_keeps_attributes_and_writes_provenance(bank, tmp_path):
    mesh = bank.reconstitute("f26", exaggerate=0.5)
    mesh.normals = -mesh.vertices / np.linalg.norm(mesh.vertices, axis=1, keepdims=True)
    for name in ["out.ply", "out.obj"]:
        skinbank.write_mesh(str(tmp_path / name), mesh)
        back = skinbank.read_mesh(str(tmp_path / name))
        assert np.array_equal(back.vertices, mesh.vertices) and np.array_equal(back.faces, mesh.faces)
        if name == "out.ply":
            assert np.array_equal(back.colors, mesh.colors) and np.array_equal(back.normals, mesh.normals)
        else:  # OBJ stores colours as floats (and its reader reads no normals)
            assert np.allclose(back.colors * 255, mesh.colors, rtol=0, atol=0.01)
    header = cli_header(tmp_path / "out.ply")
    assert any("made by skinbank" in line and "reconstitute" in line for line in header)
    assert any("(Python write_mesh)" in line for line in header)
    uvs = np.zeros((len(mesh.faces), 3, 2), np.float32)
    uvs[:, :, 0] = 0.25
    skinbank.write_mesh(str(tmp_path / "corners.ply"), skinbank.Mesh(mesh.vertices, mesh.faces, uvs=uvs))
    assert np.array_equal(skinbank.read_mesh(str(tmp_path / "corners.ply")).uvs, uvs)
    with pytest.raises(skinbank.InvalidInput, match="colors has 3 rows, not 30204"):
        skinbank.Mesh(mesh.vertices, mesh.faces, colors=np.zeros((3, 3), np.uint8))
    with pytest.raises(skinbank.InvalidInput, match="faces: index 30204 is out of range"):
        skinbank.Mesh(mesh.vertices, np.array([[0, 1, 30204]]))
    with pytest.raises(skinbank.FormatError, match="no-such.png"):
        skinbank.write_mesh(str(tmp_path / "t.obj"),
                            skinbank.Mesh(mesh.vertices, mesh.faces, texture=str(tmp_path / "no-such.png")))


def test_bases_and_landmarks_stack_in_subjects_order(bank, tmp_path):
    ids = bank.subjects()
    stack, faces = bank.bases()
    assert stack.dtype == np.float32 and stack.shape == (len(ids), 1833, 3)
    assert np.array_equal(faces, bank.base(ids[0])[1])
    scan_stack, _ = bank.bases(frame="scan")
    for i, id in enumerate(ids):
        assert np.array_equal(scan_stack[i], bank.base(id)[0])
        assert np.array_equal(stack[i], bank.base(id, frame="normalized")[0])
    # The normalized frame is the one export --bases writes.
    assert bank.export_bases(str(tmp_path / "bases"))["subjects"] == ids
    for i, id in enumerate(ids):
        assert np.allclose(skinbank.read_mesh(str(tmp_path / "bases" / (id + ".ply"))).vertices, stack[i],
                           rtol=0, atol=1e-6)
    names, points = bank.landmarks()
    assert points.shape == (len(ids), len(names), 3) and points.dtype == np.float32
    for i, id in enumerate(ids):
        by_name = bank.subject_landmarks(id, frame="normalized")
        assert sorted(by_name) == sorted(names)
        for k, name in enumerate(names):
            assert np.allclose(points[i, k], by_name[name], rtol=0, atol=1e-6)
    assert bank.bases(subjects=["m56"])[0].shape == (1, 1833, 3)
    with pytest.raises(skinbank.StoreError, match="nobody"):
        bank.bases(subjects=["f26", "nobody"])


def test_verify_center_render_and_regions(bank, tmp_path):
    v = bank.verify()
    assert v["ok"] and v["subjects"] == 2 and v["subjects_reconstituted"] == 2 and v["problems"] == []
    center = bank.center(output=str(tmp_path / "center.ply"))
    subprocess.run([EXE, "center", bank.path, "-o", str(tmp_path / "cli.ply")], check=True, capture_output=True)
    assert np.array_equal(center.vertices, skinbank.read_mesh(str(tmp_path / "cli.ply")).vertices)
    assert center.provenance and "center" in center.provenance[0]
    assert np.array_equal(bank.center(subjects=["f26"]).vertices, bank.base("f26", frame="normalized")[0])
    r = bank.render(str(tmp_path / "b.png"), subject=["f26", "m56"], what="base", size="64x48")
    assert r["pictures"] == 2 and (tmp_path / "b.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = skinbank.render(str(tmp_path / "center.ply"), str(tmp_path / "c.png"), size="32", view="front,left")
    assert r["pictures"] == 2 and r["width"] >= 64 and (tmp_path / "c.png").exists()
    regions = bank.regions(str(tmp_path / "regions.json"))
    assert "nose" in regions["regions"] and (tmp_path / "regions.json").exists()
    with pytest.raises(skinbank.OptionError, match="size") as e:
        skinbank.render(str(tmp_path / "center.ply"), str(tmp_path / "c.png"), size="0x0")
    assert e.value.option == "size"


def test_export_displacement_map_and_print(bank, tmp_path):
    d = bank.export_displacement_map(str(tmp_path / "f26.png"), "f26", 64, padding=2)
    assert d["size"] == 64 and not d["float"] and d["covered_texels"] > 0
    assert (tmp_path / "f26.png").exists() and (tmp_path / "f26.png.json").exists()
    with pytest.raises(skinbank.InvalidInput, match="did you mean 'padding'"):
        bank.export_displacement_map(str(tmp_path / "x.png"), "f26", 64, paddin=2)
    p = skinbank.print_mesh(bank.path, str(tmp_path / "f26.stl"), skin="f26", height="40mm", voxel="0.7mm")
    assert p["closed_manifold"] and p["triangles"] > 0 and (tmp_path / "f26.stl").exists()
    with pytest.raises(skinbank.OptionError, match="height"):
        skinbank.print_mesh(bank.path, str(tmp_path / "x.stl"), skin="f26", height="tall")
    assert "print_mesh" in dir(skinbank)


def test_build_from_a_list_skips_what_is_stored_and_reports_a_failed_row(bank, coloured_f26, tmp_path):
    r = bank.build(scans={"f26": str(coloured_f26[0]), "m56": str(DATA / "facefuns" / "m56.ply"),
                          "gone": str(tmp_path / "gone.ply")}, jobs=1)
    status = {row["id"]: row["status"] for row in r["rows"]}
    assert status == {"f26": "skipped", "m56": "skipped", "gone": "failed"}
    assert r["failed"] == 1 and "gone.ply" in [row for row in r["rows"] if row["id"] == "gone"][0]["error"]
    with pytest.raises(skinbank.InvalidInput, match="one of manifest= and scans="):
        bank.build()
    with pytest.raises(skinbank.OptionError, match="jobs"):
        bank.build(scans=[str(coloured_f26[0])], jobs="two")


def test_subject_management_on_a_copy(bank, tmp_path):
    copy = skinbank.Bank(str(tmp_path / "copy.h5"))
    m = copy.merge([bank.path], copy=True)
    assert m["created"] and [s[0] for s in m["subjects"]] == ["f26", "m56"]
    copy.rename("f26", "anna")
    copy.remove(["m56"])
    with pytest.raises(skinbank.StoreError):
        copy.remove(["m56"])
    c = copy.compact()
    assert c["subjects"] == 1 and c["bytes_after"] < c["bytes_before"]
    assert copy.subjects() == ["anna"]
    assert np.array_equal(copy.skin("anna"), bank.skin("f26"))


def test_augment_returns_meshes_with_the_skins_colours(bank, coloured_f26, tmp_path):
    scan = str(DATA / "facefuns" / "m26.ply")
    mesh = bank.augment(scan, "f26", output=str(tmp_path / "a.ply"))
    assert np.array_equal(mesh.colors, coloured_f26[1])
    assert np.array_equal(mesh.vertices, skinbank.read_mesh(str(tmp_path / "a.ply")).vertices)
    assert "augment" in " ".join(mesh.provenance) or "fitted to m26.ply" in " ".join(mesh.provenance)
    with pytest.raises(skinbank.InvalidInput, match="unknown option 'input'"):
        bank.augment(scan, "f26", input=scan)


def test_detect_landmarks_finds_those_the_subject_was_fitted_with(bank, coloured_f26):
    names, points, check = skinbank.detect_landmarks(str(coloured_f26[0]))
    assert points.shape == (len(names), 3) and check["fit_quality"] > 0.5
    stored = bank.subject_landmarks("f26")
    assert sorted(stored) == sorted(names)
    for name, p in zip(names, points):
        assert np.allclose(p, stored[name], rtol=0, atol=1e-4)


def test_a_fit_the_quality_check_refuses_raises_fit_refused(bank, coloured_f26, tmp_path):
    # f26's own landmarks, each given another's name: no similarity brings the template onto them.
    stored = bank.subject_landmarks("f26")
    names = sorted(stored)
    rows = [f"{name},{','.join(map(str, stored[other]))}" for name, other in zip(names, names[7:] + names[:7])]
    (tmp_path / "wrong.csv").write_text("\n".join(rows) + "\n")
    path = tmp_path / "new.h5"
    with pytest.raises(skinbank.FitRefused, match="f26.ply: the fit is not trustworthy"):
        skinbank.Bank(str(path)).add(str(coloured_f26[0]), landmarks=str(tmp_path / "wrong.csv"))
    assert issubclass(skinbank.FitRefused, skinbank.InvalidInput) and not path.exists()


def test_every_public_name_is_in_the_type_stubs():
    import ast
    stub = ast.parse((Path(skinbank.__file__).parent / "skinbank.pyi").read_text())
    top = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    top |= {t.id for n in stub.body if isinstance(n, ast.AnnAssign) for t in [n.target]}
    public = {name for name in dir(skinbank) if not name.startswith("_")}
    assert public - top == set()
    for cls in ["Bank", "Mesh"]:
        node = next(n for n in stub.body if isinstance(n, ast.ClassDef) and n.name == cls)
        members = {n.name for n in node.body if isinstance(n, ast.FunctionDef)}
        members |= {n.target.id for n in node.body if isinstance(n, ast.AnnAssign)}
        assert {m for m in dir(getattr(skinbank, cls)) if not m.startswith("_")} - members == set(), cls


def test_the_gil_is_released_while_an_operation_works(bank):
    import threading
    import time

    def count_until(event):
        ticks = 0
        while not event.is_set():
            ticks += 1
        return ticks

    alone = threading.Event()
    threading.Timer(0.2, alone.set).start()
    rate = count_until(alone) / 0.2  # of this loop, on its own

    started, done, took = threading.Event(), threading.Event(), []

    def work():
        started.set()
        start = time.perf_counter()
        bank.verify()
        took.append(time.perf_counter() - start)
        done.set()

    thread = threading.Thread(target=work)
    thread.start()
    started.wait()
    ticks = count_until(done)  # this thread runs only while verify() lets go of the GIL
    thread.join()
    assert ticks > 0.25 * rate * took[0], (ticks, rate, took)


def test_texture_coordinates_and_the_texture_image_go_with_the_mesh(tmp_path):
    face = skinbank.read_mesh(str(DATA / "ict-facekit" / "identity000.obj"))
    assert face.uvs is not None and face.uvs.shape == (len(face.faces), 3, 2)  # per corner: seams
    skinbank.render(str(DATA / "facefuns" / "f26.ply"), str(tmp_path / "skin.png"), size="16")
    face.texture = str(tmp_path / "skin.png")
    (tmp_path / "out").mkdir()
    for name in ["face.obj", "face.ply"]:
        skinbank.write_mesh(str(tmp_path / "out" / name), face)
        back = skinbank.read_mesh(str(tmp_path / "out" / name))
        assert np.array_equal(back.uvs, face.uvs)
        assert back.texture == tmp_path / "out" / "skin.png"  # copied beside the output
    assert (tmp_path / "out" / "skin.png").read_bytes() == (tmp_path / "skin.png").read_bytes()


def test_texture_coordinates_survive_a_round_trip_from_python(tmp_path):
    scan_path = DATA / "ict-facekit" / "identity000.obj"
    bank = skinbank.Bank(str(tmp_path / "ict.h5"))
    bank.add(str(scan_path), landmarks=str(DATA / "ict-facekit" / "landmarks_68.csv"))
    scan = skinbank.read_mesh(str(scan_path))
    mesh = bank.reconstitute("identity000")
    assert np.array_equal(mesh.faces, scan.faces)
    assert mesh.uvs is not None and np.array_equal(mesh.uvs, scan.uvs)  # per corner, as the scan has them
