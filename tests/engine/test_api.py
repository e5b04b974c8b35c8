"""The Python API: Engine.load once, enhance many drawings (and images), engine-wide parameters."""

from __future__ import annotations

import numpy as np
import pytest

from tests.paths import ROOT
from hephaestos.engine import Engine, RULES_DIR, default_rules_path
from hephaestos.formats.results import write_result
from hephaestos.engine.language import RuleBaseError
from hephaestos.simulation.scoring import score_segments, segments_of
from hephaestos.models import EnhancementResult, Line, LineDrawing, SceneContext


def test_default_rules_path_is_in_the_repository():
    assert default_rules_path() == RULES_DIR / "default.yaml"
    assert default_rules_path().is_file() and default_rules_path("linesel-1992").is_file()


def test_load_defaults_to_rules_default():
    engine = Engine.load()
    assert engine.rule_base.name == "default"


def test_one_engine_many_drawings():
    engine = Engine.load(default_rules_path("linesel-1992"))
    for k in range(5):
        d = LineDrawing(width=200, height=200, lines=[Line(id=1, x1=0, y1=0, x2=60 + k, y2=0)])
        assert engine.enhance(d).lines[0].probability == 1.0


def test_engine_wide_parameters_and_per_run_overrides():
    engine = Engine.load(default_rules_path("linesel-1992"), parameters={"MAXLINELENGTH": 30})
    d = LineDrawing(width=200, height=200, lines=[Line(id=1, x1=0, y1=0, x2=40, y2=0)])
    assert engine.enhance(d).lines[0].probability == 1.0
    assert engine.enhance(d, parameters={"MAXLINELENGTH": 45}).lines[0].probability == 0.5


def test_bad_engine_wide_parameters_fail_at_load():
    with pytest.raises(RuleBaseError, match="E600"):
        Engine.load(default_rules_path("linesel-1992"), parameters={"MAXLENGTH": 30})


def test_engine_wide_overrides_that_read_the_scene_load_and_resolve_per_run():
    # the linesel-scene set: MAXLINELENGTH from the scene, which Engine.load does not have
    engine = Engine.load(default_rules_path("linesel-1992"),
                         parameters={"MAXLINELENGTH": "0.5 * scene.longest_expected_line_px"})
    d = LineDrawing(width=200, height=200, lines=[Line(id=1, x1=0, y1=0, x2=40, y2=0)])
    short = SceneContext(width=200, height=200, longest_expected_line_px=60.0)  # MAXLINELENGTH 30
    long = SceneContext(width=200, height=200, longest_expected_line_px=200.0)  # MAXLINELENGTH 100
    first = engine.enhance(d, scene=short)
    assert first.parameters["MAXLINELENGTH"] == 30.0 and first.lines[0].probability == 1.0
    second = engine.enhance(d, scene=long)
    assert second.parameters["MAXLINELENGTH"] == 100.0 and second.lines[0].probability == 0.5
    with pytest.raises(RuleBaseError, match="E700"):  # a run without that scene field still says so
        engine.enhance(d)


def test_engine_wide_override_reading_an_unknown_scene_field_fails_at_load():
    with pytest.raises(RuleBaseError, match="E600"):
        Engine.load(default_rules_path("linesel-1992"), parameters={"MAXLINELENGTH": "0.5 * scene.no_such_field"})


def test_empty_drawing():
    result = Engine.load(default_rules_path("linesel-1992")).enhance(LineDrawing(width=10, height=10))
    assert result.lines == [] and result.drawing.lines == [] and len(result.stages) == 5


def test_result_round_trips_through_json(tmp_path):
    engine = Engine.load(default_rules_path("linesel-1992"))
    d = LineDrawing(
        width=200,
        height=200,
        lines=[Line(id=1, x1=0, y1=0, x2=60, y2=0), Line(id=2, x1=66, y1=0, x2=126, y2=0), Line(id=7, x1=0, y1=90, x2=5, y2=90)],
    )
    result = engine.enhance(d)
    path = tmp_path / "r.json"
    write_result(result, path)
    back = EnhancementResult.model_validate_json(path.read_text())
    assert back.model_dump() == EnhancementResult.model_validate(result.model_dump()).model_dump()
    assert back.decision(8).sources == [1, 2]
    assert [o.sources for o in back.outputs] == [[1, 2]]


def test_enhance_image_detects_then_judges():
    from hephaestos.vision.pipeline import detect_image

    engine = Engine.load(default_rules_path("linesel-1992"))
    grey = box_image(1).astype(np.float32)
    result = engine.enhance_image(grey, scene=SceneContext(width=200, height=160))
    # the same as detecting with the vision pipeline and enhancing the drawing
    detected = detect_image(grey).to_drawing()
    alone = engine.enhance(detected, scene=SceneContext(width=200, height=160))
    assert result.model_dump(exclude={"stages"}) == alone.model_dump(exclude={"stages"})
    assert sorted(d.id for d in result.lines if d.origin == "input") == sorted(ln.id for ln in detected.lines)
    # the box's edges are detected and certain (longer than MAXLINELENGTH)
    certain = [ln for ln in detected.lines if ln.length > 50]
    assert score_segments(segments_of(LineDrawing(width=200, height=160, lines=certain)), BOX_EDGES).recall > 0.9
    assert all(result.decision(ln.id).fired[0].rule == "long-line" for ln in certain)
    assert result.drawing.provenance.detector

BOX_EDGES = np.array([[49.5, 39.5, 149.5, 39.5], [149.5, 39.5, 149.5, 119.5], [149.5, 119.5, 49.5, 119.5], [49.5, 119.5, 49.5, 39.5]])


def box_image(seed: int) -> np.ndarray:
    """A bright rectangle on a dark plate (edges BOX_EDGES), a little noise."""
    grey = np.full((160, 200), 60.0)
    grey[40:120, 50:150] = 180.0
    return np.clip(grey + np.random.default_rng(seed).normal(0, 3, grey.shape), 0, 255).astype(np.uint8)


def test_docs_engine_example_is_the_api_example():
    # docs/engine.md shows the docstring example of hephaestos.engine.api; keep them the same.
    import hephaestos.engine.api as api

    doc = (ROOT / "docs" / "engine.md").read_text(encoding="utf-8")
    example = [ln.strip() for ln in api.__doc__.splitlines() if ln.strip().startswith((">>>", "...", "["))]
    assert all(line in doc for line in example)


def test_the_enhanced_drawing_keeps_the_input_drawings_noise_measures():
    drawing = LineDrawing(width=100, height=80, noise_sigma=3.5, gradient_noise=1.25,
                          lines=[Line(id=1, x1=0, y1=0, x2=60, y2=0), Line(id=2, x1=5, y1=5, x2=5, y2=70)])
    result = Engine.load(RULES_DIR / "linesel-1992.yaml").enhance(drawing)
    assert (result.drawing.noise_sigma, result.drawing.gradient_noise) == (3.5, 1.25)
    assert result.hypotheses == [] and result.rule_base_activation is None
    assert EnhancementResult.model_validate_json(result.model_dump_json()) == result
