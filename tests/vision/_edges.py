"""Small analytic test scenes for the detector tests: blurred step edges with noise."""

from __future__ import annotations

import math

import cv2
import numpy as np

_erf = np.vectorize(math.erf, otypes=[np.float64])


def step_edge(
    direction: float,
    contrast: float,
    *,
    size: int = 128,
    noise: float = 4.0,
    blur: float = 1.2,
    seed: int = 0,
    base: float = 100.0,
) -> np.ndarray:
    """A straight step edge through the image centre, as the preprocessor would hand it over.

    The edge runs along ``direction`` (degrees from +x toward +y); the side at
    positive signed distance ``-(x - c) sin t + (y - c) cos t`` is brighter by
    ``contrast``. The step is blurred analytically (Gaussian of ``blur`` px),
    Gaussian noise of sigma ``noise`` is added with a fixed seed, and the
    result is smoothed by a 7x7 Gaussian (seed 000, 6.4), float32.
    """
    y, x = np.mgrid[:size, :size].astype(np.float64)
    t = math.radians(direction)
    c = (size - 1) / 2.0
    distance = -(x - c) * math.sin(t) + (y - c) * math.cos(t)
    image = base + contrast * 0.5 * (1.0 + _erf(distance / (blur * math.sqrt(2.0))))
    image += np.random.default_rng(seed).normal(0.0, noise, image.shape)
    return cv2.GaussianBlur(image.astype(np.float32), (7, 7), 0)


def edge_segment(direction: float, size: int = 128) -> np.ndarray:
    """Ground truth of `step_edge`: the edge clipped to the image, ``x1, y1, x2, y2``."""
    t = math.radians(direction)
    c = (size - 1) / 2.0
    d = np.array([math.cos(t), math.sin(t)])
    # Largest s with centre + s d inside [0, size - 1]^2.
    with np.errstate(divide="ignore"):
        reach = np.min(np.where(np.abs(d) > 1e-12, c / np.abs(d), np.inf))
    return np.array([c - reach * d[0], c - reach * d[1], c + reach * d[0], c + reach * d[1]])


def matches(line: np.ndarray, truth: np.ndarray, *, distance: float = 2.0, angle: float = 7.5) -> float:
    """Fraction of ``truth`` covered by ``line`` within ``distance`` px and ``angle`` degrees."""
    t0, t1 = truth[:2], truth[2:]
    length = float(np.hypot(*(t1 - t0)))
    u = (t1 - t0) / length
    l0, l1 = line[:2], line[2:]
    lu = (l1 - l0) / max(float(np.hypot(*(l1 - l0))), 1e-12)
    turn = math.degrees(math.acos(min(abs(float(u @ lu)), 1.0)))
    normal = np.array([-u[1], u[0]])
    if turn > angle or max(abs(float((l0 - t0) @ normal)), abs(float((l1 - t0) @ normal))) > distance:
        return 0.0
    a, b = sorted([float((l0 - t0) @ u), float((l1 - t0) @ u)])
    return max(0.0, min(b, length) - max(a, 0.0)) / length


def two_steps(direction: float, gap: float, weak: float, strong: float, *, seed: int = 0, size: int = 128) -> np.ndarray:
    """Two parallel step edges of one polarity ``gap`` px apart through the centre (like `step_edge`).

    The edges lie at signed distance ``-gap / 2`` (contrast ``weak``) and
    ``+gap / 2`` (contrast ``strong``) from the centre line along
    ``direction``; blur 1.2 px, noise 4, then the 7x7 Gaussian.
    """
    y, x = np.mgrid[:size, :size].astype(np.float64)
    t = math.radians(direction)
    c = (size - 1) / 2.0
    distance = -(x - c) * math.sin(t) + (y - c) * math.cos(t)
    scale = 1.2 * math.sqrt(2.0)
    image = 100.0 + weak * 0.5 * (1.0 + _erf((distance + gap / 2) / scale))
    image += strong * 0.5 * (1.0 + _erf((distance - gap / 2) / scale))
    image += np.random.default_rng(seed).normal(0.0, 4.0, image.shape)
    return cv2.GaussianBlur(image.astype(np.float32), (7, 7), 0)


def two_steps_truth(direction: float, gap: float, size: int = 128) -> np.ndarray:
    """The two edges of `two_steps` (weak first), each 120 px long about the centre, (2, 4)."""
    t = math.radians(direction)
    c = (size - 1) / 2.0
    along = 60.0 * np.array([math.cos(t), math.sin(t)])
    normal = np.array([-math.sin(t), math.cos(t)])
    rows = [np.r_[c + s * gap / 2 * normal - along, c + s * gap / 2 * normal + along] for s in (-1.0, 1.0)]
    return np.array(rows)
