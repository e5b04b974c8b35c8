"""``POST /hypotheses`` and ``POST /hypotheses/image``: seam and pothole hypotheses (issue 4, item 6).

The same as ``hephaestos hypotheses`` and :mod:`hephaestos.surveys.seams`: the
workpiece, camera, pose and lighting are looked up in the service's domain
database, the drawing (or the image's detected lines) is enhanced with a line
rule base and judged by a hypothesis rule base of the catalogue; the answer is
the :class:`~hephaestos.surveys.seams.SurveyResult`. With ``potholes=true`` an
image is searched for the pothole model instead (seed 001).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from hephaestos.app.service.catalogue import Lease, RuleCatalogue
from hephaestos.app.service.deps import (
    get_catalogue, get_database_path, json_body, json_body_doc, open_database, without_path,
)
from hephaestos.app.service.detect import IMAGE_ERRORS
from hephaestos.app.service.enhance import query_overrides
from hephaestos.app.service.errors import ServiceError, engine_errors, set_places
from hephaestos.app.service.images import ImageUpload, image_body, read_image, survey_bytes, upload_path
from hephaestos.app.service.limits import check_line_count, limits_of, run_limited
from hephaestos.app.service.live_rules import VERSION_HEADER, stamp
from hephaestos.app.service.schemas import DetectOptions, ErrorResponse
from hephaestos.surveys import PotholeSurvey, SEAM_DETECTOR_OPTIONS, SeamSurvey, SurveyResult
from hephaestos.models import LineDrawing

__all__ = ["router", "HypothesesRequest", "HypothesesImageOptions"]

router = APIRouter(prefix="/hypotheses", tags=["hypotheses"])

_ERRORS = {
    404: {"model": ErrorResponse, "description": "Unknown rule base, or a record the domain database lacks."},
    422: {"model": ErrorResponse, "description": "Bad drawing or override, no domain database: every diagnostic."},
}


class _Scene(BaseModel):
    workpiece: str | None = Field(None, description="Workpiece code in the domain database (seam surveys).")
    camera: str = Field(..., description="Camera name in the domain database.")
    pose: str | None = Field(None, description="Camera pose name (default: the database's only pose).")
    lighting: str | None = Field(None, description="Lighting condition name.")
    rules: str | None = Field(None, description="Hypothesis rule base (GET /rules); default seams, or potholes.")
    enhance_rules: str | None = Field(
        "default", description="Line rule base run first on the lines (seam surveys); 'none': the lines as given."
    )


class HypothesesRequest(_Scene):
    """Body of ``POST /hypotheses``: a drawing of a workpiece and where it was seen from."""

    drawing: LineDrawing
    workpiece: str = Field(..., description="Workpiece code in the domain database.")
    parameters: dict[str, Any] = Field(default_factory=dict, description="Overrides of the hypothesis rule base.")


class HypothesesImageOptions(DetectOptions, _Scene):
    """Query of ``POST /hypotheses/image``: the detector's options, the scene and the rule bases."""

    potholes: bool = Field(False, description="Look for the pothole model (seed 001) instead of seams.")
    pothole_model: str = Field("pothole-2ft", description="Pothole model name.")
    set: list[str] = Field(default_factory=list, description="Overrides NAME=VALUE of the hypothesis rule base.")


def _lookup(call, field: str, db):
    """``call()``, with a record the database ``db`` lacks as 404 S105 naming ``field``."""
    from hephaestos.domain_db import RecordNotFound

    try:
        return call()
    except RecordNotFound as exc:
        raise ServiceError.at_field(404, "S105", without_path(str(exc.args[0]), db.path), field) from None
    except ValueError as exc:  # no single pose
        message = without_path(str(exc), db.path)
        raise ServiceError.at_field(422, "S100", message, field.rsplit(".", 1)[0] + ".pose") from None


def _leases(catalogue: RuleCatalogue, scene: _Scene, where: str, default: str):
    """The leases of the hypothesis rule base (of kind ``default``) and of the line rule base run first."""
    route = "/hypotheses" + ("/image" if where == "query" else "")
    rules = catalogue.lease(scene.rules or default, field=f"{where}.rules", kind=default, where=route)
    enhance = None
    if default == "seams" and scene.enhance_rules not in (None, "none"):
        enhance = catalogue.lease(scene.enhance_rules, field=f"{where}.enhance_rules", kind="lines",
                                  where=f"{route} (enhance_rules)")
    return rules, enhance


def _response(result: SurveyResult, rules, enhance) -> JSONResponse:
    """The result, each enhancement naming the rule base version it ran on (and the header naming both)."""
    result = result.model_copy(update={
        "result": stamp(result.result, rules.version), "guided_result": stamp(result.guided_result, rules.version),
        "enhancement": stamp(result.enhancement, enhance.version) if enhance is not None else result.enhancement})
    labels = ", ".join(lease.version.label for lease in (rules, enhance) if lease is not None)
    # PotResult's field is is_present in JSON, as seed 001 names it
    return JSONResponse(result.model_dump(mode="json", by_alias=True), headers={VERSION_HEADER: labels})


@router.post("", response_model=SurveyResult, responses=_ERRORS, openapi_extra=json_body_doc(HypothesesRequest))
async def hypotheses(
    request: Request,
    body: Annotated[HypothesesRequest, Depends(json_body(HypothesesRequest))],
    catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
    db_path: Annotated[Path | None, Depends(get_database_path)],
):
    """The seam hypotheses of a drawing of a workpiece seen by a camera from a pose (rules/seams.yaml)."""
    rules, enhance = _leases(catalogue, body, "body", "seams")
    check_line_count(len(body.drawing.lines), limits_of(request).max_lines, "body.drawing.lines")
    result = await run_limited(request, _survey_drawing, body, db_path, rules, enhance)
    return _response(result, rules, enhance)


def _survey_drawing(body: HypothesesRequest, db_path: Path | None, rules: Lease, enhance: Lease | None) -> SurveyResult:
    with open_database(db_path, "body.workpiece") as db:
        survey = _lookup(lambda: SeamSurvey.from_db(db, body.workpiece, body.camera, body.pose, body.lighting),
                         "body.workpiece", db)
    places = {("parameters", i): f"body.parameters.{name}" for i, name in enumerate(body.parameters, start=1)}
    with engine_errors(places, "body"):
        return survey.run(body.drawing, rules=rules.engine, enhance_rules=enhance.engine if enhance else None,
                          parameters=body.parameters or None)


def _grey(image: ImageUpload):
    """The grey image of an upload (for the pothole survey), S200 when it cannot be read."""
    from hephaestos.vision.imageio import ImageError, load_image

    with upload_path(image.data, image.name) as path:
        try:
            return load_image(path)
        except ImageError as exc:
            raise ServiceError.at_field(422, "S200", str(exc).replace(str(path), image.name), "body") from None


def _survey_image(image: ImageUpload, options: HypothesesImageOptions, db_path: Path | None, rules: Lease,
                  enhance: Lease | None, overrides) -> SurveyResult:
    where = "query.camera"
    with open_database(db_path, where) as db:
        if options.potholes:
            survey = _lookup(lambda: PotholeSurvey.from_db(db, options.camera, options.pose, options.pothole_model),
                             where, db)
        else:
            if options.workpiece is None:
                raise ServiceError.at_field(422, "S100", "a seam survey needs a workpiece (or potholes=true)",
                                            "query.workpiece")
            survey = _lookup(lambda: SeamSurvey.from_db(db, options.workpiece, options.camera, options.pose,
                                                    options.lighting), "query.workpiece", db)
    places = set_places(len(options.set))
    if options.potholes:
        grey = _grey(image)
        with engine_errors(places, "body"):
            return survey.run(grey, rules=rules.engine, parameters=overrides or None)
    # SeamSurvey.detect: through a camera with lens distortion the image is undistorted first, as in the library.
    detected = survey_bytes(image.data, image.name, options, defaults=SEAM_DETECTOR_OPTIONS, detect=survey.detect)
    with engine_errors(places, "body"):  # the image too: guided verification measures it, as the library does
        return survey.run(detected.to_drawing(), rules=rules.engine, enhance_rules=enhance.engine if enhance else None,
                                 parameters=overrides or None, image=detected.image)


@router.post("/image", response_model=SurveyResult, responses={**IMAGE_ERRORS, **_ERRORS}, openapi_extra=image_body())
async def hypotheses_image(
    request: Request,
    options: Annotated[HypothesesImageOptions, Query()],
    catalogue: Annotated[RuleCatalogue, Depends(get_catalogue)],
    db_path: Annotated[Path | None, Depends(get_database_path)],
):
    """Detect the lines of an image and find the workpiece's seams, or (``potholes=true``) the pothole in view."""
    rules, enhance = _leases(catalogue, options, "query", "potholes" if options.potholes else "seams")
    overrides = query_overrides(options.set)
    image = await read_image(request, options.filename)
    result = await run_limited(request, _survey_image, image, options, db_path, rules, enhance, overrides)
    return _response(result, rules, enhance)
