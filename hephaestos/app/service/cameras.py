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
from starlette.datastructures import UploadFile

from hephaestos.app.service.deps import get_database_path, open_database
from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.images import ImageUpload, check_pixels, upload_path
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

_BODY = {
    "requestBody": {
        "required": True,
        "description": "The chessboard images (PNG, JPEG, TIFF, PGM or BMP): one multipart field `file` per image.",
        "content": {
            "multipart/form-data": {
                "schema": {"type": "object", "required": ["file"], "properties": {
                    "file": {"type": "array", "items": {"type": "string", "format": "binary"},
                             "description": "The images, all of one size."}}}
            }
        },
    }
}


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


async def _read_uploads(request: Request) -> list[ImageUpload]:
    """The images of a multipart form, one field ``file`` each; S100 for another form or field, S200 if empty."""
    if not request.headers.get("content-type", "").startswith("multipart/form-data"):
        raise ServiceError.at_field(422, "S100", "send the images as a multipart form, one field 'file' per image",
                                    "body")
    form = await request.form()
    for key in form.keys():
        if key != "file":
            raise ServiceError.at_field(422, "S100", f"form field '{key}' is not read here; the field is 'file'",
                                        f"body.{key}")
    uploads = []
    for k, item in enumerate(form.getlist("file")):
        if not isinstance(item, UploadFile):
            raise ServiceError.at_field(422, "S100", "field 'file' must be a file upload, not text", f"body.file.{k}")
        upload = ImageUpload(await item.read(), item.filename or f"upload-{k}")
        if not upload.data:
            raise ServiceError.at_field(422, "S200", f"{upload.name}: the image is empty", f"body.file.{k}")
        check_pixels(request, upload, f"body.file.{k}")
        uploads.append(upload)
    if not uploads:
        raise ServiceError.at_field(422, "S100", "the form has no image: send each as a field 'file'", "body.file")
    return uploads


def _grey(upload: ImageUpload, index: int):
    from hephaestos.vision.imageio import ImageError, load_image

    with upload_path(upload.data, upload.name) as path:
        try:
            return load_image(path)
        except ImageError as exc:
            raise ServiceError.at_field(422, "S200", str(exc).replace(str(path), upload.name),
                                        f"body.file.{index}") from None


def _calibrate(uploads: list[ImageUpload], board: Chessboard, options: CalibrateOptions,
               db_path: Path | None) -> Camera:
    from hephaestos.surveys.calibration import CalibrationRefused, calibrate_camera

    with open_database(db_path, "query.name") as db:
        if not options.replace and options.name in {n for n, _ in db.names("cameras")}:
            raise ServiceError.at_field(409, "S106", f"{db.path.name}: already holds camera '{options.name}'; "
                                        "send replace=true to overwrite", "query.name")
        images = [(u.name, _grey(u, k)) for k, u in enumerate(uploads)]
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
    uploads = await _read_uploads(request)
    camera = await run_limited(request, _calibrate, uploads, board, options, db_path)
    return JSONResponse(camera.model_dump(mode="json"))
