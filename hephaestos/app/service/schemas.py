"""Request and response models of the HTTP service that the data contract does not already give.

Drawings, scene contexts and enhancement results travel as the contract models
of :mod:`hephaestos.models` themselves; this module adds only what is about the
service: the rule base catalogue, lint diagnostics, the enhance request, and
errors as values with a location.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, StrictFloat, StrictInt, StrictStr, create_model

from hephaestos.models import LineDrawing, SceneContext

__all__ = [
    "SERVICE_CODES",
    "Diagnostic",
    "ErrorResponse",
    "ImageRefusal",
    "Health",
    "ParameterInfo",
    "RuleBaseInfo",
    "LintRequest",
    "LintResult",
    "EnhanceRequest",
    "DetectOptions",
    "OverrideValue",
]

#: Codes of the errors the service itself finds (the rule language's are E100..E700, docs/rules.md).
SERVICE_CODES: dict[str, str] = {
    "S100": "invalid request (a field, the JSON, or the body)",
    "S101": "unknown rule base",
    "S102": "unknown rule-parameter set, or one for another rule base",
    "S103": "no domain database",
    "S104": "request body too large",
    "S105": "unknown record of the domain database (workpiece, camera, pose, lighting, pothole model)",
    "S106": "the domain database holds a record of that name already (replace was not asked)",
    "S107": "rule base of the wrong kind (lines, seams, potholes) for the route or the name it replaces",
    "S108": "the rule base text names another rule base than the route",
    "S109": "no or a wrong bearer token (401), or a service that takes no writes (403)",
    "S110": "unknown rule base version, or no earlier version to restore",
    "S111": "the rule base store could not be written (nothing was activated)",
    "S112": "the request took longer than the service's time limit (503)",
    "S113": "a drawing of more lines than the service accepts (413)",
    "S114": "the engine process running the request ended; it was started again (503)",
    "S200": "unreadable image",
    "S201": "image refused (too dark, too bright or too flat to survey)",
    "S202": "bad detector option",
    "S203": "image larger than the service accepts (pixels its header declares; 413)",
    "S300": "the engine could not run the rule base on the drawing",
    "S400": "calibration refused (too few usable boards, RMS error too high, focal lengths undetermined)",
    "S500": "internal error",
}

#: A parameter override: a number (in the parameter's unit) or an expression such as ``"5mm"``.
OverrideValue = StrictInt | StrictFloat | StrictStr


class Diagnostic(BaseModel):
    """One error at one place: a rule base file position, or a field of the request."""

    code: str = Field(
        ..., description="Stable code: E100..E700 (rule language, docs/rules.md) or S100..S500 (SERVICE_CODES)."
    )
    message: str
    file: str | None = Field(
        None, description='Rule base file, "parameters" (overrides by position), "--set", or "request".'
    )
    line: int | None = Field(None, description="1-based line in the file (for overrides: the override's position).")
    col: int | None = Field(None, description="1-based column.")
    rule_id: str | None = Field(None, description="Id of the rule the error is in.")
    field: str | None = Field(None, description='Dotted path of the request field, e.g. "body.drawing.lines.0.x1".')
    source_line: str | None = Field(None, description="The line of the file the error is on.")


class ImageRefusal(BaseModel):
    """Why an image was refused, with the numbers measured (seed 000, 6.4)."""

    reason: Literal["dark", "bright", "flat"]
    mean: float = Field(..., description="Mean grey value of the averaged frames.")
    grey_range: float = Field(..., description="Used grey range (99th minus 1st percentile, grey levels).")


class ErrorResponse(BaseModel):
    """The body of every 4xx and 5xx answer: a summary and every diagnostic found."""

    error: str = Field(..., description="Code of the kind of error (SERVICE_CODES, or E### of the first diagnostic).")
    message: str = Field(..., description="One-line summary.")
    diagnostics: list[Diagnostic] = Field(default_factory=list)
    refusal: ImageRefusal | None = None


class Health(BaseModel):
    """``GET /health``."""

    status: Literal["ok"] = "ok"
    version: str
    rule_bases: list[str] = Field(..., description="Names of the rule bases that loaded.")
    database: str | None = Field(None, description="File name of the domain database, when the service has one.")


class ParameterInfo(BaseModel):
    """A parameter of a rule base as its file declares it."""

    name: str
    default: float | str = Field(..., description="The default as written: a number or an expression.")
    value: float | None = Field(
        None, description="The default's value for an empty scene (px, deg or none); null when it needs the scene."
    )
    unit: str | None = None
    doc: str = ""


class RuleBaseInfo(BaseModel):
    """A rule base the service can run (``GET /rules``)."""

    name: str
    version: str
    description: str
    source: str = Field(..., description="File the rule base was read from (its name, or <name>/v<k>.yaml in the "
                                         "service's store for an upload).")
    stages: list[str] = Field(default_factory=list)
    parameters: list[ParameterInfo] = Field(default_factory=list)
    diagnostics: list[Diagnostic] = Field(
        default_factory=list, description="Load-time errors: a rule base with any cannot be run."
    )
    kind: Literal["lines", "seams", "potholes"] | None = Field(
        None, description="What it judges (hephaestos.engine.kinds); null for a rule base with errors."
    )
    active_version: int | None = Field(
        None, description="The service's number of the active version (GET /rules/{name}/versions)."
    )


class LintRequest(BaseModel):
    """``POST /rules/lint`` as JSON (the body may also be the YAML text itself)."""

    model_config = ConfigDict(extra="forbid")

    text: str = Field(..., description="The YAML text of a rule base file.")
    file: str = Field("rules.yaml", description="Name to give the file in the diagnostics.")


class LintResult(BaseModel):
    """Every load-time error of one rule base text, sorted by place."""

    file: str
    ok: bool
    diagnostics: list[Diagnostic]


class EnhanceRequest(BaseModel):
    """``POST /enhance``: a drawing, the rule base to judge it with, overrides and the scene."""

    model_config = ConfigDict(extra="forbid")

    drawing: LineDrawing
    rules: str = Field("default", description="Name of the rule base (GET /rules).")
    parameters: dict[str, OverrideValue] = Field(
        default_factory=dict, description="Overrides NAME -> number (the parameter's unit) or expression ('5mm')."
    )
    parameter_set: str | None = Field(
        None, description="A rule-parameter set of the domain database; `parameters` override it in turn."
    )
    scene: SceneContext | None = Field(None, description="What is known of the scene; default: the drawing's size.")


#: What the HTTP process reads of an :class:`EnhanceRequest`: the rule base and its overrides. The
#: drawing and scene are read and checked where they are judged (an engine process), so that the one
#: process that answers every request does not validate hundreds of lines of each.
EnhanceRequestHead = create_model(
    "EnhanceRequestHead", __config__=ConfigDict(extra="ignore"),
    **{name: (field.annotation, field) for name, field in EnhanceRequest.model_fields.items()
       if name in ("rules", "parameters", "parameter_set")},
)


class DetectOptions(BaseModel):
    """Preprocessing and detector options, as the ``detect`` command's (query parameters)."""

    model_config = ConfigDict(extra="forbid")

    stretch: Literal["auto", "linear", "equalize", "none"] = Field(
        "auto", description="Histogram stretch; auto: linear, only when the grey range used is narrow."
    )
    filter: Literal["gaussian", "median", "none"] = Field(
        "gaussian", description="7x7 separable Gaussian or 3x3 median."
    )
    sigma: float | None = Field(None, gt=0, description="Sigma of the Gaussian in px (default 1.4).")
    no_check: bool = Field(False, description="Survey even an image too dark, bright or flat.")
    sectors: int | None = Field(None, description="Gradient orientation sectors per scheme.")
    min_pixels: int | None = Field(None, description="Smallest line-support region (px).")
    min_gradient: float | None = Field(None, description="Gradient magnitude floor (grey levels per px).")
    rotation: float | None = Field(None, description="Centre of the first sector (degrees).")
    filename: str | None = Field(None, description="Name of the image (raw bodies; a multipart upload has its own).")
