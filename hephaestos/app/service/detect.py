"""``POST /detect``: an image in, its line drawing out (seed 000, 6.4-6.7), as ``hephaestos detect``."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query, Request
from hephaestos.app.service.images import image_body, read_image, survey_bytes
from hephaestos.app.service.limits import run_limited
from hephaestos.app.service.schemas import DetectOptions, ErrorResponse
from hephaestos.models import LineDrawing

__all__ = ["router", "IMAGE_ERRORS"]

router = APIRouter(tags=["detect"])

#: Error answers of the routes that take an image.
IMAGE_ERRORS = {
    404: {"model": ErrorResponse, "description": "Unknown rule base or rule-parameter set."},
    413: {"model": ErrorResponse, "description": "Body too large."},
    422: {"model": ErrorResponse,
          "description": "Unreadable or refused image (with the measured numbers), bad option."},
}


@router.post("/detect", response_model=LineDrawing, responses=IMAGE_ERRORS, openapi_extra=image_body())
async def detect(request: Request, options: Annotated[DetectOptions, Query()]) -> LineDrawing:
    """Detect the straight lines of an image; the drawing's provenance says how (detector, preprocessing, digest).

    An image too dark, too bright or too flat is refused (422) with the mean grey and grey range measured;
    ``no_check=true`` surveys it anyway.
    """
    image = await read_image(request, options.filename)
    return await run_limited(request, _drawing_of, image.data, image.name, options)


def _drawing_of(data: bytes, name: str, options: DetectOptions) -> LineDrawing:
    """The drawing alone goes back from an engine process: not the image it was found in."""
    return survey_bytes(data, name, options).to_drawing()
