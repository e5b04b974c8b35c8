"""Single-image seam measurement on rendered workpieces: the confirmed seams on their faces' planes, in mm (issue 11)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hephaestos.domain_db import Pose
from hephaestos.domain_db.seam_planes import seam_plane
from hephaestos.surveys import SeamSurvey
from hephaestos.surveys.seam_measure import EDGE_FLOOR_PX
from hephaestos.geometry.frames import CROWD_REACH_PX


def _line_distance(points, line) -> np.ndarray:
    """Distances (mm) of ``points`` from the infinite line through the two points ``line``."""
    line = np.asarray(line, float)
    u = (line[1] - line[0]) / np.linalg.norm(line[1] - line[0])
    rel = np.asarray(points, float) - line[0]
    return np.linalg.norm(rel - np.outer(rel @ u, u), axis=1)


def _oblique(wp) -> Pose:
    """bench_single_image.py's oblique view: 1 m up and 0.35 m to -y of the seams' centre."""
    c = np.concatenate([np.asarray(s.path, float) for s in wp.seams]).mean(axis=0)
    centre = np.array([c[0], c[1], 0.0])
    return Pose(name="oblique-y-1000", position=tuple(centre + [0, -350.0, 1000.0]), look_at=tuple(centre))


@pytest.fixture(scope="module")
def thick_stiffener(record, rendered_workpiece):
    """WP-STIFF rendered with its stiffener 20 % thicker than the database says: the feet 1 mm out (F1 at y = 294)."""
    wp, camera, light = record("workpieces", "WP-STIFF"), record("cameras", "thesis-mx"), record("lighting", "diffuse")
    pose = _oblique(wp)
    scene = rendered_workpiece(wp, camera, pose, lighting=light, seed=7, scale={"S1": (1.0, 1.2, 1.0)})
    survey = SeamSurvey.from_records(wp, camera, pose, light)
    return survey, scene, survey.run(scene.image)


def test_a_seam_off_the_model_is_measured_within_its_uncertainty_of_the_truth(thick_stiffener):
    _, scene, result = thick_stiffener
    m = next(m for m in result.measured_seams if m.seam == "F1")
    assert next(h for h in result.hypotheses if h.id == m.hypothesis).status == "confirmed"
    truth = next(t for t in scene.truth_seams if t.seam == "F1").world
    ends = np.reshape(m.endpoints_mm, (2, 3))
    # on the groundplate's top, the measured ends lie within 3 sigma (the fit's, with the edge-position floor)
    assert m.plane_part == "G1" and np.allclose(ends[:, 2], 0.0, atol=1e-9)
    error = _line_distance(ends, truth)
    assert (error <= 3 * np.array(m.sigma_endpoints_total_mm)).all(), (error, m.sigma_endpoints_total_mm)
    assert m.sigma_endpoints_total_mm[0] >= EDGE_FLOOR_PX * m.mm_per_px
    # the model's seam is 1 mm off the truth; the measurement sees that offset (toward -y: F1 at y = 294)
    nominal = _line_distance(np.reshape(m.model_segment_mm, (2, 3)), truth)
    assert nominal.min() == pytest.approx(1.0)
    assert error.max() < 0.25 * nominal.min()
    true_offset = (truth[0] - np.reshape(m.model_segment_mm, (2, 3))[0]) @ np.array(m.across_mm)
    assert abs(m.offset_mm - true_offset) <= 3 * m.sigma_offset_total_mm
    assert m.offset_mm * true_offset > 0 and abs(m.angle_deg) < 0.5
    assert m.method == "jacobian" and m.lines and m.sigma_offset_mm > 0
    # no model edge runs beside F1 closer than the detector resolves two edges
    assert not m.crowded and (m.neighbour_px is None or m.neighbour_px > CROWD_REACH_PX)


def test_the_measurement_comes_with_the_json_and_leaves_the_hypotheses_as_they_were(thick_stiffener):
    survey, scene, result = thick_stiffener
    doc = json.loads(result.model_dump_json(by_alias=True))
    row = doc["measured_seams"][0]
    assert {"endpoints_mm", "offset_mm", "angle_deg", "sigma_offset_mm", "sigma_endpoints_total_mm"} <= set(row)
    # the same survey without a workpiece model measures nothing and finds the same hypotheses
    bare = SeamSurvey(survey.scene, survey.expected, survey.lens).run(scene.image)
    assert bare.measured_seams == []
    assert [h.model_dump() for h in bare.hypotheses] == [h.model_dump() for h in result.hypotheses]


def test_a_top_down_corner_seam_is_measured_on_the_ground(record, rendered_workpiece):
    wp, camera = record("workpieces", "WP-LSTRUT"), record("cameras", "thesis-mx")
    pose = record("poses", "top-down-1m")
    scene = rendered_workpiece(wp, camera, pose, seed=1)
    result = SeamSurvey.from_records(wp, camera, pose).run(scene.image)
    assert result.measured_seams
    for m in result.measured_seams:
        truth = next(t for t in scene.truth_seams if t.seam == m.seam).world
        error = _line_distance(np.reshape(m.endpoints_mm, (2, 3)), truth)
        assert (error <= 3 * np.array(m.sigma_endpoints_total_mm)).all(), (m.seam, error)


def test_the_seam_plane_is_the_base_part_face_the_camera_sees(record):
    bracket = record("workpieces", "WP-BRACKET")
    top = seam_plane(bracket, "FK1", [100.0, 200.0, 1000.0])  # bracket foot on the groundplate
    assert top.part == "G1" and np.allclose(top.normal, [0, 0, 1])
    # the vertical seam of bracket and wall: on the wall's face x = 10, seen from +x
    wall = seam_plane(bracket, "FK3", [600.0, 250.0, 300.0])
    assert wall.part == "W1" and np.allclose(wall.normal, [1, 0, 0])
    np.testing.assert_allclose(wall.path, [[10, 295, 0], [10, 295, 150]])
    with pytest.raises(KeyError, match="no seam 'X9'"):
        seam_plane(bracket, "X9", [0, 0, 1000])


def test_lines_crossing_the_model_seam_at_an_angle_are_no_bead_edges(record, rendered_workpiece):
    # From 1 m straight down, WP-BRACKET's wall foot FW1 has one long line along it and two short ones of the
    # bracket's edges that cross the model seam at a few degrees, one mostly on each side. Taken for a bead's
    # two edges, they alone made the seam (5.5 degrees turned, 3 mm off); crossing, they disagree and go.
    wp, camera, light = record("workpieces", "WP-BRACKET"), record("cameras", "thesis-mx"), record("lighting", "diffuse")
    c = np.concatenate([np.asarray(s.path, float) for s in wp.seams]).mean(axis=0)
    pose = Pose(name="top-1000-r0", position=(c[0], c[1], 1000.0), look_at=(c[0], c[1], 0.0), up=(0.0, 1.0, 0.0))
    scene = rendered_workpiece(wp, camera, pose, lighting=light, seed=7)
    result = SeamSurvey.from_records(wp, camera, pose, light).run(scene.image)
    m = next(m for m in result.measured_seams if m.seam == "FW1")
    assert len(m.left_out) >= 2 and abs(m.angle_deg) < 0.5
    # an edge of the bracket runs beside the wall's foot within the reach (5 px): the measurement says so
    assert m.crowded and 0.5 < m.neighbour_px <= CROWD_REACH_PX
    truth = next(t for t in scene.truth_seams if t.seam == "FW1").world
    error = _line_distance(np.reshape(m.endpoints_mm, (2, 3)), truth)
    assert (error <= 3 * np.array(m.sigma_endpoints_total_mm)).all(), (error, m.sigma_endpoints_total_mm)
