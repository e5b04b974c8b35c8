"""The domain database on SQLite: round trips, transactions, migrations."""

from __future__ import annotations

import sqlite3

import pytest

from hephaestos.domain_db import (
    Camera,
    DomainDB,
    Fixture,
    Lighting,
    RecordExists,
    RecordNotFound,
    bundled_fixture,
    default_db_path,
    dumps_fixture,
    load_fixture,
    loads_fixture,
)
from hephaestos.domain_db.models import Part, Workpiece
from hephaestos.domain_db.schema import MIGRATIONS, SCHEMA_VERSION, _statements, current_version
from hephaestos.domain_db.store import KINDS
from tests.paths import ROOT


def _by_key(fixture: Fixture) -> dict:
    return {kind: {getattr(r, "code", None) or r.name: r for r in getattr(fixture, kind)} for kind in KINDS}


def test_bundled_fixture_round_trips_through_the_database(tmp_path):
    fixture = bundled_fixture()
    with DomainDB(tmp_path / "ddb.sqlite") as db:
        db.import_fixture(fixture)
        out = db.export()
    assert _by_key(out) == _by_key(fixture)
    # Written out and read back, the text is stable too.
    text = dumps_fixture(out)
    assert dumps_fixture(loads_fixture(text)) == text


def test_every_fixture_file_round_trips_record_for_record(tmp_path):
    from hephaestos.domain_db.fixtures import BUNDLED_DIR

    for path in sorted(BUNDLED_DIR.glob("*.yaml")):
        fixture = load_fixture(path)
        with DomainDB(tmp_path / f"{path.stem}.sqlite") as db:
            db.import_fixture(fixture)
            assert _by_key(db.export()) == _by_key(fixture), path.name


def test_bundled_fixtures_hold_what_the_brief_asks_for():
    f = bundled_fixture()
    wps = {w.code: w for w in f.workpieces}
    assert [p.kind.value for p in wps["WP-BUTT"].parts] == ["groundplate", "groundplate"]
    assert [s.type.value for s in wps["WP-BUTT"].seams] == ["butt"]
    assert [s.type.value for s in wps["WP-STIFF"].seams] == ["fillet", "fillet"]
    assert [s.type.value for s in wps["WP-TSTRUT"].seams] == ["fillet", "fillet"]
    assert [s.type.value for s in wps["WP-LSTRUT"].seams] == ["corner"]
    kinds = {p.kind.value for w in f.workpieces for p in w.parts}
    assert {"bracket", "wall", "stiffener", "t_strut", "l_strut"} <= kinds
    cams = {c.name: c for c in f.cameras}
    assert cams["thesis-mx"].thesis is not None and cams["dtu-calibrated"].distortion.k1 == -0.25888
    assert {p.name for p in f.pothole_models} == {"pothole-2ft"}
    assert f.pothole_models[0].diameter_mm == pytest.approx(609.6)
    linesel = {r.name: r for r in f.rule_parameter_sets}["linesel-1992"].values()
    assert (linesel["MAXLINELENGTH"], linesel["MINLINELENGTH"], linesel["DISTANCE1"], linesel["DISTANCE2"]) == (
        50, 20, 15, 5)


def test_values_keep_their_types_and_bits(tmp_path):
    third = 1.0 / 3.0
    cam = Camera(name="c", width=10, height=10, intrinsics={"fx": third, "fy": 2.0, "cx": 4.5, "cy": -1e-300})
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.put(cam)
        back = db.camera("c")
        rps = bundled_fixture().rule_parameter_sets[0]
        db.put(rps)
        values = db.rule_parameter_set(rps.name).values()
    assert back == cam and back.intrinsics.fx == third
    assert isinstance(values["MAXLINELENGTH"], int) and values == rps.values()


def test_import_refuses_to_overwrite_and_changes_nothing(tmp_path):
    f = bundled_fixture()
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.import_fixture(Fixture(workpieces=f.workpieces[:1]))
        new_light = Lighting(name="new-light")
        with pytest.raises(RecordExists, match="WP-BUTT"):
            db.import_fixture(Fixture(lighting=[new_light], workpieces=f.workpieces[:1]))
        assert db.names("lighting") == []
        changed = f.workpieces[0].model_copy(update={"description": "changed"})
        db.import_fixture(Fixture(workpieces=[changed]), replace=True)
        assert db.workpiece("WP-BUTT").description == "changed"


def test_a_failing_record_rolls_back_the_whole_import(tmp_path):
    good = bundled_fixture().workpieces[0]
    # A record that slipped past validation (a wrong kind) fails on the
    # table's CHECK constraint after the good one was written.
    bad_part = Part.model_construct(code="X", kind=type("K", (), {"value": "spaceship"})(), description="",
                                    boxes=[], faces=[], edges=[])
    bad = Workpiece.model_construct(code="BAD", description="", parts=[bad_part], seams=[])
    fixture = Fixture.model_construct(version=1, workpieces=[good, bad], cameras=[], poses=[], lighting=[],
                                      pothole_models=[], rule_parameter_sets=[])
    with DomainDB(tmp_path / "d.sqlite") as db:
        with pytest.raises(sqlite3.IntegrityError):
            db.import_fixture(fixture)
        assert db.names("workpieces") == []


def test_unknown_record_names_the_file_and_what_is_known(tmp_path):
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.import_fixture(bundled_fixture())
        with pytest.raises(RecordNotFound, match=r"d\.sqlite.*no camera 'nikon'.*thesis-mx"):
            db.camera("nikon")
        db.delete("cameras", "thesis-mx")
        assert "thesis-mx" not in {n for n, _ in db.names("cameras")}


def test_default_path_comes_from_the_environment(tmp_path, monkeypatch):
    target = tmp_path / "sub" / "env.sqlite"
    monkeypatch.setenv("HEPHAESTOS_DB", str(target))
    assert default_db_path() == target
    with DomainDB() as db:
        assert db.path == target
    assert target.exists()
    monkeypatch.delenv("HEPHAESTOS_DB")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    assert default_db_path() == tmp_path / "xdg" / "hephaestos" / "domain.sqlite"


def _make_version_1(path) -> None:
    conn = sqlite3.connect(path, isolation_level=None)
    for statement in _statements(MIGRATIONS[0]):
        conn.execute(statement)
    conn.execute("UPDATE schema_version SET version = 1")
    conn.execute(
        "INSERT INTO cameras (name, description, width, height, model, fx, fy, cx, cy, skew) "
        "VALUES ('old', 'from version 1', 640, 480, 'pinhole', 500, 500, 319.5, 239.5, 0)"
    )
    conn.execute("INSERT INTO workpieces (code, description) VALUES ('W', 'old workpiece')")
    conn.execute("INSERT INTO parts (workpiece_id, seq, code, kind) VALUES (1, 0, 'G1', 'groundplate')")
    conn.execute("INSERT INTO part_elements (part_id, seq, element, points) "
                 "VALUES (1, 0, 'box', '[[0,0,-5],[10,10,0]]')")
    conn.execute("INSERT INTO parts (workpiece_id, seq, code, kind) VALUES (1, 1, 'G2', 'groundplate')")
    conn.execute("INSERT INTO part_elements (part_id, seq, element, points) "
                 "VALUES (2, 0, 'box', '[[10,0,-5],[20,10,0]]')")
    conn.execute("INSERT INTO seams (workpiece_id, seq, code, type, part_a, part_b, path) "
                 "VALUES (1, 0, 'B1', 'butt', 1, 2, '[[10,0,0],[10,10,0]]')")
    conn.close()


def test_an_older_file_is_migrated_on_open_and_keeps_its_records(tmp_path):
    path = tmp_path / "v1.sqlite"
    _make_version_1(path)
    with DomainDB(path) as db:
        cam = db.camera("old")
        assert cam.intrinsics.fx == 500 and cam.distortion.k1 == 0.0  # version 2 added distortion
        old = db.workpiece("W")
        assert old.parts[0].boxes[0].max == (10.0, 10.0, 0.0)
        assert old.seams[0].code == "B1" and old.seams[0].width_mm is None  # version 3 added widths
        db.put(Lighting(name="lamp"))  # a version-2 table
    conn = sqlite3.connect(path)
    assert current_version(conn) == SCHEMA_VERSION == 5
    conn.close()


def test_a_newer_file_is_refused_with_its_name(tmp_path):
    path = tmp_path / "future.sqlite"
    DomainDB(path).close()
    conn = sqlite3.connect(path, isolation_level=None)
    conn.execute("UPDATE schema_version SET version = 99")
    conn.close()
    with pytest.raises(RuntimeError, match=r"future\.sqlite: schema version 99 is newer"):
        DomainDB(path)


def test_rule_parameter_sets_use_the_names_and_units_their_rule_base_declares():
    from pathlib import Path

    from ruamel.yaml import YAML

    rules_dir = ROOT / "rules"
    for rps in bundled_fixture().rule_parameter_sets:
        declared = YAML(typ="safe").load((rules_dir / f"{rps.rule_base}.yaml").read_text())["parameters"]
        for p in rps.parameters:
            assert p.name in declared, f"{rps.name}: {p.name} is not a parameter of {rps.rule_base}"
            assert p.unit == declared[p.name].get("unit", ""), f"{rps.name}: unit of {p.name}"
        if rps.name == "linesel-1992":
            assert {p.name: p.value for p in rps.parameters} == {k: v["default"] for k, v in declared.items()}
