"""Surveys: seam and pothole hypotheses of an image, from the domain database and two rule bases (issue 4, item 6).

A :class:`Survey` is a workpiece seen by a camera from a pose: the scene
context that rule parameters read as ``scene.<field>`` and the expected lines
that rules ``for: expected`` relate detected lines to, both built once from the
domain database (``hephaestos.domain_db.expected``, seed 000, 7.1). Its
:meth:`Survey.hypotheses` detects the lines of an image (or takes a drawing),
enhances them with a line rule base (``rules/default.yaml``) and gives the
enhanced lines to the hypothesis rule base (``rules/seams.yaml``), whose
result carries the seam hypotheses.

A :class:`PotholeSurvey` is a camera and pose and a pothole model: its
:meth:`PotholeSurvey.run` finds the bright blobs of a frame
(``hephaestos.vision.blobs``), matches each with the exact image of the model
circle where it lies (``hephaestos.domain_db.potholes``, seed 001, 3.4.3) and
lets ``rules/potholes.yaml`` decide; the answer is seed 001's PotResult.

Examples
--------
>>> from hephaestos.domain_db import bundled_fixture
>>> from hephaestos.engine.survey import Survey
>>> f = bundled_fixture()
>>> pick = lambda records, key: next(r for r in records if (getattr(r, "code", None) or r.name) == key)
>>> survey = Survey.from_records(pick(f.workpieces, "WP-STIFF"), pick(f.cameras, "thesis-mx"),
...                              pick(f.poses, "top-down-1m"))
>>> result = survey.hypotheses(survey.expected_drawing(), enhance_rules=None)
>>> [(h.kind, h.seam, h.parts, h.status) for h in result.hypotheses]
[('fillet', 'F1', ['S1', 'G1'], 'confirmed')]
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import BaseModel, Field

from hephaestos.domain_db.potholes import PotResult
from hephaestos.engine.guided import guided_lines, has_guided_parameters, part_measures
from hephaestos.engine.hypotheses import BlobTable, ExpectedLines
from hephaestos.models import EnhancementResult, Hypothesis, Line, LineDrawing, SceneContext

__all__ = ["SEAM_DETECTOR_OPTIONS", "Survey", "PotholeSurvey", "SurveyResult", "hypotheses", "survey_file", "save_survey_overlay", "pick_pose"]

# The seam survey's own detector options (issue 4): 10 orientation sectors instead of the detector's 8
# part the bracket's sliver face from the faces beside it (its short side FK3, its foot FK1) in more
# views, and on the benchmark's and a second set of renders confirm no more wrong-sized seams;
# 12 and 16 sectors find more but also confirm the short joint FK3 of a bracket twice as thick
# (docs/benchmarks.md, seams). The plain ``detect`` defaults stay as they are.
SEAM_DETECTOR_OPTIONS: dict[str, Any] = {"n_sectors": 10}

_ENGINES: dict[tuple[str, int], Any] = {}  # (rule base file, its mtime) -> Engine: compiled once per process
_ENGINES_LOCK = threading.Lock()


def _engine(rules, default: str):
    """The engine of a rule base (an ``Engine``, or a file or a name in rules/, loaded once per process)."""
    from hephaestos.engine.api import Engine, resolve_rules

    if isinstance(rules, Engine):
        return rules
    path = resolve_rules(rules if rules is not None else default)
    key = (str(Path(path).resolve()), Path(path).stat().st_mtime_ns)  # an edited file is loaded again
    with _ENGINES_LOCK:
        if key not in _ENGINES:
            _ENGINES[key] = Engine.load(path)
        return _ENGINES[key]


class SurveyResult(BaseModel):
    """What a survey found: the hypotheses, and how the rule bases got there."""

    kind: Literal["seams", "potholes"]
    scene: SceneContext = Field(..., description="The scene context the rules read (scene.<field>).")
    hypotheses: list[Hypothesis] = Field(default_factory=list, description="Every hypothesis, confirmed or rejected.")
    pothole: PotResult | None = Field(
        None, description="Pothole surveys: seed 001's PotResult (is_present, distance_ft, distance_m, world_x_mm, ...)."
    )
    result: EnhancementResult = Field(..., description="The hypothesis rule base's result (its lines, explanation, hypotheses).")
    enhancement: EnhancementResult | None = Field(None, description="The line rule base's result, when lines were enhanced first.")
    guided: LineDrawing | None = Field(
        None, description="Seam surveys of an image: the lines measured along the expected lines of the seams the "
        "detected lines left without a confirmed hypothesis (guided verification; provenance hephaestos.guided)."
    )
    guided_result: EnhancementResult | None = Field(
        None, description="The hypothesis rule base's result on the guided lines (its hypotheses are merged into hypotheses)."
    )
    undistorted: bool = Field(
        False, description="Seam surveys: whether the image was undistorted before its lines were detected (a camera "
        "with lens distortion); then every image coordinate of the result is in ideal (undistorted) pixels."
    )

    @property
    def confirmed(self) -> list[Hypothesis]:
        """The confirmed hypotheses."""
        return [h for h in self.hypotheses if h.status == "confirmed"]


def pick_pose(db, pose: str | None) -> str:
    """``pose``, or the only pose of ``db``; ValueError naming the poses when there is no single one."""
    if pose is not None:
        return pose
    names = [name for name, _ in db.names("poses")]
    if len(names) == 1:
        return names[0]
    raise ValueError(f"{db.path}: give a pose (--pose): the database has {len(names)} ({', '.join(names) or 'none'})")


# ------------------------------------------------------------------ seams
class Survey:
    """A workpiece seen by a camera from a pose, ready to find its weld seams in images.

    Parameters
    ----------
    scene : SceneContext
        What the rules read as ``scene.<field>``.
    expected : ExpectedLines
        The expected lines (visible model edges, labelled with parts and seams).
    lens : hephaestos.domain_db.PinholeCamera, optional
        The camera whose lens distortion an image is freed of before its lines are
        detected (:meth:`~hephaestos.domain_db.PinholeCamera.undistort_image`); then
        ``scene`` and ``expected`` must be in its ideal pixels (``lens.ideal()``), as
        :meth:`from_records` makes them. None, or a camera without distortion: images
        are taken as they are.

    Notes
    -----
    Lens distortion (seed 002, 2.11): straight edges are bent in the image, by several
    pixels toward its borders for the calibration of seed 002, so they would neither lie
    on the expected lines nor come out as single lines. A survey of a distorting camera
    therefore works in ideal pixels, those of the same camera matrix without distortion:
    the expected lines, the scene context and the back-projection are the ideal camera's,
    an image is undistorted before detection, and every image coordinate of the result
    (lines, hypotheses' ``image_segment``, guided lines) is an ideal pixel. A drawing given
    instead of an image is taken as already in ideal pixels. A camera without distortion
    takes the same path as before there was any of this.
    """

    def __init__(self, scene: SceneContext, expected: ExpectedLines, lens=None):
        self.scene = scene
        self.expected = expected
        self.lens = lens if lens is not None and lens.has_distortion else None

    @property
    def undistorts(self) -> bool:
        """Whether images are undistorted before their lines are detected."""
        return self.lens is not None

    @classmethod
    def from_records(cls, workpiece, camera, pose, lighting=None, *, undistort: bool = True) -> "Survey":
        """From domain-database records (``Workpiece``, ``Camera``, ``Pose``, optional ``Lighting``).

        With ``undistort`` (default) a camera with lens distortion is surveyed in ideal
        pixels (class notes); ``undistort=False`` ignores its distortion, as the survey did
        before (expected lines with distorted endpoints, the image as it is): the peer of
        ``benchmarks/bench_seams.py --camera``.
        """
        from hephaestos.domain_db import PinholeCamera
        from hephaestos.domain_db.expected import expected_scene

        lens = PinholeCamera.from_records(camera, pose)
        if not (undistort and lens.has_distortion):
            scene, drawing = expected_scene(None, workpiece, camera, pose, lighting)
            return cls(scene, ExpectedLines.from_drawing(drawing, workpiece, lens))
        ideal = camera.model_copy(update={"distortion": type(camera.distortion)()})
        scene, drawing = expected_scene(None, workpiece, ideal, pose, lighting)
        return cls(scene, ExpectedLines.from_drawing(drawing, workpiece, lens.ideal()), lens)

    @classmethod
    def from_db(cls, db, workpiece, camera, pose=None, lighting=None, *, undistort: bool = True) -> "Survey":
        """Look the records named by strings up in ``db`` (a ``DomainDB``; records are taken as they are).

        ``RecordNotFound`` names a code or name that ``db`` lacks; a name without a
        database is a ValueError naming it.
        """
        def get(kind: str, value):
            if not isinstance(value, str):
                return value
            if db is None:
                raise ValueError(f"{kind} {value!r}: a name needs a domain database (db=...), or give the record")
            return getattr(db, kind)(value)

        if pose is None and db is not None:
            pose = pick_pose(db, pose)
        if pose is None:
            raise ValueError("a seam survey needs a camera pose")
        return cls.from_records(get("workpiece", workpiece), get("camera", camera), get("pose", pose),
                                get("lighting", lighting) if lighting is not None else None, undistort=undistort)

    def detect(self, source, detector_options: Mapping[str, Any] | None = None, *, name: str | None = None):
        """The detected lines (an ``ImageSurvey``) of an image, a file or frames, undistorted first if need be.

        When :attr:`undistorts`, each frame is undistorted (``lens.undistort_image``, bilinear) before the frames are
        averaged and the lines detected; the ``ImageSurvey``'s ``raw`` and ``image`` are
        then in ideal pixels, and its drawing's provenance has ``undistorted``: the lens
        ``{k1, k2, p1, p2}``. The source names stay those of the files, unless ``name``
        gives one (the HTTP service names an upload, not its temporary file).
        """
        if not self.undistorts:
            return _detect(source, detector_options, source=name)
        from hephaestos.vision.imageio import load_image

        frames = list(source) if isinstance(source, (list, tuple)) else [source]
        names = [str(f) for f in frames if isinstance(f, (str, Path))]
        ideal = [self.lens.undistort_image(load_image(f) if isinstance(f, (str, Path)) else np.asarray(f))
                 for f in frames]
        if name is None and len(names) == len(frames):
            name = ", ".join(names)
        return _UndistortedSurvey(_detect(ideal, detector_options, source=name), self.lens.distortion)

    def expected_drawing(self) -> LineDrawing:
        """The expected lines as a drawing (ids 1..M in the order of the expected drawing)."""
        seg = self.expected.segments
        lines = [Line(id=i + 1, x1=s[0], y1=s[1], x2=s[2], y2=s[3]) for i, s in enumerate(seg.tolist())]
        return LineDrawing(width=self.scene.width, height=self.scene.height, lines=lines)

    def hypotheses(
        self,
        source: LineDrawing | Any,
        *,
        rules: str | Path | None = None,
        enhance_rules: str | Path | None = "default",
        parameters: Mapping[str, Any] | None = None,
        enhance_parameters: Mapping[str, Any] | None = None,
        detector_options: Mapping[str, Any] | None = None,
        image: np.ndarray | None = None,
        guided: bool = True,
    ) -> SurveyResult:
        """The seam hypotheses of a drawing or an image.

        Parameters
        ----------
        source : LineDrawing, path-like or (H, W) ndarray
            A line drawing, or an image whose lines are detected first
            (``hephaestos.vision.pipeline.survey_image``, seed 000, 6.5).
        rules : Engine, path or name, optional
            The hypothesis rule base (default ``rules/seams.yaml``).
        enhance_rules : Engine, path or name, optional
            The line rule base run first (default ``rules/default.yaml``); None: the lines as given.
        parameters, enhance_parameters : mapping, optional
            Parameter overrides of the two rule bases.
        detector_options : mapping, optional
            Keywords of ``detect_lines`` for an image (default :data:`SEAM_DETECTOR_OPTIONS`);
            the drawing's provenance records them. Ignored for a drawing.
        image : (H, W) ndarray, optional
            With a drawing: the image it was detected from (as the detector saw it,
            ``ImageSurvey.image``), for the guided verification. An image ``source`` brings its own.
            Through a distorting camera both must be in ideal pixels (:meth:`detect` makes them so).
        guided : bool, optional
            Guided verification (default True; needs an image and a rule base with the
            ``GUIDED_*`` parameters): the edges of the seams' parts are measured for
            ``part_offset`` and ``part_found``, and each seam left without a confirmed
            hypothesis is measured along its expected line; the lines found are judged by
            the same rule base and their hypotheses of those seams replace the detected
            lines' (``hephaestos.engine.guided``).

        Notes
        -----
        The guided lines are in ``SurveyResult.guided``; a hypothesis they decided names
        them in ``supporting_lines``, counts them in ``measures["guided_lines"]``, and its
        ``rules`` list the rules of the detected lines' run first, then those of the guided
        run (stages ``guided support`` and ``guided check``).
        """
        if isinstance(source, LineDrawing):
            drawing = source
        else:
            detected = self.detect(source, detector_options)
            drawing, image = detected.to_drawing(), detected.image
        enhancement = None
        if enhance_rules is not None:
            enhancement = _engine(enhance_rules, "default").enhance(drawing, scene=self.scene, parameters=enhance_parameters)
            drawing = enhancement.drawing
        engine = _engine(rules, "seams")
        values = self._guided_values(engine, parameters) if guided and image is not None else None
        expected = self.expected
        if values is not None:
            offset, found = part_measures(np.asarray(image), expected, values)
            expected = dataclasses.replace(expected, part_offset_px=offset, part_found=found)
        result = engine.enhance(drawing, scene=self.scene, parameters=parameters, expected=expected)
        # A drawing says in its provenance whether its image was undistorted (Survey.detect).
        undistorted = self.undistorts and (not isinstance(source, LineDrawing)
                                           or "undistorted" in source.provenance.parameters)
        survey = SurveyResult(kind="seams", scene=self.scene, hypotheses=result.hypotheses, result=result,
                              enhancement=enhancement, undistorted=undistorted)
        if values is not None:
            self._verify(survey, engine, np.asarray(image), expected, values, parameters, drawing)
        return survey

    def _guided_values(self, engine, parameters: Mapping[str, Any] | None) -> dict[str, float] | None:
        """The hypothesis rule base's parameters for this scene, when it has the guided ones."""
        from hephaestos.engine.language import resolve_parameters

        values = resolve_parameters(engine.checked, self.scene, {**engine.parameters, **(parameters or {})} or None)
        return values if has_guided_parameters(values) else None

    def _verify(self, survey: SurveyResult, engine, image: np.ndarray, expected: ExpectedLines,
                values: Mapping[str, float], parameters, drawing: LineDrawing) -> None:
        """Guided verification of the seams without a confirmed hypothesis (seed 000, 7.1), in place."""
        confirmed = {h.seam for h in survey.hypotheses if h.status == "confirmed" and h.seam}
        todo = sorted({code for code in expected.seam if code} - confirmed)
        if not todo:
            return
        first = max((line.id for line in drawing.lines), default=0) + 1
        lines = guided_lines(image, expected, todo, values, first_id=first)
        survey.guided = lines
        if not lines.lines:
            return
        second = engine.enhance(lines, scene=self.scene, parameters=parameters, expected=expected)
        survey.guided_result = second
        # only the seams looked for: a guided line nearest a seam the detected lines confirmed changes nothing
        wanted = [h for h in second.hypotheses if h.seam in todo]
        merged = _merge(survey.hypotheses, wanted, lines)
        survey.hypotheses = merged
        survey.result = survey.result.model_copy(update={"hypotheses": merged})


def _merge(first: list[Hypothesis], guided: list[Hypothesis], lines: LineDrawing) -> list[Hypothesis]:
    """The hypotheses of the detected lines, each replaced by the guided run's of the same seam (ids 1..n).

    A guided hypothesis keeps the first run's rules of its seam before its own, whose stages
    are prefixed ``guided`` and whose asserting rules name the guided line they came from.
    """
    by_seam = {h.seam: h for h in guided if h.seam}
    attrs = {line.id: line.attributes for line in lines.lines}
    out, used = [], set()
    for h in first:
        g = by_seam.get(h.seam) if h.seam else None
        if g is None:
            out.append(h)
            continue
        out.append(_guided_hypothesis(g, attrs, h.rules))
        used.add(h.seam)
    out += [_guided_hypothesis(g, attrs, []) for g in guided if g.seam not in used]
    return [h.model_copy(update={"id": k}) for k, h in enumerate(out, 1)]


def _guided_hypothesis(h: Hypothesis, attrs: Mapping[int, Any], before: list) -> Hypothesis:
    """``h`` of the guided run, its rules marked as guided after the first run's ``before``."""
    rules = []
    for r in h.rules:
        detail = r.detail
        if r.line is not None and r.line in attrs:
            a = attrs[r.line]
            detail = (f"guided line {r.line}: measured along expected line {a.guided_expected_line} "
                      f"(offset {a.guided_offset:+.2f} px, fraction {a.guided_fraction:.2f}, rms {a.fit_rms:.2f} px)")
        rules.append(r.model_copy(update={"stage": f"guided {r.stage}", "detail": detail}))
    measures = {**h.measures, "guided_lines": float(sum(1 for i in h.supporting_lines if i in attrs))}
    return h.model_copy(update={"rules": list(before) + rules, "measures": measures})


def hypotheses(
    source: LineDrawing | Any,
    *,
    workpiece,
    camera,
    pose=None,
    lighting=None,
    db=None,
    rules: str | Path | None = None,
    enhance_rules: str | Path | None = "default",
    parameters: Mapping[str, Any] | None = None,
    detector_options: Mapping[str, Any] | None = None,
) -> SurveyResult:
    """The seam hypotheses of one drawing or image: ``Survey.from_db(...).hypotheses(...)`` in one call.

    ``workpiece``, ``camera``, ``pose`` and ``lighting`` are records of the domain
    database, or their codes and names in ``db``. For many images of one scene,
    make the :class:`Survey` once.
    """
    survey = Survey.from_db(db, workpiece, camera, pose, lighting)
    return survey.hypotheses(source, rules=rules, enhance_rules=enhance_rules, parameters=parameters,
                             detector_options=detector_options)


def _detect(image, options: Mapping[str, Any] | None = None, source: str | None = None):
    """The detected lines of an image (or frames) with the seam survey's detector options."""
    from hephaestos.vision.pipeline import survey_image

    frames = image if isinstance(image, (list, tuple)) else [image]
    return survey_image(frames, source=source, **dict(SEAM_DETECTOR_OPTIONS if options is None else options))


@dataclasses.dataclass(frozen=True)
class _UndistortedSurvey:
    """An ``ImageSurvey`` of undistorted frames whose drawing's provenance says so."""

    survey: Any
    distortion: np.ndarray

    def __getattr__(self, name: str):
        return getattr(self.survey, name)

    def to_drawing(self) -> LineDrawing:
        drawing = self.survey.to_drawing()
        k1, k2, p1, p2 = (float(v) for v in self.distortion)
        base = drawing.provenance
        parameters = {**base.parameters, "undistorted": {"k1": k1, "k2": k2, "p1": p1, "p2": p2}}
        return drawing.model_copy(update={"provenance": base.model_copy(update={"parameters": parameters})})


# ------------------------------------------------------------------ potholes
class PotholeSurvey:
    """A camera in a pose looking for the pothole model (seed 001).

    Parameters
    ----------
    camera : hephaestos.domain_db.PinholeCamera
        The camera and its pose.
    model : hephaestos.domain_db.PotholeModel
        The circle on the ground.
    scene : SceneContext
        What the rules read as ``scene.<field>`` (image size, scale, names).
    """

    def __init__(self, camera, model, scene: SceneContext):
        self.camera, self.model, self.scene = camera, model, scene

    @classmethod
    def from_records(cls, camera, pose, model) -> "PotholeSurvey":
        """From ``Camera``, ``Pose`` and ``PotholeModel`` records."""
        from hephaestos.domain_db import PinholeCamera

        cam = PinholeCamera.from_records(camera, pose)
        ground = cam.principal_ground_point(model.plane_z_mm)
        scale = cam.px_per_mm(ground) if np.isfinite(ground).all() else None
        scene = SceneContext(width=cam.width, height=cam.height, camera=camera.name, pose=pose.name,
                             px_per_mm=scale if scale is not None and np.isfinite(scale) and scale > 0 else None)
        return cls(cam, model, scene)

    @classmethod
    def from_db(cls, db, camera: str, pose: str | None = None, model: str = "pothole-2ft") -> "PotholeSurvey":
        """Look the records up in ``db``; ``RecordNotFound`` names a name it lacks."""
        pose = pick_pose(db, pose)
        return cls.from_records(db.camera(camera), db.pose(pose), db.pothole_model(model))

    def run(self, grey: np.ndarray, *, rules: str | Path | None = None, parameters: Mapping[str, Any] | None = None,
            **blob_options: Any) -> SurveyResult:
        """Blobs of ``grey``, matched with the model and judged by ``rules`` (default ``rules/potholes.yaml``).

        The PotResult (seed 001, 4.2) reports the nearest confirmed pothole: present or
        not, its distance in feet and metres and its world position.
        """
        from hephaestos.domain_db.potholes import match_potholes, pot_result
        from hephaestos.vision.blobs import find_bright_blobs

        blobs = find_bright_blobs(np.asarray(grey), **blob_options)
        match = match_potholes(blobs, self.camera, self.model)
        table = BlobTable.from_match(blobs, match, self.model)
        empty = LineDrawing(width=self.scene.width, height=self.scene.height)
        result = _engine(rules, "potholes").enhance(empty, scene=self.scene, parameters=parameters, blobs=table)
        confirmed = np.zeros(len(blobs), bool)
        for h in result.hypotheses:
            if h.status == "confirmed" and h.kind == "pothole" and h.blob is not None:
                confirmed[h.blob] = True
        decided = pot_result(blobs, dataclasses.replace(match, is_pothole=confirmed))
        return SurveyResult(kind="potholes", scene=self.scene, hypotheses=result.hypotheses, result=result,
                            pothole=decided)


# ------------------------------------------------------------------ files (the `hypotheses` command)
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
    from hephaestos.formats.overlay import save_overlay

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
    :data:`SEAM_DETECTOR_OPTIONS`). Through a camera with lens distortion the image is
    undistorted first and everything is in ideal pixels (:class:`Survey`); the overlay is
    then drawn on the undistorted image. A drawing is taken as already in ideal pixels.
    """
    from hephaestos.engine.api import IMAGE_SUFFIXES
    from hephaestos.formats.atomic import write_atomic

    if Path(out).suffix.lower() != ".json":
        raise ValueError(f"{out}: the hypotheses are written as JSON; name it *.json")
    if overlay is not None and Path(overlay).suffix.lower() != ".png":
        raise ValueError(f"{overlay}: the overlay is written as PNG; name it *.png")
    is_image = Path(source).suffix.lower() in IMAGE_SUFFIXES
    grey = None
    if potholes:
        if not is_image:
            raise ValueError(f"{source}: a pothole survey reads an image ({', '.join(IMAGE_SUFFIXES)})")
        from hephaestos.vision.imageio import load_image

        grey = load_image(source)
        result = PotholeSurvey.from_db(db, camera, pose, pothole_model).run(grey, rules=rules, parameters=parameters)
    else:
        if workpiece is None:
            raise ValueError("a seam survey needs a workpiece (--workpiece CODE)")
        survey = Survey.from_db(db, workpiece, camera, pose, lighting)
        seen = None
        if is_image:
            detected = survey.detect([source], detector_options)
            drawing, grey, seen = detected.to_drawing(), detected.raw, detected.image
        else:
            from hephaestos.formats.drawing import load_drawing

            drawing = load_drawing(source)
        result = survey.hypotheses(drawing, rules=rules, enhance_rules=enhance_rules, parameters=parameters, image=seen)
    write_atomic(out, result.model_dump_json(indent=1, by_alias=True) + "\n")  # PotResult's is_present
    if overlay is not None:
        save_survey_overlay(overlay, result, grey)
    return result


def summary(result: SurveyResult) -> str:
    """One line about a survey: hypotheses confirmed and rejected, and the pothole answer."""
    confirmed = result.confirmed
    text = f"{len(confirmed)} of {len(result.hypotheses)} hypotheses confirmed"
    if confirmed and result.kind == "seams":
        text += " (" + ", ".join(f"{h.kind} {h.seam or h.expected_line}" for h in confirmed) + ")"
    if result.pothole is not None:
        p = result.pothole
        text += f"; pothole at {p.distance_ft:.2f} ft ({p.distance_m:.2f} m)" if p.is_present() else "; no pothole"
    return text
