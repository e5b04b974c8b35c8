"""``POST /enhance`` and ``POST /enhance/image``: judge a drawing's lines with a rule base (issue 3)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from pydantic import Field, ValidationError

from hephaestos.engine import Engine
from hephaestos.engine.language import RuleBaseError, parse_overrides
from hephaestos.app.service.catalogue import Lease, RuleCatalogue
from hephaestos.app.service.deps import (
    get_catalogue, get_database_path, json_body, json_body_doc, parameter_set_overrides,
)
from hephaestos.app.service.detect import IMAGE_ERRORS
from hephaestos.app.service.errors import ServiceError, engine_errors, invalid_body, rule_base_error, set_places
from hephaestos.app.service.images import ImageUpload, image_body, read_image, survey_bytes
from hephaestos.app.service.limits import check_line_count, limits_of, run_limited
from hephaestos.app.service.live_rules import answer, answer_json
from hephaestos.app.service.schemas import DetectOptions, EnhanceRequest, EnhanceRequestHead, ErrorResponse
from hephaestos.models import EnhancementResult, LineDrawing, SceneContext

__all__ = ["router", "EnhanceImageOptions", "run_engine", "query_overrides"]

router = APIRouter(prefix="/enhance", tags=["enhance"])

_ERRORS = {
    404: {"model": ErrorResponse, "description": "Unknown rule base or rule-parameter set."},
    422: {"model": ErrorResponse, "description": "Bad drawing, override, scene or rule base: every diagnostic."},
}


class EnhanceImageOptions(DetectOptions):
    """Query of ``POST /enhance/image``: the detector's options, the rule base and its overrides."""

    rules: str = Field("default", description="Name of the rule base (GET /rules).")
    set: list[str] = Field(default_factory=list, description="Overrides NAME=VALUE, as the command's --set.")
    parameter_set: str | None = Field(None, description="A rule-parameter set of the domain database.")


def _check_finite(drawing: LineDrawing) -> None:
    """S100 naming the first line with a coordinate that is not a finite number (JSON may carry NaN)."""
    coords = np.array([(ln.x1, ln.y1, ln.x2, ln.y2) for ln in drawing.lines], dtype=np.float64).reshape(-1, 4)
    bad = np.argwhere(~np.isfinite(coords))
    if len(bad):
        row, col = bad[0]
        field = f"body.drawing.lines.{row}.{('x1', 'y1', 'x2', 'y2')[col]}"
        message = f"line id {drawing.lines[row].id}: coordinate {coords[row, col]} is not a finite number"
        raise ServiceError.at_field(422, "S100", message, field)


def run_engine(engine: Engine, drawing: LineDrawing, scene: SceneContext | None,
               overrides: dict[str, object], fields: dict[str, str]) -> EnhancementResult:
    """``engine.enhance`` with its errors as answers; ``fields[name]`` is where override ``name`` came from."""
    with engine_errors(_override_places(overrides, fields), "body.drawing"):
        return engine.enhance(drawing, scene=scene, parameters=overrides or None)


def _judged(lease: Lease, drawing: LineDrawing, scene: SceneContext | None, overrides: dict[str, object],
            fields: dict[str, str]) -> str:
    """The answer's JSON, made where the engine ran: pickling the result's hundreds of records back to the
    HTTP process would cost more than writing their JSON once."""
    return answer_json(run_engine(lease.engine, drawing, scene, overrides, fields), lease.version)


def _override_places(overrides: dict[str, object], fields: dict[str, str]) -> dict[tuple[str, int], str]:
    """Where the engine's diagnostics put each override -> its request field.

    An API value is at ("parameters", its position); a ``--set`` one carries its own location.
    """
    places = {}
    for position, (name, value) in enumerate(overrides.items(), start=1):
        where = value[1] if isinstance(value, tuple) else None
        places[(where.file, where.line) if where is not None else ("parameters", position)] = fields[name]
    return places


def _overrides(db_path: Path | None, parameter_set: str | None, rules: str, named: dict[str, object],
               fields: dict[str, str], set_field: str) -> tuple[dict[str, object], dict[str, str]]:
    """The rule-parameter set's values, then the request's own (which win), and the request field of each."""
    merged: dict[str, object] = {}
    where: dict[str, str] = {}
    if parameter_set:
        for name, value in parameter_set_overrides(db_path, parameter_set, rules, field=set_field).items():
            merged[name], where[name] = value, f"{set_field}.{name}"
    for name, value in named.items():
        merged[name], where[name] = value, fields[name]
    return merged, where


@router.post("", response_model=EnhancementResult, responses=_ERRORS, openapi_extra=json_body_doc(EnhanceRequest))
async def enhance(
    request: Request,
    head: Annotated[EnhanceRequestHead, Depends(json_body(EnhanceRequestHead))],
    catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
    db_path: Annotated[Path | None, Depends(get_database_path)],
) -> EnhancementResult:
    """Judge the lines of a drawing: the enhanced drawing and the explanation of every decision.

    Overrides come from ``parameter_set`` (the domain database), then ``parameters``; an unknown or
    ill-typed one is a 422 naming its field, with the rule language's E600 diagnostic. The answer
    names the rule base version it ran on (header X-Rule-Base-Version, field rule_base_activation).
    """
    lease = catalogue.lease(head.rules, field="body.rules", kind="lines", where="/enhance")
    named = dict(head.parameters)
    overrides, fields = _overrides(db_path, head.parameter_set, head.rules, named,
                                   {n: f"body.parameters.{n}" for n in named}, "body.parameter_set")
    text = await run_limited(request, _judged_body, lease, await request.body(), limits_of(request).max_lines,
                             overrides, fields)
    return answer(text, lease.version)


def _judged_body(lease: Lease, raw: bytes, max_lines: int, overrides: dict[str, object],
                 fields: dict[str, str]) -> str:
    """The answer's JSON for the request body ``raw``, whose drawing and scene are read here."""
    try:
        body = EnhanceRequest.model_validate_json(raw)
    except ValidationError as exc:
        raise invalid_body(exc) from None
    check_line_count(len(body.drawing.lines), max_lines, "body.drawing.lines")
    _check_finite(body.drawing)
    return _judged(lease, body.drawing, body.scene, overrides, fields)


def query_overrides(items: list[str]) -> dict[str, object]:
    """``set=NAME=VALUE`` items parsed as the command's ``--set`` (located by position)."""
    try:
        return dict(parse_overrides(items))
    except RuleBaseError as exc:
        raise rule_base_error(exc, set_places(len(items))) from None


def _scene_field(image: ImageUpload) -> SceneContext | None:
    """The multipart field ``scene`` (a SceneContext as JSON), when sent."""
    text = image.fields.get("scene")
    if text is None:
        return None
    try:
        return SceneContext.model_validate_json(text)
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(["body.scene", *map(str, first["loc"])])
        raise ServiceError.at_field(422, "S100", f"{field}: {first['msg']}", field) from None


def _survey_and_judge(lease: Lease, image: ImageUpload, options: EnhanceImageOptions, scene: SceneContext | None,
                      overrides: dict[str, object], fields: dict[str, str]) -> str:
    drawing = survey_bytes(image.data, image.name, options).to_drawing()
    scene = scene or SceneContext(width=drawing.width, height=drawing.height)  # as Engine.enhance_image
    return _judged(lease, drawing, scene, overrides, fields)


_SCENE_DOC = "Optional: what is known of the scene, a SceneContext as JSON (default: the image size)."


@router.post("/image", response_model=EnhancementResult, responses=IMAGE_ERRORS,
             openapi_extra=image_body(scene=_SCENE_DOC))
async def enhance_image(
    request: Request,
    options: Annotated[EnhanceImageOptions, Query()],
    catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
    db_path: Annotated[Path | None, Depends(get_database_path)],
) -> EnhancementResult:
    """Detect the lines of an image (as ``POST /detect``), then judge them (as ``POST /enhance``).

    A multipart upload may carry a ``scene`` field besides ``file``; overrides are ``set=NAME=VALUE``.
    """
    lease = catalogue.lease(options.rules, field="query.rules", kind="lines", where="/enhance/image")
    named = query_overrides(options.set)
    fields = {name: f"query.set.{where.line - 1}" for name, (_, where) in named.items()}
    merged, fields = _overrides(db_path, options.parameter_set, options.rules, named, fields, "query.parameter_set")
    image = await read_image(request, options.filename, text_fields=("scene",))
    scene = _scene_field(image)  # a bad scene is refused before the image is surveyed
    text = await run_limited(request, _survey_and_judge, lease, image, options, scene, merged, fields)
    return answer(text, lease.version)
