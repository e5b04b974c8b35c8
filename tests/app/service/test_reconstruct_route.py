"""``POST /reconstruct``: a sequence's frames uploaded, its 3-D lines and seams answered as the library gives them (issue 11)."""

from __future__ import annotations

import warnings

import cv2
import pytest

from hephaestos.app.service import create_app
from hephaestos.domain_db import DomainDB, Fixture, Pose, Trajectory, bundled_fixture
from hephaestos.engine import RULES_DIR
from hephaestos.simulation.sequences import render_sequence
from hephaestos.surveys.sequence import lines3d_document, survey_sequence
from hephaestos.vision.imageio import load_image

with warnings.catch_warnings():
    warnings.filterwarnings("ignore", message=r".*install `httpx2`")
    from fastapi.testclient import TestClient

START = Pose(name="s", position=(300.0, 100.0, 1000.0), look_at=(300.0, 100.0, 0.0), up=(0.0, 1.0, 0.0))
TRAJECTORY = Trajectory(name="across-f1", camera="thesis-mx", start=START, moves=[(0.0, 38.0, 0.0)] * 5)


@pytest.fixture(scope="module")
def sequence(tmp_path_factory):
    """The database (bundled records and the trajectory across F1) and the six frames as PNG files."""
    folder = tmp_path_factory.mktemp("reconstruct")
    db = folder / "domain.sqlite"
    with DomainDB(db) as ddb:
        ddb.import_fixture(bundled_fixture())
        ddb.import_fixture(Fixture(trajectories=[TRAJECTORY]))
        wp, cam = ddb.workpiece("WP-STIFF"), ddb.camera("thesis-mx")
    seq = render_sequence(wp, cam, TRAJECTORY, seed=5, supersample=2)
    paths = []
    for i, image in enumerate(seq.images):
        paths.append(folder / f"f{i}.png")
        cv2.imwrite(str(paths[-1]), image)
    return db, paths, wp, cam


def _files(paths):
    return [("file", (p.name, p.read_bytes(), "image/png")) for p in paths]


def _without_times(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k != "seconds"}


def test_the_route_answers_what_the_library_reconstructs(sequence):
    db, paths, wp, cam = sequence
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=db))  # a read route: no token needed
    res = client.post("/reconstruct", params={"camera": "thesis-mx", "trajectory": "across-f1",
                                              "workpiece": "WP-STIFF"}, files=_files(paths))
    assert res.status_code == 200, res.text
    doc = res.json()
    expected = lines3d_document(survey_sequence([load_image(p) for p in paths], cam, TRAJECTORY, workpiece=wp))
    assert _without_times(doc) == _without_times(expected)
    assert set(doc["seconds"]) == set(expected["seconds"])
    f1 = next(s for s in doc["seams"] if s["seam"] == "F1")
    assert f1["measured"] and f1["deviation_mm"] < 8.0 and doc["frames"] == 6
    # without a workpiece: the lines, no seams
    bare = client.post("/reconstruct", params={"camera": "thesis-mx", "trajectory": "across-f1"}, files=_files(paths))
    assert bare.status_code == 200, bare.text
    assert bare.json()["seams"] == [] and bare.json()["lines"]
    # (without a workpiece the depths tracked over are the camera's, so the lines are not those above)
    unbounded = lines3d_document(survey_sequence([load_image(p) for p in paths], cam, TRAJECTORY))
    assert _without_times(bare.json()) == _without_times(unbounded)
    # the tracker goes through: the seed's endpoint boxes (5 px) as the library has them
    boxes = client.post("/reconstruct", params={"camera": "thesis-mx", "trajectory": "across-f1", "tracker": "boxes"},
                        files=_files(paths))
    library = survey_sequence([load_image(p) for p in paths], cam, TRAJECTORY, tracker="boxes")
    assert boxes.status_code == 200 and _without_times(boxes.json()) == _without_times(lines3d_document(library))


def test_the_route_refuses_what_the_command_refuses(sequence):
    db, paths, _, _ = sequence
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=db))
    query = {"camera": "thesis-mx", "trajectory": "across-f1"}
    res = client.post("/reconstruct", params=query, files=_files(paths[:2]))
    assert res.status_code == 422 and res.json()["error"] == "S100"
    assert "2 images for the 6 frames of trajectory 'across-f1'" in res.json()["message"]
    res = client.post("/reconstruct", params={**query, "trajectory": "nope"}, files=_files(paths))
    assert res.status_code == 404 and res.json()["diagnostics"][0]["field"] == "query.trajectory"
    res = client.post("/reconstruct", params=query)
    assert res.status_code == 422 and res.json()["error"] == "S100"
    res = client.post("/reconstruct", params={"camera": "thesis-mx"}, files=_files(paths))
    assert res.status_code == 422  # the trajectory is required
    broken = [("file", ("f0.png", b"not an image", "image/png"))]
    res = client.post("/reconstruct", params=query, files=broken)
    assert res.status_code == 422 and res.json()["error"] == "S200"


def test_reads_protected_need_the_token(sequence):
    db, paths, _, _ = sequence
    client = TestClient(create_app(rules_dir=RULES_DIR, db_path=db, token="reconstruct-token-0123", protect_reads=True))
    res = client.post("/reconstruct", params={"camera": "thesis-mx", "trajectory": "across-f1"}, files=_files(paths))
    assert res.status_code == 401
