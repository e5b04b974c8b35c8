"""The data contract between the parts of the survey: lines and line drawings.

Every part speaks these pydantic models; JSON in and out of the service is
these models, and D2D and DXF are serialisations of them.

Conventions: pixel coordinates have x to the right and y down, with the
origin at the centre of the top-left pixel; angles are in degrees.
"""

from __future__ import annotations

import gc
import math
import operator
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from itertools import repeat
from typing import Annotated, Any, TypeVar

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

__all__ = [
    "LineAttributes",
    "Line",
    "Provenance",
    "LineDrawing",
    "SceneContext",
    "FiredRule",
    "LineDecision",
    "OutputLineSource",
    "StageReport",
    "EnhancementResult",
    "HypothesisRule",
    "ImageEllipse",
    "Hypothesis",
    "construct_from_columns",
    "collector_paused",
]

Model = TypeVar("Model", bound=BaseModel)


class LineAttributes(BaseModel):
    """The line attributes of seed 000, section 6.7.

    Every field is optional: ``None`` means "not measured" (a drawing read
    from a D2D file written elsewhere may carry only some of them). Attributes
    this model does not name are kept as extra fields, so foreign files
    survive a round trip.
    """

    model_config = ConfigDict(extra="allow")

    # From the grey-value and gradient images.
    grey_mean: float | None = Field(None, description="Mean grey value of the line-support region.")
    grey_variance: float | None = Field(None, description="Variance of the grey values of the region (grey^2).")
    orientation: float | None = Field(
        None, description="Mean gradient orientation of the region, degrees in [0, 360), pointing to the darker side."
    )
    grey_left: float | None = Field(
        None, description="Mean grey value beside the line on its left, walking from endpoint 1 to endpoint 2."
    )
    grey_right: float | None = Field(None, description="Mean grey value beside the line on its right.")
    contrast: float | None = Field(None, description="|grey_left - grey_right|: contrast across the line (grey levels).")
    steepness: float | None = Field(
        None, description="Mean gradient magnitude across the line (grey levels per pixel)."
    )
    # From the list of regions.
    n_pixels: int | None = Field(None, description="Number of pixels of the line-support region.")
    region_length: float | None = Field(None, description="Extent of the region along the line (px).")
    region_width: float | None = Field(None, description="Extent of the region across the line (px).")
    neighbours: list[int] | None = Field(None, description="Ids of the lines whose regions adjoin this line's region.")
    # From the fitted line.
    sigma_slope: float | None = Field(None, description="Uncertainty of the fitted slope a (seed 000, eq. 6.11).")
    sigma_intercept: float | None = Field(
        None, description="Uncertainty of the fitted intercept b in px (seed 000, eq. 6.12)."
    )
    fit_rms: float | None = Field(None, description="RMS distance of the region's pixels from the fitted line (px).")
    mos: float | None = Field(
        None,
        description="Measurement of straightness: largest deviation (degrees) of the gradient orientation "
        "profile along the line from its mean; small for a straight edge.",
    )
    straight: bool | None = Field(
        None, description="False when the region holds two lines or a curve (from the orientation profile)."
    )
    moments: list[Annotated[float, Field(allow_inf_nan=False)]] | None = Field(
        None,
        description="Sufficient statistics of the support pixels [n, sx, sy, sxx, sxy, syy], so that two "
        "lines can be re-fitted through both regions' pixels when they are joined (finite: JSON has no "
        "infinity, and a list has no 'not measured' entry).",
    )
    # Significance and noise-relative evidence (issue 9).
    log10_nfa: float | None = Field(
        None,
        description="log10 of the a-contrario number of false alarms: (W*H)^(5/2) times the chance that pure "
        "noise aligns at least nfa_aligned of the nfa_samples samples of the line's rectangle with the line "
        "(within +-180/n_sectors degrees, p = 1/n_sectors). Negative = significant (NFA < 1); the more "
        "negative, the less likely noise.",
    )
    nfa_samples: int | None = Field(
        None,
        description="Samples of the line's rectangle (length x region_width, on a grid about 2 px apart) "
        "inside the image.",
    )
    nfa_aligned: int | None = Field(
        None, description="Of those samples, the ones whose gradient orientation agrees with the line's normal."
    )
    contrast_snr: float | None = Field(
        None, description="contrast / the drawing's noise_sigma: the step across the line in units of the pixel noise."
    )
    steepness_snr: float | None = Field(
        None,
        description="steepness / the drawing's gradient_noise: the gradient across the line in units of the "
        "noise of one gradient component.",
    )



class Line(BaseModel):
    """A straight line segment with a stable integer id."""

    id: int = Field(..., ge=1, description="Stable id; in a D2D file, the 1-based position in the Lines section.")
    x1: float = Field(..., allow_inf_nan=False)
    y1: float = Field(..., allow_inf_nan=False)
    x2: float = Field(..., allow_inf_nan=False)
    y2: float = Field(..., allow_inf_nan=False)
    attributes: LineAttributes = Field(default_factory=LineAttributes)

    @property
    def length(self) -> float:
        """Euclidean length in pixels."""
        return math.hypot(self.x2 - self.x1, self.y2 - self.y1)

    @property
    def direction(self) -> float:
        """Undirected direction of the segment in degrees, in [0, 180), measured from +x toward +y."""
        return math.degrees(math.atan2(self.y2 - self.y1, self.x2 - self.x1)) % 180.0


class Provenance(BaseModel):
    """How a drawing was made."""

    detector: str = Field(..., description="Name of the detector or program that made the drawing.")
    parameters: dict[str, Any] = Field(default_factory=dict, description="Its parameters, as used.")
    source: str | None = Field(None, description="Name of the source image or drawing file.")
    source_digest: str | None = Field(None, description="'sha256:<hex>' of the source image's pixel data.")


class LineDrawing(BaseModel):
    """A 2-D line drawing of one image."""

    width: int = Field(..., ge=0, description="Image width in pixels (0 when unknown).")
    height: int = Field(..., ge=0, description="Image height in pixels (0 when unknown).")
    lines: list[Line] = Field(default_factory=list)
    provenance: Provenance | None = None
    noise_sigma: float | None = Field(
        None,
        ge=0,
        allow_inf_nan=False,
        description="Standard deviation of the image's pixel noise before smoothing, in the grey levels of the "
        "lines' attributes (after any stretch); None when not measured.",
    )
    gradient_noise: float | None = Field(
        None,
        ge=0,
        allow_inf_nan=False,
        description="Standard deviation of one component of the detector's gradient that this noise causes "
        "(grey levels per px); None when not measured.",
    )

    @model_validator(mode="after")
    def _ids_are_unique(self) -> "LineDrawing":
        seen: set[int] = set()
        for line in self.lines:
            if line.id in seen:
                raise ValueError(f"line id {line.id} occurs more than once")
            seen.add(line.id)
        return self

    def line(self, line_id: int) -> Line:
        """The line with id ``line_id``; KeyError when there is none."""
        for line in self.lines:
            if line.id == line_id:
                return line
        raise KeyError(line_id)


class SceneContext(BaseModel):
    """What is known about the scene before its lines are judged (seed 000, 7.1).

    Rule parameters and conditions read these fields as ``scene.<field>``.
    The domain database builds a context from a workpiece, a camera and a
    pose; without one, a context holds only the image size. Every number is
    finite (they reach durable_rules, whose JSON knows no infinity or NaN).
    """

    model_config = ConfigDict(allow_inf_nan=False)

    width: int = Field(0, ge=0, description="Image width (px).")
    height: int = Field(0, ge=0, description="Image height (px).")
    px_per_mm: float | None = Field(None, gt=0, description="Image scale on the groundplate (px per mm).")
    longest_expected_line_px: float | None = Field(
        None, gt=0, description="Length of the longest edge expected in the image (px)."
    )
    shortest_expected_line_px: float | None = Field(
        None, gt=0, description="Length of the shortest edge expected in the image (px)."
    )
    expected_directions: list[float] = Field(
        default_factory=list, description="Directions (degrees in [0, 180)) that edges of the scene may have."
    )
    workpiece: str | None = Field(None, description="Workpiece code in the domain database.")
    camera: str | None = Field(None, description="Camera name in the domain database.")
    lighting: str | None = Field(None, description="Lighting condition name in the domain database.")
    pose: str | None = Field(None, description="Camera pose name in the domain database.")
    sharp_shadows: bool | None = Field(
        None, description="Whether the lighting casts sharp shadows, which make false long lines (seed 000, 7.2)."
    )
    expected_contrast: float | None = Field(
        None, gt=0, description="Typical grey-level step across a real edge under this lighting (grey levels)."
    )
    noise_sigma: float | None = Field(
        None, ge=0, description="The image's pixel noise (grey levels, standard deviation): the drawing's "
        "noise_sigma unless the caller gives one; None when it was not measured."
    )
    gradient_noise: float | None = Field(
        None, ge=0, description="The noise of one component of the detector's gradient (grey levels per px): the "
        "drawing's gradient_noise unless the caller gives one; None when it was not measured."
    )


# ---------------------------------------------------------------- rule engine results (issue 3)
class FiredRule(BaseModel):
    """One rule that fired on a line, and what it did (the explanation, ``docs/rules.md``)."""

    stage: str = Field(..., description="Name of the stage.")
    pass_number: int = Field(1, ge=1, description="Pass of the stage (repeating stages run several).")
    rule: str = Field(..., description="Id of the rule.")
    action: str = Field(..., description="set_probability, add_evidence, reject, join or connect.")
    other: int | None = Field(None, description="Pair rules: id of the other line of the pair.")
    value: float | None = Field(None, description="Probability set or evidence added.")
    overridden: bool = Field(
        False, description="A set_probability that lost to an earlier one in the same stage (it did nothing)."
    )
    detail: str | None = Field(None, description="Reject reason; the new line of a join; the endpoints a connect moved.")


class LineDecision(BaseModel):
    """What the engine decided about one line: every input line, and every line a join made."""

    id: int
    origin: str = Field("input", description='"input", or "join" for a line the engine made.')
    probability: float = Field(..., description="Final probability (sigmoid(logit(prior) + evidence)).")
    status: str = Field(..., description='"kept", "rejected" or "merged".')
    merged_into: int | None = Field(None, description="The line a merged line was joined into.")
    output_id: int | None = Field(
        None, description="The output line that now carries this line (after chains of joins); None when rejected."
    )
    sources: list[int] = Field(default_factory=list, description="Joined lines: the input lines it came from.")
    fired: list[FiredRule] = Field(default_factory=list, description="Rules that fired on the line, in order.")


class OutputLineSource(BaseModel):
    """For each line of the enhanced drawing, the input lines it came from."""

    id: int
    probability: float
    sources: list[int]


class StageReport(BaseModel):
    """How a stage ran: passes, facts asserted, activations, time."""

    name: str
    passes: int
    facts: int
    activations: int
    seconds: float


class EnhancementResult(BaseModel):
    """The output of the rule engine: the enhanced drawing and the explanation of every decision."""

    rule_base: str = Field(..., description="Name of the rule base.")
    rule_base_version: str
    rule_base_source: str = Field(..., description="File the rule base was read from.")
    rule_base_activation: int | None = Field(
        None, description="The HTTP service's number of the rule base version that ran (GET /rules/{name}/versions); "
        "None from the Python API and the command line."
    )
    parameters: dict[str, float] = Field(default_factory=dict, description="Parameter values used in this run.")
    drawing: LineDrawing = Field(
        ..., description="The enhanced drawing: kept lines, each with its probability as attribute 'probability'."
    )
    lines: list[LineDecision] = Field(default_factory=list, description="Every input line and every line a join made.")
    outputs: list[OutputLineSource] = Field(default_factory=list, description="Every output line and its sources.")
    stages: list[StageReport] = Field(default_factory=list)
    hypotheses: list["Hypothesis"] = Field(
        default_factory=list, description="Seam and pothole hypotheses of the rules (issue 4), in the order asserted."
    )

    def decision(self, line_id: int) -> LineDecision:
        """The decision about line ``line_id``; KeyError when there is none."""
        for decision in self.lines:
            if decision.id == line_id:
                return decision
        raise KeyError(line_id)


# ---------------------------------------------------------------- hypotheses (issue 4)
class HypothesisRule(BaseModel):
    """One rule that acted on a hypothesis: asserted (with a supporting line), confirmed or rejected it."""

    stage: str
    pass_number: int = Field(1, ge=1)
    rule: str = Field(..., description="Id of the rule.")
    action: str = Field(..., description="assert_hypothesis, confirm or reject.")
    line: int | None = Field(None, description="assert_hypothesis from a line: the supporting line's id.")
    value: float | None = Field(None, description="The confidence it gave.")
    detail: str | None = Field(None, description="Reject reason.")


class ImageEllipse(BaseModel):
    """An ellipse in the image (px; angle of the major axis in degrees in [0, 180), from +x toward +y)."""

    cx: float
    cy: float
    semi_major: float
    semi_minor: float
    angle: float


class Hypothesis(BaseModel):
    """What the rules say is in the scene: a weld seam of the model, or a pothole (issue 4).

    A hypothesis is asserted by rules ``for: expected`` (one line near an expected
    line supports it) or ``for: blob``; rules ``for: hypothesis`` confirm or reject
    it. It is ``confirmed`` when a rule confirmed it and none rejected it, else
    ``rejected`` with the reasons.
    """

    id: int = Field(..., ge=1, description="1, 2, ... in the order asserted.")
    kind: str = Field(..., description="fillet, butt, corner (seam types) or pothole, as the rule named it.")
    refers_to: str = Field(..., description="seam, edge (one expected line) or blob.")
    workpiece: str | None = Field(None, description="Workpiece code in the domain database.")
    seam: str | None = Field(None, description="Seam id in the workpiece model.")
    seam_type: str | None = Field(None, description="The model's type of that seam.")
    parts: list[str] = Field(default_factory=list, description="Part ids the seam joins (model).")
    expected_line: int | None = Field(None, description="The expected line (1-based in the expected drawing) measured against.")
    blob: int | None = Field(None, description="Index of the blob (pothole hypotheses).")
    confidence: float = Field(..., description="Confidence in [0, 1].")
    status: str = Field(..., description='"confirmed" or "rejected".')
    reasons: list[str] = Field(default_factory=list, description="Why it was rejected.")
    image_segment: list[float] | None = Field(None, description="[x1, y1, x2, y2] px of the measured seam.")
    image_ellipse: ImageEllipse | None = Field(None, description="The blob's ellipse (pothole hypotheses).")
    world_segment_mm: list[float] | None = Field(
        None, description="[x1, y1, z1, x2, y2, z2] mm: image_segment back-projected onto the seam's plane."
    )
    world_point_mm: list[float] | None = Field(None, description="[x, y, z] mm: the pothole's centre on the ground.")
    supporting_lines: list[int] = Field(default_factory=list, description="Ids of the lines that support it.")
    measures: dict[str, float | None] = Field(
        default_factory=dict, description="What the rules measured: n_lines, length_px, coverage, offset, width_px, ..."
    )
    rules: list[HypothesisRule] = Field(default_factory=list, description="The rules that decided, in order.")


EnhancementResult.model_rebuild()


# ---------------------------------------------------------------- fast construction of trusted values
def construct_from_columns(model: type[Model], columns: Mapping[str, Sequence[Any]], count: int) -> list[Model]:
    """``count`` instances of ``model`` from columns of trusted values, as ``model_construct`` makes them.

    Instance i is what ``model.model_construct(**{name: column[i] for name,
    column in columns.items()})`` would be, with the same ``__dict__`` (in
    field order), set fields and extras, but built several times faster:
    ``model_construct`` walks every field of the model in Python for every
    instance, which for a drawing of a thousand lines costs more than
    detecting them. No value is validated: this is for code that made the
    values with the types the model declares (the detector); input from
    users goes through ``model_validate``.

    Parameters
    ----------
    model : type of BaseModel
        A model without aliases, private attributes, root type or
        ``model_post_init`` (TypeError otherwise).
    columns : mapping of str to sequence
        Field (or, where the model allows extras, extra) name to ``count``
        values. Fields not given take their defaults; extras of a model that
        ignores them are dropped, as ``model_construct`` drops them.
    count : int
        Number of instances.

    Returns
    -------
    list of ``model``

    Examples
    --------
    >>> made = construct_from_columns(Line, {"id": [1, 2], "x1": [0.0, 1.0], "y1": [0.0, 0.0],
    ...                                      "x2": [3.0, 1.0], "y2": [4.0, 2.0]}, 2)
    >>> [line.length for line in made], made[1] == Line.model_construct(id=2, x1=1.0, y1=0.0, x2=1.0, y2=2.0)
    ([5.0, 2.0], True)
    """
    fields = model.__pydantic_fields__
    if (
        model.__pydantic_root_model__
        or model.__pydantic_post_init__
        or model.__private_attributes__
        or any(f.alias is not None or f.validation_alias is not None for f in fields.values())
    ):
        raise TypeError(f"construct_from_columns: {model.__name__} has aliases, private attributes or a post-init")
    short = [name for name, column in columns.items() if len(column) != count]
    if short:
        raise ValueError(f"construct_from_columns: columns {', '.join(short)} do not hold {count} values")
    names = tuple(fields)
    given = frozenset(name for name in names if name in columns)
    values = [columns[name] if name in columns else _defaults(fields[name], count) for name in names]
    allow = model.model_config.get("extra") == "allow"
    extra_names = tuple(name for name in columns if name not in fields) if allow else ()
    with collector_paused():
        # Each step maps a C function over every instance: a Python loop
        # would spend more in its bytecode than in making the objects.
        out = list(map(object.__new__, repeat(model, count)))
        _assign(out, _SET_DICT, _dicts(names, values, count))
        _assign(out, _SET_FIELDS_SET, map(set, repeat(given, count)))
        extras = _dicts(extra_names, [columns[name] for name in extra_names], count) if allow else repeat(None, count)
        _assign(out, _SET_EXTRA, extras)
        _assign(out, _SET_PRIVATE, repeat(None, count))
    return out


@contextmanager
def collector_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector over a block that makes many containers that live on.

    Young collections would walk every new container of a drawing (instances,
    dicts, sets, lists) only to find that none is garbage, and a middle one
    again. So, when the collector is enabled and the program has frozen
    nothing itself (``gc.get_freeze_count() == 0``): on entering, the young
    generations are collected (``gc.collect(1)``: survivors promoted and
    counted as usual); the collector is off in the block; on leaving, what
    the block made, now all that is young, is filed straight into the oldest
    generation by ``gc.freeze()`` and ``gc.unfreeze()`` (two list splices),
    to be walked only by full collections, as it would be once promoted.
    Cyclic garbage made in the block (by another thread) waits for a full
    collection. Otherwise the block only pauses the collector. Nested blocks
    file once, at the end of the outermost.
    """
    collecting = gc.isenabled()
    filing = collecting and gc.get_freeze_count() == 0
    if filing:
        gc.collect(1)
    gc.disable()
    try:
        yield
    finally:
        if filing:
            gc.freeze()
            gc.unfreeze()
        if collecting:
            gc.enable()


# The setters of pydantic's slots: mapped over the instances, they skip the look-up
# of the slot by name that ``object.__setattr__`` makes for every instance.
_SET_DICT = BaseModel.__dict__["__dict__"].__set__
_SET_FIELDS_SET = BaseModel.__dict__["__pydantic_fields_set__"].__set__
_SET_EXTRA = BaseModel.__dict__["__pydantic_extra__"].__set__
_SET_PRIVATE = BaseModel.__dict__["__pydantic_private__"].__set__


def _assign(instances: list, setter: Any, values: Iterable[Any]) -> None:
    """Call ``setter(instance, value)`` (a slot's setter) for each instance and the next of ``values``."""
    deque(map(setter, instances, values), maxlen=0)


def _dicts(names: tuple[str, ...], columns: Sequence[Iterable[Any]], count: int) -> list[dict[str, Any]]:
    """``count`` new dicts, dict i mapping ``names`` in order to the i-th values of ``columns``."""
    # Copies of a dict that already holds every key are allocated at their
    # final size; each column then replaces its key's value in place in every
    # dict by one mapped C call (``operator.setitem``), which is cheaper than
    # updating each dict from pairs of a row.
    dicts = list(map(dict.copy, repeat(dict.fromkeys(names), count)))
    for name, column in zip(names, columns):
        deque(map(operator.setitem, dicts, repeat(name), column), maxlen=0)
    return dicts


def _defaults(field: Any, count: int) -> Sequence[Any]:
    """The default of a field for ``count`` instances: one object each where it is mutable or made by a factory."""
    if field.default_factory is None and isinstance(field.default, (type(None), bool, int, float, str, tuple)):
        return repeat(field.default, count)  # type: ignore[return-value]
    return [field.get_default(call_default_factory=True, validated_data={}) for _ in range(count)]
