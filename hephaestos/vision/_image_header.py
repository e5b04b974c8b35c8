"""The size an image file declares, read from its header before any pixel is decoded.

A decoder allocates what the header declares: a 388 kB PNG that declares
20000 x 20000 pixels costs gigabytes before anything can refuse it. So the
width and height of the formats the survey reads (:data:`FORMATS`) are read
here with :mod:`struct`, from the first bytes of the file, and checked against
a pixel limit first. The layouts are those of the format specifications: PNG
IHDR (ISO/IEC 15948, 11.2.2), JPEG SOFn (ITU-T T.81, B.2.2), TIFF IFD tags 256
and 257 (TIFF 6.0, section 2; BigTIFF), BMP BITMAPINFOHEADER and
BITMAPCOREHEADER, and the Netpbm headers (P1-P7).

Examples
--------
>>> import struct, zlib
>>> ihdr = struct.pack(">IIBBBBB", 20000, 20000, 8, 0, 0, 0, 0)
>>> png = b"\\x89PNG\\r\\n\\x1a\\n" + struct.pack(">I", 13) + b"IHDR" + ihdr + b"\\0" * 4
>>> declared_size(png)
('PNG', 20000, 20000)
>>> declared_size(b"P5\\n# a comment\\n640 480\\n255\\n")
('PNM', 640, 480)
"""

from __future__ import annotations

import re
import struct

__all__ = ["FORMATS", "HeaderError", "declared_size"]

#: The formats whose size is read here (the survey's image suffixes: formats.suffixes).
FORMATS = ("PNG", "JPEG", "TIFF", "BMP", "PNM")

_PNG = b"\x89PNG\r\n\x1a\n"
# JPEG start-of-frame markers: every SOFn but DHT (C4), JPG (C8) and DAC (CC).
_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
# Markers without a length: TEM, RSTn, SOI, EOI.
_STANDALONE = frozenset({0x01, *range(0xD0, 0xDA)})
_PNM_TOKEN = re.compile(rb"(?:\s|#[^\n]*(?:\n|\Z))*([^\s#]+)")


class HeaderError(ValueError):
    """A header of a known format that cannot be read (truncated, or no size in it)."""


def declared_size(data: bytes) -> tuple[str, int, int] | None:
    """The format and the (width, height) that ``data`` declares, or None for another format.

    Parameters
    ----------
    data : bytes
        The file, or at least its header.

    Returns
    -------
    (format, width, height) or None
        ``format`` is one of :data:`FORMATS`.

    Raises
    ------
    HeaderError
        A file of one of :data:`FORMATS` whose header is truncated or gives no size.
    """
    try:
        if data.startswith(_PNG):
            return _png(data)
        if data.startswith(b"\xff\xd8"):
            return _jpeg(data)
        if data[:4] in (b"II*\0", b"MM\0*", b"II+\0", b"MM\0+"):
            return _tiff(data)
        if data.startswith(b"BM"):
            return _bmp(data)
        if len(data) >= 2 and data[:1] == b"P" and data[1:2] in b"1234567":
            return _pnm(data)
    except HeaderError:
        raise
    except (struct.error, IndexError):
        raise HeaderError("the header is truncated") from None
    except ValueError:  # a PNM size of thousands of digits
        raise HeaderError("the header gives no usable size") from None
    return None


def _png(data: bytes) -> tuple[str, int, int]:
    length, kind = struct.unpack_from(">I4s", data, 8)
    if kind != b"IHDR" or length < 8:
        raise HeaderError("a PNG file must start with its IHDR chunk")
    width, height = struct.unpack_from(">II", data, 16)
    return "PNG", width, height


def _jpeg(data: bytes) -> tuple[str, int, int]:
    position = 2
    while True:
        # Markers may be padded with 0xFF fill bytes.
        while data[position] == 0xFF and data[position + 1] == 0xFF:
            position += 1
        if data[position] != 0xFF:
            raise HeaderError("a JPEG segment does not start with a marker")
        marker = data[position + 1]
        if marker in _STANDALONE:
            position += 2
            continue
        if marker in (0xD9, 0xDA):  # end of image, or start of scan before any frame header
            raise HeaderError("no frame header (SOF) before the image data")
        (length,) = struct.unpack_from(">H", data, position + 2)
        if marker in _SOF:
            height, width = struct.unpack_from(">HH", data, position + 5)
            if height == 0:  # given later by a DNL marker, after the data
                raise HeaderError("the frame header gives no height (DNL)")
            return "JPEG", width, height
        if length < 2:
            raise HeaderError("a JPEG segment length below 2")
        position += 2 + length


def _tiff(data: bytes) -> tuple[str, int, int]:
    order = "<" if data[:2] == b"II" else ">"
    big = data[2:4] in (b"+\0", b"\0+")
    if big:
        (offset,) = struct.unpack_from(order + "Q", data, 8)
        (count,) = struct.unpack_from(order + "Q", data, offset)
        entry, start, value_at = 20, offset + 8, 12
    else:
        (offset,) = struct.unpack_from(order + "I", data, 4)
        (count,) = struct.unpack_from(order + "H", data, offset)
        entry, start, value_at = 12, offset + 2, 8
    size: dict[int, int] = {}
    for k in range(min(count, 4096)):
        at = start + k * entry
        tag, kind = struct.unpack_from(order + "HH", data, at)
        if tag in (256, 257):
            code = {3: "H", 4: "I", 16: "Q"}.get(kind)
            if code is None:
                raise HeaderError(f"TIFF tag {tag} of type {kind}: expected SHORT, LONG or LONG8")
            (size[tag],) = struct.unpack_from(order + code, data, at + value_at)
    if 256 not in size or 257 not in size:
        raise HeaderError("the first image directory gives no ImageWidth and ImageLength")
    return "TIFF", size[256], size[257]


def _bmp(data: bytes) -> tuple[str, int, int]:
    (header,) = struct.unpack_from("<I", data, 14)
    if header == 12:  # BITMAPCOREHEADER
        width, height = struct.unpack_from("<HH", data, 18)
    else:
        width, height = struct.unpack_from("<ii", data, 18)
    return "BMP", abs(width), abs(height)  # a negative height is a top-down bitmap


def _pnm(data: bytes) -> tuple[str, int, int]:
    if data[1:2] == b"7":  # PAM: WIDTH and HEIGHT lines before ENDHDR
        head = data[: data.find(b"ENDHDR")] if b"ENDHDR" in data[:4096] else data[:4096]
        found = {k: re.search(rb"(?m)^" + k + rb"\s+(\d+)", head) for k in (b"WIDTH", b"HEIGHT")}
        if not all(found.values()):
            raise HeaderError("a PAM header without WIDTH and HEIGHT")
        return "PNM", int(found[b"WIDTH"][1]), int(found[b"HEIGHT"][1])
    tokens, position = [], 2
    for _ in range(2):
        match = _PNM_TOKEN.match(data, position)
        if not match or not match[1].isdigit():
            raise HeaderError("a PNM header without width and height")
        tokens.append(int(match[1]))
        position = match.end()
    return "PNM", tokens[0], tokens[1]
