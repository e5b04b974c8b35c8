"""Image gradient: the input of the sector image (seed 000, 6.5)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Gradient"]


@dataclass(frozen=True)
class Gradient:
    """Gradient images of one grey image, all of shape (H, W), float32.

    ``orientation`` is in degrees in [0, 360), measured from +x toward +y
    (image axes: x right, y down) and points toward the darker side, as in
    seed 000, figure 6.8. Pixels with zero gradient have ``magnitude == 0``.
    """

    gx: np.ndarray
    gy: np.ndarray
    magnitude: np.ndarray
    orientation: np.ndarray
