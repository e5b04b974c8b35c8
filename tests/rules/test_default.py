"""rules/default.yaml: it lints clean, meets issue 3's quality targets on a generated scene, and
rejects few true lines (the thesis's mistake II, seed 000, 7.1), measured as benchmarks/bench_engine.py
measures it."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from hephaestos.engine import Engine, default_rules_path
from hephaestos.engine.language import lint
from hephaestos.models import Line, LineAttributes, LineDrawing
from tests.paths import ROOT

BENCH = ROOT / "benchmarks" / "bench_engine.py"


def _bench():
    spec = importlib.util.spec_from_file_location("bench_engine", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def bench():
    return _bench()


@pytest.fixture(scope="module")
def engines():
    return {name: Engine.load(default_rules_path(name)) for name in ("default", "linesel-1992")}


@pytest.fixture(scope="module")
def scene_judged(bench, engines, synthetic_scene):
    """Seed 1, unrotated: not a tuning scene (seeds 10-17); one of the benchmark's 16."""
    from hephaestos.vision.pipeline import detect_image

    scene = synthetic_scene(seed=1, rotation=0.0)
    d = detect_image(scene.image).to_drawing()
    return {name: bench.judge(engine, d, scene.truth_segments) for name, engine in engines.items()}


def test_default_rules_lint_clean():
    assert lint([default_rules_path("default")]) == []


def test_default_rules_document_every_rule():
    from hephaestos.engine.language import load_rule_base

    base = load_rule_base(default_rules_path("default"))
    undocumented = [r.id for s in base.stages for r in s.rules if not r.description]
    assert undocumented == []


def test_default_meets_the_quality_targets_on_a_generated_scene(scene_judged):
    # Measured with the significance-based default (version 2.0): precision 0.965, recall 0.912
    # (raw 0.927), F1 0.938 (linesel 0.701); version 1.0 had 0.966, 0.916, 0.940.
    j = scene_judged["default"]
    assert j["score"].precision >= 0.90
    assert j["score"].recall >= j["raw"].recall - 0.05
    assert j["score"].f1 > scene_judged["linesel-1992"]["score"].f1


def test_default_rejects_few_true_lines_on_a_generated_scene(scene_judged):
    # Measured with version 2.0: 6 true lines lost (mistake II), 3 truth edges lost (1.0: 5 and 2);
    # the bounds leave room for small changes of the detector, not for a rule that drops edges.
    j = scene_judged["default"]
    assert len(j["lost"]) <= 8, j["lost"]
    assert j["edges_lost"] <= 4


# Attributes in the image's grey levels: their right thresholds depend on the camera, the lighting and
# the stretch, so the default rule base reads none of them (issue 9): it reads contrast and steepness
# only relative to the measured noise (contrast_snr, steepness_snr), and significance.
GREY_LEVEL_NAMES = {"grey_mean", "grey_variance", "grey_left", "grey_right", "contrast", "steepness"}


def test_default_reads_no_attribute_in_grey_levels():
    from hephaestos.engine.language import ast, load_rule_base

    base = load_rule_base(default_rules_path("default"))
    exprs = [p.default for p in base.parameters] + [r.when for s in base.stages for r in s.rules if r.when]
    exprs += [a.argument for s in base.stages for r in s.rules for a in r.then
              if a.kind in ("add_evidence", "set_probability") and a.argument is not None]
    read = {n.parts[-1] for e in exprs for n in ast.names(e)}
    assert read & GREY_LEVEL_NAMES == set()
    assert {"log10_nfa", "steepness_snr"} <= read


def test_default_judges_a_line_by_significance_not_by_its_grey_levels():
    # Two lines alike but for significance: the significant one is kept, the one noise makes
    # ten times an image is not; multiplying every grey-level attribute changes neither.
    base = dict(n_pixels=30, fit_rms=0.5, mos=6.0, sigma_intercept=1.0, steepness_snr=5.0,
                nfa_samples=60, nfa_aligned=40, contrast=20.0, steepness=6.0, grey_left=120.0, grey_right=100.0)
    engine = Engine.load(default_rules_path("default"))
    for scale in (1.0, 4.0):
        grey = {k: v * scale for k, v in base.items() if k in GREY_LEVEL_NAMES}
        lines = [Line(id=k, x1=20.0, y1=40.0 * k, x2=50.0, y2=40.0 * k,
                      attributes=LineAttributes(**{**base, **grey, "log10_nfa": nfa}))
                 for k, nfa in ((1, -12.0), (2, 1.0))]
        result = engine.enhance(LineDrawing(width=256, height=256, lines=lines))
        assert {x.id: x.status for x in result.lines} == {1: "kept", 2: "rejected"}, scale


def _line(k: int, x1: float, y1: float, x2: float, y2: float) -> Line:
    return Line(id=k, x1=x1, y1=y1, x2=x2, y2=y2, attributes=LineAttributes())


def test_mistake_two_counts_only_truth_no_kept_line_covers(bench, engines):
    import numpy as np

    truth = np.array([[0.0, 0.0, 200.0, 0.0], [0.0, 100.0, 30.0, 100.0]])
    d = LineDrawing(width=256, height=256, lines=[
        _line(1, 0.0, 0.0, 200.0, 0.0),  # kept: a long line on the first edge
        _line(2, 50.0, 1.0, 60.0, 1.0),  # rejected, but the long line covers its truth: redundant
        _line(3, 5.0, 100.0, 15.0, 100.0),  # rejected, and nothing else covers its truth: lost
        _line(4, 100.0, 200.0, 110.0, 200.0),  # rejected, on no truth: a right rejection
    ])
    j = bench.judge(engines["default"], d, truth)
    statuses = {x.id: x.status for x in j["result"].lines}
    assert statuses == {1: "kept", 2: "rejected", 3: "rejected", 4: "rejected"}
    assert j["lost"] == [3]
    assert j["redundant"] == [2]
    assert j["edges_lost"] == 0  # 10 of the second edge's 30 px: never half covered
    assert j["length_lost"] == pytest.approx(10.0, abs=1.0)
