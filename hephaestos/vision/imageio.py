"""Image input: loading grey images, averaging frames, digests (seed 000, 6.4).

The survey works on grey values in 8-bit units (0..255) held as float32,
whatever the file stored: colour is converted to grey with the ITU-R BT.601
weights (OpenCV's ``cvtColor``); 16-bit images are scaled by 255/65535, and a
PGM/PPM by 255/maxval of its own header (so a 12-bit camera's file is not 16
times too dark). A 16-bit PNG or TIFF whose samples all lie below 4096 holds a
12-bit camera's data: it is scaled by 255/4095, and :func:`read_image` says so.
Thresholds stated in grey levels then mean the same for every camera. The
thesis grabs four frames of one scene and averages them to remove part of the
random noise; :func:`average_frames` does that for frames given as files or
arrays.

Before a file is decoded, the width and height its header declares are checked
against a pixel limit (:func:`max_pixels`: 100 megapixels, or
``$HEPHAESTOS_MAX_PIXELS``), so that a small file declaring a huge image is
refused before the decoder allocates it; only the formats whose headers are
read (PNG, JPEG, TIFF, BMP, PNM) are decoded.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from hephaestos.formats.suffixes import IMAGE_SUFFIXES, is_image_path
from hephaestos.vision._image_header import HeaderError, declared_size

__all__ = [
    "ImageError", "ImageTooLarge", "IMAGE_EXTENSIONS", "DEFAULT_MAX_PIXELS", "LoadedImage", "max_pixels", "check_image_size",
    "read_image", "load_image", "average_frames", "read_frames", "image_digest", "is_image_path",
]

#: Largest image decoded (pixels) unless ``$HEPHAESTOS_MAX_PIXELS`` or a ``max_pixels`` argument says otherwise.
DEFAULT_MAX_PIXELS = 100_000_000
#: 16-bit samples all below this are a 12-bit camera's.
_TWELVE_BIT = 4096
#: Bytes of a file in which its size is looked for first.
_HEAD = 1 << 20

#: File name extensions :func:`load_image` accepts (case-insensitive): the table of ``formats.suffixes``.
IMAGE_EXTENSIONS = IMAGE_SUFFIXES

# Scale from a file's integer range to 8-bit grey units.
_SCALE = {np.dtype(np.uint8): 1.0, np.dtype(np.uint16): 255.0 / 65535.0}


class ImageError(ValueError):
    """An image that cannot be read or used; the message names the file or frame."""


class ImageTooLarge(ImageError):
    """An image whose header declares more pixels than the limit (nothing was decoded)."""


@dataclass(frozen=True)
class LoadedImage:
    """An image file read as grey values in 8-bit units, and how its samples were scaled.

    Attributes
    ----------
    grey : (H, W) ndarray of float32
        Grey values in 0..255.
    note : str or None
        Said when the scaling is not the file's sample type's: a 12-bit camera's data in a
        16-bit file (scaled by 255/4095); None otherwise.
    """

    grey: np.ndarray
    note: str | None = None


def max_pixels() -> int:
    """The pixel limit of :func:`load_image`: ``$HEPHAESTOS_MAX_PIXELS`` when set, else :data:`DEFAULT_MAX_PIXELS`.

    Raises
    ------
    ImageError
        When the variable is set to something other than a positive integer.
    """
    text = os.environ.get("HEPHAESTOS_MAX_PIXELS", "").strip()
    if not text:
        return DEFAULT_MAX_PIXELS
    if not text.isdigit() or int(text) < 1:
        raise ImageError(f"HEPHAESTOS_MAX_PIXELS={text!r}: expected a positive whole number of pixels")
    return int(text)


def check_image_size(data: bytes | np.ndarray, name: str, limit: int | None = None) -> tuple[int, int]:
    """The (width, height) the header of image file ``data`` declares, checked against ``limit`` pixels.

    Parameters
    ----------
    data : bytes or (n,) ndarray of uint8
        The file (its first few kilobytes suffice but for JPEGs with long metadata).
    name : str
        Names the file in errors.
    limit : int, optional
        Most pixels accepted (default :func:`max_pixels`).

    Raises
    ------
    ImageError
        The format is not PNG, JPEG, TIFF, BMP or PNM; the header cannot be read; or it
        declares an empty image, or (ImageTooLarge) more than ``limit`` pixels. Nothing has
        been decoded.

    Examples
    --------
    >>> import struct
    >>> png = b"\\x89PNG\\r\\n\\x1a\\n" + struct.pack(">I4sII", 13, b"IHDR", 20000, 20000) + bytes(9)
    >>> check_image_size(png, "big.png")
    Traceback (most recent call last):
    ...
    hephaestos.vision.imageio.ImageTooLarge: big.png: the PNG header declares 20000x20000 pixels (400000000), ...
    """
    limit = max_pixels() if limit is None else limit
    try:
        found = declared_size(bytes(data[:_HEAD]))
    except HeaderError as exc:
        if len(data) <= _HEAD:
            raise ImageError(f"{name}: not a readable image ({exc})") from None
        try:  # a JPEG whose metadata come before its frame header
            found = declared_size(bytes(data))
        except HeaderError as again:
            raise ImageError(f"{name}: not a readable image ({again})") from None
    if found is None:
        raise ImageError(f"{name}: not a readable image (not a PNG, JPEG, TIFF, BMP or PNM file)")
    kind, width, height = found
    if width == 0 or height == 0:
        raise ImageError(f"{name}: not a readable image (the {kind} header declares {width}x{height} pixels)")
    if width * height > limit:
        raise ImageTooLarge(f"{name}: the {kind} header declares {width}x{height} pixels ({width * height}), more "
                         f"than the {limit} accepted (HEPHAESTOS_MAX_PIXELS)")
    return width, height


def load_image(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> np.ndarray:
    """Load an image file as grey values in 8-bit units.

    Parameters
    ----------
    path : path-like
        A PNG, JPEG, TIFF, PNM (PGM, PPM, ...) or BMP file, 8 or 16 bits per
        sample, grey, grey with alpha, colour or colour with alpha.
    max_pixels : int, optional
        Most pixels accepted, checked from the header before decoding
        (default :func:`max_pixels`: 100 megapixels, or ``$HEPHAESTOS_MAX_PIXELS``).

    Returns
    -------
    grey : (H, W) ndarray of float32
        Grey values in 0..255 (16-bit samples scaled by 255/65535, or by 255/4095
        when all are below 4096, a 12-bit camera's; colour converted with the
        BT.601 weights; alpha ignored).

    Raises
    ------
    ImageError
        When the file is missing, unreadable, corrupt, empty, larger than
        ``max_pixels``, of another format or of a sample type other than
        8/16-bit unsigned; the message names the file.

    References
    ----------
    seed 000, 6.4 (grabbing).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "g.png"
    >>> _ = cv2.imwrite(str(path), np.full((2, 3), 65535, np.uint16))
    >>> load_image(path)
    array([[255., 255., 255.],
           [255., 255., 255.]], dtype=float32)
    """
    return read_image(path, max_pixels=max_pixels).grey


def read_image(path: str | os.PathLike[str], *, max_pixels: int | None = None) -> LoadedImage:
    """:func:`load_image`, with a note of how the samples were scaled when it is not by their type.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "twelve.png"
    >>> _ = cv2.imwrite(str(path), np.array([[0, 4095]], np.uint16))
    >>> loaded = read_image(path)
    >>> loaded.grey.tolist(), loaded.note
    ([[0.0, 255.0]], '12-bit samples in a 16-bit file (all below 4096): scaled by 255/4095')
    """
    name = os.fspath(path)
    try:
        raw = np.fromfile(name, dtype=np.uint8)
    except FileNotFoundError:
        raise ImageError(f"{name}: no such image file") from None
    except IsADirectoryError:
        raise ImageError(f"{name}: is a folder, not an image file") from None
    except OSError as exc:
        raise ImageError(f"{name}: cannot read the image file: {exc.strerror or exc}") from None
    if raw.size == 0:
        raise ImageError(f"{name}: the image file is empty")
    check_image_size(raw, name, max_pixels)
    pnm = _read_pnm(raw, name)
    if pnm is not None:
        return LoadedImage(pnm)
    # imdecode (rather than imread) reads through numpy, so non-ASCII paths work
    # and a missing file is told apart from a corrupt one.
    try:
        image = cv2.imdecode(raw, cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH | cv2.IMREAD_ANYCOLOR)
    except cv2.error as exc:  # a decoder refusing what the header promised
        raise ImageError(f"{name}: not a readable image ({exc.err or 'the decoder failed'})") from None
    if image is None or image.size == 0:
        raise ImageError(f"{name}: not a readable image (corrupt, truncated or of an unknown format)")
    note = None
    if image.dtype == np.uint16 and int(image.max()) < _TWELVE_BIT:
        note = f"12-bit samples in a 16-bit file (all below {_TWELVE_BIT}): scaled by 255/{_TWELVE_BIT - 1}"
    return LoadedImage(_to_grey(image, name, 255.0 / (_TWELVE_BIT - 1) if note else None), note)


# A PNM header token, after whitespace and comments.
_PNM_TOKEN = re.compile(rb"(?:\s|#[^\n]*(?:\n|\Z))*([^\s#]+)")


def _read_pnm(raw: np.ndarray, name: str) -> np.ndarray | None:
    """Decode a PGM/PPM (P2, P3, P5, P6) ourselves, scaled by its own maxval.

    OpenCV scales ASCII files of maxval < 256 to 255 but returns the others
    unscaled, so a 12-bit camera's PGM (maxval 4095) would look 16 times too
    dark. Returns None for files that are no such PNM.
    """
    data = raw.tobytes()
    if len(data) < 2 or data[:1] != b"P" or data[1:2] not in (b"2", b"3", b"5", b"6"):
        return None
    tokens, position = [], 0
    for _ in range(4):
        match = _PNM_TOKEN.match(data, position)
        if not match or not (tokens == [] or match[1].isdigit()):
            raise ImageError(f"{name}: not a readable image (bad PNM header)")
        tokens.append(match[1])
        position = match.end()
    try:
        width, height, maxval = (int(t) for t in tokens[1:])
    except ValueError:  # thousands of digits
        raise ImageError(f"{name}: not a readable image (bad PNM header)") from None
    channels = 3 if data[1:2] in (b"3", b"6") else 1
    count = width * height * channels
    if not (0 < maxval < 65536) or count == 0:
        raise ImageError(f"{name}: not a readable image (PNM size {width}x{height}, maxval {maxval})")
    if data[1:2] in (b"5", b"6"):
        dtype = np.dtype(">u2") if maxval > 255 else np.dtype(np.uint8)
        body = data[position + 1 : position + 1 + count * dtype.itemsize]
        samples = np.frombuffer(body[: len(body) - len(body) % dtype.itemsize], dtype=dtype)
    else:
        try:
            samples = np.array(data[position:].split()[:count], dtype=np.int64) if position < len(data) else np.zeros(0)
        except (ValueError, OverflowError):
            raise ImageError(f"{name}: not a readable image (a PNM sample is not a whole number)") from None
    if samples.size < count:
        raise ImageError(f"{name}: not a readable image (PNM truncated: {samples.size} of {count} samples)")
    image = samples[:count].astype(np.float32).reshape((height, width, channels))
    if channels == 3:
        image = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)  # PNM stores red first
    grey = image.reshape(height, width)
    return grey * np.float32(255.0 / maxval)


def _to_grey(image: np.ndarray, name: str, scale: float | None = None) -> np.ndarray:
    """Convert a decoded image (H, W[, C]) to float32 grey in 8-bit units (``scale``: instead of its type's)."""
    scale = _SCALE.get(image.dtype) if scale is None else scale
    if scale is None:
        raise ImageError(f"{name}: samples of type {image.dtype} are not supported (8- or 16-bit unsigned only)")
    if image.ndim == 3:
        codes = {1: None, 3: cv2.COLOR_BGR2GRAY, 4: cv2.COLOR_BGRA2GRAY}
        if image.shape[2] not in codes:
            raise ImageError(f"{name}: {image.shape[2]} channels per pixel are not supported (1, 3 or 4)")
        code = codes[image.shape[2]]
        image = image[:, :, 0] if code is None else cv2.cvtColor(image, code)
    elif image.ndim != 2:
        raise ImageError(f"{name}: not a 2-D image (shape {image.shape})")
    grey = image.astype(np.float32)
    if scale != 1.0:
        grey *= np.float32(scale)
    return grey


def average_frames(
    frames: Sequence[np.ndarray | str | os.PathLike[str]], *, names: Sequence[str] | None = None,
    max_pixels: int | None = None,
) -> np.ndarray:
    """Average several frames of one scene to reduce random noise.

    Parameters
    ----------
    frames : sequence of (H, W) ndarray or path-like
        The frames, all of one size; paths are loaded with :func:`load_image`.
    names : sequence of str, optional
        Names of the frames for error messages (default: the paths, or
        ``frame <k>`` counted from 1 for arrays).
    max_pixels : int, optional
        Most pixels of a file (see :func:`load_image`).

    Returns
    -------
    grey : (H, W) ndarray of float32
        The mean of the frames (a single frame is returned as float32).

    Raises
    ------
    ImageError
        When there are no frames, a frame is not 2-D, or a frame's size
        differs from the first one's; the message names the frame.

    References
    ----------
    seed 000, 6.4: "four images are grabbed and the images are averaged".

    Examples
    --------
    >>> average_frames([np.zeros((2, 2)), np.full((2, 2), 3.0)])
    array([[1.5, 1.5],
           [1.5, 1.5]], dtype=float32)
    """
    return read_frames(frames, names=names, max_pixels=max_pixels).grey


# Sample types whose every value float32 holds exactly (so a single frame is its own mean, cast once).
_EXACT_IN_FLOAT32 = frozenset(map(np.dtype, (np.bool_, np.uint8, np.int8, np.uint16, np.int16, np.float16, np.float32)))


def read_frames(
    frames: Sequence[np.ndarray | str | os.PathLike[str]], *, names: Sequence[str] | None = None,
    max_pixels: int | None = None,
) -> LoadedImage:
    """:func:`average_frames`, with the note of :func:`read_image` of the first file that has one."""
    if len(frames) == 0:
        raise ImageError("no frames to average")
    if names is None:
        names = [os.fspath(f) if isinstance(f, (str, os.PathLike)) else f"frame {k}" for k, f in enumerate(frames, 1)]
    total: np.ndarray | None = None
    note = None
    for frame, name in zip(frames, names):
        if isinstance(frame, (str, os.PathLike)):
            loaded = read_image(frame, max_pixels=max_pixels)
            grey, note = loaded.grey, note or loaded.note
        else:
            grey = np.asarray(frame)
        if grey.ndim != 2:
            raise ImageError(f"{name}: a frame must be a 2-D grey image, got shape {grey.shape}")
        if len(frames) == 1 and grey.dtype in _EXACT_IN_FLOAT32:
            # The mean of one frame whose samples float32 holds exactly: the float64 sum and the division by 1
            # would give the same bits, at the cost of three passes over the image (docs/benchmarks.md).
            return LoadedImage(grey.astype(np.float32), note)
        if total is None:
            # float64 accumulator: many 16-bit frames would lose precision in float32.
            total = grey.astype(np.float64)
        elif grey.shape != total.shape:
            raise ImageError(
                f"{name}: frame size {grey.shape[1]}x{grey.shape[0]} differs from the first frame's "
                f"{total.shape[1]}x{total.shape[0]} ({names[0]}); frames of one scene must be the same size"
            )
        else:
            total += grey
    assert total is not None
    return LoadedImage((total / len(frames)).astype(np.float32), note)


def image_digest(grey: np.ndarray) -> str:
    """A stable content digest of an image's pixel data.

    The digest covers the shape, the sample type and the samples in row-major
    order, so equal pictures give equal digests and a transposed or retyped
    copy does not.

    Parameters
    ----------
    grey : ndarray
        The image (any shape and dtype).

    Returns
    -------
    str
        ``"sha256:<64 hex digits>"``.

    Examples
    --------
    >>> image_digest(np.zeros((2, 2), np.float32))[:7]
    'sha256:'
    """
    array = np.ascontiguousarray(grey)
    digest = hashlib.sha256()
    digest.update(f"{array.dtype.str}:{'x'.join(map(str, array.shape))}\n".encode())
    digest.update(array.data)
    return "sha256:" + digest.hexdigest()
