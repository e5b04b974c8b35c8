"""A workpiece from a DXF drawing (written here with ezdxf), into the database and out unchanged."""

from __future__ import annotations

import re

import ezdxf
import pytest
from ezdxf import units

from hephaestos.domain_db import DomainDB, Fixture, bundled_fixture
from hephaestos.domain_db.dxf_import import APPID, DxfImportError, export_dxf, import_dxf
from hephaestos.domain_db.expected import workpiece_mesh


def _box_faces(x0, y0, z0, x1, y1, z1):
    return [
        [(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)],
        [(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)],
        [(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)],
        [(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)],
        [(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)],
        [(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)],
    ]


def _write_stiffened_plate(path, *, unit=units.MM, scale=1.0):
    """A groundplate (3DFACEs on its layer), a stiffener named by XDATA, two seams, some clutter."""
    doc = ezdxf.new("R2010")
    doc.units = unit
    doc.appids.add(APPID)
    msp = doc.modelspace()
    s = scale
    for face in _box_faces(0, 0, -10 * s, 600 * s, 400 * s, 0):
        msp.add_3dface(face, dxfattribs={"layer": "HPH-groundplate-G1"})
    for face in _box_faces(0, 295 * s, 0, 600 * s, 305 * s, 80 * s):
        e = msp.add_3dface(face, dxfattribs={"layer": "STEEL"})
        e.set_xdata(APPID, [(1000, "part=S1"), (1000, "kind=stiffener"), (1000, "description=Flat bar 80 x 10")])
    # A centre line drawn on the stiffener as a 3-D polyline, and a marking as an LWPOLYLINE.
    msp.add_polyline3d([(0, 300 * s, 80 * s), (300 * s, 300 * s, 80 * s), (600 * s, 300 * s, 80 * s)],
                       dxfattribs={"layer": "HPH-stiffener-S1"})
    msp.add_lwpolyline([(10 * s, 10 * s), (50 * s, 10 * s), (50 * s, 50 * s)], close=True,
                       dxfattribs={"layer": "HPH-groundplate-G1"})
    for code, y in (("F1", 295), ("F2", 305)):
        e = msp.add_line((0, y * s, 0), (600 * s, y * s, 0), dxfattribs={"layer": f"HPH-seam-fillet-{code}"})
        e.set_xdata(APPID, [(1000, "joins=S1,G1")])
    msp.add_text("title block", dxfattribs={"layer": "NOTES"})
    msp.add_line((0, -50, 0), (600, -50, 0), dxfattribs={"layer": "DIMENSIONS"})
    doc.saveas(path)


def test_dxf_workpiece_reads_parts_faces_edges_and_seams(tmp_path):
    path = tmp_path / "stiff.dxf"
    _write_stiffened_plate(path)
    result = import_dxf(path, code="WP-DXF", description="from CAD")
    wp = result.workpiece
    assert [(p.code, p.kind.value) for p in wp.parts] == [("G1", "groundplate"), ("S1", "stiffener")]
    g1, s1 = wp.parts
    assert len(g1.faces) == 6 and len(s1.faces) == 6 and s1.description == "Flat bar 80 x 10"
    assert g1.edges == [[(10.0, 10.0, 0.0), (50.0, 10.0, 0.0), (50.0, 50.0, 0.0), (10.0, 10.0, 0.0)]]
    assert s1.edges == [[(0.0, 300.0, 80.0), (300.0, 300.0, 80.0), (600.0, 300.0, 80.0)]]
    assert [(s.code, s.type.value, s.parts) for s in wp.seams] == [("F1", "fillet", ("S1", "G1")),
                                                                  ("F2", "fillet", ("S1", "G1"))]
    assert wp.seams[0].path == [(0.0, 295.0, 0.0), (600.0, 295.0, 0.0)]
    assert result.warnings and "2 entities" in result.warnings[0]


def test_dxf_workpiece_goes_into_the_database_and_out_unchanged(tmp_path):
    path = tmp_path / "stiff.dxf"
    _write_stiffened_plate(path)
    wp = import_dxf(path, code="WP-DXF").workpiece
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.import_fixture(Fixture(workpieces=[wp]))
        out = db.workpiece("WP-DXF")
    assert out == wp
    # And out as DXF again: the drawing reads back to the same workpiece.
    export_dxf(out, tmp_path / "again.dxf")
    assert import_dxf(tmp_path / "again.dxf", code="WP-DXF").workpiece == wp


def test_bundled_workpieces_survive_export_to_dxf_and_back(tmp_path):
    for wp in bundled_fixture().workpieces:
        export_dxf(wp, tmp_path / f"{wp.code}.dxf")
        back = import_dxf(tmp_path / f"{wp.code}.dxf", code=wp.code, description=wp.description).workpiece
        assert back.seams == wp.seams
        # Boxes come back as their faces: the same edges.
        a, b = workpiece_mesh(wp), workpiece_mesh(back)
        assert sorted(map(str, a.edges.round(9).tolist())) == sorted(map(str, b.edges.round(9).tolist()))


def test_dxf_units_are_scaled_to_millimetres(tmp_path):
    path = tmp_path / "metres.dxf"
    _write_stiffened_plate(path, unit=units.M, scale=0.001)
    wp = import_dxf(path).workpiece
    assert wp.code == "metres"
    assert wp.seams[0].path[1] == pytest.approx((600.0, 295.0, 0.0))
    # Forced units override the header.
    as_mm = import_dxf(path, units="mm").workpiece
    assert as_mm.seams[0].path[1] == pytest.approx((0.6, 0.295, 0.0))


def test_dxf_errors_name_the_entity_and_its_layer(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = units.MM
    doc.appids.add(APPID)
    msp = doc.modelspace()
    msp.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0)], dxfattribs={"layer": "HPH-spaceship-X1"})
    bad_seam = msp.add_line((0, 0, 0), (1, 0, 0), dxfattribs={"layer": "HPH-seam-butt-B1"})
    circle = msp.add_circle((0, 0), 5, dxfattribs={"layer": "HPH-plate-P1"})
    doc.saveas(tmp_path / "bad.dxf")
    with pytest.raises(DxfImportError) as info:
        import_dxf(tmp_path / "bad.dxf")
    text = str(info.value)
    assert "bad.dxf: 3DFACE #" in text and "'HPH-spaceship-X1': unknown part kind 'spaceship'" in text
    assert f"LINE #{bad_seam.dxf.handle} on layer 'HPH-seam-butt-B1'" in text and "joins=" in text
    assert f"CIRCLE #{circle.dxf.handle}" in text and "not read" in text


def test_dxf_seam_joining_an_unknown_part_is_refused(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = units.MM
    doc.appids.add(APPID)
    msp = doc.modelspace()
    msp.add_3dface([(0, 0, 0), (1, 0, 0), (1, 1, 0)], dxfattribs={"layer": "HPH-plate-P1"})
    msp.add_line((0, 0, 0), (1, 0, 0), dxfattribs={"layer": "HPH-seam-butt-B1"}).set_xdata(
        APPID, [(1000, "joins=P1,P7")])
    doc.saveas(tmp_path / "orphan.dxf")
    with pytest.raises(DxfImportError, match=r"orphan\.dxf: workpiece: .*B1.*P7"):
        import_dxf(tmp_path / "orphan.dxf")


def test_not_a_dxf_file(tmp_path):
    path = tmp_path / "x.dxf"
    path.write_text("hello\n")
    with pytest.raises(DxfImportError, match=r"x\.dxf: not a readable DXF file"):
        import_dxf(path)


def test_block_references_name_their_part_by_attributes(tmp_path):
    doc = ezdxf.new("R2010")
    doc.units = units.MM
    block = doc.blocks.new("FLATBAR")
    for face in _box_faces(0, 0, 0, 600, 10, 80):
        block.add_3dface(face)
    block.add_text("FB 80x10", dxfattribs={"insert": (10, 0)})  # an annotation: skipped, not an error
    block.add_attdef("PART", (0, 0))
    block.add_attdef("KIND", (0, 0))
    msp = doc.modelspace()
    for face in _box_faces(0, 0, -10, 600, 400, 0):
        msp.add_3dface(face, dxfattribs={"layer": "HPH-groundplate-G1"})
    for code, y in (("S1", 95.0), ("S2", 295.0)):
        msp.add_blockref("FLATBAR", (0, y, 0)).add_auto_attribs({"PART": code, "KIND": "stiffener"})
    doc.saveas(tmp_path / "blocks.dxf")
    wp = import_dxf(tmp_path / "blocks.dxf").workpiece
    assert [(p.code, p.kind.value, len(p.faces)) for p in wp.parts] == [
        ("G1", "groundplate", 6), ("S1", "stiffener", 6), ("S2", "stiffener", 6)]
    ys = sorted({pt[1] for face in wp.part("S2").faces for pt in face})
    assert ys == [295.0, 305.0]


def test_malformed_files_are_dxf_import_errors_naming_the_file(tmp_path):
    # ezdxf raised StopIteration on these, and a dozen other kinds on other broken files.
    for name, text in (("section.dxf", "0\nSECTION\n"), ("header.dxf", "0\nSECTION\n2\nHEADER\n9\n$ACADVER\n1\n"
                                                                       "AC1015\n9\nBLOCK\n0\nENDSEC\n0\nEOF\n")):
        path = tmp_path / name
        path.write_text(text)
        with pytest.raises(DxfImportError, match=rf"^{re.escape(str(path))}: not a readable DXF file"):
            import_dxf(path)


def test_blocks_inserting_blocks_are_expanded_within_a_bound(tmp_path):
    import time

    doc = ezdxf.new("R2010")
    for level in range(7):  # ten INSERTs of a block of ten INSERTs, ...: ten million lines
        block = doc.blocks.new(f"B{level}")
        if level == 0:
            block.add_line((0, 0, 0), (1, 0, 0), dxfattribs={"layer": "HPH-plate-P1"})
        for i in range(10 if level else 0):
            block.add_blockref(f"B{level - 1}", (i, 0, 0))
    doc.modelspace().add_blockref("B6", (0, 0, 0), dxfattribs={"layer": "HPH-plate-P1"})
    path = tmp_path / "nested.dxf"
    doc.saveas(path)
    start = time.perf_counter()
    with pytest.raises(DxfImportError, match=r"block references \(INSERT\) expand to more than 10000 entities"):
        import_dxf(path)
    assert time.perf_counter() - start < 20


def test_db_import_of_the_seams_dxf_names_what_it_is_and_stores_nothing(tmp_path):
    """The seams DXF of ``hypotheses --dxf`` is measured seams, not a workpiece: refused, saying so."""
    from click.testing import CliRunner

    from hephaestos.app.cli import main
    from tests.paths import ROOT

    db = tmp_path / "d.sqlite"
    runner = CliRunner()
    assert runner.invoke(main, ["db", "--db", str(db), "init"]).exit_code == 0
    seams = tmp_path / "seams.dxf"
    survey = runner.invoke(main, ["hypotheses", str(ROOT / "samples" / "workpiece-stiff.png"), "--workpiece",
                                  "WP-STIFF", "--camera", "thesis-mx", "--pose", "top-down-1m", "--db", str(db),
                                  "--out", str(tmp_path / "h.json"), "--dxf", str(seams)])
    assert survey.exit_code == 0, survey.output
    before = runner.invoke(main, ["db", "--db", str(db), "list"]).output
    result = runner.invoke(main, ["db", "--db", str(db), "import", str(seams)])
    assert result.exit_code == 1
    message = " ".join(result.output.split())
    assert f"{seams}: a seams DXF" in message and "1 line (seams F1) of workpiece 'WP-STIFF'" in message
    assert "not a workpiece drawing" in message and "HPH-<kind>-<code>" in message
    assert "unknown seam type" not in message
    assert runner.invoke(main, ["db", "--db", str(db), "list"]).output == before


def test_a_seams_dxf_without_its_header_mark_is_recognised_by_its_lines(tmp_path):
    # Files written before the header property HEPHAESTOS_CONTENT: SEAM- layers with a HEPHAESTOS id and workpiece.
    doc = ezdxf.new()
    doc.appids.add(APPID)
    for k, code in enumerate(("F1", "F2"), start=1):
        y = 295 + 10 * k
        line = doc.modelspace().add_line((0, y, 0), (600, y, 0), dxfattribs={"layer": "SEAM-FILLET"})
        line.set_xdata(APPID, [(1071, k), (1040, 0.9), (1000, f"seam={code}"), (1000, "parts=S1,G1"),
                               (1000, "workpiece=WP-STIFF")])
    doc.saveas(tmp_path / "old-seams.dxf")
    with pytest.raises(DxfImportError, match=r"a seams DXF .*2 lines \(seams F1, F2\) of workpiece 'WP-STIFF'"):
        import_dxf(tmp_path / "old-seams.dxf")
