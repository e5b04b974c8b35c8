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

__all__ = [
    "IDENTIFIER",
    "ParameterSpec",
    "RelationsSpec",
    "SetProbabilitySpec",
    "AddEvidenceSpec",
    "RejectSpec",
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
    """How candidate pairs of lines are found for pair rules and quantifiers."""

    radius: NumberOrExpression = Field(
        ...,
        description="Pairs of lines whose segment distance is at most this (px) are related, "
        "e.g. 'max(DISTANCE1, CDISTANCE1)'.",
    )

    _no_bool = field_validator("radius", mode="before")(_reject_bool)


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


ActionSpec = Union[
    Literal["reject", "join", "connect"],
    SetProbabilitySpec,
    AddEvidenceSpec,
    RejectSpec,
]


class RuleSpec(_Spec):
    """A rule: when the condition holds for a line (or an ordered pair of lines), do the actions."""

    id: str = Field(..., min_length=1, description="Unique id of the rule in the rule base.")
    description: str = Field("", description="What the rule says, in a sentence.")
    salience: int = Field(0, description="Higher salience applies first within a stage; then file order.")
    target: Literal["line", "pair"] = Field(
        "line",
        alias="for",
        description="line: the rule matches single lines; pair: ordered pairs (a, b) of related lines.",
    )
    when: str | bool | None = Field(None, description="The condition (an expression); absent: always.")
    then: list[ActionSpec] = Field(  # type: ignore[valid-type]
        ...,
        min_length=1,
        description="Actions, in order: set_probability, add_evidence, reject, join, connect (join and connect: pair rules).",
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
    parameters: dict[ParameterName, ParameterSpec] = Field(
        default_factory=dict, description="Named parameters used in expressions."
    )
    relations: RelationsSpec | None = Field(None, description="Candidate pairs of lines (needed by pair rules and quantifiers).")
    stages: list[StageSpec] = Field(..., min_length=1, description="Stages, run in file order.")
