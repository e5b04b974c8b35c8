"""The seam survey: weld-seam hypotheses of an image of a workpiece, from the domain database and two rule bases.

A :class:`SeamSurvey` is a workpiece seen by a camera from a pose: the scene
context that rule parameters read as ``scene.<field>`` and the expected lines
that rules ``for: expected`` relate detected lines to, both built once from the
domain database (``hephaestos.domain_db.expected``, seed 000, 7.1). Its
:meth:`SeamSurvey.run` detects the lines of an image (or takes a drawing),
enhances them with a line rule base (``rules/default.yaml``) and gives the
enhanced lines to the hypothesis rule base (``rules/seams.yaml``), whose
result carries the seam hypotheses; seams left unconfirmed are then looked
for where the model says they are (:mod:`hephaestos.surveys.guided`), and the
confirmed ones are measured on their faces' planes (:mod:`hephaestos.surveys.seam_measure`).

Examples
--------
>>> from hephaestos.domain_db import bundled_fixture
>>> f = bundled_fixture()
>>> pick = lambda records, key: next(r for r in records if (getattr(r, "code", None) or r.name) == key)
>>> survey = SeamSurvey.from_records(pick(f.workpieces, "WP-STIFF"), pick(f.cameras, "thesis-mx"),
...                                  pick(f.poses, "top-down-1m"))
>>> result = survey.run(survey.expected_drawing(), enhance_rules=None)
>>> [(h.kind, h.seam, h.parts, h.status) for h in result.hypotheses]
[('fillet', 'F1', ['S1', 'G1'], 'confirmed')]
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.engine.items import ExpectedLines
from hephaestos.models import Hypothesis, Line, LineDrawing, SceneContext
from hephaestos.surveys.engines import engine_for
from hephaestos.surveys.guided import guided_lines, has_guided_parameters, part_measures
from hephaestos.surveys.result import SurveyResult, pick_pose
from hephaestos.surveys.seam_measure import measure_seams

__all__ = ["SEAM_DETECTOR_OPTIONS", "SeamSurvey", "survey_seams"]

# Ten orientation sectors rather than the detector's eight separate the narrow faces of
# brackets from their neighbours (docs/benchmarks.md, seams); plain ``detect`` keeps eight.
SEAM_DETECTOR_OPTIONS: dict[str, Any] = {"n_sectors": 10}


class SeamSurvey:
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
    workpiece : Workpiece, optional
        The model the confirmed seams are measured against on their faces' planes
        (``SurveyResult.measured_seams``, :mod:`hephaestos.surveys.seam_measure`);
        :meth:`from_records` gives it. None: nothing is measured.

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
    is surveyed in its image pixels as they are.
    """

    def __init__(self, scene: SceneContext, expected: ExpectedLines, lens=None, workpiece=None):
        self.scene = scene
        self.expected = expected
        self.lens = lens if lens is not None and lens.has_distortion else None
        self.workpiece = workpiece  # the model the confirmed seams are measured against (None: not measured)

    @property
    def undistorts(self) -> bool:
        """Whether images are undistorted before their lines are detected."""
        return self.lens is not None

    @classmethod
    def from_records(cls, workpiece, camera, pose, lighting=None, *, undistort: bool = True) -> "SeamSurvey":
        """From domain-database records (``Workpiece``, ``Camera``, ``Pose``, optional ``Lighting``).

        With ``undistort`` (default) a camera with lens distortion is surveyed in ideal
        pixels (class notes); ``undistort=False`` ignores its distortion (expected lines
        with distorted endpoints, the image as it is): the peer of
        ``benchmarks/bench_seams.py --camera``.
        """
        from hephaestos.domain_db import PinholeCamera
        from hephaestos.domain_db.expected import expected_scene

        lens = PinholeCamera.from_records(camera, pose)
        if not (undistort and lens.has_distortion):
            scene, drawing = expected_scene(None, workpiece, camera, pose, lighting)
            return cls(scene, ExpectedLines.from_drawing(drawing, workpiece, lens), workpiece=workpiece)
        ideal = camera.model_copy(update={"distortion": type(camera.distortion)()})
        scene, drawing = expected_scene(None, workpiece, ideal, pose, lighting)
        return cls(scene, ExpectedLines.from_drawing(drawing, workpiece, lens.ideal()), lens, workpiece=workpiece)

    @classmethod
    def from_db(cls, db, workpiece, camera, pose=None, lighting=None, *, undistort: bool = True) -> "SeamSurvey":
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
        """The detected lines (an ``ImageDetection``) of an image, a file or frames, undistorted first if need be.

        When :attr:`undistorts`, each frame is undistorted (``lens.undistort_image``, bilinear) before the frames are
        averaged and the lines detected; the ``ImageDetection``'s ``raw`` and ``image`` are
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
        return _UndistortedDetection(_detect(ideal, detector_options, source=name), self.lens.distortion)

    def expected_drawing(self) -> LineDrawing:
        """The expected lines as a drawing (ids 1..M in the order of the expected drawing)."""
        seg = self.expected.segments
        lines = [Line(id=i + 1, x1=s[0], y1=s[1], x2=s[2], y2=s[3]) for i, s in enumerate(seg.tolist())]
        return LineDrawing(width=self.scene.width, height=self.scene.height, lines=lines)

    def run(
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
            (``hephaestos.vision.pipeline.detect_image``, seed 000, 6.5).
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
            ``ImageDetection.image``), for the guided verification. An image ``source`` brings its own.
            Through a distorting camera both must be in ideal pixels (:meth:`detect` makes them so).
        guided : bool, optional
            Guided verification (default True; needs an image and a rule base with the
            ``GUIDED_*`` parameters): the edges of the seams' parts are measured for
            ``part_offset`` and ``part_found``, and each seam left without a confirmed
            hypothesis is measured along its expected line; the lines found are judged by
            the same rule base and their hypotheses of those seams replace the detected
            lines' (``hephaestos.surveys.guided``).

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
            enhancement = engine_for(enhance_rules, "default").enhance(drawing, scene=self.scene, parameters=enhance_parameters)
            drawing = enhancement.drawing
        engine = engine_for(rules, "seams")
        values = self._guided_values(engine, parameters) if guided and image is not None else None
        expected = self.expected
        if values is not None:
            offset, found = part_measures(np.asarray(image), expected, values)
            expected = dataclasses.replace(expected, part_offset_px=offset, part_found=found)
        result = engine.enhance(drawing, scene=self.scene, parameters=parameters, expected=expected)
        # A drawing says in its provenance whether its image was undistorted (SeamSurvey.detect).
        undistorted = self.undistorts and (not isinstance(source, LineDrawing)
                                           or "undistorted" in source.provenance.parameters)
        survey = SurveyResult(kind="seams", scene=self.scene, hypotheses=result.hypotheses, result=result,
                              enhancement=enhancement, undistorted=undistorted)
        if values is not None:
            self._verify(survey, engine, np.asarray(image), expected, values, parameters, drawing)
        if self.workpiece is not None and expected.camera is not None:
            survey.measured_seams = measure_seams(survey.hypotheses, [drawing, survey.guided], expected.camera,
                                                  self.workpiece, expected)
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


def survey_seams(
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
    """The seam hypotheses of one drawing or image: ``SeamSurvey.from_db(...).run(...)`` in one call.

    ``workpiece``, ``camera``, ``pose`` and ``lighting`` are records of the domain
    database, or their codes and names in ``db``. For many images of one scene,
    make the :class:`SeamSurvey` once.
    """
    survey = SeamSurvey.from_db(db, workpiece, camera, pose, lighting)
    return survey.run(source, rules=rules, enhance_rules=enhance_rules, parameters=parameters,
                      detector_options=detector_options)


def _detect(image, options: Mapping[str, Any] | None = None, source: str | None = None):
    """The detected lines of an image (or frames) with the seam survey's detector options."""
    from hephaestos.vision.pipeline import detect_image

    frames = image if isinstance(image, (list, tuple)) else [image]
    return detect_image(frames, source=source, **dict(SEAM_DETECTOR_OPTIONS if options is None else options))


@dataclasses.dataclass(frozen=True)
class _UndistortedDetection:
    """An ``ImageDetection`` of undistorted frames whose drawing's provenance says so."""

    detection: Any
    distortion: np.ndarray

    def __getattr__(self, name: str):
        return getattr(self.detection, name)

    def to_drawing(self) -> LineDrawing:
        drawing = self.detection.to_drawing()
        k1, k2, p1, p2 = (float(v) for v in self.distortion)
        base = drawing.provenance
        parameters = {**base.parameters, "undistorted": {"k1": k1, "k2": k2, "p1": p1, "p2": p2}}
        return drawing.model_copy(update={"provenance": base.model_copy(update={"parameters": parameters})})
