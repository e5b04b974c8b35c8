"""A pothole crossed by a shadow, found whole by its own outline (issue 9).

The light of the shadows (``hephaestos.vision._shadow_light``) is read from
the ground beside a white, and where a shadow ends inside a white or merges
with the ground's dark patches beyond it the shaded part of the white is
read as ground: the white is found as its lit piece only, too small for the
model. The white's outline does not depend on the light: across it the
white is brighter than the ground next to it by the same contrast in the
light and in the shade. So a piece of a white beside a shadow is taken as
part of the model's image when

* the piece's outline in the light (away from any shadow's edge) is an arc
  of the ellipse the model makes there: its centre is fitted with the
  expected shape (axes and angle from the camera) held, and the fitted size
  is within the model's tolerance;
* along that whole ellipse, light or shade, the image just inside is
  brighter than just outside by a good part of the white's own contrast
  (most of the way round: where a shadow's edge crosses the outline the two
  sides lie in different light);
* the part of the ellipse the piece does not cover lies in shadow, or is
  itself brighter than the lit ground by the white's contrast bar.

The ellipse then replaces the piece and the pieces inside it, as one blob.
A piece may also be about the model's size but holed: a band across a
white's middle leaves its lit rims joined round the dark core into a ring,
which the fill check rejects; it is tried the same way (it may spill out
of the ellipse by a lane line's stub as much as :func:`trim_to_outline`
cuts off).

The same outline serves two other checks: a blob too large for the model
(a far pothole with a stub of the lane line it lies on) is cut to the
model's ellipse fitted to its outline (:func:`trim_to_outline`), and an
accepted blob that only the light of the shadows made bright, with no
white's contrast along its outline (a grass patch beside a pole's band), is
left out (:func:`drop_shade_lifted`).
"""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.domain_db.potholes import MatchCriteria
from hephaestos.surveys._outline_fit import fitted_ellipse, outline_of
from hephaestos.vision.blobs import Blobs, relabel
from hephaestos.vision._shadow_light import DEAD_ZONE, edge_reach

__all__ = ["complete_in_shadow", "drop_shade_lifted", "trim_to_outline"]

_ANGLES = 72  # samples round a hypothesised outline
_AROUND = 0.75  # fraction of them that must show the white's contrast
_MAX_OUTSIDE = 0.1  # the lit piece lies inside the ellipse but for this fraction of its own area
_MIN_STRETCH = 0.125  # a rest bordering at least this much of the ellipse's outline shows it along its stretch
_SOME_OUTLINE = 0.1  # a white shows its contrast along at least this much of its outline, shaded or not
_MIN_FILL = MatchCriteria().min_fill  # below it a blob about the model's size is holed or ragged
_MIN_PART = 0.25  # a piece whose whole outline is fitted is at least this much of the model's area
_JUDGED = 0.5  # the contrast is judged at least at this fraction of the points round an ellipse
_MAX_TRIMMED = 2.0  # a blob is cut to the model's ellipse when the ellipse may be at least half of it
_THIN = 0.75  # outside a white's ellipse, a part of inscribed radius under this of its b is a line's stub
_BLUR_MARGIN = 0.5  # px the contrast reads stand beyond the fit's step: half the ratio image's smoothing sigma


def complete_in_shadow(blobs: Blobs, match, camera, model, *, unfound: bool = False) -> Blobs:
    """``blobs`` with each piece of a shadowed white too small for the model that passes the outline test redrawn whole.

    ``match`` is ``match_potholes(blobs, camera, model)``; returns ``blobs``
    itself when nothing changes (no shadow in view, or no piece passes).
    With ``unfound`` (the light of the shadows was looked for), a frame in
    which it found no shadow is tried too, its large pieces only (at least
    a quarter of the model's area): a faint shadow on dark ground (asphalt,
    0.61 of the light: seed 5053, frame 29, 800x600 and 1280x960) is not
    found, yet dims a white of high contrast below the blob threshold
    (the midpoint of ground and white), and only the lit piece is left. With
    no light of the shadows the rest must be a white by its own contrast.
    """
    factor = blobs.threshold.shadow
    if not len(blobs) or (factor is None and not unfound):
        return blobs
    tol = model.size_tolerance
    with np.errstate(invalid="ignore"):
        # Too small, rejected or not (a lit piece whose axes pass the match alone is accepted with its
        # centre off: seed 5050, 800x600, frame 8, 0.63 of the area, 3.2 % off), or about the size but
        # holed or ragged: a shadow across a white's middle leaves its lit rims round a dark core, a ring
        # the fill check rejects.
        candidate = match.located & ((match.area_ratio < 1.0 - tol)
                                     | (~match.is_pothole & (match.fill_ratio < _MIN_FILL)
                                        & (match.area_ratio <= 1.0 + tol)))
        if factor is None:
            candidate &= match.area_ratio >= _MIN_PART
    if not candidate.any():
        return blobs
    if factor is None:  # no shadow's light, nor its edges
        image, factor = blobs.threshold.ratio, np.ones_like(blobs.threshold.ratio)
        change = np.zeros_like(factor)
    else:
        image = blobs.threshold.ratio * factor  # the image over the smooth light alone: contrasts of the image's own
        change = _shadow_change(factor)
    threshold = _contrast_bar(blobs.threshold)
    if not np.isfinite(threshold):
        return blobs
    labels = blobs.labels.copy()
    boxes = _boxes(labels)
    done = np.zeros(len(blobs), bool)
    for i in np.flatnonzero(candidate)[np.argsort(-blobs.area[candidate])]:  # a few dozen pieces per frame
        if done[i]:
            continue
        # The fit reads the piece's box, padded by the model's size (the reach of the edge test).
        win = _window(boxes[blobs.label[i]], int(np.ceil(match.expected_major_px[i])) + 2, labels.shape)
        near = labels[win] == blobs.label[i]
        if not near.any():
            continue
        # A holed piece of about the model's size may spill out of it by a stub of a lane line, as much as
        # trim_to_outline cuts off a blob too large; a smaller piece lies inside but for a sliver.
        spill = _MAX_OUTSIDE if match.area_ratio[i] < 1.0 - tol else tol
        depth = _edge_depth(boxes[blobs.label[i]], factor, match.expected_major_px[i])
        lit = change[win] <= depth
        fits = _centre_fits(near, lit, camera, model, blobs.centroid[i], offset=(win[1].start, win[0].start),
                            whole=match.area_ratio[i] >= _MIN_PART)
        # The piece over the whole image only for a fit to check: most pieces of a large frame get none.
        ellipse = next((e for e in fits if _holds(e, labels == blobs.label[i], image, factor, threshold,
                                                  blobs.threshold.ground, spill, (change, depth))), None)
        if ellipse is None:
            continue
        inside = _inside(ellipse, blobs.centroid)
        done |= inside
        labels[np.isin(labels, blobs.label[inside])] = 0
        labels[_filled(ellipse, labels.shape)] = blobs.label[i]
    return relabel(blobs, labels) if done.any() else blobs


def _centre_fits(piece: np.ndarray, lit: np.ndarray, camera, model, start: np.ndarray, offset, whole: bool = True):
    """The model's ellipse on the piece's outline away from shadows' edges, then on its whole outline (lazily).

    However small the piece, its arc must fix the centre well within the
    reads across the outline (half their step), or the fit is not given. A
    band along a white and about as wide as it puts most of the white's
    outline within a shadow's edge reach: what is left away from the edges
    is the band's ends and a lane line's stub, and the fit goes astray (seed
    5044, frame 13, 640x480: 44 of 233 outline pixels, 19 of them on the
    white's ellipse; 800x600: 83 px off along the major axis, yet its error
    within the bar). The white's outline in the shade is its own all the
    same (its contrast is the same there), so the whole outline is fitted
    next, when the edges hide most of it and the first fit fails or fails
    the checks after it (the contrast round the ellipse, the rest in
    shadow), which do not change.
    """
    outline = outline_of(piece)
    # The vote's band widened (see fitted_ellipse), and the whole outline fitted, only for a piece that may
    # be much of a white (``whole``); the latter only where the edges hide most of its outline:
    # elsewhere the lit arcs are the white's, and the false shade's edges hide most of the outline of
    # grass's small pieces, hundreds per large frame, which a second fit would only cost time on.
    hidden = whole and (outline & ~lit).sum() > (outline & lit).sum()
    for part in (lit, np.ones_like(lit)) if hidden else (lit,):
        ellipse, error = fitted_ellipse(outline, part, camera, model, start, offset=offset, widen=whole)
        if ellipse is not None and error <= 0.5 * _step(ellipse[2]):
            yield ellipse


def trim_to_outline(blobs: Blobs, match, camera, model) -> Blobs:
    """``blobs`` with each rejected blob too large for the model cut to the model's ellipse on its own outline.

    A far pothole on a lane line makes one blob with a stub of the line where
    the two join: thicker there than the line, the stub outlasts the split
    opening (a disc about the pothole's semi-minor axis) and widens the blob
    past the tolerance (seed 5014, bundled camera, frame 19: minor axis 1.32
    of the model's). The pothole's own outline is most of the blob's: the
    model's ellipse is fitted to it as in :func:`complete_in_shadow`
    (the shape the camera's, the centre voted by the outline away from
    shadows' edges; then its whole outline, where a band hides most of it)
    and kept when the blob covers it (but for the size tolerance of its
    area), at most the tolerance of the blob lies outside it but for parts
    thinner than the white (:func:`_cuts_to`), and the white's contrast shows
    most of the way round it; the blob is then cut to the ellipse. The blob
    may be up to twice the model's area: a false shade beside a white lifts
    a grass patch joined to it (seed 5068, frame 22, grass, bundled camera:
    1.74 of the model's area). Returns ``blobs`` itself when nothing changes.
    """
    if not len(blobs):
        return blobs
    tol = model.size_tolerance
    with np.errstate(invalid="ignore"):
        candidate = (match.located & ~match.is_pothole & (match.area_ratio >= 1.0 - tol)
                     & (match.area_ratio <= _MAX_TRIMMED)
                     & ((match.major_ratio > 1.0 + tol) | (match.minor_ratio > 1.0 + tol)))
    if not candidate.any():
        return blobs
    factor = blobs.threshold.shadow
    threshold = _contrast_bar(blobs.threshold)
    if not np.isfinite(threshold):
        return blobs
    image = blobs.threshold.ratio if factor is None else blobs.threshold.ratio * factor
    change = None if factor is None else _shadow_change(factor)
    labels = blobs.labels.copy()
    boxes = _boxes(labels)
    cut = False
    for i in np.flatnonzero(candidate):  # a few blobs per frame
        piece = labels == blobs.label[i]
        depth = np.inf if factor is None else _edge_depth(boxes[blobs.label[i]], factor, match.expected_major_px[i])
        lit = np.ones(piece.shape, bool) if factor is None else change <= depth
        outline = outline_of(piece)
        # A band along the white hides most of its outline within its edges: the arcs left lit are the
        # stub's, and the fit goes astray; the whole outline is fitted next (as in _centre_fits).
        for part in (lit,) if factor is None else (lit, np.ones_like(lit)):
            ellipse = fitted_ellipse(outline, part, camera, model, blobs.centroid[i])[0]
            if ellipse is not None and _cuts_to(ellipse, piece, tol) and _around(
                    ellipse, image, threshold, None if factor is None else (change, depth)) >= _AROUND:
                labels[piece & ~_filled(ellipse, piece.shape)] = 0
                cut = True
                break
    return relabel(blobs, labels) if cut else blobs


def _cuts_to(ellipse, piece: np.ndarray, tol: float) -> bool:
    """The piece covers the ellipse (but for ``tol``) and what lies outside it is a line's stub or a sliver.

    Outside the ellipse at most ``tol`` of the piece, not counting the parts
    thinner than the white (inscribed radius under :data:`_THIN` of its
    semi-minor axis): a lane line near the camera is wider than the split
    disc sized by a far white on it, and its stub to the image's bottom
    outlasts the opening (seed 5066, frame 6, gravel, bundled camera: a stub
    of 0.46 of the blob, 4.6 px in inscribed radius, the white's b 8.0 px).
    """
    filled = _filled(ellipse, piece.shape)
    if (piece & filled).sum() < (1.0 - tol) * filled.sum():
        return False
    outside = (piece & ~filled).astype(np.uint8)
    n, parts = cv2.connectedComponents(outside, connectivity=8)
    radius = np.zeros(n)
    np.maximum.at(radius, parts[outside > 0], cv2.distanceTransform(outside, cv2.DIST_L2, 3)[outside > 0])
    thick = (radius >= _THIN * ellipse[2])[parts] & (outside > 0)
    return bool(thick.sum() <= tol * piece.sum())


def drop_shade_lifted(blobs: Blobs, match) -> Blobs:
    """``blobs`` without the accepted blobs that only the light of the shadows made bright: no white's outline.

    Near a shadow the light of the shadows is carried along its edges into
    whatever lies between two dark reads that agree, and on textured ground
    (grass beside a pole's band) a light patch between dark ones is given a
    shadow's light that it does not lie in: over that light it reads as
    bright as a white (seed 5017, bundled camera, frame 24: a grass patch
    1.2 times the lit ground, given 0.75, read 1.6). A white, in the light or
    in a shadow, is brighter than the ground just outside its outline by its
    own contrast in the image over the smooth light (the shadow's light is
    the same either side); a texture patch is not. So an accepted blob whose
    mean light of the shadows is below ``1 - DEAD_ZONE`` is kept only when
    half that contrast (half the way to the bar of :func:`complete_in_shadow`)
    shows along some of its own outline (a tenth: where a shadow's edge
    crosses a white, or the light is wrong along its rim, much of it does
    not; on seeds 5008-5010 a shadow-crossed pothole showed it on 0.38-0.73
    of its outline, a texture patch on none). Returns ``blobs`` itself when
    none goes.
    """
    factor = blobs.threshold.shadow
    if factor is None or not match.is_pothole.any():
        return blobs
    labels = blobs.labels
    n = int(labels.max(initial=0)) + 1
    lab = labels.ravel()
    light = np.bincount(lab, factor.ravel().astype(np.float64), n) / np.maximum(np.bincount(lab, minlength=n), 1)
    suspect = np.flatnonzero(match.is_pothole & (light[blobs.label] < 1.0 - DEAD_ZONE))
    if not len(suspect):
        return blobs
    threshold = _contrast_bar(blobs.threshold)
    image = blobs.threshold.ratio * factor
    bar = 1.0 + 0.5 * (threshold - 1.0)  # half the way to the bar: some of a white's outline clears it
    gone = [i for i in suspect
            if _edge_contrast(labels == blobs.label[i], image, max(2.0, 0.15 * blobs.semi_minor[i]), bar)
            < _SOME_OUTLINE]
    if not gone:
        return blobs
    return relabel(blobs, np.where(np.isin(labels, blobs.label[gone]), 0, labels))


def _edge_contrast(piece: np.ndarray, image: np.ndarray, step: float, threshold: float) -> float:
    """The fraction of the piece's outline pixels where the image ``step`` px inside is ``threshold`` times that outside.

    Inside and outside are along the normal of the piece's outline (the
    gradient of the piece's mask, lightly smoothed), in its bounding box.
    """
    ys, xs = np.nonzero(piece)
    pad = int(np.ceil(step)) + 3
    y0, x0 = max(ys.min() - pad, 0), max(xs.min() - pad, 0)
    y1, x1 = min(ys.max() + pad + 1, piece.shape[0]), min(xs.max() + pad + 1, piece.shape[1])
    box = piece[y0:y1, x0:x1].astype(np.uint8)
    outline = outline_of(box > 0)
    soft = cv2.GaussianBlur(box.astype(np.float32), (0, 0), 1.0)
    gx, gy = cv2.Sobel(soft, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(soft, cv2.CV_32F, 0, 1, ksize=3)
    v, u = np.nonzero(outline)
    norm = np.maximum(np.hypot(gx[v, u], gy[v, u]), 1e-6)
    nx, ny = -gx[v, u] / norm, -gy[v, u] / norm  # outward: the mask falls off across the outline
    px, py = (u + x0).astype(np.float32), (v + y0).astype(np.float32)

    def read(sign):
        return cv2.remap(image, (px + sign * step * nx)[None].astype(np.float32),
                         (py + sign * step * ny)[None].astype(np.float32), cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)[0]

    with np.errstate(invalid="ignore", divide="ignore"):
        contrast = read(-1.0) / read(1.0)
    return float(np.mean(contrast >= threshold)) if len(contrast) else 0.0


def _contrast_bar(chosen) -> float:
    """The contrast across a white's outline that counts: halfway from the ground's to the white's, in log.

    The white's own contrast is ``w / m`` (its level over the ground's); a
    read a few px either side of an outline on textured ground falls short
    of it now and then, so the bar is its geometric mean with 1, and at
    least three sigmas of the contrast of two reads of plain ground.
    """
    m, s = chosen.ground, chosen.spread
    return max(float(np.sqrt(chosen.bright_mode / m)), 1.0 + 3.0 * np.sqrt(2.0) * s / m)


def _shadow_change(factor: np.ndarray) -> np.ndarray:
    """How much the light changes within a shadow's edge reach of each pixel (0 away from shadows' edges)."""
    box = np.ones((2 * int(np.ceil(edge_reach(factor.shape))) + 1,) * 2, np.uint8)
    return cv2.dilate(factor, box) - cv2.erode(factor, box)


def _edge_depth(box, factor: np.ndarray, reach: float) -> float:
    """The change of light within a shadow's edge reach that marks an edge near a piece: half the shadow's depth.

    Half the depth of the darkest shadow within ``reach`` of the piece's
    ``box`` (``[y0, y1, x0, x1]``, inclusive): the false shade of a textured
    ground (its dips read as faint shadows) changes the light by less than
    a real shadow's edge does.
    """
    y0, y1, x0, x1 = (int(v) for v in box)
    r = int(np.ceil(reach))
    window = factor[max(y0 - r, 0):y1 + r + 1, max(x0 - r, 0):x1 + r + 1]
    return max(2.0 * DEAD_ZONE, 0.5 * (1.0 - float(window.min())))


def _boxes(labels: np.ndarray) -> np.ndarray:
    """Per label, the bounding box of its pixels: rows (label, [y0, y1, x0, x1]), inclusive."""
    ys, xs = np.nonzero(labels)
    lab = labels[ys, xs]
    n = int(labels.max(initial=0)) + 1
    box = np.zeros((n, 4), np.int64)
    box[:, 0] = box[:, 2] = np.iinfo(np.int64).max
    np.minimum.at(box[:, 0], lab, ys)
    np.maximum.at(box[:, 1], lab, ys)
    np.minimum.at(box[:, 2], lab, xs)
    np.maximum.at(box[:, 3], lab, xs)
    return box


def _window(box, pad: int, shape) -> tuple[slice, slice]:
    """The box grown by ``pad`` px, within the image."""
    y0, y1, x0, x1 = (int(v) for v in box)
    return (slice(max(y0 - pad, 0), min(y1 + pad + 1, shape[0])), slice(max(x0 - pad, 0), min(x1 + pad + 1, shape[1])))


def _around(ellipse, image: np.ndarray, threshold: float, edges=None) -> float:
    """The fraction of the judged points round the ellipse where the image just inside is ``threshold`` times that outside."""
    shows, judged, _ = _ring(ellipse, image, threshold, edges)
    return _share(shows, judged)


def _share(shows: np.ndarray, judged: np.ndarray) -> float:
    """The fraction of the counted points that ``show`` the contrast; 0 when under half the points count.

    A point counts when it is ``judged`` or shows the contrast all the same:
    a read at a shadow's edge that shows the white's contrast is one of the
    white's (the light of the shadows is wrong inside a shaded white, and
    so is where it puts the edge: seed 5005, 800x600, frame 16), one that
    does not says nothing of it.
    """
    counted = judged | shows
    n = int(counted.sum())
    return float(shows.sum()) / n if n and n >= _JUDGED * len(judged) else 0.0


def _ring(ellipse, image: np.ndarray, threshold: float, edges=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per point round the ellipse: whether the contrast shows, whether the point is judged; the inside reads' px.

    The image just inside is ``threshold`` times that outside where it
    shows. A point is judged when both its reads lie in the image and, with
    ``edges`` = ``(change, depth)`` (the light's change within a shadow's edge
    reach, :func:`_shadow_change`, and the change that marks an edge there,
    :func:`_edge_depth`), the outline there is no shadow's edge: across one
    the two reads lie in different light, and where the edge runs along the
    outline (a band's side just outside a white) it says nothing of the
    white (seed 5051, 640x480, frame 18: 15 of 72 points). A white near the
    image's side has its outside reads beyond it there (the same frame: 5).
    """
    (cx, cy), a, b, angle = ellipse
    t = np.radians(angle)
    e1, e2 = np.array([np.cos(t), np.sin(t)]), np.array([-np.sin(t), np.cos(t)])
    phi = np.linspace(0, 2 * np.pi, _ANGLES, endpoint=False)
    # Half a pixel beyond the fit's own tolerance (_step): the ratio image carries its 1 px smoothing on
    # top of the camera's blur, and reads 2 px either side of a small white's outline fell within it.
    step = _step(b) + _BLUR_MARGIN
    ring = np.outer(a * np.cos(phi), e1) + np.outer(b * np.sin(phi), e2)  # (n, 2) offsets on the outline
    radial = ring / np.linalg.norm(ring, axis=1, keepdims=True)

    def read(source, offsets):
        xy = np.array([cx, cy]) + offsets
        return cv2.remap(source, xy[:, 0].astype(np.float32)[None], xy[:, 1].astype(np.float32)[None],
                         cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)[0]

    inner, outer = read(image, ring - step * radial), read(image, ring + step * radial)
    judged = np.isfinite(inner) & np.isfinite(outer)
    if edges is not None:
        change, depth = edges
        with np.errstate(invalid="ignore"):
            judged &= read(change, ring) <= depth
    with np.errstate(invalid="ignore", divide="ignore"):
        shows = inner / outer >= threshold
    return shows, judged, np.array([cx, cy]) + ring - step * radial


def _step(b: float) -> float:
    """How far (px) either side of an outline of semi-minor axis ``b`` its contrast is read: beyond its blur."""
    return max(2.0, 0.15 * b)


def _holds(ellipse, piece: np.ndarray, image: np.ndarray, factor: np.ndarray, threshold: float,
           ground: float, spill: float = _MAX_OUTSIDE, edges=None) -> bool:
    """The white's contrast most of the way round the ellipse, the piece inside it, the rest of it a shaded white.

    The rest is a white the light left below the blob threshold: in shadow
    by the light of the shadows, or, where that light missed the shadow (a
    band along a white near the image's edge, whose far side has too little
    ground to read), itself brighter than the lit ground by the white's
    contrast bar.
    """
    shows, judged, inside = _ring(ellipse, image, threshold, edges)
    if _share(shows, judged) < _AROUND:
        return False
    filled = _filled(ellipse, piece.shape)
    area = piece.sum()
    if (piece & ~filled).sum() > spill * area:
        return False
    rest = filled & ~piece
    if not rest.any():
        return False
    if float(np.mean(factor[rest])) < 1.0 - DEAD_ZONE or float(np.median(image[rest])) >= threshold * ground:
        return True
    # A shadow too faint or too short for its light to be carried in dims the rest and the ground beside
    # it alike: the rest is a white when its own stretch of the outline shows the white's contrast.
    h, w = rest.shape
    u, v = np.rint(inside).astype(int).T
    on = (u >= 0) & (u < w) & (v >= 0) & (v < h)
    by_rest = np.zeros(len(shows), bool)
    by_rest[on] = rest[v[on], u[on]]
    return bool(by_rest.sum() >= _MIN_STRETCH * len(shows) and _share(shows[by_rest], judged[by_rest]) >= _AROUND)


def _filled(ellipse, shape) -> np.ndarray:
    """The ellipse's pixels."""
    (cx, cy), a, b, angle = ellipse
    out = np.zeros(shape, np.uint8)
    k = 16  # cv2.ellipse's sub-pixel shift of 4 bits
    cv2.ellipse(out, (int(round(cx * k)), int(round(cy * k))), (int(round(a * k)), int(round(b * k))), angle,
                0, 360, 1, -1, cv2.LINE_8, 4)
    return out > 0


def _inside(ellipse, points: np.ndarray) -> np.ndarray:
    """Which points lie inside the ellipse."""
    (cx, cy), a, b, angle = ellipse
    t = np.radians(angle)
    d = np.asarray(points, float) - [cx, cy]
    u = d[:, 0] * np.cos(t) + d[:, 1] * np.sin(t)
    v = -d[:, 0] * np.sin(t) + d[:, 1] * np.cos(t)
    return (u / a) ** 2 + (v / b) ** 2 <= 1.0
