"""Synthetic ground-plane frames with exact truth: simulated potholes on grass, asphalt, sand or gravel (seed 001).

The obstacle course of seed 001 (1, 1.1): grass, pavement or sand, white or
yellow lane markers about 3 in wide, and simulated potholes, white circles
2 ft across, seen by a camera mounted at an incline. A frame is rendered
through a given 3 x 3 homography from the ground plane (world x, y in mm) to
ideal pixels, so that this module needs no camera model (the domain database
makes the homography: ``hephaestos.domain_db.conics.ground_homography``).

Rendering is by supersampling: every pixel is the mean of ``supersample^2``
sub-samples, each mapped back to the ground by the inverse homography. There
it reads

* the ground's albedo from a periodic texture tile laid on the ground (so the
  texture recedes in perspective): grass (dark, fine blades and patches),
  asphalt (darker, grain and bright aggregate specks), sand (bright, ripples
  and grain) or gravel (stones of about 2.5 cm, each of its own grey, rounded
  by shading, with dark gaps between them);
* white wherever it falls inside a pothole, a small white spot or a lane line
  (a ground segment of width ``lane_width_mm``): shapes are tested exactly in
  ground coordinates, so their edges are exact up to the sub-sample grid;
* the sky or a far treeline above the horizon (rays that never meet the
  ground);
* the light of each :class:`Shadow` it lies in: a convex polygon on the ground
  (a pole's or a tree trunk's band, the edge of the vehicle's shadow) that lets
  through a fraction of the light, with a soft edge (the penumbra) of a given
  width on the ground. Shadows darken the ground and the white alike, not the
  sky; where two overlap the darker one counts.

The albedo is then lit: a gain, a linear ramp of illumination across the
frame (the sun, a shadow, the camera's gain control) and an offset; blurred
a little (defocus) and given Gaussian sensor noise, rounded and clipped to
uint8.

The truth tells for each pothole whether it is fully in view (its whole rim
projects in front of the camera and inside the image) or partly, and where
its centre projects.

Examples
--------
>>> H = np.array([[0.5, 0.0, 128.0], [0.0, -0.5, 128.0], [0.0, 0.0, 1.0]])  # top-down, 2 mm per px
>>> img, truth = render_ground_frame(H, size=(256, 256), potholes=[(0.0, 0.0, 60.0)], seed=1)
>>> img.shape, img.dtype.name, truth.potholes[0].fully_in_view
((256, 256), 'uint8', True)
>>> int(img[128, 128]) > 200, int(img[10, 10]) < 150
(True, True)
"""

from __future__ import annotations

from typing import Literal, Sequence

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["GroundTruth", "Light", "PotholeTruth", "Shadow", "TEXTURES", "render_ground_frame"]

TEXTURES = ("grass", "asphalt", "sand", "gravel")
_TILE = 512  # texels a side of the periodic ground texture
_TEXEL_MM = 8.0  # ground size of one texel: a tile repeats every 4.1 m
_STRIP = 32  # output rows rendered at a time (bounds memory for large frames)
_RIM_SAMPLES = 360  # points on a pothole's rim tested for "fully in view"

# Texture statistics (albedo in grey levels at gain 1): mean, fine grain
# sigma and its scale (texels), coarse sigma and its scale.
_TEXTURE = {
    "grass": dict(mean=95.0, fine=16.0, fine_scale=0.8, coarse=12.0, coarse_scale=30.0),
    "asphalt": dict(mean=75.0, fine=10.0, fine_scale=0.6, coarse=6.0, coarse_scale=50.0),
    "sand": dict(mean=160.0, fine=6.0, fine_scale=0.8, coarse=6.0, coarse_scale=15.0),
    "gravel": dict(mean=110.0, fine=5.0, fine_scale=0.6, coarse=5.0, coarse_scale=40.0),
}
_STONE_TEXELS = 3.0  # mean spacing of gravel stones: 24 mm
_STONE_GREY = (115.0, 22.0)  # mean and sigma of a stone's own albedo
_GAP_GREY = 55.0  # the dark gaps between stones


class Light(BaseModel):
    """How a frame is lit: ``grey = gain (1 + ramp t) albedo + offset``, ``t`` in [-1/2, 1/2] across it."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    gain: float = Field(1.0, gt=0, description="Overall illumination (1 = the albedos as given).")
    ramp: float = Field(0.0, ge=0, lt=2, description="Relative change of the illumination across the frame.")
    ramp_angle: float = Field(0.0, description="Direction of the ramp (degrees, from +x toward +y).")
    offset: float = Field(0.0, description="Grey added everywhere (stray light, black level).")


class Shadow(BaseModel):
    """A shadow on the ground: a convex polygon (ground mm) that lets through ``light`` of the light.

    The edge is soft: across a band ``penumbra_mm`` wide centred on the
    polygon's outline the light changes linearly from ``light`` to 1. The
    distance to the outline is the largest of the distances to the lines of
    its sides, exact inside and along the sides, a little short outside the
    corners (which round them slightly).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    polygon: tuple[tuple[float, float], ...] = Field(..., min_length=3, description="Convex outline (mm), either turn.")
    light: float = Field(0.5, gt=0, lt=1, description="Fraction of the light inside the shadow.")
    penumbra_mm: float = Field(30.0, ge=0, description="Width of the soft edge on the ground (mm).")

    @classmethod
    def band(cls, start: tuple[float, float], end: tuple[float, float], width_mm: float, **kw) -> "Shadow":
        """The shadow of a pole or a trunk: a band ``width_mm`` wide along the ground segment ``start``-``end``.

        >>> Shadow.band((0.0, 0.0), (0.0, 1000.0), 200.0, light=0.4).polygon[0]
        (100.0, 0.0)
        """
        (ax, ay), (bx, by) = start, end
        n = np.array([by - ay, ax - bx], float)
        n *= 0.5 * width_mm / max(np.hypot(*n), 1e-12)
        corners = [(ax + n[0], ay + n[1]), (bx + n[0], by + n[1]), (bx - n[0], by - n[1]), (ax - n[0], ay - n[1])]
        return cls(polygon=tuple((float(x), float(y)) for x, y in corners), **kw)

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Signed distance (mm, negative inside) of ground points ``x, y`` to the outline."""
        p = np.asarray(self.polygon, float)
        q = np.roll(p, -1, axis=0)
        e = q - p
        area2 = float(np.sum(p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]))
        # Outward normals: to the right of each side for a counter-clockwise outline.
        n = np.column_stack([e[:, 1], -e[:, 0]]) * (1.0 if area2 > 0 else -1.0)
        n /= np.maximum(np.hypot(n[:, 0], n[:, 1]), 1e-12)[:, None]
        offset = np.sum(n * p, axis=1)
        d = np.full(np.shape(x), -np.inf, np.float64)
        for (nx, ny), o in zip(n, offset):  # a few sides, each over the whole array
            d = np.maximum(d, nx * x + ny * y - o)
        return d

    def factor(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The light's factor at ground points ``x, y``: ``light`` inside, 1 outside, linear across the penumbra."""
        d = self.distance(x, y)
        if self.penumbra_mm > 0:
            inside = np.clip(0.5 - d / self.penumbra_mm, 0.0, 1.0)
        else:
            inside = (d <= 0).astype(np.float64)
        return 1.0 - (1.0 - self.light) * inside


class PotholeTruth(BaseModel):
    """One simulated pothole of a frame."""

    model_config = ConfigDict(frozen=True)

    x_mm: float
    y_mm: float
    radius_mm: float
    fully_in_view: bool = Field(..., description="Its whole rim is in front of the camera and inside the image.")
    in_view: bool = Field(..., description="Some of its rim or its centre is in the image.")
    centre_px: tuple[float, float] | None = Field(None, description="Image of its centre (not the ellipse centre).")


class GroundTruth(BaseModel):
    """Everything a frame holds, in ground mm."""

    model_config = ConfigDict(frozen=True)

    width: int
    height: int
    texture: str
    potholes: list[PotholeTruth]
    lane_lines: list[tuple[tuple[float, float], tuple[float, float]]]
    spots: list[tuple[float, float, float]]
    shadows: list[Shadow] = Field(default_factory=list)
    light: Light
    noise: float
    seed: int


def _periodic_noise(rng: np.random.Generator, sigma: float) -> np.ndarray:
    """White noise blurred by a Gaussian of ``sigma`` texels with wrap-around (FFT), unit variance."""
    f = np.fft.fftfreq(_TILE)
    g = np.exp(-2.0 * (np.pi * sigma) ** 2 * (f[:, None] ** 2 + f[None, :] ** 2))
    n = np.fft.ifft2(np.fft.fft2(rng.standard_normal((_TILE, _TILE))) * g).real
    return (n / n.std()).astype(np.float32)


def _stones(rng: np.random.Generator) -> np.ndarray:
    """Periodic gravel: round stones about random seeds, each of its own grey, shaded, with dark gaps between."""
    n = int(_TILE * _TILE / _STONE_TEXELS ** 2)
    seeds = rng.integers(0, _TILE, (n, 2))
    # The nearest seed of every texel, in the 3 x 3 repetition of the seeds, cut to the middle tile: periodic.
    shift = _TILE * np.arange(3)
    rows = (seeds[:, 0, None, None] + shift[None, :, None] + 0 * shift[None, None, :]).ravel()
    cols = (seeds[:, 1, None, None] + 0 * shift[None, :, None] + shift[None, None, :]).ravel()
    free = np.ones((3 * _TILE, 3 * _TILE), np.uint8)
    free[rows, cols] = 0
    dist, labels = cv2.distanceTransformWithLabels(free, cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
    stone_of_label = np.zeros(labels.max() + 1, np.int64)
    stone_of_label[labels[rows, cols]] = np.repeat(np.arange(n), 9)
    mid = slice(_TILE, 2 * _TILE)
    stone = stone_of_label[labels[mid, mid]]
    grey = rng.normal(*_STONE_GREY, n).astype(np.float32)[stone]
    radius = rng.uniform(0.45, 0.75, n).astype(np.float32)[stone] * _STONE_TEXELS
    r = dist[mid, mid] / radius
    # Shaded round: darker toward its rim, where the stone's surface turns away; a gap beyond.
    return np.where(r < 1.0, grey * (1.0 - 0.35 * r * r), _GAP_GREY).astype(np.float32)


def _texture_tile(kind: str, rng: np.random.Generator) -> np.ndarray:
    """A periodic albedo tile (float32, grey levels) of ``_TILE`` texels a side."""
    p = _TEXTURE[kind]
    fine = _periodic_noise(rng, p["fine_scale"])
    coarse = _periodic_noise(rng, p["coarse_scale"])
    tile = p["mean"] + p["fine"] * fine + p["coarse"] * coarse
    if kind == "gravel":
        tile = _stones(rng) + (tile - p["mean"])
    if kind == "asphalt":  # sparse bright aggregate
        specks = rng.random((_TILE, _TILE)) < 0.01
        tile = tile + 45.0 * specks
    if kind == "sand":  # ripples across the course
        y = np.arange(_TILE, dtype=np.float32)[:, None]
        tile = tile + 4.0 * np.sin(2 * np.pi * 8 * y / _TILE + rng.uniform(0, 2 * np.pi))
    return np.clip(tile, 0.0, 255.0).astype(np.float32)


def _inside_shapes(x: np.ndarray, y: np.ndarray, circles: np.ndarray, segments: np.ndarray, half_width: float):
    """Whether ground points ``x, y`` (any shape) lie in a circle ``(K, 3)`` or a thick segment ``(L, 4)``."""
    inside = np.zeros(x.shape, bool)
    if len(circles):
        dx = x[..., None] - circles[:, 0]
        dy = y[..., None] - circles[:, 1]
        inside |= (dx * dx + dy * dy <= circles[:, 2] ** 2).any(-1)
    if len(segments):
        ax, ay, bx, by = (segments[:, i] for i in range(4))
        ex, ey = bx - ax, by - ay
        length2 = np.maximum(ex * ex + ey * ey, 1e-12)
        px, py = x[..., None] - ax, y[..., None] - ay
        t = np.clip((px * ex + py * ey) / length2, 0.0, 1.0)
        qx, qy = px - t * ex, py - t * ey
        inside |= (qx * qx + qy * qy <= half_width * half_width).any(-1)
    return inside


def _project(H: np.ndarray, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ground points ``(N, 2)`` to pixels ``(N, 2)`` and whether each is in front of the camera."""
    ph = np.column_stack([xy, np.ones(len(xy))]) @ H.T
    with np.errstate(divide="ignore", invalid="ignore"):
        return ph[:, :2] / ph[:, 2:3], ph[:, 2] > 0


def _pothole_truth(H: np.ndarray, potholes: np.ndarray, width: int, height: int) -> list[PotholeTruth]:
    out = []
    th = np.linspace(0.0, 2 * np.pi, _RIM_SAMPLES, endpoint=False)
    ring = np.column_stack([np.cos(th), np.sin(th)])
    n = len(potholes)
    rims = (potholes[:, None, :2] + potholes[:, None, 2:3] * ring[None]).reshape(-1, 2)
    uv, front = _project(H, np.vstack([rims, potholes[:, :2]]) if n else np.zeros((0, 2)))
    inside = front & (uv[:, 0] >= -0.5) & (uv[:, 0] <= width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= height - 0.5)
    rim_in = inside[: n * _RIM_SAMPLES].reshape(n, _RIM_SAMPLES)
    centre_in, centre_uv, centre_front = inside[n * _RIM_SAMPLES:], uv[n * _RIM_SAMPLES:], front[n * _RIM_SAMPLES:]
    for i, (x, y, r) in enumerate(potholes.tolist()):  # building the records of a few potholes
        c = (float(centre_uv[i, 0]), float(centre_uv[i, 1])) if centre_front[i] else None
        out.append(PotholeTruth(x_mm=x, y_mm=y, radius_mm=r, fully_in_view=bool(rim_in[i].all()),
                                in_view=bool(rim_in[i].any() or centre_in[i]), centre_px=c))
    return out


def render_ground_frame(
    homography: np.ndarray,
    *,
    size: tuple[int, int] = (256, 256),
    texture: Literal["grass", "asphalt", "sand", "gravel"] = "grass",
    potholes: Sequence[tuple[float, float, float]] = (),
    lane_lines: Sequence[tuple[tuple[float, float], tuple[float, float]]] = (),
    spots: Sequence[tuple[float, float, float]] = (),
    shadows: Sequence[Shadow] = (),
    light: Light | None = None,
    noise: float = 3.0,
    blur: float = 0.5,
    white: float = 235.0,
    sky: float | None = None,
    lane_width_mm: float = 76.2,
    supersample: int = 4,
    seed: int = 0,
) -> tuple[np.ndarray, GroundTruth]:
    """Render a frame of the ground seen through ``homography`` (seed 001, 1.1: the obstacle course).

    Parameters
    ----------
    homography : (3, 3) array_like
        Ground (x, y, 1) in mm to ideal pixels (u, v, 1), up to scale, with a
        positive third coordinate for points in front of the camera.
    size : (int, int), optional
        ``(width, height)`` of the frame (px).
    texture : {"grass", "asphalt", "sand", "gravel"}, optional
        Ground texture.
    potholes : sequence of (x_mm, y_mm, radius_mm), optional
        White circles (seed 001's are 2 ft across: radius 304.8).
    lane_lines : sequence of ((x1, y1), (x2, y2)), optional
        Ground segments (mm) painted white, ``lane_width_mm`` wide.
    spots : sequence of (x_mm, y_mm, radius_mm), optional
        Small white things that are not potholes (paper, flowers, a pail's
        lid): white circles like the potholes, smaller.
    shadows : sequence of Shadow, optional
        Shadows on the ground (they darken the white too).
    light : Light, optional
        Gain, ramp and offset (default: even light, gain 1).
    noise : float, optional
        Sigma of the Gaussian sensor noise (grey levels).
    blur : float, optional
        Sigma of the Gaussian defocus (px); 0: none.
    white : float, optional
        Albedo of the white paint (grey levels at gain 1).
    sky : float, optional
        Grey above the horizon; default 0.7 x the texture's mean (a treeline).
    lane_width_mm : float, optional
        Width of the lane lines (3 in).
    supersample : int, optional
        Sub-samples per pixel side.
    seed : int, optional
        Seed of the texture and the noise.

    Returns
    -------
    image : (height, width) ndarray of uint8
    truth : GroundTruth
    """
    if texture not in _TEXTURE:
        raise ValueError(f"texture {texture!r} is not one of {', '.join(TEXTURES)}")
    H = np.asarray(homography, float)
    if H.shape != (3, 3):
        raise ValueError(f"homography must be 3 x 3, got shape {H.shape}")
    width, height = (int(v) for v in size)
    if width < 1 or height < 1 or supersample < 1:
        raise ValueError(f"size {size} and supersample {supersample} must be positive")
    light = light or Light()
    rng = np.random.default_rng(seed)
    tile = _texture_tile(texture, rng)
    circles = np.asarray([*potholes, *spots], float).reshape(-1, 3)
    segments = np.asarray(lane_lines, float).reshape(-1, 4)
    sky_grey = 0.7 * _TEXTURE[texture]["mean"] if sky is None else float(sky)
    Hi = np.linalg.inv(H)
    s = supersample
    sub = (np.arange(s) + 0.5) / s - 0.5  # sub-sample offsets within a pixel
    us = (np.arange(width)[:, None] + sub[None, :]).ravel()
    albedo = np.empty((height, width), np.float32)
    for r0 in range(0, height, _STRIP):  # strips of rows: memory, not speed
        r1 = min(height, r0 + _STRIP)
        vs = (np.arange(r0, r1)[:, None] + sub[None, :]).ravel()
        U, V = np.meshgrid(us, vs)
        X = Hi[0, 0] * U + Hi[0, 1] * V + Hi[0, 2]
        Y = Hi[1, 0] * U + Hi[1, 1] * V + Hi[1, 2]
        W = Hi[2, 0] * U + Hi[2, 1] * V + Hi[2, 2]
        ground = W > 0
        with np.errstate(divide="ignore", invalid="ignore"):
            X, Y = np.where(ground, X / W, 0.0), np.where(ground, Y / W, 0.0)
        mx = np.mod(X / _TEXEL_MM, _TILE).astype(np.float32)
        my = np.mod(Y / _TEXEL_MM, _TILE).astype(np.float32)
        a = cv2.remap(tile, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        a = np.where(_inside_shapes(X, Y, circles, segments, 0.5 * lane_width_mm) & ground, white, a)
        if shadows:
            lit = np.min([sh.factor(X, Y) for sh in shadows], axis=0)
            a = a * np.where(ground, lit, 1.0)
        a = np.where(ground, a, sky_grey)
        albedo[r0:r1] = a.reshape(r1 - r0, s, width, s).mean(axis=(1, 3))
    t = np.cos(np.radians(light.ramp_angle)) * (np.arange(width) / max(width - 1, 1) - 0.5)[None, :] + \
        np.sin(np.radians(light.ramp_angle)) * (np.arange(height) / max(height - 1, 1) - 0.5)[:, None]
    grey = light.gain * (1.0 + light.ramp * t) * albedo + light.offset
    if blur > 0:
        grey = cv2.GaussianBlur(grey.astype(np.float32), (0, 0), blur, borderType=cv2.BORDER_REFLECT)
    if noise > 0:
        grey = grey + rng.normal(0.0, noise, grey.shape)
    image = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    truth = GroundTruth(
        width=width, height=height, texture=texture,
        potholes=_pothole_truth(H, np.asarray(potholes, float).reshape(-1, 3), width, height),
        lane_lines=[((float(a), float(b)), (float(c), float(d))) for a, b, c, d in segments.tolist()],
        spots=[(float(a), float(b), float(c)) for a, b, c in np.asarray(spots, float).reshape(-1, 3).tolist()],
        shadows=list(shadows), light=light, noise=float(noise), seed=int(seed),
    )
    return image, truth
