"""Pydantic v2 models of the structure of a rule base file (validation and JSON Schema).

These models say what keys a rule base file has and of what type; the loader
validates the YAML against them (mapping every error to the file position of
the offending key or value) and ``hephaestos schema`` publishes them as JSON
Schema, so the descriptions below are what an editor shows. Expressions are
strings here; the expression parser and the checker judge their content.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, StringConstraints, field_validator

from hephaestos.engine.language.targets import TARGETS, ReferenceKind, TargetKey

__all__ = [
    "IDENTIFIER",
    "ParameterSpec",
    "RelationsSpec",
    "ConditionSpec",
    "SetProbabilitySpec",
    "AddEvidenceSpec",
    "RejectSpec",
    "HypothesisSpec",
    "AssertHypothesisSpec",
    "ConfirmSpec",
    "ActionSpec",
    "RuleSpec",
    "StageSpec",
    "RuleBaseSpec",
]

#: What a parameter name looks like (it is used as a bare name in expressions).
IDENTIFIER = r"^[A-Za-z_][A-Za-z0-9_]*$"
ParameterName = Annotated[str, StringConstraints(pattern=IDENTIFIER)]
NumberOrExpression = Union[float, str]


def _reject_bool(value: Any) -> Any:
    # pydantic would read true/false as 1.0/0.0; in a rule file that is a mistake.
    if isinstance(value, bool):
        raise ValueError("expected a number or an expression string, not a boolean")
    return value


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", populate_by_name=True)


class ParameterSpec(_Spec):
    """A rule parameter, overridable per run (--set NAME=VALUE)."""

    default: NumberOrExpression = Field(
        ...,
        description="A number, or an expression over scene.<field> and other parameters, "
        "e.g. '0.5 * scene.longest_expected_line_px'.",
    )
    unit: Literal["px", "deg", "mm"] | None = Field(
        None, description="Unit of the value: px, deg or mm (mm is converted with scene.px_per_mm); none: dimensionless."
    )
    doc: str = Field(..., description="One line saying what the parameter means.")

    _no_bool = field_validator("default", mode="before")(_reject_bool)


class RelationsSpec(_Spec):
    """How candidate pairs of lines are found for pair rules and quantifiers, and lines near expected lines."""

    radius: NumberOrExpression | None = Field(
        None,
        description="Pairs of lines whose segment distance is at most this (px) are related, "
        "e.g. 'max(DISTANCE1, CDISTANCE1)'.",
    )
    expected_radius: NumberOrExpression | None = Field(
        None,
        description="Rules for: expected relate a detected line to the expected lines whose segments are at most "
        "this far from it (px), e.g. '3 * POSITION_TOL'.",
    )

    _no_bool = field_validator("radius", "expected_radius", mode="before")(_reject_bool)


class ConditionSpec(_Spec):
    """A named condition, written once and used by its name in rules' conditions (docs/rules.md)."""

    when: str = Field(
        ..., min_length=1,
        description="The condition, read where the name is used, e.g. 'angle < COLLINEAR and endpoint_distance < CONTINUE'.",
    )
    doc: str = Field(..., description="One line saying what the condition means.")


class SetProbabilitySpec(_Spec):
    """Set the line's prior probability (the first set_probability of a stage wins)."""

    set_probability: NumberOrExpression = Field(..., description="Prior probability of the line, in [0, 1].")

    _no_bool = field_validator("set_probability", mode="before")(_reject_bool)


class AddEvidenceSpec(_Spec):
    """Add log-odds evidence to the line (always adds)."""

    add_evidence: NumberOrExpression = Field(..., description="Log-odds added to the line's evidence.")

    _no_bool = field_validator("add_evidence", mode="before")(_reject_bool)


class RejectSpec(_Spec):
    """Reject the line, saying why."""

    reject: str = Field(..., description="Reject the line, giving a reason.")


class HypothesisSpec(_Spec):
    """What assert_hypothesis asserts."""

    kind: Annotated[str, StringConstraints(pattern=IDENTIFIER)] = Field(
        ..., description="What is there: a seam type (fillet, butt, corner) or pothole."
    )
    confidence: NumberOrExpression = Field(..., description="Confidence in [0, 1], an expression over the rule's names.")
    refers_to: ReferenceKind | None = Field(
        None,
        description="seam: one hypothesis per seam of the expected line (default for: expected); edge: per expected "
        "line; blob: per blob (for: blob).",
    )

    _no_bool = field_validator("confidence", mode="before")(_reject_bool)


class AssertHypothesisSpec(_Spec):
    """Assert (or support) a hypothesis: rules for: expected (with the line as support) and for: blob."""

    assert_hypothesis: HypothesisSpec


class ConfirmSpec(_Spec):
    """Confirm the hypothesis (rules for: hypothesis), setting its confidence."""

    confirm: NumberOrExpression = Field(..., description="The hypothesis's confidence, in [0, 1].")

    _no_bool = field_validator("confirm", mode="before")(_reject_bool)


ActionSpec = Union[
    Literal["reject", "join", "connect", "confirm"],
    SetProbabilitySpec,
    AddEvidenceSpec,
    RejectSpec,
    AssertHypothesisSpec,
    ConfirmSpec,
]


def _actions_description() -> str:
    """The actions of each target, targets with the same actions together, as the schema says them."""
    groups: dict[tuple[str, ...], list[str]] = {}
    for t in TARGETS.values():
        groups.setdefault(t.actions, []).append(f"{t.key} rules" if not t.is_item else f"for: {t.key}")
    return "; ".join(f"{', '.join(actions)} ({', '.join(users)})" for actions, users in groups.items())


class RuleSpec(_Spec):
    """A rule: when the condition holds for a line (or an ordered pair of lines), do the actions."""

    id: str = Field(..., min_length=1, description="Unique id of the rule in the rule base.")
    description: str = Field("", description="What the rule says, in a sentence.")
    salience: int = Field(0, description="Higher salience applies first within a stage; then file order.")
    target: TargetKey = Field(
        "line",
        alias="for",
        description="; ".join(f"{t.key}: {t.description}" for t in TARGETS.values()) + ".",
    )
    when: str | bool | None = Field(None, description="The condition (an expression); absent: always.")
    then: list[ActionSpec] = Field(  # type: ignore[valid-type]
        ...,
        min_length=1,
        description="Actions, in order: " + _actions_description() + ".",
    )


class StageSpec(_Spec):
    """A stage: its rules see the drawing as it was at the start of the stage."""

    name: str = Field(..., min_length=1, description="Unique name of the stage.")
    description: str = Field("", description="What the stage does.")
    repeat: int = Field(
        1, ge=1, le=1000, description="Run the stage again on the changed lines until nothing fires, at most this many passes."
    )
    rules: list[RuleSpec] = Field(..., min_length=1, description="The stage's rules.")


class RuleBaseSpec(_Spec):
    """A Hephaestos rule base: parameters and ordered stages of rules (docs/rules.md)."""

    model_config = ConfigDict(title="Hephaestos rule base")

    name: str = Field(..., min_length=1, description="Name of the rule base.")
    version: str = Field(..., description='Version of the rule base, a string (quote it: "1.0").')
    description: str = Field("", description="What the rule base is for.")
    kind: Literal["lines", "seams", "potholes"] | None = Field(
        None,
        description="What the rule base judges: lines (enhance), seams (seam hypotheses: rules for expected and "
        "hypothesis) or potholes (rules for blob and hypothesis). Absent: inferred from the rules' targets "
        "(potholes with a rule for blob, seams with one for expected or hypothesis, else lines).",
    )
    parameters: dict[ParameterName, ParameterSpec] = Field(
        default_factory=dict, description="Named parameters used in expressions."
    )
    relations: RelationsSpec | None = Field(None, description="Candidate pairs of lines (needed by pair rules and quantifiers).")
    conditions: dict[ParameterName, ConditionSpec] = Field(
        default_factory=dict, description="Named conditions: a part of a condition written once, used by its name in rules."
    )
    stages: list[StageSpec] = Field(..., min_length=1, description="Stages, run in file order.")
