"""Image files: every file gives a grey image or ImageError naming it, within the pixel limit, never cv2.error."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np
from hypothesis import given

from hephaestos.vision.imageio import ImageError, load_image
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import near

_GREY = (np.random.default_rng(0).random((12, 9)) * 255).astype(np.uint8)
SEEDS = [cv2.imencode(ext, _GREY)[1].tobytes() for ext in (".png", ".jpg", ".tif", ".bmp", ".pgm")]
SEEDS += [cv2.imencode(".png", _GREY.astype(np.uint16) * 16)[1].tobytes(),
          cv2.imencode(".tif", np.dstack([_GREY] * 3))[1].tobytes(),
          b"P2\n3 2\n255\n1 2 3\n4 5 6\n", b"P3\n1 1\n255\n1 2 3\n", b"P1\n2 2\n0 1 1 0\n", b"P4\n8 1\n\xaa",
          b"P7\nWIDTH 2\nHEIGHT 1\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n\x01\x02"]
IMAGE_TOKENS = [b"\xff", b"\x00", b"\x00\x00", b"\xff\xff\xff\xff", b"\x7f\xff\xff\xff", b"99999", b"65535", b" ",
                b"\n", b"#", b"-1", b"\xff\xd8", b"\xff\xc0\x00\x11\x08", b"IHDR", b"II*\x00", b"BM"]
_FOLDER = Path(tempfile.mkdtemp(prefix="hephaestos-fuzz-images-"))
LIMIT = 4_000_000


@budget(2000, deadline_ms=2000)
@given(near(SEEDS, IMAGE_TOKENS, max_edits=6))
def test_images_load_or_name_the_file(data):
    COUNTS["image"] += 1
    path = _FOLDER / "fuzz.img"
    path.write_bytes(data)
    try:
        grey = load_image(path, max_pixels=LIMIT)
    except ImageError as err:
        assert str(path) in str(err)
        return
    assert grey.ndim == 2 and grey.dtype == np.float32 and grey.size <= LIMIT
