"""Bright-blob analysis: threshold from the histogram, binary image, blobs with ellipses (seed 001).

Seed 001 (3.4.3, figure 3-4) finds simulated potholes, white circles on grass,
asphalt or sand, in four steps: a histogram of the image chooses a brightness
threshold (2.2.1: "the histogram always followed a bimodal plot"), the
threshold makes a binary image, noise and the painted lane lines are removed,
and the remaining blobs are measured ("checked for the ellipsoid pattern").
:func:`find_bright_blobs` does the same (the threshold is
:func:`bright_threshold`, in :mod:`hephaestos.vision._bright_threshold`),
with these choices:

* **Illumination.** The light over a frame is not even (sun, shade, the
  camera's gain), and a bright sand next to a dim white overlaps in grey.
  Reflectance over illumination is what separates white from the ground, so
  the image is divided by a smooth background and the ratio is thresholded,
  not the grey. The background is fitted to the medians of about 8 x 8
  blocks: first a least-median-of-squares plane (Rousseeuw; 200 random block
  triples), which follows the majority of the blocks, the ground, and
  ignores the sky above the horizon, a shaded band or white paint, around
  which least squares would bend; then a quadratic surface refitted to the
  plane's inlier blocks (3 x MAD rejection), held within the values it
  takes on those blocks (where none holds it, as under a large shadow over
  a corner, a quadratic extrapolates). Once a threshold is chosen, the
  fit is repeated with the bright pixels (dilated by 3 px) left out of the
  block medians, and the threshold chosen again. The ratio image is smoothed
  by a Gaussian (``smooth``, 1 px): noise and the finest grain are smaller
  than any blob worth finding.
* **Threshold from the histogram.** On the ratio image the ground is one
  broad mode near 1 and white objects a small mode far above it. The ground
  level ``m`` is the peak of the (lightly smoothed) histogram between 1 / 1.3
  and 1.3 (the flat sky makes a taller, narrower peak lower down) and its spread
  ``s`` the peak's half width at half maximum / 1.1774 (one sigma of a normal
  peak), taken on the narrower side: dark sky or shade widens one side,
  white paint the other. Pixels above the floor ``max(m + k s, (1 +
  min_contrast) m)`` form the bright tail: the ground's own brightest texture
  and, when one is in view, the white mode. Otsu's threshold of the tail
  alone splits the two; the median of its upper class is the white level
  ``w``, and the threshold is the midpoint ``(m + w) / 2`` (never below the
  floor): the valley of seed 001's bimodal histogram, and the grey at which
  an area-averaged edge pixel is half covered, so that blob areas are
  unbiased. With nothing white in view the threshold rises into the texture's
  sparse tail, whose specks the next step removes.
* **Shadows.** A smooth surface does not follow the step a shadow makes,
  so by default (``light="shadows"``) the background is that surface times
  the light of the shadows, measured on a working image of about 256 px a
  side (:mod:`hephaestos.vision._shadow_light`: dark regions with sharp
  edges, their light carried along their edges into the whites they cross,
  where the ground on both sides of a white lies in the same shadow).
  A large shadow bends the smooth surface toward it; once the shadows are
  found, the surface is fitted again to the lit ground alone (shadows and
  whites left out) and the shadows' light measured again over it.
  Measured at that scale, a shadow's edge is spread over a few working px
  (``edge_reach``): a white it crosses reads as two pieces split by a dark
  seam along the edge. Within that reach of an edge, a dark pixel with
  bright pixels on both sides of it across the edge is bright.
* **Saturation.** Under strong light a white clips at the sensor's top
  grey, and over bright sand its ratio can fall below the threshold; clipped
  pixels at least ``min_contrast / 2`` above their ground count as bright
  (the ground's own texture rarely clips, and then in specks).
* **Noise.** A morphological opening (3 x 3 cross) removes specks of one or
  two pixels; components smaller than ``min_area`` pixels are dropped.
* **Lane lines.** A painted line 3 in wide (seed 001, 1) is a component far
  longer than it is wide; components with ``semi_major / semi_minor >
  max_elongation`` (or longer than ``max_length`` px, when given) are
  removed. A 2 ft circle seen at a slant is an ellipse of aspect at most
  about 5 in the seed's geometry (at 30 ft); the default, 8, keeps it. A
  white blob that touches a line makes one component with it, elongated or
  ragged (fill ratio below 0.9, where an ellipse has 1); such components are
  first opened by a disc of ``split`` px (7), wider than a line's image and
  narrower than a pothole's, which cuts the line away.
* **Blob analysis.** Area, centroid and second moments of each component
  come from one ``np.bincount`` each over the labelled pixels (no loop over
  blobs); the ellipse of equal moments has semi-axes ``2 sqrt(lambda)`` for
  the eigenvalues ``lambda`` of the covariance (a filled ellipse of semi-axes
  ``a, b`` has variances ``a^2 / 4, b^2 / 4``; each pixel adds 1/12 of its
  own).

Pixel coordinates follow :mod:`hephaestos.models`: x right, y down, the origin
at the centre of the top-left pixel.

Examples
--------
>>> import cv2
>>> img = np.full((120, 160), 90, np.uint8)
>>> _ = cv2.ellipse(img, (80, 60), (30, 12), 0, 0, 360, 240, -1)
>>> blobs = find_bright_blobs(img)
>>> len(blobs), blobs.centroid.round(1).tolist()
(1, [[80.0, 60.0]])
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from hephaestos.vision._bright_threshold import BrightThreshold, bright_threshold
from hephaestos.vision._shadow_light import DEAD_ZONE, edge_reach

__all__ = ["Blobs", "BrightThreshold", "bright_threshold", "find_bright_blobs", "relabel"]

_PIXEL_VARIANCE = 1.0 / 12.0  # variance of a unit pixel's own area along each axis
_SPLIT_STEP = 1.4  # ratio of successive disc sizes of the split opening


@dataclass(frozen=True)
class Blobs:
    """Bright blobs of one image, columnar: entry ``i`` of every array is blob ``i``.

    Attributes
    ----------
    label : (N,) ndarray of int
        The blob's value in ``labels``.
    area : (N,) ndarray of int
        Pixels.
    centroid : (N, 2) ndarray
        Centre of mass (x, y) in px: also the centre of its moment ellipse.
    semi_major, semi_minor : (N,) ndarray
        Semi-axes (px) of the ellipse with the blob's second moments.
    angle : (N,) ndarray
        Direction of the major axis, degrees in [0, 180) from +x toward +y.
    bbox : (N, 4) ndarray of int
        ``x, y, width, height`` of the bounding box (px).
    fill_ratio : (N,) ndarray
        ``area / (pi semi_major semi_minor)``: 1 for a filled ellipse,
        ``3 / pi`` for a rectangle, less for a ring or a ragged blob.
    elongation : (N,) ndarray
        ``semi_major / semi_minor`` (>= 1).
    touches_border : (N,) ndarray of bool
        The bounding box reaches the image edge: the blob may be cut off.
    split : (N,) ndarray of bool
        The blob was cut out of a larger elongated or ragged one by the
        ``split`` opening (e.g. a pothole touching a lane line).
    labels : (M, N) ndarray of int32
        Label image of the kept blobs (0 elsewhere).
    threshold : BrightThreshold
        How the binary image was made.
    n_small, n_elongated : int
        Components removed as noise (too small) and as lane lines.
    n_split : int
        Elongated or ragged components opened by the ``split`` disc (a lane
        line narrower than the disc vanishes there).
    """

    label: np.ndarray
    area: np.ndarray
    centroid: np.ndarray
    semi_major: np.ndarray
    semi_minor: np.ndarray
    angle: np.ndarray
    bbox: np.ndarray
    fill_ratio: np.ndarray
    elongation: np.ndarray
    touches_border: np.ndarray
    split: np.ndarray
    labels: np.ndarray
    threshold: BrightThreshold
    n_small: int
    n_elongated: int
    n_split: int

    def __len__(self) -> int:
        return len(self.label)

    def columns(self) -> dict[str, np.ndarray]:
        """The per-blob columns as a dict of flat arrays (for tables and facts)."""
        return {
            "label": self.label, "area": self.area,
            "centroid_x": self.centroid[:, 0], "centroid_y": self.centroid[:, 1],
            "semi_major": self.semi_major, "semi_minor": self.semi_minor, "angle": self.angle,
            "bbox_x": self.bbox[:, 0], "bbox_y": self.bbox[:, 1], "bbox_width": self.bbox[:, 2],
            "bbox_height": self.bbox[:, 3], "fill_ratio": self.fill_ratio, "elongation": self.elongation,
            "touches_border": self.touches_border, "split": self.split,
        }


def _moments(labels: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
    """Area, centroid and central second moments of labels 1..n-1, one bincount each."""
    ys, xs = np.nonzero(labels)
    lab = labels[ys, xs]
    xs = xs.astype(np.float64)
    ys = ys.astype(np.float64)
    cnt = np.bincount(lab, minlength=n).astype(np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        mx = np.bincount(lab, xs, n) / cnt
        my = np.bincount(lab, ys, n) / cnt
        # Centred per pixel before squaring: sums of raw squares lose digits.
        dx, dy = xs - mx[lab], ys - my[lab]
        cxx = np.bincount(lab, dx * dx, n) / cnt + _PIXEL_VARIANCE
        cyy = np.bincount(lab, dy * dy, n) / cnt + _PIXEL_VARIANCE
        cxy = np.bincount(lab, dx * dy, n) / cnt
    return cnt, mx, my, cxx, cxy, cyy


def _components(binary: np.ndarray, connectivity: int) -> dict[str, np.ndarray]:
    """Connected components of ``binary`` with their moment ellipses (index 0: the background)."""
    n, labels, stats, _ = cv2.connectedComponentsWithStats(binary, connectivity=connectivity, ltype=cv2.CV_32S)
    return dict(n=n, labels=labels, stats=stats, **_ellipses(labels, n))


def _ellipses(labels: np.ndarray, n: int) -> dict[str, np.ndarray]:
    """Area, centroid and moment ellipse of labels 0..n-1 of a label image."""
    cnt, mx, my, cxx, cxy, cyy = _moments(labels, n)
    half_tr = 0.5 * (cxx + cyy)
    root = np.sqrt(np.maximum(0.25 * (cxx - cyy) ** 2 + cxy * cxy, 0.0))
    semi_major = 2.0 * np.sqrt(np.maximum(half_tr + root, 0.0))
    semi_minor = 2.0 * np.sqrt(np.maximum(half_tr - root, _PIXEL_VARIANCE))
    with np.errstate(invalid="ignore", divide="ignore"):
        fill = cnt / (np.pi * semi_major * semi_minor)
    return dict(area=cnt, mx=mx, my=my, semi_major=semi_major,
                semi_minor=semi_minor, angle=np.degrees(0.5 * np.arctan2(2.0 * cxy, cxx - cyy)) % 180.0,
                elongation=semi_major / semi_minor, fill=fill)


def _binary(grey: np.ndarray, chosen: BrightThreshold, saturation: float | None, from_histogram: bool,
            min_contrast: float, opening: int) -> np.ndarray:
    """The binary image: bright pixels (and clipped ones), opened to remove specks."""
    bright = chosen.ratio > chosen.threshold
    if saturation is None and grey.dtype == np.uint8:
        saturation = 254.0
    if saturation is not None and from_histogram:
        # A clipped white reads only as bright as the sensor goes: on bright
        # ground under strong light its ratio falls below the threshold.
        # Saturated pixels clearly above their ground count as bright.
        bright |= (grey >= saturation) & (chosen.ratio > chosen.ground * (1.0 + 0.5 * min_contrast))
    binary = bright.astype(np.uint8)
    if chosen.shadow is not None:
        binary = _bridge_shadow_edges(binary, chosen.shadow)
    if opening > 1:
        kernel = cv2.getStructuringElement(cv2.MORPH_CROSS, (opening, opening))
        binary = cv2.morphologyEx(binary, cv2.MORPH_OPEN, kernel)
    return binary


def _bridge_shadow_edges(binary: np.ndarray, factor: np.ndarray) -> np.ndarray:
    """``binary`` with the dark seams along the shadows' edges filled where bright lies on both sides.

    The light of the shadows is measured at a coarser scale than the image
    (``_shadow_light.edge_reach``): within that reach of a shadow's edge the
    background is too bright on the shaded side and too dark on the lit one,
    and a white that the edge crosses reads as two, split by a dark seam
    along the edge. There, and only there, a pixel is bright when the image
    is bright on both sides of it across the edge (along the factor's
    gradient) within the reach: the seam is closed, a white's outline along
    the edge or a gap between two whites beside it is not.
    """
    reach = edge_reach(binary.shape)
    d = 2 * int(np.ceil(reach)) + 1
    box = np.ones((d, d), np.uint8)
    # The edge zone: where the factor changes within the reach by more than
    # the depth of the texture's own dips (``_shadow_light``'s knee).
    zone = (cv2.dilate(factor, box) - cv2.erode(factor, box)) > 2.0 * DEAD_ZONE
    if not zone.any():
        return binary
    smooth = cv2.GaussianBlur(factor, (0, 0), 0.5 * reach)
    gx, gy = cv2.Sobel(smooth, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(smooth, cv2.CV_32F, 0, 1, ksize=3)
    norm = np.maximum(np.hypot(gx, gy), 1e-12)
    nx, ny = gx / norm, gy / norm
    h, w = binary.shape
    ys, xs = np.nonzero(zone & (binary == 0))  # only the dark pixels of the zone can change
    out = binary.copy()
    both = np.ones(len(ys), bool)
    for sign in (1.0, -1.0):  # each side: bright at half the reach or at the reach
        side = np.zeros(len(ys), bool)
        for t in (0.5 * reach, reach):
            u = np.rint(xs + sign * t * nx[ys, xs]).astype(np.intp)
            v = np.rint(ys + sign * t * ny[ys, xs]).astype(np.intp)
            inside = (u >= 0) & (u < w) & (v >= 0) & (v < h)
            side[inside] |= binary[v[inside], u[inside]] > 0
        both &= side
    out[ys[both], xs[both]] = 1
    return out


def _split(binary: np.ndarray, labels: np.ndarray, suspect: np.ndarray, size: int,
           relative: float) -> tuple[np.ndarray, np.ndarray]:
    """Open the ``suspect`` components by discs of ``size`` px or more; (new binary, pixels kept from them).

    A pothole that touches a lane line makes one blob with the line, an
    elongated or ragged one. Opened by a disc wider than the line's image,
    the line goes and the pothole stays (its ends a little trimmed where they
    are sharper than the disc). Both grow with the camera's resolution and
    nearness, so each component's disc is ``relative`` times its inscribed
    radius (the pothole's half minor axis: wider than a lane line's image at
    the same distance up to about 14 ft in seed 001's geometry), at least
    ``size``. Discs come in steps of a factor 1.4, one opening per step in use.
    """
    mask = suspect[labels]
    # Quantised to steps of 1.4 from ``size``: a handful of openings, not one per blob.
    steps = _steps(mask, labels, len(suspect), size, relative) if relative > 0 else np.zeros(len(suspect), int)
    step = np.where(suspect, steps, -1)
    opened = _open_by_steps(labels, mask, step, size)
    if relative > 0:
        opened |= _reopen_thinner(mask & ~opened, opened, step[labels], size, relative)
    return np.where(mask, opened, binary > 0).astype(np.uint8), mask & opened


def _open_by_steps(labels: np.ndarray, mask: np.ndarray, step: np.ndarray, size: int) -> np.ndarray:
    """``mask`` opened label by label by the disc of each label's ``step`` (-1: not opened, left out)."""
    opened = np.zeros(mask.shape, bool)
    for k in np.unique(step[step >= 0]):  # one opening per disc size in use
        d = int(round(size * _SPLIT_STEP ** k)) | 1
        disc = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (d, d))
        part = (step == k)[labels] & mask
        opened |= cv2.morphologyEx(part.astype(np.uint8), cv2.MORPH_OPEN, disc) > 0
    return opened


def _steps(mask: np.ndarray, labels: np.ndarray, n: int, size: int, relative: float) -> np.ndarray:
    """Per label of ``labels`` (within ``mask``): the step of the disc ``relative`` times its inscribed radius.

    The disc is at least ``size``; steps are the powers of 1.4 from ``size``.
    """
    inside = cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 3)
    radius = np.zeros(n)
    np.maximum.at(radius, labels[mask], inside[mask])
    sizes = np.maximum(float(size), relative * radius)
    return np.floor(np.log(sizes / size) / np.log(_SPLIT_STEP) + 1e-9).astype(int)


def _reopen_thinner(residual: np.ndarray, first: np.ndarray, used: np.ndarray, size: int,
                    relative: float) -> np.ndarray:
    """What the split opening removed that a smaller disc, sized by its own part, keeps.

    One component may join two whites of different sizes by a lane line (a
    pothole near the camera, partly in view, and a far one on the same
    line): opened by the disc of the thicker, the thinner is trimmed to its
    middle or goes. Each part of what the opening removed is opened again by
    the disc of its own inscribed radius when that is smaller (the line,
    thinner than the part's disc, goes again); a piece so kept that touches
    a piece of the first opening which needs a larger disc than it is left
    out: it is a stub of the line at the thicker white. A piece the opening
    kept that is itself thinner than its disc (the far white's middle) is
    opened again with what was removed round it: its own ends are no stubs.
    """
    n1, firsts = cv2.connectedComponents(first.astype(np.uint8), connectivity=8)
    first_step = _steps(first, firsts, n1, size, relative)
    was_first = np.full(n1, -1)
    np.maximum.at(was_first, firsts[first], used[first])
    moved = ((np.arange(n1) > 0) & (first_step < was_first))[firsts] & first
    residual, first = residual | moved, first & ~moved
    n, parts = cv2.connectedComponents(residual.astype(np.uint8), connectivity=8)
    if n <= 1:
        return np.zeros(residual.shape, bool)
    step = _steps(residual, parts, n, size, relative)
    was = np.full(n, -1)
    np.maximum.at(was, parts[residual], used[residual])
    step = np.where((np.arange(n) > 0) & (step < was), step, -1)
    if not (step >= 0).any():
        return np.zeros(residual.shape, bool)
    second = _open_by_steps(parts, residual, step, size)
    m, pieces = cv2.connectedComponents(second.astype(np.uint8), connectivity=8)
    need = np.where(first, first_step[firsts] + 1, 0).astype(np.uint8)
    beside = cv2.dilate(need, np.ones((3, 3), np.uint8))  # the largest step needed by a first piece touching
    own = np.zeros(m, int)
    np.maximum.at(own, pieces[second], step[parts[second]])
    touch = np.zeros(m, int)
    np.maximum.at(touch, pieces[second], beside[second].astype(int) - 1)
    return second & (touch <= own)[pieces]


def find_bright_blobs(grey: np.ndarray, *, threshold: float | None = None, k: float = 5.0,
                      min_contrast: float = 0.2, flatten: bool = True, smooth: float = 1.0,
                      light: Literal["shadows", "smooth"] = "shadows", opening: int = 3,
                      min_area: int = 20,
                      max_elongation: float = 8.0, max_length: float | None = None,
                      split: int = 7, split_relative: float = 1.0, split_fill: float = 0.9,
                      saturation: float | None = None,
                      connectivity: int = 8, ground: np.ndarray | None = None) -> Blobs:
    """Bright blobs of a grey image, with their moment ellipses (seed 001, 3.4.3).

    Parameters
    ----------
    grey : (M, N) ndarray
        Grey image.
    threshold : float, optional
        Fixed threshold in grey levels; default: chosen from the histogram
        (:func:`bright_threshold`, with ``k``, ``min_contrast``, ``flatten``,
        ``smooth``).
    opening : int, optional
        Size of the cross-shaped opening that removes specks (0: none).
    min_area : int, optional
        Smallest blob kept (px, after the opening).
    max_elongation : float, optional
        Lane-line removal: blobs with ``semi_major / semi_minor`` above it go.
    max_length : float, optional
        Lane-line removal: blobs whose major axis ``2 semi_major`` is longer
        than this (px) go too (default: no limit).
    split : int, optional
        Diameter (px) of the disc that opens blobs that are elongated or
        ragged (fill ratio below ``split_fill``) before they are judged: a
        white blob joined to a lane line is split from it (0: no split).
        Wider than a lane line's image, narrower than the blobs sought.
    split_relative : float, optional
        The disc is at least this times the blob's inscribed radius (in px),
        so that it grows with the blob and the line (0: ``split`` px always).
    split_fill : float, optional
        Fill ratio below which a blob is opened by ``split``.
    saturation : float, optional
        Grey at which the sensor clips (default 254 for uint8 input, none
        otherwise): saturated pixels more than ``min_contrast / 2`` above
        their ground are bright whatever the threshold (not with a fixed
        ``threshold``).
    connectivity : {4, 8}, optional
        Pixel connectivity of a blob.
    ground : (M, N) ndarray of bool, optional
        The pixels that see the ground (below the horizon: the camera knows,
        ``hephaestos.domain_db.potholes.ground_mask``); the light of shadows
        is read only there (default: everywhere).

    Returns
    -------
    Blobs
        The kept blobs, ordered by label (top to bottom of their first pixel).

    References
    ----------
    Seed 001, 2.2.1 (histogram threshold), 2.3.3 (blob analysis), 3.4.3
    (noise and lane-line removal, the ellipsoid check).
    """
    chosen = bright_threshold(grey, k=k, min_contrast=min_contrast, flatten=flatten, smooth=smooth,
                              threshold=threshold, light=light, ground=ground)
    binary = _binary(np.asarray(grey), chosen, saturation, threshold is None, min_contrast, opening)
    c = _components(binary, connectivity)
    split_from = np.zeros(binary.shape, bool)
    n_split = 0
    if split > 1:
        suspect = (np.arange(c["n"]) > 0) & (c["area"] >= min_area) & ((c["elongation"] > max_elongation)
                                                                       | (c["fill"] < split_fill))
        n_split = int(suspect.sum())
        if n_split:
            binary, split_from = _split(binary, c["labels"], suspect, split, split_relative)
            c = _components(binary, connectivity)
    ids = np.arange(c["n"])
    labels, stats, cnt = c["labels"], c["stats"], c["area"]
    semi_major, elongation = c["semi_major"], c["elongation"]
    was_split = np.bincount(labels[split_from], minlength=c["n"]) > 0
    small = (cnt < min_area) & (ids > 0)
    too_long = elongation > max_elongation
    if max_length is not None:
        too_long |= 2.0 * semi_major > max_length
    long_ = too_long & ~small & (ids > 0)
    keep = (ids > 0) & ~small & ~long_
    kept = ids[keep]
    remap = np.zeros(c["n"], np.int32)
    remap[kept] = kept
    return _blobs(c, kept, stats[kept, :4], was_split[kept], remap[labels], chosen,
                  n_small=int(small.sum()), n_elongated=int(long_.sum()), n_split=n_split)


def _blobs(c: dict[str, np.ndarray], kept: np.ndarray, bbox: np.ndarray, split: np.ndarray, labels: np.ndarray,
           threshold: BrightThreshold, **counts: int) -> Blobs:
    """The `Blobs` of labels ``kept``, their measures taken from ``c`` (as `_ellipses` gives them)."""
    h, w = labels.shape
    x, y, bw, bh = bbox.T
    return Blobs(
        label=kept,
        area=c["area"][kept].astype(np.int64),
        centroid=np.column_stack([c["mx"][kept], c["my"][kept]]),
        semi_major=c["semi_major"][kept],
        semi_minor=c["semi_minor"][kept],
        angle=c["angle"][kept],
        bbox=bbox.astype(np.int64),
        fill_ratio=c["fill"][kept],
        elongation=c["elongation"][kept],
        touches_border=(x == 0) | (y == 0) | (x + bw == w) | (y + bh == h),
        split=split,
        labels=labels,
        threshold=threshold,
        **counts,
    )


def relabel(blobs: Blobs, labels: np.ndarray) -> Blobs:
    """``blobs`` measured again over ``labels``, a label image in which a later step joined or redrew blobs.

    Labels keep their values (a label that no longer occurs is dropped); a
    blob is ``split`` when its label was; the threshold and the counts of
    removed components are those of ``blobs``.
    """
    labels = np.asarray(labels, np.int32)
    n = int(max(labels.max(initial=0), blobs.label.max(initial=0))) + 1
    c = _ellipses(labels, n)
    kept = np.flatnonzero(c["area"] > 0)
    kept = kept[kept > 0]
    ys, xs = np.nonzero(labels)
    lab = labels[ys, xs]
    lo_x, lo_y = np.full(n, labels.shape[1]), np.full(n, labels.shape[0])
    hi_x, hi_y = np.full(n, -1), np.full(n, -1)
    np.minimum.at(lo_x, lab, xs), np.minimum.at(lo_y, lab, ys), np.maximum.at(hi_x, lab, xs), np.maximum.at(hi_y, lab, ys)
    bbox = np.column_stack([lo_x, lo_y, hi_x - lo_x + 1, hi_y - lo_y + 1])[kept]
    was_split = np.zeros(n, bool)
    was_split[blobs.label] = blobs.split
    return _blobs(c, kept, bbox, was_split[kept], labels, blobs.threshold,
                  n_small=blobs.n_small, n_elongated=blobs.n_elongated, n_split=blobs.n_split)
