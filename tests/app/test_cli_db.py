"""The ``hephaestos db`` commands."""

from __future__ import annotations

from click.testing import CliRunner

from hephaestos.domain_db import DomainDB, bundled_fixture, load_fixture
from hephaestos.app.cli import main


def _run(*args, env=None):
    return CliRunner().invoke(main, list(args), env=env, catch_exceptions=False)


def test_init_list_show_export(tmp_path):
    db = str(tmp_path / "d.sqlite")
    r = _run("db", "--db", db, "init")
    assert r.exit_code == 0 and "5 workpieces" in r.output
    r = _run("db", "list", "--db", db)
    assert r.exit_code == 0 and "WP-STIFF" in r.output and "linesel-1992" in r.output
    r = _run("db", "--db", db, "show", "thesis-mx")
    assert r.exit_code == 0 and "focal_length_mm: 16.0" in r.output
    out = tmp_path / "all.yaml"
    r = _run("db", "--db", db, "export", "--out", str(out))
    assert r.exit_code == 0 and r.output == ""
    exported = load_fixture(out)
    assert {w.code for w in exported.workpieces} == {w.code for w in bundled_fixture().workpieces}


def test_database_from_the_environment(tmp_path):
    db = tmp_path / "env.sqlite"
    r = _run("db", "init", "--empty", env={"HEPHAESTOS_DB": str(db)})
    assert r.exit_code == 0 and db.exists()
    r = _run("db", "list", env={"HEPHAESTOS_DB": str(db)})
    assert "empty" in r.output


def test_import_yaml_and_dxf_and_refusals(tmp_path):
    db = str(tmp_path / "d.sqlite")
    fixture = tmp_path / "one.yaml"
    fixture.write_text("version: 1\nlighting:\n  - {name: lamp, kind: diffuse}\n")
    assert _run("db", "--db", db, "import", str(fixture)).exit_code == 0
    r = _run("db", "--db", db, "import", str(fixture))
    assert r.exit_code == 1 and "already holds lighting 'lamp'" in r.output
    assert _run("db", "--db", db, "import", "--replace", str(fixture)).exit_code == 0

    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nlighting:\n  - {name: lamp2, kind: disco}\n")
    r = _run("db", "--db", db, "import", str(bad))
    assert r.exit_code == 1 and f"{bad}:3:" in r.output and "lighting[0].kind" in r.output

    from hephaestos.domain_db.dxf_import import export_dxf

    wp = bundled_fixture().workpieces[0]
    export_dxf(wp, tmp_path / "butt.dxf")
    r = _run("db", "--db", db, "import", str(tmp_path / "butt.dxf"), "--code", "WP-BUTT-CAD")
    assert r.exit_code == 0, r.output
    with DomainDB(db) as ddb:
        assert ddb.workpiece("WP-BUTT-CAD").seams == wp.seams
        assert [n for n, _ in ddb.names("lighting")] == ["lamp"]


def test_show_unknown_code(tmp_path):
    db = str(tmp_path / "d.sqlite")
    _run("db", "--db", db, "init", "--empty")
    r = _run("db", "--db", db, "show", "NOPE")
    assert r.exit_code == 1 and "no record 'NOPE'" in r.output


def test_read_only_commands_with_a_missing_database_say_so_and_create_nothing(tmp_path):
    db = tmp_path / "nowhere" / "d.sqlite"
    for args in (["db", "list"], ["db", "show", "WP-STIFF"], ["db", "export"], ["camera", "show", "thesis-mx"],
                 ["db", "scene", "WP-STIFF", "thesis-mx", "top-down-1m"]):
        r = _run(*args, "--db", str(db))
        assert r.exit_code == 1, args
        assert "no such domain database" in r.output and "hephaestos db init" in r.output, args
    image = tmp_path / "scene.png"
    image.write_bytes(b"")  # never read: the database is looked for first
    r = _run("hypotheses", str(image), "--workpiece", "WP-STIFF", "--camera", "thesis-mx", "--db", str(db),
             "--out", str(tmp_path / "h.json"))
    assert r.exit_code == 1 and "hephaestos db init" in r.output
    assert list(tmp_path.iterdir()) == [image]  # no folder, no empty database, no output


def test_export_never_overwrites_the_database(tmp_path):
    db = tmp_path / "d.sqlite"
    _run("db", "--db", str(db), "init", "--empty")
    before = db.read_bytes()
    r = _run("db", "--db", str(db), "export", "--out", str(db))
    assert r.exit_code == 2 and "is an input of the command" in r.output
    assert db.read_bytes() == before


def test_scene_prints_the_context_and_writes_the_expected_drawing(tmp_path):
    import json

    from hephaestos.formats.drawing import load_drawing

    db = str(tmp_path / "d.sqlite")
    _run("db", "--db", db, "init")
    out = tmp_path / "expected.json"
    r = _run("db", "--db", db, "scene", "WP-STIFF", "thesis-mx", "top-down-1m", "--lighting", "diffuse",
             "--expected", str(out))
    assert r.exit_code == 0, r.output
    ctx = json.loads(r.output)
    assert ctx["workpiece"] == "WP-STIFF" and ctx["pose"] == "top-down-1m" and ctx["lighting"] == "diffuse"
    assert ctx["px_per_mm"] > 1.0 and ctx["expected_directions"] == [0.0]
    drawing = load_drawing(out)
    assert any(line.attributes.model_extra.get("seam") == "F1" for line in drawing.lines)
    d2d = tmp_path / "expected.d2d"
    r = _run("db", "--db", db, "scene", "WP-BUTT", "thesis-mx", "top-down-1m", "--expected", str(d2d))
    assert r.exit_code == 0, r.output
    assert any(line.attributes.model_extra.get("seam") == "B1" for line in load_drawing(d2d).lines)
    r = _run("db", "--db", db, "scene", "WP-STIFF", "nikon", "top-down-1m")
    assert r.exit_code == 1 and "no camera 'nikon'" in r.output
