"""Images sent to the service: multipart uploads or raw bodies, surveyed as the ``detect`` command does.

The bytes are written to a file in a private temporary folder and read by
:func:`hephaestos.vision.pipeline.detect_image` exactly as a file named on the
command line would be (the same decoder, PNM reader, 16-bit scaling and
digest), so a drawing from the service equals the command's for the same
image and options; only the provenance's ``source`` is the upload's name.
"""

from __future__ import annotations

import re
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from starlette.datastructures import UploadFile
from starlette.requests import Request

from hephaestos.app.service.errors import ServiceError
from hephaestos.app.service.schemas import DetectOptions
from hephaestos.vision.pipeline import ImageDetection, detect_image

__all__ = [
    "MAX_BODY_BYTES", "too_large", "ImageUpload", "image_body", "read_body", "read_image", "survey_bytes",
    "survey_arguments", "upload_path", "check_pixels", "image_files_body", "read_image_uploads", "upload_grey",
]

#: Largest request body accepted (bytes): a 16-bit 4096 x 4096 image is 32 MiB uncompressed.
MAX_BODY_BYTES = 64 * 2**20

_BINARY = {"type": "string", "format": "binary"}


def image_body(**text_fields: str) -> dict:
    """The OpenAPI request body of an image route (it reads the body itself, to take either form).

    ``text_fields`` are further multipart fields, name -> description.
    """
    form = {"file": {**_BINARY, "description": "The image file."},
            **{k: {"type": "string", "description": d} for k, d in text_fields.items()}}
    return {
        "requestBody": {
            "required": True,
            "description": "The image: a multipart upload (field `file`), or the raw bytes of a PNG, JPEG, TIFF, "
                           "PGM or BMP file.",
            "content": {
                "multipart/form-data": {"schema": {"type": "object", "required": ["file"], "properties": form}},
                "application/octet-stream": {"schema": _BINARY},
                "image/png": {"schema": _BINARY},
            },
        }
    }


def image_files_body(what: str, each: str) -> dict:
    """The OpenAPI request body of a route that takes several images: one multipart field ``file`` each."""
    return {
        "requestBody": {
            "required": True,
            "description": f"{what} (PNG, JPEG, TIFF, PGM or BMP): one multipart field `file` per image.",
            "content": {
                "multipart/form-data": {
                    "schema": {"type": "object", "required": ["file"], "properties": {
                        "file": {"type": "array", "items": _BINARY, "description": each}}}
                }
            },
        }
    }


_UNSAFE = re.compile(r"[^A-Za-z0-9._-]+")


def too_large(size: int, limit: int = MAX_BODY_BYTES) -> ServiceError:
    """413 (S104) for a body of ``size`` bytes."""
    message = f"request body of {size} bytes is larger than the {limit} bytes accepted"
    return ServiceError.at_field(413, "S104", message, "body")


async def read_body(request: Request) -> bytes:
    """The raw body; 413 (S104) beyond the app's ``Limits.max_body_bytes``.

    The app's middleware (:class:`~hephaestos.app.service.limits.BodyLimit`) refuses a larger body
    before the route runs, declared or chunked; this is for an app without it.
    """
    from hephaestos.app.service.limits import limits_of

    data = await request.body()
    limit = limits_of(request).max_body_bytes
    if len(data) > limit:
        raise too_large(len(data), limit)
    return data


@dataclass(frozen=True)
class ImageUpload:
    """An image sent to the service: its bytes, its name, and the form's text fields (multipart only)."""

    data: bytes
    name: str
    fields: dict[str, str] = field(default_factory=dict)


async def _read_form(request: Request, text_fields: tuple[str, ...]):
    form = await request.form()
    known = ("file", *text_fields)
    for key in form.keys():
        if key not in known:
            message = f"form field '{key}' is not read here; the fields are {', '.join(map(repr, known))}"
            raise ServiceError.at_field(422, "S100", message, f"body.{key}")
    upload = form.get("file")
    if not isinstance(upload, UploadFile):
        raise ServiceError.at_field(422, "S100", "the form has no image: send it as the file field 'file'", "body.file")
    texts = {k: v for k in text_fields if isinstance(v := form.get(k), str)}
    return upload, texts


async def read_image(request: Request, filename: str | None = None, *,
                     text_fields: tuple[str, ...] = ()) -> ImageUpload:
    """The image: multipart field ``file`` (and the text fields named), else the raw body.

    Raises
    ------
    ServiceError
        S100 for a form without a file or with a field not read, S200 for an empty image,
        S104 for a body too large.
    """
    if request.headers.get("content-type", "").startswith("multipart/form-data"):
        upload, texts = await _read_form(request, text_fields)
        image = ImageUpload(await upload.read(), upload.filename or filename or "upload", texts)
    else:
        image = ImageUpload(await read_body(request), filename or "upload")
    if not image.data:
        raise ServiceError.at_field(422, "S200", f"{image.name}: the image is empty", "body")
    check_pixels(request, image, "body")
    return image


def check_pixels(request: Request, image: ImageUpload, field: str) -> None:
    """The upload's header read before anything is decoded: 413 (S203) when it declares more pixels than the
    service accepts (``Limits.max_pixels``), 422 (S200) when it is no image the survey reads."""
    from hephaestos.app.service.limits import limits_of
    from hephaestos.vision.imageio import ImageError, ImageTooLarge, check_image_size

    try:
        check_image_size(image.data, image.name, limits_of(request).max_pixels)
    except ImageTooLarge as exc:
        raise ServiceError.at_field(413, "S203", str(exc), field) from None
    except ImageError as exc:
        raise ServiceError.at_field(422, "S200", str(exc), field) from None


def survey_arguments(options: DetectOptions) -> dict:
    """Keyword arguments of ``detect_image`` for ``options``, mapped as the ``detect`` command maps its own."""
    detector = {"n_sectors": options.sectors, "min_region_pixels": options.min_pixels,
                "min_gradient": options.min_gradient, "rotation": options.rotation}
    preprocess = {"check": not options.no_check, **({"sigma": options.sigma} if options.sigma is not None else {})}
    return {"stretch": options.stretch, "filter": options.filter, "preprocess_options": preprocess,
            **{k: v for k, v in detector.items() if v is not None}}


#: Detector keyword -> query parameter, so that an option error names what the client sent.
_QUERY_NAMES = {"n_sectors": "sectors", "min_region_pixels": "min_pixels", "min_gradient": "min_gradient",
                "rotation": "rotation", "sigma": "sigma"}


def _option_error(message: str) -> ServiceError:
    """S202 for a detector option ``detect_image`` refused, in the query's names."""
    named = [q for keyword, q in _QUERY_NAMES.items() if re.search(rf"\b{keyword}\b", message)]
    for keyword, query in _QUERY_NAMES.items():
        message = re.sub(rf"\b{keyword}\b", query, message)
    return ServiceError.at_field(422, "S202", message, f"query.{named[0]}" if named else "query")


@contextmanager
def upload_path(data: bytes, name: str) -> Iterator[Path]:
    """``data`` in a temporary file named like the upload ``name`` (its unsafe characters replaced), removed after."""
    safe = _UNSAFE.sub("_", Path(name).name).lstrip(".") or "upload"
    with tempfile.TemporaryDirectory(prefix="hephaestos-upload-") as folder:
        path = Path(folder) / safe
        path.write_bytes(data)
        yield path


def survey_bytes(data: bytes, name: str, options: DetectOptions, defaults: dict | None = None,
                 detect=None) -> ImageDetection:
    """Detect the lines of the image in ``data`` (seed 000, 6.4-6.7, through ``detect_image``).

    ``defaults`` are detector keywords used where the query gives none (a seam
    survey detects with ``SEAM_DETECTOR_OPTIONS``, as the library and CLI do).
    ``detect(frames, options, name=...)`` replaces ``detect_image`` (a seam survey's
    ``SeamSurvey.detect``, which undistorts the image of a camera with lens distortion).

    Raises
    ------
    ServiceError
        S200 (unreadable image), S201 (refused, with the measured numbers), S202 (bad detector option).
    """
    from hephaestos.vision.imageio import ImageError
    from hephaestos.vision.preprocess import ImageRefused

    with upload_path(data, name) as path:
        try:
            arguments = {**(defaults or {}), **survey_arguments(options)}
            if detect is not None:
                return detect([path], arguments, name=name)
            return detect_image([path], source=name, **arguments)
        except ImageRefused as exc:
            raise ServiceError.refused(exc) from None
        except ImageError as exc:  # the message names the temporary file: name the upload instead
            raise ServiceError.at_field(422, "S200", str(exc).replace(str(path), name), "body") from None
        except ValueError as exc:
            raise _option_error(str(exc)) from None


async def read_image_uploads(request: Request) -> list[ImageUpload]:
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


def upload_grey(upload: ImageUpload, index: int):
    """The grey image of upload ``index`` (as ``load_image`` reads a file); S200 naming it when it is unreadable."""
    from hephaestos.vision.imageio import ImageError, load_image

    with upload_path(upload.data, upload.name) as path:
        try:
            return load_image(path)
        except ImageError as exc:
            raise ServiceError.at_field(422, "S200", str(exc).replace(str(path), upload.name),
                                        f"body.file.{index}") from None
