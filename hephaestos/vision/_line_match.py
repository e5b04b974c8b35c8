"""How well a frame's lines fit a track's predicted lines (:mod:`hephaestos.vision.tracking`).

A candidate fits a predicted segment when its direction is within the angle
limit of the prediction's, both its ends within the distance limit of the
predicted line, and it overlaps the predicted extent within a margin; its
cost is the distance and the angle, each over its limit. A track whose depth
is not known yet has many predictions (variants); the cost is the least.
"""

from __future__ import annotations

import numpy as np

__all__ = ["match_costs", "pair_costs", "within_turn"]


def within_turn(pred: np.ndarray, cand: np.ndarray, max_angle: float) -> np.ndarray:
    """(U, M) whether each candidate's direction lies within ``max_angle`` (and a hair) of the range of
    directions of a track's variants ``pred`` (U, V, 4): outside it, no variant fits."""
    def direction(seg):  # degrees, (-90, 90]
        return np.degrees(np.arctan2(seg[..., 3] - seg[..., 1], seg[..., 2] - seg[..., 0]))

    def turn(a):  # a difference of line directions, into (-90, 90]
        return 90.0 - np.mod(90.0 - a, 180.0)

    theta = direction(pred)  # (U, V)
    ref = np.fmax.reduce(theta, axis=1)  # any variant's (NaN: none)
    rel = turn(theta - ref[:, None])
    low, high = np.fmin.reduce(rel, axis=1), np.fmax.reduce(rel, axis=1)
    c = turn(direction(cand)[None, :] - ref[:, None])  # (U, M)
    reach = max_angle + 1e-6
    return (c >= low[:, None] - reach) & (c <= high[:, None] + reach)


def match_costs(pred: np.ndarray, cand: np.ndarray, max_angle: float, max_dist: float,
                 margin: float) -> np.ndarray:
    """(T, M) cost of each candidate against each track's predictions (min over variants); inf when none fits."""
    return _variant_costs(pred[:, None], cand[None, :, None], max_angle, max_dist, margin).min(axis=-1)


def pair_costs(pred: np.ndarray, cand: np.ndarray, max_angle: float, max_dist: float,
                margin: float) -> np.ndarray:
    """(N,) cost of candidate ``cand[k]`` (N, 4) against the predictions ``pred[k]`` (N, V, 4), min over variants."""
    return _variant_costs(pred, cand[:, None], max_angle, max_dist, margin).min(axis=-1)


def _variant_costs(pred: np.ndarray, cand: np.ndarray, max_angle: float, max_dist: float,
                   margin: float) -> np.ndarray:
    """The cost of candidates ``cand`` (..., 4) against predicted segments ``pred`` (..., 4), broadcast: the
    distance and angle from the predicted line, each over its limit, where both are within them and the
    candidate overlaps the predicted extent (within ``margin``); inf elsewhere."""
    a0 = pred[..., :2]
    d = pred[..., 2:] - a0
    length = np.linalg.norm(d, axis=-1)
    u = d / np.maximum(length, 1e-9)[..., None]
    n = np.stack([-u[..., 1], u[..., 0]], axis=-1)
    c0, c1 = cand[..., :2], cand[..., 2:]
    cd = c1 - c0
    cu = cd / np.maximum(np.linalg.norm(cd, axis=-1), 1e-9)[..., None]
    angle = np.degrees(np.arccos(np.clip(np.abs((u * cu).sum(axis=-1)), 0.0, 1.0)))
    w0, w1 = c0 - a0, c1 - a0
    dist = np.maximum(np.abs((n * w0).sum(axis=-1)), np.abs((n * w1).sum(axis=-1)))
    s0, s1 = (u * w0).sum(axis=-1), (u * w1).sum(axis=-1)
    overlap = (np.maximum(s0, s1) >= -margin) & (np.minimum(s0, s1) <= length + margin)
    ok = (angle <= max_angle) & (dist <= max_dist) & overlap
    return np.where(ok, dist / max_dist + angle / max_angle, np.inf)
