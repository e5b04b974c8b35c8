"""Random panel workpieces (issue 9, item 6): valid records, reproducible, seams where the parts meet, surveyable."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hephaestos.domain_db import DomainDB, Fixture
from hephaestos.domain_db.models import PartKind, SeamType, Workpiece
from hephaestos.simulation.random_workpieces import RANGES_MM, random_workpiece

SEEDS = range(12)
TOL_MM = 1e-6


@pytest.fixture(scope="module")
def generated():
    return {seed: random_workpiece(seed) for seed in SEEDS}


def _boxes(part) -> np.ndarray:
    """(B, 2, 3) boxes of a part; a part of faces as the bounding box of its vertices."""
    if part.boxes:
        return np.array([[b.min, b.max] for b in part.boxes], float)
    pts = np.concatenate([np.asarray(f, float) for f in part.faces])
    return np.array([[pts.min(axis=0), pts.max(axis=0)]])


def _on_surface(point: np.ndarray, part) -> bool:
    """Whether ``point`` lies on the surface of ``part`` (on a box's boundary, or on a plane of its faces)."""
    if part.faces:
        lo, hi = _boxes(part)[0]
        inside = bool(((point >= lo - TOL_MM) & (point <= hi + TOL_MM)).all())
        on_plane = any(abs(np.cross(f[1] - f[0], f[2] - f[0]) @ (point - f[0])) < 1e-6
                       for f in (np.asarray(face, float) for face in part.faces))
        return inside and on_plane
    for lo, hi in _boxes(part):
        inside = ((point >= lo - TOL_MM) & (point <= hi + TOL_MM)).all()
        on_face = (np.isclose(point, lo, atol=TOL_MM) | np.isclose(point, hi, atol=TOL_MM)).any()
        if inside and on_face:
            return True
    return False


def test_records_are_valid_and_go_into_a_database(generated, tmp_path):
    with DomainDB(tmp_path / "generated.sqlite") as db:
        for wp, views in generated.values():
            again = Workpiece.model_validate(wp.model_dump())  # the pydantic validators, once more from plain data
            assert again == wp
            cameras = list({cam.name: cam for cam, _ in views}.values())
            db.import_fixture(Fixture(workpieces=[wp], cameras=cameras, poses=[p for _, p in views]), replace=True)
            assert db.workpiece(wp.code) == wp
            for cam, pose in views:
                assert db.camera(cam.name) == cam
                assert db.pose(pose.name) == pose


def test_same_seed_same_records_other_seed_other_records():
    assert random_workpiece(7) == random_workpiece(7)
    assert random_workpiece(7)[0].parts != random_workpiece(8)[0].parts


def test_parts_and_dimensions_are_those_of_a_panel(generated):
    for wp, _ in generated.values():
        kinds = [p.kind for p in wp.parts]
        assert kinds.count(PartKind.groundplate) == 2
        assert 2 <= kinds.count(PartKind.stiffener) <= 5
        assert kinds.count(PartKind.bracket) <= kinds.count(PartKind.wall) <= 1
        plates = [_boxes(p)[0] for p in wp.parts if p.kind == PartKind.groundplate]
        assert plates[0][1, 0] == plates[1][0, 0]  # edge to edge along x
        for lo, hi in plates:
            assert RANGES_MM["plate_thickness"][0] <= -lo[2] <= RANGES_MM["plate_thickness"][1] and hi[2] == 0
        for part in wp.parts:
            if part.kind == PartKind.stiffener:
                (lo, hi), = _boxes(part)
                assert RANGES_MM["stiffener_height"][0] <= hi[2] - lo[2] <= RANGES_MM["stiffener_height"][1]
                assert lo[0] < plates[0][1, 0] < hi[0]  # crosses the joint
        types = {s.type for s in wp.seams}
        assert {SeamType.butt, SeamType.fillet} <= types
    walls = [w for w, _ in generated.values() if any(p.kind == PartKind.wall for p in w.parts)]
    assert 0 < len(walls) < len(generated)  # with and without walls among the seeds


def test_no_two_parts_overlap(generated):
    for wp, _ in generated.values():
        for a, b in itertools.combinations(wp.parts, 2):
            for (alo, ahi), (blo, bhi) in itertools.product(_boxes(a), _boxes(b)):
                overlap = np.minimum(ahi, bhi) - np.maximum(alo, blo)
                assert not (overlap > TOL_MM).all(), (wp.code, a.code, b.code)


def test_every_seam_lies_where_its_two_parts_meet(generated):
    for wp, _ in generated.values():
        plates = [p for p in wp.parts if p.kind == PartKind.groundplate]
        for seam in wp.seams:
            path = np.asarray(seam.path, float)
            for code in seam.parts:
                part = wp.part(code)
                # a foot across the joint stands on both plates; its record names the one under most of it
                carriers = plates if part.kind == PartKind.groundplate else [part]
                for point in path:
                    assert any(_on_surface(point, c) for c in carriers), (wp.code, seam.code, code, point)
                if part.kind == PartKind.groundplate:
                    (lo, hi), = _boxes(part)
                    inside = np.clip(path[:, 0], lo[0], hi[0])
                    assert np.ptp(inside) >= 0.5 * np.ptp(path[:, 0]) - TOL_MM, (wp.code, seam.code, code)


def test_wall_options_give_corner_or_fillet_seams():
    edge, _ = random_workpiece(1, wall="edge", bracket=True)
    standing, _ = random_workpiece(1, wall="standing", bracket=False)
    bare, _ = random_workpiece(1, wall="none", n_stiffeners=2)
    assert {s.type for s in edge.seams if "W1" in s.parts} == {SeamType.corner, SeamType.fillet}  # + bracket's
    assert {s.type for s in standing.seams if "W1" in s.parts} == {SeamType.fillet}
    assert not any("W1" in s.parts for s in bare.seams)
    assert sum(p.kind == PartKind.stiffener for p in bare.parts) == 2
    with pytest.raises(ValueError, match="n_stiffeners"):
        random_workpiece(1, n_stiffeners=6)
    with pytest.raises(ValueError, match="wall"):
        random_workpiece(1, wall="roof")


def test_views_are_the_issues_cameras_distances_and_tilts(generated):
    from hephaestos.domain_db.camera import PinholeCamera

    for wp, views in generated.values():
        got = []
        for cam, pose in views:
            axis = np.asarray(pose.look_at) - np.asarray(pose.position)
            tilt = np.degrees(np.arccos(-axis[2] / np.linalg.norm(axis)))
            got.append((cam.name, cam.width, cam.height, round(float(np.linalg.norm(axis))), round(float(tilt), 6)))
            assert pose.look_at[2] == 0.0
            PinholeCamera.from_records(cam, pose)  # a camera in a pose the database can project with
        assert got == [("gen-vga-f800", 640, 480, 2500, 0.0), ("gen-vga-f800", 640, 480, 2500, 8.0),
                       ("thesis-mx", 512, 512, 1000, 0.0), ("thesis-mx", 512, 512, 1500, 0.0)]
        assert views[0][0].pinhole().fx == 800.0


def test_a_generated_workpiece_rendered_and_surveyed_finds_its_butt_seam(bundled):
    from hephaestos.simulation.scenes import SceneSpec
    from hephaestos.simulation.workpieces import render_workpiece
    from hephaestos.surveys.seams import SeamSurvey

    wp, views = random_workpiece(3)
    cam, pose = views[3]  # thesis-mx from 1.5 m straight down: 512 x 512
    light = next(lt for lt in bundled.lighting if lt.name == "diffuse")
    scene = render_workpiece(wp, cam, pose, lighting=light, noise=SceneSpec(), seed=31, supersample=4)
    butt = [s for s in scene.truth_seams if s.seam == "B1"]
    assert sum(s.length_px for s in butt) > 100  # the joint is in view, in pieces between the stiffeners
    found = SeamSurvey.from_records(wp, cam, pose, light).run(scene.image).hypotheses
    hits = [h for h in found if h.seam == "B1" and h.status == "confirmed"]
    assert hits
    a, b = butt[0].segment
    u = (b - a) / np.linalg.norm(b - a)
    ends = np.asarray(hits[0].image_segment, float).reshape(2, 2) - a
    assert np.abs(ends[:, 0] * u[1] - ends[:, 1] * u[0]).max() <= 2.0  # within 2 px of the truth line
