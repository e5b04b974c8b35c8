"""Observations of a track that a parallel neighbour may have pulled (issue 11).

Two parallel edges closer than the blur resolves pull each other's detected
positions; :func:`crowded_observations` marks the views of each track where
that may have happened, so that its 3-D line is measured without them
(:func:`hephaestos.surveys.sequence.survey_sequence`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hephaestos.geometry import parallel_beside
from hephaestos.vision.tracking import Tracks

__all__ = ["crowded_observations"]


def crowded_observations(tracks: Tracks, segments: Sequence[np.ndarray], *, reach_px: float,
                         own_px: float = 2.0, max_angle_deg: float = 2.0, merged: bool = True) -> np.ndarray:
    """(T, F) bool: where another line of the frame runs parallel to a track's observation, within ``reach_px``.

    Two parallel edges closer than the blur can resolve pull each other's
    detected position (their gradient ridges overlap), and the pull grows as
    they near: on a sweep a drift that grows with the frame reads as depth,
    while every plane still fits the line. A line of the frame is such a
    neighbour when it runs within ``max_angle_deg`` of the observation, beside
    part of it, farther than ``own_px`` from its line (nearer, it is a piece
    of the observation itself, the tracker's collinearity) and no farther
    than ``reach_px`` at both ends of the part beside it. A track's
    observations between two crowded ones are crowded too, unless a line runs
    beside them resolved (beyond the reach, within twice it). With ``merged``,
    so is the view just before and just after a crowded run when no parallel
    line lies beside it within twice the reach: a neighbour within reach in
    one view does not leave twice that distance by the next, so it has merged
    with the edge, closer than the detector resolves two lines, where it
    pulls most.
    """
    frames = [np.asarray(s, float).reshape(-1, 4) for s in segments]
    out = np.zeros(tracks.index.shape, bool)
    alone = tracks.observed.copy()
    for f, cand in enumerate(frames):
        rows = np.flatnonzero(tracks.observed[:, f])
        if not len(rows) or not len(cand):
            continue
        obs = tracks.segments[rows, f]
        beside, ends = parallel_beside(obs, cand, max_angle_deg=max_angle_deg)
        # Beside the observation, not a piece of it, and within the reach at both ends of the part beside it.
        near, farthest = beside & (np.abs(ends).min(axis=-1) > own_px), np.abs(ends).max(axis=-1)
        out[rows, f] = (near & (farthest <= reach_px)).any(axis=1)
        alone[rows, f] = ~(near & (farthest <= 2 * reach_px)).any(axis=1)
    # A neighbour seen in two frames is there in the frames between, detected or not (a faint edge comes and goes),
    # unless a frame between shows a line resolved beside the observation (within twice the reach, not within
    # it): then the two were not one neighbour held close, and that frame is clear.
    seen = np.cumsum(out, axis=1)
    out = (out | ((seen > 0) & (seen < seen[:, -1:]) & alone)) & tracks.observed
    for t in np.flatnonzero(out.any(axis=1)) if merged else []:
        fr = tracks.frames(t)
        for order in (fr, fr[::-1]):  # the view after the run's last, and the one before its first
            after = np.flatnonzero(out[t, order])[-1] + 1
            if after < len(order) and alone[t, order[after]]:
                out[t, order[after]] = True
    return out
