"""The ``hephaestos reconstruct`` command (issue 11)."""

from __future__ import annotations

import json

import cv2
import numpy as np
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.domain_db import DomainDB, Fixture, Pose, Trajectory, bundled_fixture
from hephaestos.formats.dxf import load_seams_dxf
from hephaestos.simulation.sequences import render_sequence


def test_reconstruct_writes_lines_and_the_seams_dxf(tmp_path):
    db = tmp_path / "d.sqlite"
    start = Pose(name="s", position=(300.0, 100.0, 1000.0), look_at=(300.0, 100.0, 0.0), up=(0.0, 1.0, 0.0))
    traj = Trajectory(name="across-f1", camera="thesis-mx", start=start, moves=[(0.0, 38.0, 0.0)] * 5)
    with DomainDB(db) as ddb:
        ddb.import_fixture(bundled_fixture())
        ddb.import_fixture(Fixture(trajectories=[traj]))
        wp, cam = ddb.workpiece("WP-STIFF"), ddb.camera("thesis-mx")
    seq = render_sequence(wp, cam, traj, seed=5, supersample=2)
    names = []
    for i, image in enumerate(seq.images):
        names.append(str(tmp_path / f"f{i}.png"))
        cv2.imwrite(names[-1], image)
    out, dxf = tmp_path / "lines3d.json", tmp_path / "seams3d.dxf"
    args = ["reconstruct", *names, "--db", str(db), "--camera", "thesis-mx", "--trajectory", "across-f1",
            "--workpiece", "WP-STIFF", "--out", str(out), "--dxf", str(dxf)]
    r = CliRunner().invoke(main, args, catch_exceptions=False)
    assert r.exit_code == 0, r.output
    doc = json.loads(out.read_text())
    f1 = next(s for s in doc["seams"] if s["seam"] == "F1")
    assert f1["measured"] and f1["deviation_mm"] < 8.0
    assert all((line["endpoints_mm"] is None) == (not line["measurable"]) for line in doc["lines"])
    seams = load_seams_dxf(dxf)
    assert [s.seam for s in seams] == ["F1"] and abs(seams[0].start[1] - 295.0) < 3.0


def test_reconstruct_refusals(tmp_path):
    db = str(tmp_path / "d.sqlite")
    image = tmp_path / "a.png"
    cv2.imwrite(str(image), np.tile(np.linspace(40, 200, 64).astype(np.uint8), (64, 1)))
    runner = CliRunner()
    assert runner.invoke(main, ["db", "--db", db, "init"]).exit_code == 0
    r = runner.invoke(main, ["reconstruct", str(image), "--db", db, "--camera", "thesis-mx", "--trajectory",
                             "sweep-x-1m", "--out", str(tmp_path / "o.json")])
    assert r.exit_code == 1 and "1 images for the 20 frames of trajectory 'sweep-x-1m'" in r.output
    r = runner.invoke(main, ["reconstruct", str(image), "--db", db, "--camera", "thesis-mx", "--trajectory", "nope",
                             "--out", str(tmp_path / "o.json")])
    assert r.exit_code == 1 and "no trajectory 'nope'" in r.output
    r = runner.invoke(main, ["reconstruct", str(image), "--db", db, "--camera", "thesis-mx", "--trajectory",
                             "sweep-x-1m", "--out", str(tmp_path / "o.json"), "--dxf", str(tmp_path / "s.dxf")])
    assert r.exit_code == 2 and "give --workpiece too" in r.output


def test_render_sequence_then_reconstruct_from_the_command_line(tmp_path):
    db = str(tmp_path / "d.sqlite")
    start = Pose(name="s", position=(300.0, 100.0, 1000.0), look_at=(300.0, 100.0, 0.0), up=(0.0, 1.0, 0.0))
    traj = Trajectory(name="across-f1", camera="thesis-mx", start=start, moves=[(0.0, 38.0, 0.0)] * 5)
    with DomainDB(db) as ddb:
        ddb.import_fixture(bundled_fixture())
        ddb.import_fixture(Fixture(trajectories=[traj]))
    runner = CliRunner()
    frames = tmp_path / "frames"
    r = runner.invoke(main, ["render-sequence", "--db", db, "--workpiece", "WP-STIFF", "--camera", "thesis-mx",
                             "--trajectory", "across-f1", "--out", str(frames), "--seed", "5", "--supersample", "2"])
    assert r.exit_code == 0, r.output
    names = sorted(str(p) for p in frames.glob("frame-*.png"))
    assert len(names) == 6
    truth = json.loads((frames / "truth.json").read_text())
    assert truth["workpiece"] == "WP-STIFF" and len(truth["frames"]) == 6
    assert "F1" in truth["edge_seams"] and truth["frames"][0]["image"] == "frame-000.png"
    # The trajectory's stated precision is the jitter: the camera is within a few mm of the nominal start.
    assert np.allclose(truth["frames"][0]["camera_centre_mm"], [300.0, 100.0, 1000.0], atol=2.0)
    out = tmp_path / "lines3d.json"
    r = runner.invoke(main, ["reconstruct", *names, "--db", db, "--camera", "thesis-mx", "--trajectory", "across-f1",
                             "--workpiece", "WP-STIFF", "--out", str(out)])
    assert r.exit_code == 0, r.output
    f1 = next(s for s in json.loads(out.read_text())["seams"] if s["seam"] == "F1")
    assert f1["measured"] and f1["deviation_mm"] < 8.0
    r = runner.invoke(main, ["reconstruct", *names, "--db", db, "--camera", "thesis-mx", "--trajectory", "across-f1",
                             "--out", names[0]])
    assert r.exit_code == 2 and "name it *.json" in r.output  # never over a frame
