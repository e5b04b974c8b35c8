"""PNG files, written whole or not at all: the one encoder every image output goes through."""

from __future__ import annotations

import os

import cv2
import numpy as np

from hephaestos.atomic import write_atomic

__all__ = ["encode_png", "write_png"]


def encode_png(image: np.ndarray, path: str | os.PathLike[str]) -> bytes:
    """The PNG bytes of ``image``; OSError naming ``path`` (the file they are for) when encoding fails."""
    ok, encoded = cv2.imencode(".png", image)
    if not ok:
        raise OSError(f"{os.fspath(path)}: PNG encoding failed")
    return encoded.tobytes()


def write_png(path: str | os.PathLike[str], image: np.ndarray) -> None:
    """Write ``image`` to ``path`` as PNG, whole or not at all (with the outputs of an open ``write_together``)."""
    write_atomic(path, encode_png(image, path))
