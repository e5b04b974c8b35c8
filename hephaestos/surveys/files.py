"""Surveys from files to files: what the ``enhance`` and ``hypotheses`` commands run.

Each reads an image or a drawing, runs the survey and writes its result and its
overlay whole and together, or neither (:func:`hephaestos.atomic.write_together`);
a rule base of the wrong kind is refused (``kind``, docs/rules.md); the file suffixes are those of
:mod:`hephaestos.formats.suffixes`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.atomic import write_atomic, write_together
from hephaestos.engine import Engine
from hephaestos.engine.kinds import check_kind
from hephaestos.formats.drawing import load_drawing
from hephaestos.formats.overlay import save_overlay
from hephaestos.formats.results import result_suffix, save_result_overlay, write_result
from hephaestos.formats.suffixes import IMAGE_SUFFIXES, input_kind
from hephaestos.models import EnhancementResult, SceneContext
from hephaestos.surveys.potholes import PotholeSurvey
from hephaestos.surveys.result import SurveyResult
from hephaestos.surveys.seams import SeamSurvey
from hephaestos.vision.imageio import load_image
from hephaestos.vision.pipeline import detect_image

__all__ = ["enhance_file", "survey_file", "save_survey_overlay"]


def enhance_file(
    source: str | Path,
    out: str | Path,
    *,
    rules: str | Path | None = None,
    parameters: Mapping[str, Any] | None = None,
    overlay: str | Path | None = None,
    scene: SceneContext | None = None,
) -> EnhancementResult:
    """Read a drawing (``.json``/``.d2d``) or detect one in an image, enhance it, write ``out`` (and an overlay).

    Parameters
    ----------
    source : path
        A line drawing, or an image (one of :data:`~hephaestos.formats.suffixes.IMAGE_SUFFIXES`)
        whose lines are detected first.
    out : path
        ``.json``, ``.d2d`` or ``.dxf`` (:func:`~hephaestos.formats.results.write_result`).
    rules : path, optional
        The rule base (default ``rules/default.yaml``).
    parameters : mapping, optional
        Overrides (API values, or ``parse_overrides`` output for ``--set``).
    overlay : path, optional
        A ``.png`` to draw the judged lines in.
    """
    result_suffix(out)
    _check_overlay(overlay)
    kind = input_kind(source)
    engine = Engine.load(rules)
    check_kind(engine.rule_base, "lines", where="enhance")
    grey = None
    if kind == "image":
        detected = detect_image([source])
        drawing, grey = detected.to_drawing(), detected.raw
    else:
        drawing = load_drawing(source)
    result = engine.enhance(drawing, scene=scene, parameters=parameters)
    with write_together():  # the result and its overlay, or neither
        write_result(result, out)
        if overlay is not None:
            save_result_overlay(overlay, result, drawing, grey)
    return result


def _check_overlay(overlay: str | Path | None) -> None:
    if overlay is not None and Path(overlay).suffix.lower() != ".png":
        raise ValueError(f"{overlay}: the overlay is written as PNG; name it *.png")


_RED, _GREEN, _GREY, _CYAN = (40, 40, 230), (40, 200, 40), (160, 160, 160), (220, 200, 40)


def _ellipse_segments(e, n: int = 48) -> np.ndarray:
    """An ellipse as ``n`` chords (x1, y1, x2, y2)."""
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    th = np.radians(e.angle)
    x = e.cx + e.semi_major * np.cos(t) * np.cos(th) - e.semi_minor * np.sin(t) * np.sin(th)
    y = e.cy + e.semi_major * np.cos(t) * np.sin(th) + e.semi_minor * np.sin(t) * np.cos(th)
    return np.stack([x[:-1], y[:-1], x[1:], y[1:]], axis=1)


def save_survey_overlay(path: str | Path, survey: SurveyResult, grey: np.ndarray | None = None) -> None:
    """PNG of the hypotheses over ``grey``: confirmed in green, rejected in red, the judged lines in grey,
    the lines of guided verification in cyan."""
    segs, colours = [], []
    guided = survey.guided.lines if survey.guided is not None else []
    for line, colour in [(ln, _GREY) for ln in survey.result.drawing.lines] + [(ln, _CYAN) for ln in guided]:
        segs.append([line.x1, line.y1, line.x2, line.y2])
        colours.append(colour)
    for h in survey.hypotheses:
        colour = _GREEN if h.status == "confirmed" else _RED
        pieces = [h.image_segment] if h.image_segment else []
        if h.image_ellipse is not None:
            pieces = _ellipse_segments(h.image_ellipse).tolist()
        segs += pieces
        colours += [colour] * len(pieces)
    if grey is None:
        grey = np.full((max(survey.scene.height, 1), max(survey.scene.width, 1)), 128, np.uint8)
    save_overlay(path, grey, np.array(segs, float).reshape(-1, 4), np.array(colours, np.uint8).reshape(-1, 3),
                 thickness=2)


def survey_file(
    source: str | Path,
    out: str | Path,
    *,
    db,
    camera: str,
    workpiece: str | None = None,
    pose: str | None = None,
    lighting: str | None = None,
    potholes: bool = False,
    pothole_model: str = "pothole-2ft",
    rules: str | Path | None = None,
    enhance_rules: str | Path | None = "default",
    parameters: Mapping[str, Any] | None = None,
    overlay: str | Path | None = None,
    detector_options: Mapping[str, Any] | None = None,
) -> SurveyResult:
    """What ``hephaestos hypotheses`` runs: build the survey, run it on ``source``, write ``out`` (and an overlay).

    ``source`` is an image (or, for seams, a ``.json``/``.d2d`` drawing). ``out`` is the
    :class:`SurveyResult` as JSON, written whole or not at all; so is the overlay. A seam
    survey of an image detects its lines with ``detector_options`` (default
    :data:`~hephaestos.surveys.seams.SEAM_DETECTOR_OPTIONS`). Through a camera with lens distortion the image is
    undistorted first and everything is in ideal pixels (:class:`SeamSurvey`); the overlay is
    then drawn on the undistorted image. A drawing is taken as already in ideal pixels.
    """
    if Path(out).suffix.lower() != ".json":
        raise ValueError(f"{out}: the hypotheses are written as JSON; name it *.json")
    _check_overlay(overlay)
    is_image = input_kind(source) == "image"
    grey = None
    if potholes:
        if not is_image:
            raise ValueError(f"{source}: a pothole survey reads an image ({', '.join(IMAGE_SUFFIXES)})")
        grey = load_image(source)
        result = PotholeSurvey.from_db(db, camera, pose, pothole_model).run(grey, rules=rules, parameters=parameters)
    else:
        if workpiece is None:
            raise ValueError("a seam survey needs a workpiece (--workpiece CODE)")
        survey = SeamSurvey.from_db(db, workpiece, camera, pose, lighting)
        seen = None
        if is_image:
            detected = survey.detect([source], detector_options)
            drawing, grey, seen = detected.to_drawing(), detected.raw, detected.image
        else:
            drawing = load_drawing(source)
        result = survey.run(drawing, rules=rules, enhance_rules=enhance_rules, parameters=parameters, image=seen)
    with write_together():  # the result and its overlay, or neither
        write_atomic(out, result.model_dump_json(indent=1, by_alias=True) + "\n")  # PotResult's is_present
        if overlay is not None:
            save_survey_overlay(overlay, result, grey)
    return result
