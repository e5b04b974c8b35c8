"""Pydantic v2 models of a rule test file (validation and JSON Schema, ``docs/ruletest.schema.json``).

A rule test file (``<rulebase>.test.yaml``, next to the rule bases in
``hephaestos/rules/tests/``) names a rule base and lists cases: what goes in
(lines with attributes, a drawing file or an image; a scene; parameter
overrides; expected lines and blobs for the item targets) and what must come
out (probabilities, statuses, joins, connections, hypotheses, rules that fired
or did not). The loader (:mod:`~hephaestos.engine.tester.loader`) validates the
YAML against these models and maps every error to its place in the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field

from hephaestos.engine.language.schema import json_schema_text, write_schema_text
from hephaestos.models import LineAttributes, SceneContext

__all__ = [
    "LineSpec",
    "ExpectedLineSpec",
    "LineExpectation",
    "HypothesisExpectation",
    "ExpectSpec",
    "CaseSpec",
    "RuleTestSpec",
    "ATTRIBUTE_KEYS",
    "ruletest_schema",
    "ruletest_schema_text",
]

Segment = list[float]
#: The attribute names a test line may carry (the fields of ``LineAttributes``).
ATTRIBUTE_KEYS: tuple[str, ...] = tuple(LineAttributes.model_fields)
#: The scene fields a case may set (the fields of ``SceneContext``).
SCENE_KEYS: tuple[str, ...] = tuple(SceneContext.model_fields)


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class LineSpec(BaseModel):
    """An input line: ``id`` (default: its 1-based position), ``at: [x1, y1, x2, y2]`` (px) and any line attributes."""

    model_config = ConfigDict(extra="allow")
    id: int | None = Field(None, ge=1, description="Line id (default: the 1-based position in the list).")
    at: Segment = Field(..., min_length=4, max_length=4, description="[x1, y1, x2, y2] in px.")


class ExpectedLineSpec(_Spec):
    """An expected line of the scene (rules ``for: expected``), as ``hephaestos.engine.items.ExpectedLines`` holds it."""

    at: Segment = Field(..., min_length=4, max_length=4, description="[x1, y1, x2, y2] in px.")
    seam: str = Field("", description="The seam the piece lies on ('': none).")
    seam_type: str = Field("none", description="fillet, butt, corner, or none.")
    parts: list[str] = Field(default_factory=list, description="Part codes the piece belongs to.")
    part_kind: str = Field("groundplate", description="Kind of the piece's part that is not the groundplate.")
    width_px: float | None = Field(None, description="Apparent bead width of the seam (px; none: unknown).")
    part_offset_px: float | None = Field(None, description="Measured part_offset of the seam's parts (px; none: unknown).")
    part_found: float | None = Field(None, description="Measured fraction of the seam's part edges found (none: unknown).")


class LineExpectation(_Spec):
    """What must hold of one line's decision."""

    id: int = Field(..., ge=1, description="The line (an input id, or the id of a line a join made).")
    probability: float | None = Field(None, description="Final probability, within the case's tolerance.")
    status: Literal["kept", "rejected", "merged"] | None = None
    merged_into: int | None = Field(None, description="The line it was joined into.")
    at: Segment | None = Field(None, min_length=4, max_length=4, description="Final [x1, y1, x2, y2] of a kept line (px, within at_tolerance).")
    fired: list[str] = Field(default_factory=list, description="Rules that must have fired on the line.")
    not_fired: list[str] = Field(default_factory=list, description="Rules that must not have fired on it.")


class HypothesisExpectation(_Spec):
    """A hypothesis that must be among the results (every key given must match)."""

    kind: str | None = None
    seam: str | None = None
    blob: int | None = Field(None, description="0-based index of the blob.")
    status: Literal["confirmed", "rejected", "proposed"] | None = None
    confidence: float | None = Field(None, description="Within the case's tolerance.")
    fired: list[str] = Field(default_factory=list, description="Rules that must have decided it.")
    not_fired: list[str] = Field(default_factory=list, description="Rules that must not have.")


class ExpectSpec(_Spec):
    """The expectations of a case; every one given must hold."""

    lines: list[LineExpectation] = Field(default_factory=list)
    kept: list[int] | None = Field(None, description="The ids of the output lines, exactly (any order).")
    joins: list[list[int]] = Field(default_factory=list, description="Groups of input lines joined into one output line.")
    connections: list[list[int]] = Field(
        default_factory=list, description="Pairs [a, b]: a connect rule fired on a and b (either way round).")
    hypotheses: list[HypothesisExpectation] = Field(default_factory=list)
    hypothesis_count: int | None = Field(None, ge=0, description="Number of hypotheses, exactly.")
    fired: list[str] = Field(default_factory=list, description="Rules that must have fired somewhere.")
    not_fired: list[str] = Field(default_factory=list, description="Rules that must not have fired anywhere.")


class CaseSpec(_Spec):
    """One case: the input, and what must come out."""

    name: str = Field(..., description="What the case shows, as a test name.")
    note: str = Field("", description="Why the case is there (seed section, figure, boundary).")
    scene: dict[str, Any] = Field(default_factory=dict, description=f"Scene fields: {', '.join(SCENE_KEYS)}.")
    parameters: dict[str, Union[float, str]] = Field(default_factory=dict, description="Parameter overrides NAME: value.")
    lines: list[LineSpec] | None = Field(None, description="The input lines (or give drawing or image).")
    drawing: str | None = Field(None, description="A drawing file (.json or .d2d), relative to the test file.")
    image: str | None = Field(None, description="An image file, relative to the test file: its lines are detected first.")
    expected_lines: list[ExpectedLineSpec] = Field(default_factory=list, description="Expected lines (rules for: expected).")
    blobs: list[dict[str, Union[float, bool]]] = Field(
        default_factory=list, description="Bright blobs (rules for: blob), by blob name; a name left out is unknown.")
    tolerance: float = Field(1e-6, ge=0, description="Tolerance of probabilities and confidences.")
    at_tolerance: float = Field(1e-6, ge=0, description="Tolerance of endpoint coordinates (px).")
    expect: ExpectSpec


class RuleTestSpec(_Spec):
    """A rule test file: the rule base it tests and its cases."""

    rules: str = Field(..., description="The rule base: a path relative to the test file, or a bundled name.")
    description: str = ""
    cases: list[CaseSpec] = Field(..., min_length=1)


def ruletest_schema() -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a rule test file, as a dict."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **RuleTestSpec.model_json_schema(by_alias=True)}


def ruletest_schema_text() -> str:
    """The schema as the text of ``docs/ruletest.schema.json`` (sorted keys, 2-space indent)."""
    return json_schema_text(ruletest_schema())


def write_ruletest_schema(path: str | Path) -> Path:
    """Write the schema to ``path`` whole or not at all."""
    return write_schema_text(path, ruletest_schema_text())
