"""The Python API of the rule engine: load a rule base once, enhance many drawings, from many threads.

Examples
--------
>>> from hephaestos.engine.api import Engine, default_rules_path
>>> from hephaestos.models import Line, LineDrawing
>>> engine = Engine.load(default_rules_path("linesel-1992"))
>>> drawing = LineDrawing(width=100, height=100, lines=[Line(id=1, x1=0, y1=10, x2=80, y2=10),
...                                                    Line(id=2, x1=0, y1=50, x2=8, y2=50)])
>>> result = engine.enhance(drawing)
>>> [(d.id, d.probability, d.status) for d in result.lines]
[(1, 1.0, 'kept'), (2, 0.0, 'rejected')]
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from hephaestos.engine.compiler import CompiledRuleBase, compile_rule_base
from hephaestos.engine.language import CheckedRuleBase, check_overrides, load_checked
from hephaestos.engine.runtime import Runtime
from hephaestos.engine.survey import PotholeSurvey, Survey, SurveyResult, hypotheses
from hephaestos.models import EnhancementResult, LineDrawing, SceneContext

__all__ = [
    "Engine",
    "Survey",
    "PotholeSurvey",
    "SurveyResult",
    "hypotheses",
    "default_rules_path",
    "resolve_rules",
    "RULES_DIR",
    "enhance_file",
    "summary_line",
    "write_result",
    "save_result_overlay",
    "result_suffix",
    "RESULT_SUFFIXES",
    "IMAGE_SUFFIXES",
]

#: The repository's ``rules/`` folder (the package is installed editable).
RULES_DIR = Path(__file__).resolve().parents[2] / "rules"
_engines = itertools.count(1)


def default_rules_path(name: str = "default") -> Path:
    """``rules/<name>.yaml`` of the repository."""
    return RULES_DIR / f"{name}.yaml"


def resolve_rules(rules: str | Path | None) -> Path:
    """A rule base file: ``rules`` itself when it is a file, else ``rules/<rules>.yaml``; the default when None.

    Raises ValueError naming the argument and the rule bases in ``rules/`` when neither exists.
    """
    if rules is None:
        return default_rules_path()
    if Path(rules).is_file():
        return Path(rules)
    if Path(rules).suffix == "" and default_rules_path(str(rules)).is_file():
        return default_rules_path(str(rules))
    names = ", ".join(sorted(p.stem for p in RULES_DIR.glob("*.yaml")))
    raise ValueError(f"{rules}: no such rule base file, nor a rule base of that name in {RULES_DIR} ({names})")


class Engine:
    """A loaded, checked and compiled rule base, ready to run on drawings.

    Create it with :meth:`load`. :meth:`enhance` may be called from several
    threads on one engine; each call runs in its own durable_rules sessions.
    Engines of different rule bases (or of the same file twice) have their
    own rulesets and do not interfere.
    """

    def __init__(self, checked: CheckedRuleBase, *, parameters: Mapping[str, Any] | None = None):
        self.checked = checked
        self.rule_base = checked.rule_base
        self.parameters = dict(parameters or {})
        if self.parameters:
            # Check the engine-wide overrides now (names, syntax, units), not at the first drawing;
            # their values are resolved per run, with that run's scene (they may read it).
            check_overrides(checked, self.parameters)
        slug = re.sub(r"[^A-Za-z0-9_-]+", "-", self.rule_base.name) or "rules"
        # durable_rules has one namespace of ruleset names per Host; unique names also keep logs apart.
        self.compiled: CompiledRuleBase = compile_rule_base(self.rule_base, prefix=f"heph{next(_engines)}-{slug}")
        self._runtime = Runtime(checked, self.compiled)

    @classmethod
    def load(cls, path: str | Path | None = None, *, parameters: Mapping[str, Any] | None = None) -> "Engine":
        """Load the rule base file at ``path`` (default ``rules/default.yaml``).

        Parameters
        ----------
        path : str or Path, optional
            A rule base YAML file.
        parameters : mapping, optional
            Parameter overrides for every run of this engine (NAME -> number or expression).

        Raises
        ------
        RuleBaseError
            With every load-time error of the file (or of the overrides).
        """
        return cls(load_checked(path or default_rules_path()), parameters=parameters)

    def enhance(
        self,
        drawing: LineDrawing,
        *,
        scene: SceneContext | None = None,
        parameters: Mapping[str, Any] | None = None,
        expected: Any = None,
        blobs: Any = None,
    ) -> EnhancementResult:
        """Run the rule base on ``drawing``.

        Parameters
        ----------
        drawing : LineDrawing
            The rough line drawing.
        scene : SceneContext, optional
            What is known of the scene; default: only the drawing's image size.
        parameters : mapping, optional
            Overrides for this run, on top of the engine's.
        expected : hephaestos.engine.hypotheses.ExpectedLines, optional
            The scene's expected lines: the items of rules ``for: expected`` and what
            ``expected_distance`` and ``expected_angle`` measure to (``Survey`` builds them).
        blobs : hephaestos.engine.hypotheses.BlobTable, optional
            Bright blobs matched with the pothole model: the items of rules ``for: blob``.

        Returns
        -------
        EnhancementResult
            The enhanced drawing, the explanation of every decision and the hypotheses.
        """
        merged = {**self.parameters, **(parameters or {})}
        return self._runtime.run(drawing, scene, merged or None, expected=expected, blobs=blobs)

    def enhance_image(
        self,
        image: Any,
        *,
        scene: SceneContext | None = None,
        parameters: Mapping[str, Any] | None = None,
        **detect_options: Any,
    ) -> EnhancementResult:
        """Detect the lines of an image first (``hephaestos.vision.pipeline.survey_image``), then :meth:`enhance`.

        Parameters
        ----------
        image : path-like or (H, W) ndarray, or a sequence of them
            The frames of one scene (several are averaged).
        scene, parameters
            As for :meth:`enhance`; the scene defaults to the image size.
        **detect_options
            Preprocessing and detector options of ``survey_image``.
        """
        from hephaestos.vision.pipeline import survey_image

        drawing = survey_image(image, **detect_options).to_drawing()
        scene = scene or SceneContext(width=drawing.width, height=drawing.height)
        return self.enhance(drawing, scene=scene, parameters=parameters)


# ---------------------------------------------------------------- files (the `enhance` command)
#: Extensions of the results ``write_result`` writes.
RESULT_SUFFIXES = (".json", ".d2d", ".dxf")
#: Extensions of images ``enhance_file`` detects lines in first.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".pgm", ".bmp")


def result_suffix(path: str | Path) -> str:
    """The lower-case extension of a result file, ValueError naming the file when it is none of ours."""
    suffix = Path(path).suffix.lower()
    if suffix not in RESULT_SUFFIXES:
        shown = repr(suffix) if suffix else "no extension"
        raise ValueError(f"{path}: {shown} is not a result format; use {', '.join(RESULT_SUFFIXES)}")
    return suffix


def write_result(result: EnhancementResult, path: str | Path) -> None:
    """Write ``result`` by extension, whole or not at all.

    ``.json``: the whole :class:`~hephaestos.models.EnhancementResult` (enhanced drawing and
    explanation); ``.d2d``: the kept lines with their probability as attribute ``probability``
    (D2D numbers lines 1..n: ids of joined lines are renumbered, the JSON keeps them);
    ``.dxf``: the kept lines, a layer per probability class, id and probability in XDATA.
    """
    suffix = result_suffix(path)
    if suffix == ".json":
        from hephaestos.formats.atomic import write_atomic

        write_atomic(path, result.model_dump_json(indent=1) + "\n")
    elif suffix == ".d2d":
        from hephaestos.formats.drawing import write_drawing

        write_drawing(result.drawing, path)
    else:
        import numpy as np

        from hephaestos.formats.dxf import save_drawing_dxf

        p = np.array([ln.attributes.probability for ln in result.drawing.lines], dtype=np.float64)
        save_drawing_dxf(path, result.drawing, p)


def _overlay_lines(result: EnhancementResult, input_drawing: LineDrawing):
    """Segments and probabilities to draw: the output lines, and the rejected input lines where they were."""
    import numpy as np

    rejected = {d.id: d.probability for d in result.lines if d.status == "rejected" and d.origin == "input"}
    lines = [(ln.x1, ln.y1, ln.x2, ln.y2) for ln in result.drawing.lines]
    probabilities = [ln.attributes.probability for ln in result.drawing.lines]
    for ln in input_drawing.lines:
        if ln.id in rejected:
            lines.append((ln.x1, ln.y1, ln.x2, ln.y2))
            probabilities.append(rejected[ln.id])
    return np.array(lines, dtype=np.float64).reshape(-1, 4), np.array(probabilities, dtype=np.float64)


def save_result_overlay(path: str | Path, result: EnhancementResult, input_drawing: LineDrawing, grey=None) -> None:
    """PNG of the judged lines coloured by probability class (seed 000, figure 7.6).

    Drawn over ``grey`` (the image the lines came from) or over a mid-grey canvas of the drawing's size.
    """
    import numpy as np

    from hephaestos.formats.overlay import probability_colours, save_overlay

    lines, p = _overlay_lines(result, input_drawing)
    if grey is None:
        height = input_drawing.height or int(np.ceil(lines[:, [1, 3]].max(initial=0) + 2))
        width = input_drawing.width or int(np.ceil(lines[:, [0, 2]].max(initial=0) + 2))
        grey = np.full((max(height, 1), max(width, 1)), 128, dtype=np.uint8)
    save_overlay(path, grey, lines, probability_colours(p))


def summary_line(result: EnhancementResult) -> str:
    """One line about a result: output lines, what became of the input lines, and how many input
    lines fell in each probability class of seed 000, figure 7.6 (as the thesis counts them in 7.2)."""
    import numpy as np

    from hephaestos.formats.overlay import PROBABILITY_CLASSES, probability_class

    inputs = [d for d in result.lines if d.origin == "input"]
    count = {s: sum(d.status == s for d in inputs) for s in ("kept", "merged", "rejected")}
    classes = np.bincount(probability_class(np.array([d.probability for d in inputs], dtype=float)),
                          minlength=len(PROBABILITY_CLASSES))
    per_class = ", ".join(f"{c.name} {k}" for c, k in zip(PROBABILITY_CLASSES, classes.tolist()))
    return (
        f"{len(result.drawing.lines)} lines ({count['kept']} kept, {count['merged']} merged, "
        f"{count['rejected']} rejected of {len(inputs)}; {per_class}) by {result.rule_base} {result.rule_base_version}"
    )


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
        A line drawing, or an image (one of :data:`IMAGE_SUFFIXES`) whose lines are detected first.
    out : path
        ``.json``, ``.d2d`` or ``.dxf`` (:func:`write_result`).
    rules : path, optional
        The rule base (default ``rules/default.yaml``).
    parameters : mapping, optional
        Overrides (API values, or ``parse_overrides`` output for ``--set``).
    overlay : path, optional
        A ``.png`` to draw the judged lines in.
    """
    result_suffix(out)
    if overlay is not None and Path(overlay).suffix.lower() != ".png":
        raise ValueError(f"{overlay}: the overlay is written as PNG; name it *.png")
    engine = Engine.load(rules)
    grey = None
    if Path(source).suffix.lower() in IMAGE_SUFFIXES:
        from hephaestos.vision.pipeline import survey_image

        survey = survey_image([source])
        drawing, grey = survey.to_drawing(), survey.raw
    else:
        from hephaestos.formats.drawing import load_drawing

        drawing = load_drawing(source)
    result = engine.enhance(drawing, scene=scene, parameters=parameters)
    write_result(result, out)
    if overlay is not None:
        save_result_overlay(overlay, result, drawing, grey)
    return result
