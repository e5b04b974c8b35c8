"""The one registry of names a rule expression may read (checker, docs and schema use it).

Line names are the scalar fields of :class:`hephaestos.models.LineAttributes`
(their descriptions are the models'), plus the engine's own (``length``,
``direction``, ``probability``, ``status``, ``evidence``, ``id``). Relation
names are the measured fields of a candidate pair. Scene names are the scalar
fields of :class:`hephaestos.models.SceneContext`, read as ``scene.<field>``.
List-valued fields (``neighbours``, ``moments``, ``expected_directions``) are
not expression values: :data:`LIST_FIELDS` names them so the checker can say so.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel

from hephaestos.models import LineAttributes, SceneContext
from hephaestos.engine.language.units import DEG, PX, Unit

__all__ = [
    "NameSpec",
    "LINE_NAMES",
    "RELATION_NAMES",
    "SCENE_NAMES",
    "LIST_FIELDS",
    "STATUS_VALUES",
    "LINE_PREFIXES",
    "EXPECTED_RELATION_NAMES",
    "EXPECTED_NAMES",
    "HYPOTHESIS_NAMES",
    "BLOB_NAMES",
    "SEAM_TYPES",
    "HYPOTHESIS_STATUS",
    "TARGET_PREFIXES",
    "TARGET_NAMES",
    "PREFIX_NAMES",
]

Kind = Literal["number", "bool", "string"]
STATUS_VALUES: tuple[str, ...] = ("kept", "rejected", "merged")
#: Prefixes that name a line: ``a``/``b`` in pair rules, ``other`` inside a quantifier.
LINE_PREFIXES: tuple[str, ...] = ("a", "b", "other")


@dataclass(frozen=True, slots=True)
class NameSpec:
    """What a name is: its type, unit (None: free), description, and allowed string values."""

    name: str
    type: Kind
    unit: Unit | None
    description: str
    source: Literal["attribute", "engine", "expected", "relation", "scene", "hypothesis", "blob"]
    values: tuple[str, ...] = ()


# Units of model fields; their descriptions say them in words, this says them to the checker.
_FIELD_UNITS: dict[str, Unit] = {
    "orientation": DEG,
    "region_length": PX,
    "region_width": PX,
    "sigma_intercept": PX,
    "fit_rms": PX,
    "mos": DEG,
    "width": PX,
    "height": PX,
    "longest_expected_line_px": PX,
    "shortest_expected_line_px": PX,
}


def _kind(annotation: object) -> Kind | Literal["list"] | None:
    """The expression type of a pydantic field annotation (``float | None`` -> number)."""
    args = [a for a in typing.get_args(annotation) if a is not type(None)]
    if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
        return _kind(args[0]) if len(args) == 1 else None
    if typing.get_origin(annotation) is list:
        return "list"
    return {float: "number", int: "number", bool: "bool", str: "string"}.get(annotation)  # type: ignore[arg-type]


def _model_names(model: type[BaseModel], source: str) -> tuple[dict[str, NameSpec], set[str]]:
    scalars: dict[str, NameSpec] = {}
    lists: set[str] = set()
    for name, info in model.model_fields.items():
        kind = _kind(info.annotation)
        if kind == "list":
            lists.add(name)
        elif kind is not None:
            scalars[name] = NameSpec(name, kind, _FIELD_UNITS.get(name), info.description or "", source)  # type: ignore[arg-type]
    return scalars, lists


_ENGINE_NAMES = (
    NameSpec("length", "number", PX, "Euclidean length of the segment (px).", "engine"),
    NameSpec("direction", "number", DEG, "Undirected direction of the segment, degrees in [0, 180), from +x toward +y.", "engine"),
    NameSpec("probability", "number", None, "Probability that the line is real: sigmoid(logit(prior) + evidence), as the earlier stages left it.", "engine"),
    NameSpec("status", "string", None, 'Status as the earlier stages left it: "kept", "rejected" or "merged".', "engine", STATUS_VALUES),
    NameSpec("evidence", "number", None, "Summed log-odds evidence added by earlier stages (add_evidence).", "engine"),
    NameSpec("id", "number", None, "The line's integer id.", "engine"),
    NameSpec("expected_distance", "number", PX, "Largest distance of the line's points from the nearest expected line (px); unknown without an expected drawing.", "expected"),
    NameSpec("expected_angle", "number", DEG, "Angle between the line and that nearest expected line, degrees in [0, 90]; unknown without an expected drawing.", "expected"),
    NameSpec("direction_error", "number", DEG, "Angle to the nearest of scene.expected_directions, degrees in [0, 90]; unknown when the scene gives none.", "expected"),
)

_attribute_names, _attribute_lists = _model_names(LineAttributes, "attribute")
LINE_NAMES: dict[str, NameSpec] = {**_attribute_names, **{spec.name: spec for spec in _ENGINE_NAMES}}

RELATION_NAMES: dict[str, NameSpec] = {
    spec.name: spec
    for spec in (
        NameSpec("distance", "number", PX, "Minimum Euclidean distance between the two segments (px); 0 where they cross.", "relation"),
        NameSpec("endpoint_distance", "number", PX, "Smallest distance between an endpoint of one line and an endpoint of the other (px).", "relation"),
        NameSpec("angle", "number", DEG, "Acute angle between the two directions, degrees in [0, 90].", "relation"),
        NameSpec("overlap", "number", PX, "Length of the part of the other line whose projection onto this line's line falls within this line (px).", "relation"),
        NameSpec("parallel_offset", "number", PX, "Distance of the other line's midpoint from this line's infinite line (px).", "relation"),
    )
}

_scene_names, _scene_lists = _model_names(SceneContext, "scene")
SCENE_NAMES: dict[str, NameSpec] = _scene_names
#: List-valued fields, by where they live: ``line`` or ``scene``.
LIST_FIELDS: dict[str, frozenset[str]] = {"line": frozenset(_attribute_lists), "scene": frozenset(_scene_lists)}

#: Seam types of the domain database (``none``: an expected line on no seam).
SEAM_TYPES: tuple[str, ...] = ("fillet", "butt", "corner", "none")
#: What a hypothesis becomes: confirmed by a rule and rejected by none, else rejected.
HYPOTHESIS_STATUS: tuple[str, ...] = ("proposed", "confirmed", "rejected")
#: Dotted prefixes of the rule targets ``expected``, ``hypothesis`` and ``blob``, and where each may stand.
TARGET_PREFIXES: dict[str, tuple[str, ...]] = {"line": ("expected",), "expected": ("expected", "hypothesis"), "blob": ("hypothesis",)}


def _specs(source: str, *rows: tuple) -> dict[str, NameSpec]:
    return {row[0]: NameSpec(row[0], row[1], row[2], row[3], source, *row[4:]) for row in rows}  # type: ignore[arg-type]


#: Bare names of a rule ``for: expected``: one detected line against one expected line (piece of a model edge).
EXPECTED_RELATION_NAMES: dict[str, NameSpec] = _specs(
    "relation",
    ("distance", "number", PX, "Minimum distance between the detected segment and the expected one (px); 0 where they cross."),
    ("offset", "number", PX, "Signed distance of the detected line's midpoint from the expected line (px): the two edges of a thin line have opposite signs."),
    ("max_offset", "number", PX, "Largest distance of the detected line's endpoints from the expected line's infinite line (px)."),
    ("angle", "number", DEG, "Acute angle between the detected and the expected line, degrees in [0, 90]."),
    ("overlap", "number", PX, "Length of the detected line's projection onto the expected line that falls within it (px)."),
    ("coverage", "number", None, "overlap / the expected line's length: how much of it this line covers, in [0, 1]."),
    ("nearest", "bool", None, "Of the expected lines related to the detected line, this is the one it lies closest to (largest distance of its points)."),
)

#: ``expected.<name>``: the expected line (rules for: expected) or the expected seam (rules for: hypothesis).
EXPECTED_NAMES: dict[str, NameSpec] = _specs(
    "expected",
    ("id", "number", None, "Index of the expected line in the expected drawing (1-based)."),
    ("parts", "string", None, "Codes of the model parts the expected line belongs to, joined by commas (\"S1,G1\")."),
    ("part_kind", "string", None, "Kind of the part that is not the groundplate (stiffener, l_strut, ...), else groundplate."),
    ("seam", "string", None, "Code of the seam the expected line lies along; \"\" when none."),
    ("seam_type", "string", None, "Type of that seam: fillet, butt or corner; none when the line is on no seam.", SEAM_TYPES),
    ("on_seam", "bool", None, "Whether the expected line lies along a seam of the model."),
    ("length_px", "number", PX, "Image length of the expected line; for a hypothesis, of its whole seam (px)."),
    ("width_px", "number", PX, "Apparent width of the seam's bead in the image (px); unknown on no seam."),
    ("direction", "number", DEG, "Direction of the expected line in the image, degrees in [0, 180)."),
)

#: Bare names of a rule ``for: hypothesis``: the hypothesis as measured from its supporting lines (or blob).
HYPOTHESIS_NAMES: dict[str, NameSpec] = _specs(
    "hypothesis",
    ("kind", "string", None, "What the hypothesis says is there: a seam type (fillet, butt, corner) or pothole."),
    ("confidence", "number", None, "Confidence in [0, 1]: the largest that an assert_hypothesis gave it."),
    ("status", "string", None, "proposed, confirmed or rejected, as the earlier stages left it.", HYPOTHESIS_STATUS),
    ("n_lines", "number", None, "Number of supporting lines."),
    ("length_px", "number", PX, "Length of the expected seam that the supporting lines cover (union of their projections, px)."),
    ("coverage", "number", None, "length_px / expected.length_px, in [0, 1]."),
    ("offset", "number", PX, "Signed distance of the measured seam from the expected seam line (px): the middle of the two sides of a thin line, else the mean offset of the lines."),
    ("rms_offset", "number", PX, "RMS distance of the supporting lines from the expected seam line along the visible pieces of the seam (px; each line over its run along them, weighted by that run): small when the lines of a one-line seam (fillet, corner) lie on it, large for a line that crosses it at a slant; a short stray line aside counts little."),
    ("width_px", "number", PX, "Measured width: distance between the supporting lines on the two sides of the seam line (px); unknown unless there are lines on both sides."),
    ("angle", "number", DEG, "Length-weighted mean angle of the supporting lines to the expected seam (degrees)."),
    ("part_offset", "number", PX, "Largest distance of an edge of the seam's parts (not the groundplate), measured in the image along the model's edge, from where the model puts it, over the edges found where the model puts no edge (px); 0 when every edge found lies where the model puts one; unknown without an image or when none is found."),
    ("part_found", "number", None, "Fraction (by length) of the edges of the seam's parts (not the groundplate) found in the image within POSITION_TOL of where the model puts them, of all of them but those found where the model puts another edge: small when the part is not there; unknown without an image or when the parts have no edge to measure."),
)

#: Bare names of a rule ``for: blob`` (and ``blob.<name>`` in hypothesis rules): a bright blob and its match
#: with the pothole model (hephaestos.vision.blobs and hephaestos.domain_db.potholes, seed 001, 3.4.3).
BLOB_NAMES: dict[str, NameSpec] = _specs(
    "blob",
    ("area", "number", None, "Pixels of the blob."),
    ("centroid_x", "number", PX, "Centre of mass, x (px)."),
    ("centroid_y", "number", PX, "Centre of mass, y (px)."),
    ("semi_major", "number", PX, "Semi-major axis of the blob's moment ellipse (px)."),
    ("semi_minor", "number", PX, "Semi-minor axis (px)."),
    ("angle", "number", DEG, "Direction of the major axis, degrees in [0, 180)."),
    ("fill_ratio", "number", None, "area / (pi a b): 1 for a filled ellipse."),
    ("elongation", "number", None, "semi_major / semi_minor (>= 1)."),
    ("touches_border", "bool", None, "The blob reaches the image edge: it may be cut off."),
    ("split", "bool", None, "The blob was cut out of a larger elongated or ragged one."),
    ("located", "bool", None, "The blob centre's ray meets the model's plane in front of the camera."),
    ("world_x_mm", "number", None, "World x of the located circle centre (mm)."),
    ("world_y_mm", "number", None, "World y of the located circle centre (mm)."),
    ("distance_mm", "number", None, "Horizontal distance of the circle centre from the point below the camera (mm)."),
    ("ahead_mm", "number", None, "Its component along the camera's heading (mm)."),
    ("expected_major_px", "number", PX, "Semi-major axis of the model circle's exact image ellipse there (px)."),
    ("expected_minor_px", "number", PX, "Its semi-minor axis (px)."),
    ("expected_aspect", "number", None, "Expected minor / major (1: seen from straight above)."),
    ("major_ratio", "number", None, "semi_major / expected_major_px."),
    ("minor_ratio", "number", None, "semi_minor / expected_minor_px."),
    ("area_ratio", "number", None, "area / the expected ellipse's area."),
    ("aspect_ratio", "number", None, "The blob's aspect / the expected aspect."),
    ("angle_error", "number", DEG, "Angle between the blob's and the expected major axis, degrees in [0, 90]."),
    ("centre_offset_px", "number", PX, "Distance between the circle centre's image and the ellipse centre (px)."),
    ("expected_inside", "bool", None, "The expected ellipse lies wholly inside the image."),
    ("size_tolerance", "number", None, "The pothole model's size tolerance (largest |axis ratio - 1|)."),
)

#: Bare names of a rule ``for: expected``, ``for: hypothesis`` and ``for: blob``.
TARGET_NAMES: dict[str, dict[str, NameSpec]] = {
    "expected": EXPECTED_RELATION_NAMES,
    "hypothesis": HYPOTHESIS_NAMES,
    "blob": BLOB_NAMES,
}
#: The names behind each dotted prefix of :data:`TARGET_PREFIXES`.
PREFIX_NAMES: dict[str, dict[str, NameSpec]] = {"line": LINE_NAMES, "expected": EXPECTED_NAMES, "blob": BLOB_NAMES}
