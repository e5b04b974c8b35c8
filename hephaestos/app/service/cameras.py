"""``POST /cameras/calibrate``: chessboard images in, a calibrated camera record stored and returned (issue 13).

The same as ``hephaestos camera calibrate`` and
:func:`hephaestos.surveys.calibration.calibrate_camera`: the images are a
multipart upload, one form field ``file`` per image; the board, the
camera's name and the limits are query parameters. A calibration that is
kept is stored in the service's domain database and answered with the
record (its ``calibration`` is the report); a refused one stores nothing
and answers 422 ``S400`` with a diagnostic per image left out.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

from fastapi import APIRouter, Depends, Query, Request
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field

from hephaestos.app.service.deps import get_database_path, open_database
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.images import ImageUpload, image_files_body, read_image_uploads, upload_grey
from hephaestos.app.service.limits import run_limited
from hephaestos.app.service.schemas import Diagnostic, ErrorResponse
from hephaestos.domain_db.models import Camera, Chessboard

__all__ = ["router", "CalibrateOptions"]

router = APIRouter(prefix="/cameras", tags=["cameras"])

_ERRORS = {
    409: {"model": ErrorResponse, "description": "A camera of that name exists and replace was not asked (S106)."},
    413: {"model": ErrorResponse, "description": "Body too large."},
    422: {"model": ErrorResponse, "description": "Bad option or upload, unreadable image, no domain database, or "
                                                 "the calibration refused (S400: the reason, every image left out)."},
}

_BODY = image_files_body("The chessboard images", "The images, all of one size.")


class CalibrateOptions(BaseModel):
    """Query of ``POST /cameras/calibrate``: the board, the record to store, the limits."""

    model_config = ConfigDict(extra="forbid")

    name: str = Field(..., description="Name of the camera record to store.")
    board: str = Field(..., description="Squares across and down, COLSxROWS, e.g. 9x7 (inner corners 8 x 6).")
    square_mm: float = Field(..., gt=0, description="Side of a square (mm).")
    description: str = Field("", description="Description of the record (default: what it was calibrated from).")
    skew: bool = Field(False, description="Fit the skew K[0,1] too (default: held at 0).")
    max_rms_px: float | None = Field(None, gt=0, description="Refuse above this RMS reprojection error (default 0.5).")
    max_tilt_deg: float | None = Field(None, gt=0, le=90, description="Leave out boards tilted more (default 60).")
    min_images: int | None = Field(None, ge=3, description="Refuse with fewer usable boards (default 5).")
    replace: bool = Field(False, description="Overwrite a camera record of that name.")


def _calibrate(uploads: list[ImageUpload], board: Chessboard, options: CalibrateOptions,
               db_path: Path | None) -> Camera:
    from hephaestos.surveys.calibration import CalibrationRefused, calibrate_camera

    with open_database(db_path, "query.name") as db:
        if not options.replace and options.name in {n for n, _ in db.names("cameras")}:
            raise ServiceError.at_field(409, "S106", f"{db.path.name}: already holds camera '{options.name}'; "
                                        "send replace=true to overwrite", "query.name")
        images = [(u.name, upload_grey(u, k)) for k, u in enumerate(uploads)]
        limits = {k: v for k in ("max_rms_px", "max_tilt_deg", "min_images") if (v := getattr(options, k)) is not None}
        try:
            result = calibrate_camera(images, board, name=options.name, description=options.description,
                                      skew=options.skew, **limits)
        except CalibrationRefused as exc:
            index = {u.name: k for k, u in enumerate(uploads)}
            diagnostics = [Diagnostic(code="S400", message=str(exc).splitlines()[0], file="request", field="body")]
            diagnostics += [Diagnostic(code="S400", message=f"{r.name}: {r.reason}", file=r.name,
                                       field=f"body.file.{index[r.name]}") for r in exc.rejected]
            raise ServiceError(422, ErrorResponse(error="S400", message=str(exc).splitlines()[0],
                                                  diagnostics=diagnostics)) from None
        except ValueError as exc:  # images of different sizes, a name given twice, a bad record name
            raise ServiceError.at_field(422, "S100", str(exc), "body.file") from None
        db.put(result.camera)
    return result.camera


@router.post("/calibrate", response_model=Camera, responses=_ERRORS, openapi_extra=_BODY)
async def calibrate(
    request: Request,
    options: Annotated[CalibrateOptions, Query()],
    db_path: Annotated[Path | None, Depends(get_database_path)],
):
    """Calibrate a camera from chessboard images and store it in the domain database, with its report.

    Boards not found, or seen more obliquely than ``max_tilt_deg``, are left out (the report's
    ``rejected``). Too few usable boards, an RMS error above ``max_rms_px`` or undetermined focal
    lengths: 422 S400, nothing stored.
    """
    try:
        board = Chessboard.parse(options.board, options.square_mm)
    except ValueError as exc:
        raise ServiceError.at_field(422, "S100", str(exc), "query.board") from None
    uploads = await read_image_uploads(request)
    camera = await run_limited(request, _calibrate, uploads, board, options, db_path)
    return JSONResponse(camera.model_dump(mode="json"))
