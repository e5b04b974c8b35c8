"""Model-guided edge measurement: look for an edge where the model says it is (seed 000, 7.1).

The line-support-region detector (seed 000, 6.5) looks at the whole image and
merges short or close edges (a bracket's sliver face, a stiffener's foot a few
pixels beside its top edge). The thesis's knowledge-based idea is the other way
round: the knowledge base knows where an edge should be, so "look where the model
says" (seed 000, 7.1, the expected line drawing). :func:`measure_along` samples
the image on a grid aligned with each expected segment, ``search_px`` to either
side of it, takes the grey-level derivative across the segment, finds in every
sample column the edge response of the segment's polarity nearest the expected
line, and fits a straight line through the consistent responses (median offset,
then least squares on the inliers, RMS, fraction of the columns that respond).
:func:`guided_segments` turns the runs of consistent responses into segments that
can be judged like detected lines.

Everything is vectorised over the samples of all segments at once: one
``cv2.remap`` of one grid, peaks by array comparisons; the loop over segments
(tens per scene) only does the per-segment medians and fits.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from hephaestos.geometry import segment_frames

__all__ = ["GuidedMeasure", "guided_segments", "measure_along"]

# A column responds when its peak is this many robust noise sigmas above zero (noise: the change along the edge).
_FLOOR_SIGMAS = 3.0
# Responses this close (px) to the first robust line are its inliers.
_INLIER_PX = 1.0


@dataclass(frozen=True)
class GuidedMeasure:
    """What :func:`measure_along` measured along each of M expected segments.

    Attributes
    ----------
    offset : (M,) ndarray
        Signed distance (px) of the fitted edge from the expected segment at its middle,
        along the segment's normal (its direction turned +90 degrees); NaN where nothing responds.
    slope : (M,) ndarray
        Change of that distance per px along the segment.
    rms : (M,) ndarray
        RMS distance (px) of the inlier responses from the fitted edge.
    fraction : (M,) ndarray
        Fraction of the segment's sample columns with an inlier response, in [0, 1].
    strength : (M,) ndarray
        Median derivative (grey levels per px) of the inlier responses.
    polarity : (M,) ndarray
        +1 when the grey rises along the normal across the edge, -1 when it falls, 0 when none.
    column_segment : (C,) ndarray of int
        The segment of every sample column.
    column_t : (C,) ndarray
        Position (px) of every sample column along its segment from the segment's first end.
    column_s : (C,) ndarray
        Offset (px) of the column's chosen response; NaN where it has none.
    inlier : (C,) ndarray of bool
        Whether the column's response is an inlier of its segment's fitted edge.
    floor : float
        The noise floor (grey levels per px) a response had to exceed.
    """

    offset: np.ndarray
    slope: np.ndarray
    rms: np.ndarray
    fraction: np.ndarray
    strength: np.ndarray
    polarity: np.ndarray
    column_segment: np.ndarray
    column_t: np.ndarray
    column_s: np.ndarray
    inlier: np.ndarray
    floor: float


def measure_along(
    image: np.ndarray,
    segments: np.ndarray,
    *,
    search_px: float | np.ndarray,
    step_px: float = 1.0,
    offset_step_px: float = 0.25,
    end_margin_px: float = 2.0,
    along_px: float = 5.0,
    floor_sigmas: float = _FLOOR_SIGMAS,
    inlier_px: float = _INLIER_PX,
    min_fraction: float = 0.3,
    polarity: float | None = None,
    interpolation: int = cv2.INTER_CUBIC,
) -> GuidedMeasure:
    """Measure the edge nearest each expected segment within ``search_px`` across it.

    Parameters
    ----------
    image : (H, W) ndarray
        Grey image (smoothed, as the detector sees it: ``ImageDetection.image``).
    segments : (M, 4) ndarray
        Expected segments ``[x1, y1, x2, y2]`` (px).
    search_px : float or (M,) ndarray
        Half width of the band searched across each segment (px), one for all or one per segment.
    step_px : float, optional
        Spacing of the sample columns along a segment (px).
    offset_step_px : float, optional
        Spacing of the samples across it (px).
    end_margin_px : float, optional
        Length left out at each end, where the segment meets other edges (px).
    along_px : float, optional
        The derivative is averaged over this length along the segment (px): noise and
        texture average out, a straight edge does not.
    floor_sigmas : float, optional
        A response must exceed this many robust sigmas of the noise: of the averaged
        derivative's change along the segments, pooled over all bands.
    inlier_px : float, optional
        Responses within this distance (px) of the robust line are inliers.
    min_fraction : float, optional
        Of the two polarities' edges, the one nearer the expected line is taken when
        both respond along at least this fraction of the segment.
    polarity : {None, 1, -1}, optional
        Look only for edges whose grey rises (1) or falls (-1) along the segment's normal;
        None (default): either, as above.
    interpolation : int, optional
        The ``cv2.remap`` interpolation the image is sampled with (see Notes).

    Returns
    -------
    GuidedMeasure

    Raises
    ------
    ValueError
        For an image that is not 2-D, segments not of shape (M, 4), or a ``search_px``
        or step that is not positive.

    Notes
    -----
    The derivative across the segment is the difference of the samples half a pixel
    to either side (bicubic ``cv2.remap`` of the image: a bilinear profile has a flat-topped
    derivative between two pixel centres, which locks the edge to them), averaged over ``along_px``
    along it. In each column the local maxima of ``polarity * derivative`` above the
    floor are the candidates and the one nearest the expected line is taken (a seam's
    foot may be a weaker edge than a top edge beside it; the model says which one to
    look at); its position is refined by a parabola. Both polarities are measured and
    the nearer edge kept (see ``min_fraction``). The edge is the robust line through the responses:
    their median offset, its inliers within ``inlier_px``, a least-squares line
    ``s = a + b t`` through them, and its inliers again.

    References
    ----------
    Seed 000, 7.1 (pre-knowledge: the expected line drawing of the workpiece) and 6.6
    (least-squares line estimation).

    Examples
    --------
    >>> img = np.zeros((40, 60), np.float32); img[20:, :] = 30.0  # a step at y = 19.5
    >>> img = cv2.GaussianBlur(img, (0, 0), 1.0)  # as the detector's preprocessing blurs
    >>> m = measure_along(img, np.array([[5.0, 18.0, 55.0, 18.0]]), search_px=4.0)
    >>> round(float(m.offset[0]), 2), int(m.polarity[0]), float(m.fraction[0])
    (1.5, 1, 1.0)
    """
    image = np.asarray(image)
    segments = np.asarray(segments, float)
    if image.ndim != 2:
        raise ValueError(f"measure_along: image must be 2-D, got shape {image.shape}")
    if segments.ndim != 2 or segments.shape[1] != 4:
        raise ValueError(f"measure_along: segments must be (M, 4), got shape {segments.shape}")
    if polarity not in (None, 1, -1):
        raise ValueError(f"measure_along: polarity must be None, 1 or -1, got {polarity!r}")
    search = np.broadcast_to(np.asarray(search_px, float), (len(segments),))
    if not (np.all(search > 0) and step_px > 0 and offset_step_px > 0):
        raise ValueError(f"measure_along: search_px {search_px}, step_px {step_px} and offset_step_px "
                         f"{offset_step_px} must be > 0")
    return _measure_along(image.astype(np.float32, copy=False), segments, search, float(step_px),
                          float(offset_step_px), float(end_margin_px), float(along_px), float(floor_sigmas),
                          float(inlier_px), float(min_fraction), polarity, interpolation)


def _columns(segments: np.ndarray, step: float, margin: float):
    """Sample columns of every segment: segment index, position along it, and its frame."""
    length, u, n = segment_frames(segments)
    usable = np.clip(length - 2 * margin, 0.0, None)
    count = np.where(usable > 0, np.floor(usable / step).astype(np.int64) + 1, 0)
    seg = np.repeat(np.arange(len(segments)), count)
    first = np.concatenate([[0], np.cumsum(count)[:-1]])
    k = np.arange(len(seg)) - np.repeat(first, count)
    # columns centred on the usable part of the segment
    t = np.repeat(margin + 0.5 * (usable - (count - 1) * step), count) + k * step
    return seg, t, u, n


def _measure_along(image, segments, search, step, ds, margin, along_px, floor_sigmas, inlier_px, min_fraction,
                   polarity, interpolation=cv2.INTER_CUBIC) -> GuidedMeasure:
    m = len(segments)
    if not m:
        nothing, none = np.zeros(0), np.zeros(0, np.int64)
        return GuidedMeasure(nothing, nothing, nothing, nothing, nothing, nothing, none, nothing, nothing,
                             np.zeros(0, bool), float("inf"))
    seg, t, u, n = _columns(segments, step, margin)
    reach, search = search[seg], float(search.max())  # each column's own half width, and the grid's
    along = int(round(0.5 * (along_px / step - 1)))  # columns to either side averaged along the edge
    s = np.arange(-search - 2 * ds, search + 2 * ds + 1e-9, ds)  # two samples more each side for the derivative
    base = segments[seg, :2] + t[:, None] * u[seg]  # (C, 2) column centres
    xy = base[None, :, :] + s[:, None, None] * n[seg][None, :, :]  # (S, C, 2)
    if len(seg):
        grid = cv2.remap(image, xy[..., 0].astype(np.float32), xy[..., 1].astype(np.float32), interpolation,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)
    else:
        grid = np.zeros((len(s), 0), np.float32)
    half = int(round(0.5 / ds))  # the derivative over one pixel: samples half a pixel to either side
    deriv = (grid[2 * half:] - grid[:-2 * half]).astype(np.float64)  # (S - 2 half, C), grey per px
    s_d = s[half:len(s) - half]
    inside = np.isfinite(deriv)
    # A sample averaged from any sample where the image is not (the interpolation's support past its border:
    # NaN) has no response, and no peak is taken beside one: filled in, the missing samples would be a false
    # step beside an edge that runs along the border. The rest of its column still responds.
    full = _smooth_along(inside.astype(float), seg, along) > 1.0 - 1e-9  # samples averaged from image only
    deriv = _smooth_along(np.where(inside, deriv, 0.0), seg, along)
    # the noise floor; and never below a twentieth of the strong responses (a noise-free image has no
    # noise, but cubic interpolation rings faintly beside a step)
    strong = float(np.percentile(np.abs(deriv[full]), 95)) if full.any() else 0.0
    floor = max(floor_sigmas * _noise_sigma(deriv, seg, 2 * along + 1, full), 0.05 * strong)
    fits = []
    for sign in (1.0, -1.0) if polarity is None else (float(polarity),):
        # each polarity's nearest edge: the model does not say which side of an edge is brighter
        col_s, col_v = _nearest_peaks(sign * deriv, s_d, floor, reach, full)
        fits.append(_fit(seg, t, col_s, col_v, np.full(m, sign), m, floor, inlier_px))
    return fits[0] if len(fits) == 1 else _choose(fits[0], fits[1], min_fraction)


def _choose(a: GuidedMeasure, b: GuidedMeasure, min_fraction: float) -> GuidedMeasure:
    """Per segment, of the two polarities' edges the one nearer the expected line of those that respond
    along at least ``min_fraction`` of it; else the one that responds along more of it."""
    ok_a, ok_b = a.fraction >= min_fraction, b.fraction >= min_fraction
    nearer_b = np.abs(np.nan_to_num(b.offset, nan=np.inf)) < np.abs(np.nan_to_num(a.offset, nan=np.inf))
    take_b = np.where(ok_a & ok_b, nearer_b, np.where(ok_a | ok_b, ok_b, b.fraction > a.fraction))
    col_b = take_b[a.column_segment]
    pick = lambda x, y, by: np.where(by, y, x)  # noqa: E731
    polarity = np.where(a.fraction + b.fraction > 0, pick(a.polarity, b.polarity, take_b), 0.0)
    return GuidedMeasure(pick(a.offset, b.offset, take_b), pick(a.slope, b.slope, take_b), pick(a.rms, b.rms, take_b),
                         pick(a.fraction, b.fraction, take_b), pick(a.strength, b.strength, take_b), polarity,
                         a.column_segment, a.column_t, pick(a.column_s, b.column_s, col_b),
                         pick(a.inlier, b.inlier, col_b), a.floor)


def _smooth_along(deriv: np.ndarray, seg: np.ndarray, half: int) -> np.ndarray:
    """Mean over ``2 half + 1`` neighbouring columns of the same segment (a straight edge keeps its profile)."""
    c = deriv.shape[1]
    if half <= 0 or not c:
        return deriv
    idx = np.arange(c)
    counts = np.bincount(seg)
    first = np.concatenate([[0], np.cumsum(counts)[:-1]])[seg]
    last = first + counts[seg] - 1
    lo, hi = np.maximum(idx - half, first), np.minimum(idx + half, last)
    csum = np.concatenate([np.zeros((deriv.shape[0], 1)), np.cumsum(deriv, axis=1)], axis=1)
    return (csum[:, hi + 1] - csum[:, lo]) / (hi - lo + 1)[None, :]


def _noise_sigma(deriv: np.ndarray, seg: np.ndarray, lag: int, valid: np.ndarray) -> float:
    """Robust sigma of the averaged derivative's change along the segments, ``lag`` columns apart.

    ``valid`` (the shape of ``deriv``): the samples to use (both of a pair must be).

    A straight edge is the same in every column, so the change along a segment is
    noise and texture only (the edges themselves cancel); columns ``lag`` apart have
    been averaged over disjoint stretches.
    """
    if deriv.shape[1] <= lag:
        return float("inf")
    same = seg[lag:] == seg[:-lag]
    diff = (deriv[:, lag:] - deriv[:, :-lag])[:, same][(valid[:, lag:] & valid[:, :-lag])[:, same]]
    if not diff.size:
        return float("inf")
    return 1.4826 * float(np.median(np.abs(diff))) / np.sqrt(2.0)


def _nearest_peaks(signed: np.ndarray, s: np.ndarray, floor: float, search: np.ndarray, valid: np.ndarray):
    """Per column, the sub-sample offset and value of the local maximum above ``floor`` nearest s = 0, within
    the column's ``search`` (C,), only where ``valid`` (the shape of ``signed``) holds at it and both its
    neighbours (the parabola through them is the image's own)."""
    c = signed.shape[1]
    if signed.shape[0] < 3 or not c:
        return np.full(c, np.nan), np.full(c, np.nan)
    mid = signed[1:-1]
    peak = (mid >= signed[:-2]) & (mid > signed[2:]) & (mid > floor) & (np.abs(s[1:-1])[:, None] <= search[None, :])
    peak &= valid[1:-1] & valid[:-2] & valid[2:]
    dist = np.where(peak, np.abs(s[1:-1])[:, None], np.inf)
    row = dist.argmin(axis=0)  # index into mid
    ok = np.isfinite(dist[row, np.arange(c)])
    cols = np.arange(c)
    y0, y1, y2 = signed[row, cols], signed[row + 1, cols], signed[row + 2, cols]
    denom = y0 - 2 * y1 + y2
    shift = np.where(np.abs(denom) > 1e-12, 0.5 * (y0 - y2) / np.where(np.abs(denom) > 1e-12, denom, 1.0), 0.0)
    ds = s[1] - s[0]
    pos = s[row + 1] + np.clip(shift, -0.5, 0.5) * ds
    return np.where(ok, pos, np.nan), np.where(ok, y1, np.nan)


def _fit(seg, t, col_s, col_v, polarity, m, floor, inlier_px) -> GuidedMeasure:
    """Robust line ``s = a + b t`` per segment through its columns' responses (all segments at once)."""
    counts = np.bincount(seg, minlength=m)
    ok = np.isfinite(col_s)
    ss = np.where(ok, col_s, 0.0)
    first = np.minimum(np.concatenate([[0], np.cumsum(counts)[:-1]]), max(len(t) - 1, 0))
    last = np.minimum(first + np.maximum(counts, 1) - 1, max(len(t) - 1, 0))
    # the columns are centred on the segment: a is at its middle
    tm = t - (0.5 * (t[first] + t[last]))[seg] if len(t) else t
    a, b = _group_median(np.where(ok, col_s, np.nan), seg, m), np.zeros(m)
    live = np.bincount(seg, weights=ok, minlength=m) >= 3
    for _ in range(2):  # inliers of the current line, then the least-squares line through them
        keep = ok & live[seg] & (np.abs(ss - (a[seg] + b[seg] * tm)) <= inlier_px)
        n = np.bincount(seg, weights=keep, minlength=m)
        live &= n >= 3
        a_new, b_new = _line_sums(tm, ss, keep & live[seg], seg, m)
        a, b = np.where(live, a_new, a), np.where(live, b_new, b)
    keep = ok & (np.abs(ss - (a[seg] + b[seg] * tm)) <= inlier_px)
    n = np.bincount(seg, weights=keep, minlength=m)
    good = (np.bincount(seg, weights=ok, minlength=m) >= 3) & (n >= 3)
    inlier = keep & good[seg]
    resid = np.where(inlier, ss - (a[seg] + b[seg] * tm), 0.0)
    nn = np.maximum(n, 1)
    offset = np.where(good, a, np.nan)
    slope = np.where(good, b, 0.0)
    rms = np.where(good, np.sqrt(np.bincount(seg, weights=resid * resid, minlength=m) / nn), np.nan)
    fraction = np.where(good, n / np.maximum(counts, 1), 0.0)
    strength = np.where(good, _group_median(np.where(inlier, col_v, np.nan), seg, m), np.nan)
    return GuidedMeasure(offset, slope, rms, fraction, strength, polarity, seg, t, col_s, inlier, floor)


def _group_median(values: np.ndarray, group: np.ndarray, m: int) -> np.ndarray:
    """(m,) median of the finite ``values`` of each group (NaN where none), as ``np.median`` takes it."""
    finite = np.isfinite(values)
    v, g = values[finite], group[finite]
    order = np.lexsort((v, g))
    v, g = v[order], g[order]
    n = np.bincount(g, minlength=m)
    start = np.concatenate([[0], np.cumsum(n)[:-1]])
    lo, hi = start + (n - 1) // 2, start + n // 2
    has = n > 0
    out = np.full(m, np.nan)
    out[has] = 0.5 * (v[lo[has]] + v[hi[has]])
    return out


def _line_sums(t: np.ndarray, s: np.ndarray, keep: np.ndarray, group: np.ndarray, m: int):
    """Least-squares ``s = a + b t`` per group over the ``keep`` samples: (a, b), each (m,)."""
    w = keep.astype(float)
    n = np.bincount(group, weights=w, minlength=m)
    st = np.bincount(group, weights=w * t, minlength=m)
    ss = np.bincount(group, weights=w * s, minlength=m)
    stt = np.bincount(group, weights=w * t * t, minlength=m)
    sts = np.bincount(group, weights=w * t * s, minlength=m)
    den = n * stt - st * st
    b = np.where(np.abs(den) > 1e-12, (n * sts - st * ss) / np.where(np.abs(den) > 1e-12, den, 1.0), 0.0)
    a = np.where(n > 0, (ss - b * st) / np.maximum(n, 1), np.nan)
    return a, b


def guided_segments(
    segments: np.ndarray,
    measure: GuidedMeasure,
    *,
    max_gap_px: float = 3.0,
    min_run_px: float = 5.0,
) -> tuple[np.ndarray, np.ndarray]:
    """The runs of inlier responses of each segment as image segments on its fitted edge.

    Parameters
    ----------
    segments : (M, 4) ndarray
        The expected segments that ``measure`` was measured along.
    measure : GuidedMeasure
    max_gap_px : float, optional
        Inlier columns farther apart than this along a segment start a new run (px).
    min_run_px : float, optional
        Shorter runs are left out (px).

    Returns
    -------
    found : (K, 4) ndarray
        ``[x1, y1, x2, y2]`` of every run, on the fitted edge ``offset + slope * (t - middle)``.
    segment : (K,) ndarray of int
        The expected segment of each run.

    Examples
    --------
    >>> img = cv2.GaussianBlur(np.where(np.arange(40)[:, None] >= 20, 30.0, 0.0) + np.zeros((1, 60)), (0, 0), 1.0)
    >>> seg = np.array([[5.0, 18.0, 55.0, 18.0]])
    >>> found, which = guided_segments(seg, measure_along(img, seg, search_px=4.0))
    >>> np.round(found, 2).tolist(), which.tolist()
    ([[7.0, 19.5, 53.0, 19.5]], [0])
    """
    segments = np.asarray(segments, float).reshape(-1, 4)
    idx = np.flatnonzero(measure.inlier)
    if not len(idx):
        return np.zeros((0, 4)), np.zeros(0, np.int64)
    seg, t = measure.column_segment[idx], measure.column_t[idx]
    new = np.concatenate([[True], (seg[1:] != seg[:-1]) | (np.diff(t) > max_gap_px)])
    first, last = np.flatnonzero(new), np.concatenate([np.flatnonzero(new)[1:] - 1, [len(idx) - 1]])
    keep = t[last] - t[first] >= min_run_px
    first, last, rseg = first[keep], last[keep], seg[first[keep]]
    length, u, n = segment_frames(segments[rseg])
    mid = 0.5 * length
    ends = []
    for tt in (t[first], t[last]):
        s = measure.offset[rseg] + measure.slope[rseg] * (tt - mid)
        ends.append(segments[rseg, :2] + tt[:, None] * u + s[:, None] * n)
    return np.concatenate(ends, axis=1), rseg
