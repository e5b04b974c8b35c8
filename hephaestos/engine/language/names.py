"""The names of lines, pairs and the scene that rule expressions read (checker, docs and schema use them).

Line names are the scalar fields of :class:`hephaestos.models.LineAttributes`
(their descriptions are the models'), plus the engine's own (``length``,
``direction``, ``probability``, ``status``, ``evidence``, ``id``). Relation
names are the measured fields of a candidate pair. Scene names are the scalar
fields of :class:`hephaestos.models.SceneContext`, read as ``scene.<field>``.
List-valued fields (``neighbours``, ``moments``, ``expected_directions``) are
not expression values: :data:`LIST_FIELDS` names them so the checker can say so.
The names of the item targets (expected lines, hypotheses, blobs) are defined
beside their entries in :mod:`~hephaestos.engine.language.targets`.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass
from typing import Literal

from pydantic import BaseModel

from hephaestos.models import LineAttributes, SceneContext
from hephaestos.engine.language.units import DEG, DIMENSIONLESS, PX, Unit

__all__ = [
    "NameSpec",
    "name_specs",
    "LINE_NAMES",
    "RELATION_NAMES",
    "SCENE_NAMES",
    "LIST_FIELDS",
    "STATUS_VALUES",
    "LINE_PREFIXES",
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
    #: Where the value comes from: ``attribute``, ``engine``, ``expected``, ``relation``, ``scene``, or the
    #: key of the item target that measures it (``hypothesis``, ``blob``).
    source: str
    values: tuple[str, ...] = ()


# Units of model fields; their descriptions say them in words, this says them to the checker.
_FIELD_UNITS: dict[str, Unit] = {
    "orientation": DEG,
    "region_length": PX,
    "region_width": PX,
    "sigma_intercept": PX,
    "fit_rms": PX,
    "mos": DEG,
    "log10_nfa": DIMENSIONLESS,
    "contrast_snr": DIMENSIONLESS,
    "steepness_snr": DIMENSIONLESS,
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


def name_specs(source: str, *rows: tuple) -> dict[str, NameSpec]:
    """Name specs from rows ``(name, type, unit, description[, values])``, all from ``source``, keyed by name."""
    return {row[0]: NameSpec(row[0], row[1], row[2], row[3], source, *row[4:]) for row in rows}  # type: ignore[arg-type]
