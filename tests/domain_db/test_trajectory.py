"""Camera trajectories: the record, its frames, the store, the fixtures and the ``db`` commands (issue 11)."""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.domain_db import (
    DomainDB,
    Fixture,
    FixtureError,
    FramePose,
    Pose,
    Trajectory,
    bundled_fixture,
    loads_fixture,
)
from hephaestos.domain_db.camera import PinholeCamera

_START = Pose(name="s", position=(0.0, 0.0, 1000.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0))


def test_trajectory_round_trips_through_the_database(tmp_path):
    moves = Trajectory(name="m", camera="thesis-mx", start=_START, moves=[(10.0, 0.0, 0.0), (0.0, 5.5, -1.0)],
                       precision_mm=0.2, precision_deg=0.01, description="two moves")
    rot = ((1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.0, -1.0))
    frames = Trajectory(name="f", start=_START, frames=[FramePose(position=(1.0, 2.0, 990.0), rotation=rot),
                                                        FramePose(position=(3.0, 2.0, 990.0))])
    with DomainDB(tmp_path / "d.sqlite") as db:
        db.import_fixture(Fixture(trajectories=[moves, frames]))
        assert db.trajectory("m") == moves and db.trajectory("f") == frames
        assert db.names("trajectories") == [("f", ""), ("m", "two moves")]
        db.delete("trajectories", "m")
        assert [t.name for t in db.export().trajectories] == ["f"]


def test_frame_poses_follow_the_moves_and_keep_the_orientation():
    t = Trajectory(name="t", start=_START, moves=[(10.0, 0.0, 0.0)] * 3)
    poses = t.frame_poses()
    assert len(t) == len(poses) == 4
    assert [p.position for p in poses] == [(10.0 * i, 0.0, 1000.0) for i in range(4)]
    assert poses[3].look_at == (30.0, 0.0, 0.0) and poses[3].up == (0.0, 1.0, 0.0)
    assert [p.name for p in poses] == ["t.000", "t.001", "t.002", "t.003"]


def test_trajectory_refuses_both_or_neither_way_and_a_bad_rotation():
    with pytest.raises(ValueError, match="exactly one of 'moves' or 'frames'"):
        Trajectory(name="t", start=_START)
    with pytest.raises(ValueError, match="exactly one of 'moves' or 'frames'"):
        Trajectory(name="t", start=_START, moves=[(1.0, 0.0, 0.0)], frames=[FramePose(position=(1.0, 0.0, 0.0))])
    with pytest.raises(ValueError, match="not orthonormal"):
        Trajectory(name="t", start=_START, frames=[FramePose(position=(1.0, 0.0, 0.0),
                                                             rotation=((1, 0, 0), (0, 1, 0), (0, 1, 0)))])


def test_a_trajectory_mistake_in_a_fixture_names_its_line():
    text = "version: 1\ntrajectories:\n  - name: t\n    start: {name: s, position: [0, 0, 1], look_at: [0, 0, 0]}\n" \
           "    moves: [[1, 0, 0]]\n    precision_mm: -1\n"
    with pytest.raises(FixtureError) as exc:
        loads_fixture(text, source="t.yaml")
    assert str(exc.value.problems[0]).startswith("t.yaml:6:5: trajectories[0].precision_mm:")


def test_bundled_sweeps_and_the_db_commands(tmp_path):
    sweeps = {t.name: t for t in bundled_fixture().trajectories}
    assert {"sweep-x-1m", "sweep-y-1m", "sweep-xy-1m"} <= set(sweeps)
    assert all(len(t) == 20 and t.camera == "thesis-mx" for t in sweeps.values())
    db = str(tmp_path / "d.sqlite")
    run = CliRunner().invoke
    assert run(main, ["db", "--db", db, "init"]).exit_code == 0
    listed = run(main, ["db", "--db", db, "list"]).output
    assert any(line.split()[:2] == ["trajectories", "sweep-y-1m"] for line in listed.splitlines())
    shown = run(main, ["db", "--db", db, "show", "sweep-x-1m"]).output
    assert loads_fixture(shown).trajectories == [sweeps["sweep-x-1m"]]
    exported = run(main, ["db", "--db", db, "export"]).output
    assert {t.name for t in loads_fixture(exported).trajectories} == set(sweeps)


def test_an_arc_looks_at_its_target_from_its_distance_with_the_baseline_asked_for():
    target = np.array([300.0, 200.0, 0.0])
    t = Trajectory.arc("a", target, distance=1000.0, baseline=800.0, frames=9, direction=(1.0, 1.0, 5.0),
                       precision_mm=0.1, camera="thesis-mx")
    cams = [PinholeCamera.from_records(_camera("thesis-mx"), p) for p in t.frame_poses()]
    centres = np.array([c.C for c in cams])
    assert len(t) == 9 and t.precision_mm == 0.1 and t.camera == "thesis-mx"
    assert np.allclose(np.linalg.norm(centres - target, axis=1), 1000.0)
    assert np.linalg.norm(centres[-1] - centres[0]) == pytest.approx(800.0)
    # Diagonal seen from above (the direction's z part ignored), symmetric about the vertical through the target.
    chord = centres[-1] - centres[0]
    assert chord[2] == pytest.approx(0.0, abs=1e-9) and chord[0] == pytest.approx(chord[1])
    assert np.allclose(centres[4], target + [0.0, 0.0, 1000.0])
    # Every frame sees the target at its principal point.
    for c in cams:
        assert np.allclose(c.project(target[None], distort=False)[0], [c.K[0, 2], c.K[1, 2]], atol=1e-6)


def test_an_arc_refuses_a_baseline_it_cannot_have_and_a_vertical_direction():
    with pytest.raises(ValueError, match="0 < baseline <= 2 distance"):
        Trajectory.arc("a", (0, 0, 0), distance=100.0, baseline=250.0, frames=5)
    with pytest.raises(ValueError, match="at least 2 frames"):
        Trajectory.arc("a", (0, 0, 0), distance=100.0, baseline=50.0, frames=1)
    with pytest.raises(ValueError, match="horizontal part"):
        Trajectory.arc("a", (0, 0, 0), distance=100.0, baseline=50.0, frames=5, direction=(0.0, 0.0, 1.0))


def _camera(name):
    return next(c for c in bundled_fixture().cameras if c.name == name)


def test_db_arc_stores_the_arc_and_refuses_a_clash_and_a_bad_baseline(tmp_path):
    db = str(tmp_path / "d.sqlite")
    run = CliRunner().invoke
    assert run(main, ["db", "--db", db, "init", "--empty"]).exit_code == 0
    args = ["db", "--db", db, "arc", "over-stiff", "--target", "300", "300", "0", "--distance", "1000",
            "--baseline", "1000", "--frames", "12", "--direction", "1", "1", "--camera", "thesis-mx",
            "--precision-mm", "0.1"]
    done = run(main, args)
    assert done.exit_code == 0, done.output
    with DomainDB(db) as ddb:
        assert ddb.trajectory("over-stiff") == Trajectory.arc(
            "over-stiff", (300, 300, 0), distance=1000, baseline=1000, frames=12, direction=(1, 1, 0),
            camera="thesis-mx", precision_mm=0.1)
    clash = run(main, args)
    assert clash.exit_code != 0 and "over-stiff" in clash.output
    assert run(main, args + ["--replace"]).exit_code == 0
    bad = run(main, ["db", "--db", db, "arc", "far", "--target", "0", "0", "0", "--distance", "100",
                     "--baseline", "300"])
    assert bad.exit_code != 0 and "0 < baseline <= 2 distance" in bad.output
