"""Tracking lines through an image sequence (seed 002, 2.6-2.7; issue 11).

Two trackers, both returning the seed's index matrix (2.6: a row per track,
a column per image, the line of that image or none):

- :func:`track_endpoint_boxes` is the seed's own (2.7): a box of ``box``
  pixels around each endpoint, both endpoints of a line in the next image must
  fall in the boxes of the line in the image before, lost lines are sought in
  the later images (2.7.3) and lines that appear later start tracks of their
  own (2.7.4). It is the peer of the benchmarks.
- :func:`track_lines` predicts where each track's line is in the next frame
  from the known camera motion (the camera matrices of the frames, given as
  arrays so that this layer needs no database): before a track's depth is
  known, its line is carried to the frame for depths across ``depth_range``
  and onto horizontal planes across ``height_range`` (the epipolar constraint
  of seed 002, 3.1: a point of the line stays on its epipolar line); once
  two or more of its planes meet at an angle, the 3-D line they give is
  projected. Candidates are matched by line geometry (angle,
  distance from the predicted line, overlap with its predicted extent), so a
  line split into pieces differently in two frames is still one track (all
  its pieces are merged into one observation), and a track keeps the
  polarity of its edge where lines of both fit it; a track is predicted over
  frames where it is missing (occlusion) for up to ``max_gap`` frames; lines
  not matched start new tracks (tracks that start late), and tracks whose
  line left the view end early. A track also ends where the image of
  another, distinct 3-D line (another track's) comes within the matching
  tolerance of its own: a match there cannot tell the two apart, and once
  one is hidden the track would go on along the other at another depth.

Segments are ``[x1, y1, x2, y2]`` in ideal (undistorted) pixels, so that
the camera matrices ``K [R | t]`` apply.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from hephaestos.geometry.lines3d import camera_centres, intersect_planes, observation_planes
from hephaestos.vision._line_match import match_costs, pair_costs, within_turn

__all__ = ["Tracks", "track_endpoint_boxes", "track_lines"]

_MIN_SPAN = np.radians(0.2)  # planes meeting at less than this give no usable 3-D prediction


@dataclass(frozen=True)
class Tracks:
    """Lines tracked through a sequence: the seed's index matrix and the observations.

    Attributes
    ----------
    index : (T, F) ndarray of int
        Row of the frame's segments each track takes (its longest piece); -1 where it has none.
    segments : (T, F, 4) ndarray
        The track's observation in each frame (its pieces merged into one
        segment); NaN where it has none.
    pieces : (T, F) ndarray of int
        How many of the frame's segments the observation merges.
    """

    index: np.ndarray
    segments: np.ndarray
    pieces: np.ndarray

    def __len__(self) -> int:
        return len(self.index)

    @property
    def observed(self) -> np.ndarray:
        """(T, F) bool: where each track has an observation."""
        return self.index >= 0

    def frames(self, track: int) -> np.ndarray:
        """The frames track ``track`` is observed in."""
        return np.flatnonzero(self.index[track] >= 0)

    def gaps(self) -> np.ndarray:
        """(T,) frames missing between each track's first and last observation (filled in over an occlusion)."""
        obs = self.observed
        first = np.argmax(obs, axis=1)
        last = obs.shape[1] - 1 - np.argmax(obs[:, ::-1], axis=1)
        return last - first + 1 - obs.sum(axis=1)


def _as_frames(segments: Sequence[np.ndarray]) -> list[np.ndarray]:
    return [np.asarray(s, float).reshape(-1, 4) for s in segments]


def _build(rows: list[dict[int, tuple[int, np.ndarray, int]]], n_frames: int) -> Tracks:
    index = np.full((len(rows), n_frames), -1, int)
    segs = np.full((len(rows), n_frames, 4), np.nan)
    pieces = np.zeros((len(rows), n_frames), int)
    for t, row in enumerate(rows):
        for f, (i, s, n) in row.items():
            index[t, f], segs[t, f], pieces[t, f] = i, s, n
    return Tracks(index, segs, pieces)


# ---------------------------------------------------------------- the seed's tracker


def track_endpoint_boxes(segments: Sequence[np.ndarray], *, box: float = 5.0) -> Tracks:
    """The seed's tracker (seed 002, 2.7): both endpoints within a box of the line's last place.

    Parameters
    ----------
    segments : sequence of (M_f, 4) arrays
        The lines of each frame.
    box : float, optional
        Half the side of the search box around each endpoint (px); the seed
        recommends 5 for its camera (1.4 px of motion between images).

    Returns
    -------
    Tracks
        One track per line of the first frame and per line first matched
        later; every track is sought in every later frame from where it was last seen.
    """
    frames = _as_frames(segments)
    rows: list[dict] = [{0: (i, s, 1)} for i, s in enumerate(frames[0])]
    last = [s for s in frames[0]]
    for f in range(1, len(frames)):
        cur = frames[f]
        taken = np.zeros(len(cur), bool)
        if len(last) and len(cur):
            prev = np.asarray(last)
            # Chebyshev distance of both endpoints, the lines taken either way round.
            same = np.abs(prev[:, None, :] - cur[None]).max(axis=2)
            flipped = np.abs(prev[:, None, :] - cur[None][..., [2, 3, 0, 1]]).max(axis=2)
            cost = np.minimum(same, flipped)
            for t in np.argsort(cost.min(axis=1), kind="stable"):
                order = np.argsort(cost[t], kind="stable")
                for i in order:
                    if cost[t, i] > box:
                        break
                    if not taken[i]:
                        taken[i] = True
                        rows[t][f] = (int(i), cur[i], 1)
                        last[t] = cur[i]
                        break
        for i in np.flatnonzero(~taken):
            rows.append({f: (int(i), cur[i], 1)})
            last.append(cur[i])
    return _build(rows, len(frames))


# ---------------------------------------------------------------- prediction from the motion


def _normalised(P: np.ndarray) -> np.ndarray:
    # Scale each matrix so that its third row gives the depth: |P[2, :3]| = 1 and det(P[:, :3]) > 0.
    m = P[:, :, :3]
    scale = np.linalg.norm(m[:, 2], axis=1) * np.sign(np.linalg.det(m))
    return P / scale[:, None, None]


class _Track:
    __slots__ = ("row", "frames", "segs", "line", "last", "closed")

    def __init__(self, f: int, i: int, seg: np.ndarray, n: int) -> None:
        self.row = {f: (i, seg, n)}
        self.frames, self.segs, self.line, self.last, self.closed = [f], [seg], None, f, False

    def add(self, f: int, i: int, seg: np.ndarray, n: int, P: np.ndarray | None) -> None:
        self.row[f] = (i, seg, n)
        self.frames.append(f)
        self.segs.append(seg)
        self.last = f
        self.line = None
        if P is not None and len(self.frames) >= 2:
            planes = observation_planes(P[self.frames], np.asarray(self.segs))
            direction, point, _, across = intersect_planes(planes)
            if across[-1] > np.sin(_MIN_SPAN / 2) * across[0]:
                self.line = (point, direction)


def _depth_samples(P: np.ndarray, C: np.ndarray, depth_range: tuple[float, float], least: int,
                   spacing_px: float) -> np.ndarray:
    """Depths evenly in inverse depth over ``depth_range``, at least ``least``, as close as :func:`_sample_count`."""
    near, far = depth_range
    ends = C[:, None] + np.array([near, far])[None, :, None] * P[:, None, 2, :3]  # normalised: the unit axis
    return 1.0 / np.linspace(1.0 / near, 1.0 / far, _sample_count(P, ends, least, spacing_px))


def _height_samples(P: np.ndarray, C: np.ndarray, height_range: tuple[float, float], least: int,
                    spacing_px: float) -> np.ndarray:
    """World heights (z) evenly over ``height_range``, at least ``least``, as close as :func:`_sample_count`."""
    axis = P[:, 2, :3]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (np.array(height_range)[None, :] - C[:, 2:]) / axis[:, 2:]  # (F, 2) along the axis to each height
    ends = C[:, None] + s[..., None] * axis[:, None]
    return np.linspace(height_range[0], height_range[1], _sample_count(P, ends, least, spacing_px))


def _sample_count(P: np.ndarray, ends: np.ndarray, least: int, spacing_px: float) -> int:
    """At least ``least`` samples, and so many that the two extreme points ``ends[g]`` (F, 2, 3) of each frame's
    range, carried to the next frame or the one after (a track seen once waits one frame), are at most
    ``spacing_px`` apart in the image from one sample to the next."""
    spans = [0.0]
    for step in (1, 2):
        g = np.arange(len(P) - step)
        if not len(g):
            continue
        h = np.einsum("gij,gkj->gki", P[g + step, :, :3], ends[g]) + P[g + step, None, :, 3]
        ahead = (h[..., 2] > 0).all(axis=1) & np.isfinite(h).all(axis=(1, 2))
        px = h[ahead, :, :2] / h[ahead, :, 2:]
        spans += np.linalg.norm(px[:, 0] - px[:, 1], axis=1).tolist()
    return max(least, int(np.ceil(max(spans) / spacing_px)) + 1)


def _predict_all(active: list[_Track], f: int, P: np.ndarray | None, C: np.ndarray | None,
                 depths: np.ndarray | None, heights: np.ndarray | None = None) -> np.ndarray:
    """(T, V, 4) predicted segments of the active tracks in frame ``f``.

    A track with a 3-D line is predicted by projecting it (its last
    observation's endpoints carried onto the line); one without, by carrying
    its last observation to every depth of ``depths`` (both endpoints at one
    depth: a line square to the view) and onto every horizontal plane at
    ``heights`` (a line on a horizontal face, which a tilted camera sees
    receding), V variants; the one prediction repeated for the tracks with a
    line. Without camera matrices a track is predicted where it was last seen.
    """
    last = np.array([t.segs[-1] for t in active])
    if P is None:
        return last[:, None]
    g = np.array([t.frames[-1] for t in active])
    px = np.stack([np.stack([last[:, 0], last[:, 1], np.ones(len(last))], 1),
                   np.stack([last[:, 2], last[:, 3], np.ones(len(last))], 1)], axis=2)  # (T, 3, 2)
    rays = np.swapaxes(np.linalg.solve(P[g, :, :3], px), 1, 2)  # (T, 2, 3), depth 1 along each
    X = C[g][:, None, None] + depths[None, :, None, None] * rays[:, None]  # (T, V, 2, 3)
    if heights is not None and len(heights):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (heights[None, :, None] - C[g][:, None, None, 2]) / rays[:, None, :, 2]  # (T, H, 2)
        s = np.where(s > 0, s, np.nan)  # a plane behind the camera: no variant
        X = np.concatenate([X, C[g][:, None, None] + s[..., None] * rays[:, None]], axis=1)
    for k, t in enumerate(active):
        if t.line is not None:
            point, direction = t.line
            r = rays[k] / np.linalg.norm(rays[k], axis=1, keepdims=True)
            w = point - C[g[k]]
            b = r @ direction
            s = (b * (r @ w) - w @ direction) / np.maximum(1 - b ** 2, 1e-12)
            X[k] = point + s[:, None] * direction
    h = X @ P[f, :, :3].T + P[f, :, 3]
    return (h[..., :2] / h[..., 2:3]).reshape(len(active), -1, 4)


def _track_costs(active: list[_Track], f: int, cur: np.ndarray, P: np.ndarray | None, C: np.ndarray | None,
                 depths: np.ndarray | None, heights: np.ndarray | None, max_angle: float, max_dist: float,
                 margin: float) -> np.ndarray:
    """(T, M) cost of each of the frame's lines ``cur`` for each active track (``match_costs``).

    A track whose 3-D line is known predicts one place, one without it a range of depths and heights (its
    variants, predicted for those tracks alone): a line that fits both goes to the first (a fit costs at
    most 2).
    """
    lined = np.array([t.line is not None for t in active])
    cost = np.full((len(active), len(cur)), np.inf)
    if lined.any():
        group = [t for t, s in zip(active, lined) if s]
        cost[lined] = match_costs(_predict_all(group, f, P, C, None if depths is None else depths[:1]), cur,
                                   max_angle, max_dist, margin)
    if (~lined).any():
        rows = np.flatnonzero(~lined)
        pred = _predict_all([active[r] for r in rows], f, P, C, depths, heights)  # (U, V, 4)
        # A fit lies within max_dist of a variant's line and overlaps its extent within the margin, so inside
        # the box of all its variants grown by both: only the pairs whose boxes meet are costed.
        reach = max_dist + margin
        ends = pred.reshape(len(rows), -1, 2)
        low, high = np.fmin.reduce(ends, axis=1) - reach, np.fmax.reduce(ends, axis=1) + reach  # NaN: none
        c_low, c_high = np.minimum(cur[:, :2], cur[:, 2:]), np.maximum(cur[:, :2], cur[:, 2:])
        meet = ((c_high[None] >= low[:, None]) & (c_low[None] <= high[:, None])).all(axis=-1)
        meet &= within_turn(pred, cur, max_angle)
        i, m = np.nonzero(meet)
        cost[rows[i], m] = pair_costs(pred[i], cur[m], max_angle, max_dist, margin) + 2.0
    return cost


def _fit(pieces: np.ndarray) -> np.ndarray:
    """One segment through the endpoints of collinear pieces (length-weighted principal direction)."""
    if len(pieces) == 1:
        return pieces[0]
    pts = pieces.reshape(-1, 2)
    w = np.repeat(np.linalg.norm(pieces[:, 2:] - pieces[:, :2], axis=1), 2)
    c = (pts * w[:, None]).sum(axis=0) / w.sum()
    _, _, vt = np.linalg.svd((pts - c) * np.sqrt(w)[:, None], full_matrices=False)
    d = vt[0]
    ref = pieces[np.argmax(w[::2])]  # the longest piece's way round: its polarity, which the track keeps
    if d @ (ref[2:] - ref[:2]) < 0:
        d = -d
    s = (pts - c) @ d
    return np.concatenate([c + s.min() * d, c + s.max() * d])


def _line_distance(P: np.ndarray, lines: list[tuple[np.ndarray, np.ndarray]], segs: np.ndarray) -> np.ndarray:
    """(N, L) farthest endpoint of each segment ``segs[n]`` (seen by camera ``P[n]``) from the image of each 3-D line."""
    point = np.array([p for p, _ in lines])
    ends = np.stack([np.c_[point, np.ones(len(point))], np.c_[point + np.array([d for _, d in lines]),
                                                               np.ones(len(point))]])  # (2, L, 4)
    h = np.einsum("nij,elj->enli", P, ends)
    img = np.cross(h[0], h[1])  # (N, L, 3) image lines
    img /= np.maximum(np.linalg.norm(img[..., :2], axis=-1, keepdims=True), 1e-12)
    px = np.stack([np.c_[segs[:, :2], np.ones(len(segs))], np.c_[segs[:, 2:], np.ones(len(segs))]], axis=1)
    return np.abs(np.einsum("nli,nki->nlk", img, px)).max(axis=2)


def _ambiguous(lined: list[_Track], f: int, P: np.ndarray, C: np.ndarray, depths: np.ndarray, max_angle: float,
               max_dist: float, margin: float) -> np.ndarray:
    """(L,) which tracks with a 3-D line have, in frame ``f``, the image of another, distinct 3-D line on theirs.

    Two lines whose images come within the matching tolerance cannot be told apart by a match: an observation
    there fits both, and after one is hidden the track would go on along the other at another depth. Two tracks
    are of distinct lines when either's first observation lies off the other's image (beyond the tolerance); a
    line found again by a second track after the first lost it is not distinct from itself.
    """
    pred = _predict_all(lined, f, P, C, depths[:1])[:, 0]
    cost = match_costs(pred[:, None], pred, max_angle, max_dist, margin)
    near = np.isfinite(cost) & np.isfinite(cost.T)
    first = np.array([t.frames[0] for t in lined])
    off = _line_distance(P[first], [t.line for t in lined], np.array([t.segs[0] for t in lined])) > max_dist
    clash = near & (off | off.T)
    np.fill_diagonal(clash, False)
    return clash.any(axis=1)


def _collinear_with(seg: np.ndarray, cand: np.ndarray, max_angle: float, max_dist: float) -> np.ndarray:
    """(M,) bool: the candidates on the line of ``seg`` (angle and endpoint distance within the limits)."""
    return np.isfinite(match_costs(seg[None, None], cand, max_angle, max_dist, np.inf)[0])


def _longest(cur: np.ndarray, members: np.ndarray, way: np.ndarray | None) -> int:
    """The longest of the candidates ``members``; given ``way`` (a track's last observation), the longest of those
    running its way, if any do."""
    d = cur[members, 2:] - cur[members, :2]
    if way is not None:
        same = d @ (way[2:] - way[:2]) > 0
        members, d = (members[same], d[same]) if same.any() else (members, d)
    return int(members[np.argmax(np.linalg.norm(d, axis=1))])


def _groups(cand: np.ndarray, max_angle: float, max_dist: float) -> list[np.ndarray]:
    """Collinear groups of segments (angle and both-way endpoint distance within the limits)."""
    m = len(cand)
    if m == 0:
        return []
    cost = match_costs(cand[:, None, :], cand, max_angle, max_dist, np.inf)
    link = np.isfinite(cost) & np.isfinite(cost.T)
    label = np.arange(m)
    for _ in range(m):  # label propagation to the smallest index of each connected group
        new = np.where(link, label[None, :], m).min(axis=1)
        new = np.minimum(new, label)
        if (new == label).all():
            break
        label = new
    return [np.flatnonzero(label == g) for g in np.unique(label)]


def track_lines(segments: Sequence[np.ndarray], P: np.ndarray | None = None, *,
                depth_range: tuple[float, float] | None = None, max_angle_deg: float = 2.0,
                max_distance_px: float = 2.0, overlap_margin_px: float = 10.0, max_gap: int = 4,
                depth_samples: int = 15, height_range: tuple[float, float] | None = None,
                polarity: bool = True) -> Tracks:
    """Track lines through a sequence, predicting each from the camera's known motion.

    Parameters
    ----------
    segments : sequence of (M_f, 4) arrays
        The lines of each frame (ideal pixels; short and insignificant lines
        are best left out before).
    P : (F, 3, 4) ndarray, optional
        The camera matrix of each frame. Without it, a track is predicted
        where it was last seen (the seed's assumption of small motion).
    depth_range : (float, float), optional
        Nearest and farthest depth along the optical axis (world units) where
        the lines can be; required with ``P``.
    max_angle_deg, max_distance_px : float, optional
        How far a candidate's direction and endpoints may lie from the
        predicted line.
    overlap_margin_px : float, optional
        How far beyond the predicted extent a candidate may start and still overlap it.
    max_gap : int, optional
        Frames a track is predicted over without an observation before it
        ends; a track observed once waits one frame only.
    depth_samples : int, optional
        Depths tried, evenly in inverse depth, before a track's depth is known: at least these, and more
        where the motion between frames carries a point from one depth to the next by more than half of
        ``max_distance_px`` in the image (a wide step: between them the line's image would fit neither).
    height_range : (float, float), optional
        Lowest and highest world height (z) of horizontal faces the lines may lie on (a workpiece's plates
        and tops); before a track's depth is known it is also carried onto horizontal planes across it, as
        closely as the depths. A line at one depth is square to the view, which a tilted camera's lines
        on a horizontal face are not: their ends recede, and carried at one depth, the line misses its
        next image by more than ``max_distance_px``.
    polarity : bool, optional
        The segments run the way of their edge's polarity (the detector's:
        the darker side on the right). Of several lines that fit a track,
        the one kept is the longest of those running the track's way, if
        any: before its depth is known a track fits both edges of a thin
        dark gap a few pixels wide, which run opposite ways, and would
        otherwise swap from one to the other. False: the longest of all.

    Returns
    -------
    Tracks

    References
    ----------
    Seed 002, 2.6-2.7 (the index matrix, occluded edges filled in, edges
    appearing after the first image), 3.1 (the epipolar test).
    """
    frames = _as_frames(segments)
    C = depths = heights = None
    if P is not None:
        P = _normalised(np.asarray(P, float).reshape(-1, 3, 4))
        if len(P) != len(frames):
            raise ValueError(f"track_lines: {len(P)} camera matrices for {len(frames)} frames")
        if depth_range is None or not 0 < depth_range[0] <= depth_range[1]:
            raise ValueError(f"track_lines: give depth_range=(near, far) > 0 with the camera matrices, got "
                             f"{depth_range}")
        C = camera_centres(P)
        depths = _depth_samples(P, C, depth_range, max(depth_samples, 1), max_distance_px / 2)
        if height_range is not None:
            heights = _height_samples(P, C, height_range, 2, max_distance_px / 2)
    tracks: list[_Track] = []
    for f, cur in enumerate(frames):
        # A line seen once and not again in the next frame is most likely noise: only tracks seen twice wait
        # out a gap (this keeps the work per frame to the real lines).
        active = [t for t in tracks if f - t.last <= (max_gap + 1 if len(t.frames) > 1 else 2)]
        lined = [t for t in tracks if t.line is not None]
        if P is not None and len(lined) > 1:
            # A track ends where another line's image merges with its own (what follows may be the other line);
            # its later observations start a track of their own.
            clash = _ambiguous(lined, f, P, C, depths, max_angle_deg, max_distance_px, overlap_margin_px)
            for t in (t for t, c in zip(lined, clash) if c):
                t.closed = True
        active = [t for t in active if not t.closed]
        taken = np.full(len(cur), -1)
        if active and len(cur):
            cost = _track_costs(active, f, cur, P, C, depths, heights, max_angle_deg, max_distance_px,
                                overlap_margin_px)
            best = np.argmin(cost, axis=0)
            ok = np.isfinite(cost[best, np.arange(len(cur))])
            taken[ok] = best[ok]
            for k in np.unique(taken[ok]):
                members = np.flatnonzero(taken == k)
                longest = _longest(cur, members, active[k].segs[-1] if polarity else None)
                # Before its depth is known a track is predicted at many depths, and parallel lines a few
                # pixels apart (the two sides of a groove) can each fit one: one observation only if collinear.
                apart = ~_collinear_with(cur[longest], cur[members], max_angle_deg, max_distance_px)
                taken[members[apart]] = -1
                members = members[~apart]
                active[k].add(f, int(longest), _fit(cur[members]), len(members), P)
        free = np.flatnonzero(taken < 0)
        for group in _groups(cur[free], max_angle_deg, max_distance_px):
            members = free[group]
            longest = members[np.argmax(np.linalg.norm(cur[members, 2:] - cur[members, :2], axis=1))]
            tracks.append(_Track(f, int(longest), _fit(cur[members]), len(members)))
    return _build([t.row for t in tracks], len(frames))
