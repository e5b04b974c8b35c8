"""Seam and pothole hypotheses through rules/seams.yaml and rules/potholes.yaml (issue 4, items 3-6), end to end."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from hephaestos.domain_db import DomainDB, bundled_fixture
from hephaestos.domain_db.expected import expected_scene
from hephaestos.domain_db.files import init_db
from hephaestos.domain_db.potholes import MM_PER_FT as FT
from hephaestos.engine import Engine
from hephaestos.surveys import PotholeSurvey, SeamSurvey, survey_seams
from hephaestos.app.cli import main
from hephaestos.engine.items import expected_relations
from hephaestos.engine.runtime import EngineError
from hephaestos.formats.drawing import write_drawing
from hephaestos.models import Line, LineDrawing, SceneContext
from tests.paths import ROOT

FIXTURE = bundled_fixture()
CAMERA, POSE = "thesis-mx", "top-down-1m"


def record(records, key):
    return next(r for r in records if (getattr(r, "code", None) or r.name) == key)


def survey_of(code: str, pose: str = POSE) -> SeamSurvey:
    return SeamSurvey.from_records(record(FIXTURE.workpieces, code), record(FIXTURE.cameras, CAMERA), record(FIXTURE.poses, pose))


def model_drawing(survey: SeamSurvey, *, butt_width_px: float | None = None) -> LineDrawing:
    """The expected drawing as detected lines; a butt seam is a thin line: two edges at +-width/2."""
    ex = survey.expected
    segs = []
    for seg, seam_type, width in zip(ex.segments, ex.seam_type, ex.width_px):
        if seam_type != "butt":
            segs.append(seg)
            continue
        d = seg[2:] - seg[:2]
        normal = np.array([-d[1], d[0]]) / np.hypot(*d)
        half = 0.5 * (width if butt_width_px is None else butt_width_px)
        segs += [np.concatenate([seg[:2] + s * half * normal, seg[2:] + s * half * normal]) for s in (1, -1)]
    lines = [Line(id=i + 1, x1=s[0], y1=s[1], x2=s[2], y2=s[3]) for i, s in enumerate(segs)]
    return LineDrawing(width=survey.scene.width, height=survey.scene.height, lines=lines)


def point_line_distance(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = (b - a) / np.linalg.norm(b - a)
    rel = points - a
    return np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])


# ------------------------------------------------------------------ every seam type
@pytest.mark.parametrize(
    "code, kind, seam, parts, world_axis, world_value",
    [
        ("WP-BUTT", "butt", "B1", ["G1", "G2"], 0, 400.0),
        ("WP-STIFF", "fillet", "F1", ["S1", "G1"], 1, 295.0),
        ("WP-LSTRUT", "corner", "C1", ["G1", "L1"], 1, 400.0),
        ("WP-BRACKET", "fillet", "FK1", ["K1", "G1"], 1, 295.0),
    ],
)
def test_every_seam_type_found_on_the_expected_drawing(code, kind, seam, parts, world_axis, world_value):
    survey = survey_of(code)
    result = survey.run(model_drawing(survey), enhance_rules=None)
    (h,) = result.hypotheses
    assert (h.kind, h.seam, h.seam_type, h.parts, h.workpiece, h.status) == (kind, seam, kind, parts, code, "confirmed")
    assert h.reasons == [] and 0.9 <= h.confidence <= 1.0
    assert [r.rule for r in h.rules][-1] in ("butt-fits", "seam-line-fits")
    assert {r.line for r in h.rules if r.action == "assert_hypothesis"} == set(h.supporting_lines)
    assert len(h.supporting_lines) == (2 if kind == "butt" else 1)
    truth = survey.expected.segments[h.expected_line - 1]
    assert point_line_distance(np.reshape(h.image_segment, (2, 2)), truth[:2], truth[2:]).max() < 0.05
    world = np.reshape(h.world_segment_mm, (2, 3))
    assert np.allclose(world[:, world_axis], world_value, atol=0.1) and np.allclose(world[:, 2], 0.0, atol=1e-6)
    assert h.measures["coverage"] == pytest.approx(1.0)
    if kind == "butt":
        assert h.measures["width_px"] == pytest.approx(h.measures["expected_width_px"], abs=1e-6)


def test_a_single_line_along_a_butt_seam_is_a_plate_edge_not_a_seam():
    survey = survey_of("WP-BUTT")
    (h,) = survey.run(survey.expected_drawing(), enhance_rules=None).hypotheses
    assert h.status == "rejected" and h.reasons == ["a butt seam needs both edges of its thin line"]
    assert h.measures["width_px"] is None


def test_a_butt_seam_of_the_wrong_width_is_rejected():
    survey = survey_of("WP-BUTT")
    (h,) = survey.run(model_drawing(survey, butt_width_px=9.0), enhance_rules=None).hypotheses
    assert h.status == "rejected" and h.reasons == ["the two edges are not the model's bead width apart"]
    assert h.measures["width_px"] == pytest.approx(9.0)


def test_a_bead_thinner_than_the_detector_resolves_is_checked_at_the_resolved_width():
    # RESOLVED_WIDTH: the edges of a bead narrower than it come out that far apart, so that is the width expected
    survey = survey_of("WP-BUTT")
    expected_width = float(survey.expected.width_px[survey.expected.seam_type.index("butt")])
    assert 3.0 < expected_width < 4.5
    wide = {"RESOLVED_WIDTH": expected_width + 4.0}
    (h,) = survey.run(model_drawing(survey, butt_width_px=expected_width + 4.0), enhance_rules=None,
                             parameters=wide).hypotheses
    assert h.status == "confirmed" and "butt-fits" in [r.rule for r in h.rules]
    (h,) = survey.run(model_drawing(survey), enhance_rules=None, parameters=wide).hypotheses
    assert h.status == "rejected" and h.reasons == ["the two edges are not the model's bead width apart"]


def wrong_stiffener():
    """WP-STIFF with its stiffener twice as thick (290-310 mm instead of 295-305): the feet are 5 mm out."""
    wp = record(FIXTURE.workpieces, "WP-STIFF").model_copy(deep=True)
    wp.parts[1].boxes[0] = wp.parts[1].boxes[0].model_copy(update={"min": (0.0, 290.0, 0.0), "max": (600.0, 310.0, 80.0)})
    return wp


def test_a_stiffener_of_the_wrong_size_is_rejected():
    survey = survey_of("WP-STIFF")
    _, seen = expected_scene(None, wrong_stiffener(), record(FIXTURE.cameras, CAMERA), record(FIXTURE.poses, POSE))
    drawing = LineDrawing(width=512, height=512, lines=[
        Line(id=i + 1, x1=s[0, 0], y1=s[0, 1], x2=s[1, 0], y2=s[1, 1]) for i, s in enumerate(seen.segments)])
    (h,) = survey.run(drawing, enhance_rules=None).hypotheses
    assert (h.kind, h.seam, h.status) == ("fillet", "F1", "rejected")
    assert h.reasons == ["the seam line is farther than POSITION_TOL from the model's (a part misplaced or of another size)"]
    # the real foot (6.3 px out) and the real top edge (3.6 px to the other side) both support it
    assert h.measures["n_lines"] == 2 and h.measures["rms_offset"] > 2.0
    assert [r.rule for r in h.rules] == ["fillet-foot", "fillet-foot", "off-position"]
    # the same lines with a looser tolerance: the check is the parameter's
    (loose,) = survey.run(drawing, enhance_rules=None, parameters={"POSITION_TOL": 8}).hypotheses
    assert loose.status == "confirmed"


# ------------------------------------------------------------------ rendered images
def test_every_seam_type_found_on_rendered_images_and_the_wrong_stiffener_rejected(rendered_workpiece):
    from hephaestos.simulation.workpieces import render_workpiece

    camera, pose = record(FIXTURE.cameras, CAMERA), record(FIXTURE.poses, POSE)
    found = {}
    for code in ("WP-BUTT", "WP-STIFF", "WP-LSTRUT"):
        wp = record(FIXTURE.workpieces, code)
        scene = rendered_workpiece(wp, camera, pose, seed=1)
        result = survey_seams(scene.image, workpiece=wp, camera=camera, pose=pose)
        confirmed = result.confirmed
        assert [h.seam for h in confirmed] == [s.seam for s in scene.truth_seams]
        for h, truth in zip(confirmed, scene.truth_seams):
            assert point_line_distance(np.reshape(h.image_segment, (2, 2)), truth.segment[0], truth.segment[1]).max() <= 2.0
            found[h.kind] = h.seam
    assert found == {"butt": "B1", "fillet": "F1", "corner": "C1"}
    wp = record(FIXTURE.workpieces, "WP-STIFF")
    scene = render_workpiece(wp, camera, pose, seed=2, scale={"S1": (1.0, 2.0, 1.0)})
    result = survey_seams(scene.image, workpiece=wp, camera=camera, pose=pose)
    assert result.confirmed == [] and [h.reasons[0].split(" (")[0] for h in result.hypotheses] == [
        "the seam line is farther than POSITION_TOL from the model's"]


# ------------------------------------------------------------------ rule semantics
def test_lines_near_expected_lines_in_line_rules_and_expected_rules_without_expected_lines(tmp_path):
    rules = tmp_path / "near.yaml"
    rules.write_text(
        'name: near\nversion: "1"\nrelations: {expected_radius: 4}\nstages:\n'
        "  - name: s\n    rules:\n"
        "      - id: far\n        when: expected_distance > 3 or expected_angle > 5\n        then: [{reject: far from the model}]\n"
        "      - id: any-edge\n        for: expected\n        when: nearest\n"
        "        then: [{assert_hypothesis: {kind: edge, confidence: coverage, refers_to: edge}}]\n",
        encoding="utf-8",
    )
    engine = Engine.load(rules)
    survey = survey_of("WP-STIFF")
    drawing = model_drawing(survey)
    extra = [Line(id=100, x1=200, y1=300, x2=260, y2=300), Line(id=101, x1=0, y1=137, x2=100, y2=137)]
    drawing = drawing.model_copy(update={"lines": drawing.lines + extra})
    result = engine.enhance(drawing, scene=survey.scene, expected=survey.expected)
    assert [d.id for d in result.lines if d.status == "rejected"] == [100]
    # every expected line got its own hypothesis; line 101 runs along F1 but only 1.3 px off it
    assert len(result.hypotheses) == len(survey.expected)
    f1 = next(h for h in result.hypotheses if h.expected_line == 3)
    assert f1.supporting_lines == [3, 101] and f1.refers_to == "edge"
    assert f1.confidence == pytest.approx(1.0)
    plain = engine.enhance(drawing, scene=survey.scene)  # no expected lines: unknown distances, no items
    assert plain.hypotheses == [] and all(d.status == "kept" for d in plain.lines)


def test_expected_relations_measure_offset_coverage_and_nearest():
    survey = survey_of("WP-STIFF")
    ex = survey.expected
    foot, top = ex.segments[2, 1], ex.segments[3, 1]  # F1 and the stiffener's near top edge (y in px)
    lines = np.array([[0.0, foot + 2.0, 256.0, foot + 2.0], [0.0, top + 0.8, 512.0, top + 0.8]])
    li, pj, rel = expected_relations(lines, ex, 6.0)
    f1 = np.flatnonzero((li == 0) & (pj == 2))[0]
    assert rel["coverage"][f1] == pytest.approx(256.0 / 512.0, abs=1e-9)
    assert abs(rel["offset"][f1]) == pytest.approx(2.0, abs=1e-6) and rel["angle"][f1] == pytest.approx(0.0)
    # line 2 lies 0.8 px from the stiffener's top edge and 9.7 px from F1: its nearest is the top edge
    assert [int(j) for j in pj[(li == 1) & rel["nearest"]]] == [3]
    assert rel["nearest"][f1]


def test_a_confidence_outside_0_1_at_run_time_names_the_rule(tmp_path):
    rules = tmp_path / "bad.yaml"
    rules.write_text(
        'name: bad\nversion: "1"\nrelations: {expected_radius: 4}\nstages:\n  - name: s\n    rules:\n'
        "      - id: too-sure\n        for: expected\n"
        "        then: [{assert_hypothesis: {kind: edge, confidence: 2 * coverage}}]\n",
        encoding="utf-8",
    )
    survey = survey_of("WP-STIFF")
    with pytest.raises(EngineError, match=r"bad.yaml:7:9: rule too-sure: assert_hypothesis gave the confidence 2.0"):
        Engine.load(rules).enhance(model_drawing(survey), scene=survey.scene, expected=survey.expected)


def test_hypotheses_are_deterministic():
    survey = survey_of("WP-BRACKET", "top-down-1m5")
    from hephaestos.simulation.workpieces import render_workpiece

    scene = render_workpiece(record(FIXTURE.workpieces, "WP-BRACKET"), record(FIXTURE.cameras, CAMERA),
                             record(FIXTURE.poses, "top-down-1m5"), seed=3)
    runs = [survey.run(scene.image) for _ in range(2)]
    dumps = [[h.model_dump() for h in r.hypotheses] for r in runs]
    assert dumps[0] == dumps[1] and len(dumps[0]) >= 2


# ------------------------------------------------------------------ potholes
@pytest.fixture(scope="module")
def potholes():
    return PotholeSurvey.from_records(record(FIXTURE.cameras, "bearcat-pothole"), record(FIXTURE.poses, "bearcat-4ft-12ft"),
                                      record(FIXTURE.pothole_models, "pothole-2ft"))


LANES = [((-5 * FT, 0.0), (-5 * FT, 80 * FT)), ((5 * FT, 0.0), (5 * FT, 80 * FT))]


def frame(survey, render, **kw):
    from hephaestos.domain_db.conics import ground_homography
    from hephaestos.simulation.ground import Light

    kw.setdefault("light", Light(gain=0.9, ramp=0.3, ramp_angle=60))
    kw.setdefault("lane_lines", LANES)
    return render(ground_homography(survey.camera), supersample=3, noise=4.0, **kw)[0]


@pytest.mark.parametrize("ahead_ft, side_ft", [(6.0, 0.0), (12.0, 0.0), (12.0, 2.5)])
def test_pothole_found_at_6_and_12_ft_through_the_rule_file(potholes, ground_frame, ahead_ft, side_ft):
    x, y = side_ft * FT, ahead_ft * FT
    result = potholes.run(frame(potholes, ground_frame, texture="asphalt", potholes=[(x, y, FT)], seed=int(ahead_ft)))
    p = result.pothole
    assert p.is_present() and p.n_potholes == 1
    assert p.get_distance() == pytest.approx(np.hypot(x, y) / FT, rel=0.05)
    assert p.distance_m == pytest.approx(p.distance_ft * 0.3048)
    wx, wy = p.get_result()
    assert np.hypot(wx - x, wy - y) < 0.05 * np.hypot(x, y)
    (h,) = result.confirmed
    assert h.kind == "pothole" and [r.rule for r in h.rules] == ["located-blob", "matches-model"]
    assert h.world_point_mm[:2] == pytest.approx([wx, wy])
    assert h.image_ellipse.semi_major > h.image_ellipse.semi_minor > 0


def test_lane_lines_and_small_white_spots_rejected_through_the_rule_file(potholes, ground_frame):
    spots = [(-1 * FT, 5.5 * FT, 40.0), (1.5 * FT, 7 * FT, 75.0), (0.0, 10 * FT, 100.0)]
    dash = [((2 * FT, 5 * FT), (3.5 * FT, 6 * FT))]
    result = potholes.run(frame(potholes, ground_frame, texture="grass", spots=spots, lane_lines=LANES + dash, seed=3))
    assert not result.pothole.is_present() and result.pothole.n_potholes == 0 and result.pothole.get_result() is None
    assert result.hypotheses and all(h.status == "rejected" for h in result.hypotheses)
    assert all("smaller than the model's image at that place (a white spot)" in h.reasons for h in result.hypotheses)


# ------------------------------------------------------------------ command line
@pytest.fixture(scope="module")
def db_path(tmp_path_factory):
    path = tmp_path_factory.mktemp("db") / "domain.sqlite"
    with DomainDB(path) as db:
        init_db(db)
    return path


def test_cli_hypotheses_of_a_drawing_with_overlay(tmp_path, db_path):
    survey = survey_of("WP-STIFF")
    write_drawing(model_drawing(survey), tmp_path / "lines.json")
    out, png = tmp_path / "h.json", tmp_path / "h.png"
    run = CliRunner().invoke(main, ["hypotheses", str(tmp_path / "lines.json"), "--db", str(db_path), "--workpiece",
                                    "WP-STIFF", "--camera", CAMERA, "--pose", POSE, "--enhance-rules", "none",
                                    "--out", str(out), "--overlay", str(png)])
    assert run.exit_code == 0, run.output
    assert run.output == f"{out}: 1 of 1 hypotheses confirmed (fillet F1)\n"
    body = json.loads(out.read_text(encoding="utf-8"))
    assert body["kind"] == "seams" and body["scene"]["workpiece"] == "WP-STIFF"
    assert [(h["seam"], h["status"]) for h in body["hypotheses"]] == [("F1", "confirmed")]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # --set reaches the rule base
    run = CliRunner().invoke(main, ["hypotheses", str(tmp_path / "lines.json"), "--db", str(db_path), "--workpiece",
                                    "WP-STIFF", "--camera", CAMERA, "--pose", POSE, "--enhance-rules", "none",
                                    "--set", "MIN_COVERAGE=1.5", "--out", str(out)])
    assert run.exit_code == 0 and "0 of 1 hypotheses confirmed" in run.output


def test_cli_potholes_of_an_image(tmp_path, db_path, potholes, ground_frame):
    import cv2

    cv2.imwrite(str(tmp_path / "frame.png"), np.clip(frame(potholes, ground_frame, texture="sand", potholes=[(0.0, 6 * FT, FT)], seed=6), 0, 255).astype(np.uint8))
    out = tmp_path / "p.json"
    run = CliRunner().invoke(main, ["hypotheses", str(tmp_path / "frame.png"), "--potholes", "--db", str(db_path),
                                    "--camera", "bearcat-pothole", "--pose", "bearcat-4ft-12ft", "--out", str(out)])
    assert run.exit_code == 0, run.output
    body = json.loads(out.read_text(encoding="utf-8"))
    assert body["pothole"]["is_present"] and body["pothole"]["distance_ft"] == pytest.approx(6.0, rel=0.05)
    assert run.output.startswith(f"{out}: 1 of 1 hypotheses confirmed; pothole at ")


@pytest.mark.parametrize(
    "args, message",
    [
        (["--workpiece", "WP-NOPE", "--camera", CAMERA, "--pose", POSE], "no workpiece 'WP-NOPE'; known: WP-BRACKET"),
        (["--workpiece", "WP-STIFF", "--camera", "nikon", "--pose", POSE], "no camera 'nikon'; known:"),
        (["--workpiece", "WP-STIFF", "--camera", CAMERA], "Invalid value for --pose: give a pose: the domain database has 3"),
        (["--workpiece", "WP-STIFF", "--camera", CAMERA, "--pose", POSE, "--rules", "nosuch"], "nosuch: no such rule base"),
        (["--camera", CAMERA, "--pose", POSE], "give --workpiece CODE (or --potholes)"),
        (["--potholes", "--camera", CAMERA, "--pose", POSE], "a pothole survey reads an image"),
    ],
)
def test_cli_errors_name_the_record(tmp_path, db_path, args, message):
    write_drawing(LineDrawing(width=512, height=512), tmp_path / "lines.json")
    out = tmp_path / "h.json"
    run = CliRunner().invoke(main, ["hypotheses", str(tmp_path / "lines.json"), "--db", str(db_path), *args, "--out", str(out)])
    assert run.exit_code != 0 and message in run.output
    assert not out.exists()


def test_tolerances_in_mm_need_the_scene_scale():
    """seams.yaml's tolerances are in mm as well as px: a scene without px_per_mm is an error naming the parameter."""
    from hephaestos.engine.language import RuleBaseError

    survey = survey_of("WP-STIFF")
    bare = SeamSurvey(SceneContext(width=512, height=512), survey.expected)
    with pytest.raises(RuleBaseError, match=r"seams.yaml:11:38: E700 1.5 mm needs scene.px_per_mm"):
        bare.run(model_drawing(survey), enhance_rules=None)


def test_blob_rules_read_parameters_and_overrides(tmp_path, potholes, ground_frame):
    rules = tmp_path / "big.yaml"
    rules.write_text(
        'name: big\nversion: "1"\nparameters:\n  MIN_AREA: {default: 100, doc: Smallest blob.}\nstages:\n'
        "  - name: s\n    rules:\n      - id: big\n        for: blob\n        when: area >= MIN_AREA\n"
        "        then: [{assert_hypothesis: {kind: pothole, confidence: 'min(1, area / (10 * MIN_AREA))'}}]\n"
        "  - name: t\n    rules:\n      - id: all\n        for: hypothesis\n        then: [confirm]\n",
        encoding="utf-8",
    )
    image = frame(potholes, ground_frame, texture="asphalt", potholes=[(0.0, 12 * FT, FT)], seed=12)
    found = potholes.run(image, rules=rules)
    (h,) = found.hypotheses
    assert h.status == "confirmed" and h.confidence == pytest.approx(min(1.0, h.measures["area"] / 1000))
    assert potholes.run(image, rules=rules, parameters={"MIN_AREA": 10 ** 6}).hypotheses == []


def test_a_confidence_may_read_line_attributes(tmp_path):
    rules = tmp_path / "contrast.yaml"
    rules.write_text(
        'name: contrast\nversion: "1"\nrelations: {expected_radius: 2}\nstages:\n  - name: s\n    rules:\n'
        "      - id: by-contrast\n        for: expected\n        when: expected.on_seam\n"
        "        then: [{assert_hypothesis: {kind: fillet, confidence: 'line.contrast / 100'}}]\n",
        encoding="utf-8",
    )
    survey = survey_of("WP-STIFF")
    drawing = model_drawing(survey)
    lines = [ln.model_copy(update={"attributes": ln.attributes.model_copy(update={"contrast": 10.0 * ln.id})})
             for ln in drawing.lines]
    result = Engine.load(rules).enhance(drawing.model_copy(update={"lines": lines}), scene=survey.scene,
                                        expected=survey.expected)
    (h,) = result.hypotheses
    assert h.supporting_lines == [3] and h.confidence == pytest.approx(0.3)


@pytest.mark.parametrize(
    "code, line, seam",
    [
        ("WP-STIFF", [451.0, 175.8, 59.0, 175.9], "F1"),  # runs 6 px past the end of the stiffener's foot
        ("WP-LSTRUT", [445.0, 87.5, 66.3, 87.3], "C1"),  # its end touches the short piece at the strut's corner
    ],
)
def test_nearest_is_the_expected_line_a_line_runs_along(code, line, seam):
    ex = survey_of(code, "top-down-1m5").expected
    li, pj, rel = expected_relations(np.array([line]), ex, 6.0)
    assert [ex.seam[j] for j in pj[rel["nearest"]]] == [seam]


def test_the_shipped_hypothesis_rule_bases_lint_clean():
    rules = ROOT / "rules"
    run = CliRunner().invoke(main, ["lint", str(rules / "seams.yaml"), str(rules / "potholes.yaml")])
    assert run.exit_code == 0 and run.output == ""
    for name in ("seams", "potholes"):
        text = (rules / f"{name}.yaml").read_text(encoding="utf-8")
        assert text.startswith("# yaml-language-server: $schema=../docs/rulebase.schema.json\n")


def test_coincident_expected_lines_prefer_the_seam():
    """From a camera in the plane of the butt joint, the joint face is edge-on: its top edge (the seam B1)
    and its bottom edge are one image line; a line along it supports the seam."""
    from hephaestos.domain_db import Pose

    pose = Pose(name="in-the-joint-plane", position=(400.0, -200.0, 1000.0), look_at=(400.0, 150.0, 0.0), up=(1.0, 0.0, 0.0))
    survey = SeamSurvey.from_records(record(FIXTURE.workpieces, "WP-BUTT"), record(FIXTURE.cameras, CAMERA), pose)
    ex = survey.expected
    b1 = ex.segments[ex.seam.index("B1")]
    twins = [j for j in range(len(ex)) if ex.seam[j] == "" and point_line_distance(ex.segments[j].reshape(2, 2), b1[:2], b1[2:]).max() < 0.5]
    assert twins  # the degenerate view this test is about
    line = b1 + np.array([0.0, 1.0, 0.0, 1.0]) * 0.7
    li, pj, rel = expected_relations(line[None], ex, 6.0)
    assert [ex.seam[j] for j in pj[rel["nearest"]]] == ["B1"]


def test_coverage_counts_only_the_visible_pieces_of_a_seam():
    """FW1 of WP-BRACKET is cut in two by the bracket in front of it: a line across the gap covers only the pieces."""
    survey = survey_of("WP-BRACKET", "top-down-1m5")
    ex = survey.expected
    pieces = [j for j in range(len(ex)) if ex.seam[j] == "FW1"]
    assert len(pieces) == 2
    ends = ex.segments[pieces].reshape(-1, 2)
    top, bottom = ends[np.argmin(ends[:, 1])], ends[np.argmax(ends[:, 1])]
    drawing = LineDrawing(width=512, height=512, lines=[Line(id=1, x1=top[0], y1=top[1], x2=bottom[0], y2=bottom[1])])
    (h,) = survey.run(drawing, enhance_rules=None).hypotheses
    assert h.seam == "FW1" and h.measures["coverage"] == pytest.approx(1.0)
    assert h.measures["length_px"] == pytest.approx(ex.length_px[pieces].sum())
    assert h.measures["length_px"] < np.linalg.norm(bottom - top) - 10


def _line_along(seg: np.ndarray, end_offsets: tuple[float, float]) -> LineDrawing:
    """A line over the whole of ``seg``, its two ends moved across it by ``end_offsets`` px."""
    d = seg[2:] - seg[:2]
    normal = np.array([-d[1], d[0]]) / np.hypot(*d)
    a, b = seg[:2] + end_offsets[0] * normal, seg[2:] + end_offsets[1] * normal
    return LineDrawing(width=512, height=512, lines=[Line(id=1, x1=a[0], y1=a[1], x2=b[0], y2=b[1])])


def test_a_line_crossing_a_fillet_seam_at_a_slant_is_not_along_it():
    """Its midpoint lies on the seam, its ends 4 px to either side: off position (rms_offset), not confirmed."""
    survey = survey_of("WP-STIFF")
    seg = survey.expected.segments[survey.expected.seam.index("F1")]
    (slant,) = survey.run(_line_along(seg, (-4.0, 4.0)), enhance_rules=None).hypotheses
    assert abs(slant.measures["offset"]) < 0.01
    assert slant.measures["rms_offset"] == pytest.approx(4.0 / np.sqrt(3.0), abs=0.01)  # sqrt of the mean of s^2
    assert slant.status == "rejected" and slant.reasons[0].startswith("the seam line is farther than POSITION_TOL")
    (along,) = survey.run(_line_along(seg, (0.5, 0.5)), enhance_rules=None).hypotheses
    assert along.status == "confirmed" and along.measures["rms_offset"] == pytest.approx(0.5, abs=0.01)


def test_a_rendered_bracket_of_the_wrong_size_is_not_confirmed():
    """The bracket twice as thick (feet 5 mm, 5.5 px out at 1 m): its foot and sloping edge merge into a slanted line."""
    from hephaestos.domain_db import Pose
    from hephaestos.simulation.workpieces import render_workpiece

    wp, camera = record(FIXTURE.workpieces, "WP-BRACKET"), record(FIXTURE.cameras, CAMERA)
    # bench_seams.py's view of WP-BRACKET from 1 m, the image turned by 60 degrees
    centre = np.array([145.0, 240.0, 0.0])
    up = (-np.sin(np.radians(60.0)), np.cos(np.radians(60.0)), 0.0)
    pose = Pose(name="top-1000-r60", position=tuple(centre + [0, 0, 1000.0]), look_at=tuple(centre), up=up)
    scene = render_workpiece(wp, camera, pose, seed=113, scale={"K1": (1.0, 2.0, 1.0)})
    found = {h.seam: h for h in survey_seams(scene.image, workpiece=wp, camera=camera, pose=pose).hypotheses}
    assert found["FK1"].status == "rejected"
    assert found["FK1"].measures["rms_offset"] > 2.0
    right = render_workpiece(wp, camera, pose, seed=43)  # the size of the model: FK1 found
    found = {h.seam: h for h in survey_seams(right.image, workpiece=wp, camera=camera, pose=pose).hypotheses}
    assert found["FK1"].status == "confirmed"
