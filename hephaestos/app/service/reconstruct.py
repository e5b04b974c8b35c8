"""``POST /reconstruct``: the images of a sequence in, its lines and seams in 3-D out (issue 11).

The same as ``hephaestos reconstruct`` and
:func:`hephaestos.surveys.sequence.survey_sequence`: the images are a multipart
upload, one form field ``file`` per frame in the trajectory's order; the camera,
the trajectory and the optional workpiece are records of the service's domain
database, named in the query. The answer is the JSON the command writes
(:func:`hephaestos.surveys.sequence.lines3d_document`). The route only reads the
database: it is a read route (the token only when reads are protected).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from hephaestos.app.service.deps import get_database_path, open_database, without_path
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.images import ImageUpload, image_files_body, read_image_uploads, upload_grey
from hephaestos.app.service.limits import run_limited
from hephaestos.app.service.schemas import ErrorResponse

__all__ = ["router", "ReconstructOptions"]

router = APIRouter(tags=["reconstruct"])

_ERRORS = {
    404: {"model": ErrorResponse, "description": "No camera, trajectory or workpiece of that name (S105)."},
    413: {"model": ErrorResponse, "description": "Body too large."},
    422: {"model": ErrorResponse, "description": "Bad option or upload, an unreadable or refused image, no domain "
                                                 "database, or not one image per frame of the trajectory (S100)."},
}

_BODY = image_files_body("The frames, in the trajectory's order", "The images, one per frame of the trajectory.")


class ReconstructOptions(BaseModel):
    """Query of ``POST /reconstruct``: the records of the sequence and the tracker."""

    model_config = ConfigDict(extra="forbid")

    camera: str = Field(..., description="Camera record the images were taken with.")
    trajectory: str = Field(..., description="Trajectory record: the camera's pose for each image, in order.")
    workpiece: str | None = Field(None, description="Workpiece record whose seams the lines are matched to.")
    tracker: Literal["motion", "boxes"] = Field(
        "motion", description="Track predicted from the motion, or by the endpoint boxes of seed 002 (2.7).")


def _reconstruct(uploads: list[ImageUpload], options: ReconstructOptions, db_path: Path | None) -> dict[str, Any]:
    from hephaestos.domain_db import RecordNotFound
    from hephaestos.surveys.sequence import lines3d_document, survey_sequence
    from hephaestos.vision.preprocess import ImageRefused

    with open_database(db_path, "query.camera") as db:
        records = {}
        for field in ("camera", "trajectory", "workpiece"):
            name = getattr(options, field)
            if name is None:
                continue
            try:
                records[field] = getattr(db, field)(name)
            except RecordNotFound as exc:
                raise ServiceError.at_field(404, "S105", without_path(str(exc.args[0]), db.path),
                                            f"query.{field}") from None
    images = [upload_grey(u, k) for k, u in enumerate(uploads)]
    try:
        result = survey_sequence(images, records["camera"], records["trajectory"], workpiece=records.get("workpiece"),
                                 tracker=options.tracker)
    except ImageRefused as exc:
        raise ServiceError.refused(exc) from None
    except ValueError as exc:  # not one image per frame, images of another size than the camera's
        raise ServiceError.at_field(422, "S100", str(exc), "body.file") from None
    return lines3d_document(result)


@router.post("/reconstruct", responses=_ERRORS, openapi_extra=_BODY)
async def reconstruct(
    request: Request,
    options: Annotated[ReconstructOptions, Query()],
    db_path: Annotated[Path | None, Depends(get_database_path)],
):
    """Reconstruct the lines of a sequence (one image per frame of ``trajectory``) in 3-D, and measure the seams.

    The answer is what ``hephaestos reconstruct --out`` writes: ``lines`` (each reconstructed line,
    its endpoints in mm or none when it is nearly parallel to the motion), ``seams`` (with a
    ``workpiece``: each seam's measured endpoints, deviation and sigma in mm), ``frames`` and ``seconds``.
    """
    uploads = await read_image_uploads(request)
    document = await run_limited(request, _reconstruct, uploads, options, db_path)
    return JSONResponse(document)
