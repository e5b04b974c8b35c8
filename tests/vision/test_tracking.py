"""Tracking lines through a sequence (seed 002, 2.6-2.7; issue 11)."""

from __future__ import annotations

import numpy as np
import pytest

from hephaestos.vision.tracking import track_endpoint_boxes, track_lines

_K = np.array([[900.0, 0.0, 255.5], [0.0, 900.0, 255.5], [0.0, 0.0, 1.0]])
_R = np.diag([1.0, -1.0, -1.0])  # looking straight down


def _cameras(n=10, step=(0.0, 12.0, 0.0)):
    return np.stack([_K @ np.hstack([_R, (-_R @ (np.array([0.0, -60.0, 1000.0]) + i * np.asarray(step)))[:, None]])
                     for i in range(n)])


def _image(P, ends):
    h = np.einsum("ij,mj->mi", P, np.hstack([ends, np.ones((2, 1))]))
    return (h[:, :2] / h[:, 2:]).reshape(4)


# Three edges across the motion at different heights, one along it.
_EDGES = [np.array([[-150.0, 0.0, 0.0], [150.0, 0.0, 0.0]]),
          np.array([[-150.0, 30.0, 80.0], [150.0, 30.0, 80.0]]),
          np.array([[-100.0, -40.0, 20.0], [120.0, -40.0, 20.0]]),
          np.array([[60.0, -100.0, 0.0], [60.0, 100.0, 0.0]])]


def _frames(P, drop=(), split=()):
    """Segments of every edge in every frame; ``drop`` (edge, frame) pairs are left out, ``split`` ones cut in two."""
    out = []
    for f, p in enumerate(P):
        segs = []
        for e, ends in enumerate(_EDGES):
            if (e, f) in drop:
                continue
            s = _image(p, ends)
            if (e, f) in split:
                m = 0.45 * s[:2] + 0.55 * s[2:]
                segs += [np.concatenate([s[:2], m - 0.02 * (s[2:] - s[:2])]), np.concatenate([m, s[2:]])]
            else:
                segs.append(s)
        out.append(np.asarray(segs))
    return out


def _track_of(tracks, edge_segments, frame):
    """The track holding the observation nearest the given segment in ``frame``."""
    d = np.abs(tracks.segments[:, frame] - edge_segments).max(axis=1)
    return int(np.argmin(np.where(np.isnan(d), np.inf, d)))


def test_a_track_is_filled_in_over_an_occlusion():
    P = _cameras()
    frames = _frames(P, drop={(0, 4), (0, 5), (0, 6)})
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    t = _track_of(tracks, _image(P[0], _EDGES[0]), 0)
    assert tracks.frames(t).tolist() == [0, 1, 2, 3, 7, 8, 9] and tracks.gaps()[t] == 3
    assert len(tracks) == len(_EDGES)


def test_a_line_split_differently_is_one_track():
    P = _cameras()
    frames = _frames(P, split={(1, 2), (1, 5), (2, 5)})
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    assert len(tracks) == len(_EDGES) and tracks.observed.all()
    t = _track_of(tracks, _image(P[5], _EDGES[1]), 5)
    assert tracks.pieces[t, 5] == 2 and tracks.pieces[t, 4] == 1
    # The merged observation is the whole line again.
    assert np.abs(tracks.segments[t, 5] - _image(P[5], _EDGES[1])).max() < 0.5
    # The seed's boxes need both endpoints: a split line starts new tracks.
    boxes = track_endpoint_boxes(frames, box=15.0)
    assert len(boxes) > len(_EDGES)


def test_tracks_that_start_late_and_end_early():
    P = _cameras()
    frames = _frames(P, drop={(2, f) for f in range(4)} | {(3, f) for f in range(6, 10)})
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    late = _track_of(tracks, _image(P[5], _EDGES[2]), 5)
    early = _track_of(tracks, _image(P[0], _EDGES[3]), 0)
    assert tracks.frames(late).tolist() == list(range(4, 10))
    assert tracks.frames(early).tolist() == list(range(6))


def test_prediction_follows_a_fast_motion_the_boxes_lose():
    P = _cameras(step=(0.0, 40.0, 0.0))  # 36 px a frame at the groundplate
    frames = _frames(P)
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    assert len(tracks) == len(_EDGES) and tracks.observed.all()
    boxes = track_endpoint_boxes(frames, box=5.0)
    assert len(boxes) > 2 * len(_EDGES)


def _look_at_origin(C):
    z = -C / np.linalg.norm(C)
    x = np.cross(z, [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    R = np.stack([x, np.cross(z, x), z])
    return _K @ np.hstack([R, (-R @ C)[:, None]])


def test_lines_on_horizontal_faces_are_tracked_through_an_arc_of_tilted_views():
    # An arc about the origin, diagonally, tilting 25 degrees either way: the ends of lines on the plate
    # (and on a top 80 mm up) recede, so carried at one depth their images miss the next frame's.
    d = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    P = np.stack([_look_at_origin(1000.0 * (np.sin(t) * d + np.array([0.0, 0.0, np.cos(t)])))
                  for t in np.radians(np.linspace(-25.0, 25.0, 10))])
    lines = [np.array([[-150.0, 20.0, 0.0], [150.0, 20.0, 0.0]]), np.array([[-30.0, -150.0, 0.0], [-30.0, 150.0, 0.0]]),
             np.array([[-150.0, 60.0, 80.0], [150.0, 60.0, 80.0]])]
    frames = [np.array([_image(p, ends) for ends in lines]) for p in P]
    tracks = track_lines(frames, P, depth_range=(800.0, 1200.0), height_range=(0.0, 80.0))
    assert len(tracks) == len(lines) and tracks.observed.all()
    assert len(track_lines(frames, P, depth_range=(800.0, 1200.0))) > len(lines)  # at one depth: broken up


def test_the_direction_gate_wraps_round_the_vertical():
    from hephaestos.vision._line_match import within_turn

    def seg(deg):
        t = np.radians(deg)
        return [100.0, 100.0, 100.0 + 50 * np.cos(t), 100.0 + 50 * np.sin(t)]

    variants = np.array([[seg(89.5), seg(90.5), seg(np.nan)]])  # either side of the vertical, and none
    cand = np.array([seg(-88.6), seg(92.4), seg(-87.0), seg(0.0)])  # 92.4 is -87.6; -87 is 2.5 off
    assert within_turn(variants, cand, 2.0).tolist() == [[True, True, False, False]]


def test_track_lines_refuses_matrices_without_a_depth_range():
    P = _cameras(3)
    with pytest.raises(ValueError, match="depth_range"):
        track_lines(_frames(P), P)
    with pytest.raises(ValueError, match="2 camera matrices for 3 frames"):
        track_lines(_frames(P), P[:2], depth_range=(1.0, 2.0))


def test_a_track_does_not_go_on_along_a_line_whose_image_merges_with_its_own():
    # A plate edge and an edge 80 above it: their images close in by parallax until they meet; the upper one is
    # hidden early on, and the plate edge is hidden where the other comes back, inside the matching tolerance.
    plate, upper = np.array([[-150.0, 0.0, 0.0], [150.0, 0.0, 0.0]]), np.array([[-150.0, 3.4, 80.0],
                                                                                 [150.0, 3.4, 80.0]])
    P = _cameras(14)
    seen = {"plate": range(9), "upper": [0, 1, *range(9, 14)]}
    images = {k: [_image(p, e) for p in P] for k, e in (("plate", plate), ("upper", upper))}
    frames = [np.asarray([images[k][f] for k in images if f in seen[k]]) for f in range(len(P))]
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    for t in range(len(tracks)):
        on = {k for k in images for f in tracks.frames(t) if np.allclose(tracks.segments[t, f], images[k][f])}
        assert len(on) == 1, f"track {t} holds observations of both lines: {tracks.frames(t)}"


def test_the_other_side_of_a_groove_is_not_merged_into_a_track_whose_depth_is_not_known():
    # Two edges 5 mm apart (about 4.5 px). The long one is seen first; when the short one appears, the long
    # one's track is still predicted at every depth, and one of them reaches the short one: it is not the same
    # line, so it is not merged into the observation but starts a track of its own.
    long_side = np.array([[-150.0, -2.5, 0.0], [150.0, -2.5, 0.0]])
    short_side = np.array([[-100.0, 2.5, 0.0], [100.0, 2.5, 0.0]])
    P = _cameras(n=8)
    frames = [np.array([_image(p, long_side)] + ([_image(p, short_side)] if f else [])) for f, p in enumerate(P)]
    tracks = track_lines(frames, P, depth_range=(300.0, 1400.0))
    t = _track_of(tracks, _image(P[0], long_side), 0)
    assert tracks.frames(t).tolist() == list(range(8)) and (tracks.pieces[t, 1:] == 1).all()
    assert np.allclose(tracks.segments[t, 1:], [_image(p, long_side) for p in P[1:]])
    other = _track_of(tracks, _image(P[1], short_side), 1)
    assert other != t and tracks.frames(other).tolist() == list(range(1, 8))


def _beside(seg, px):
    """``seg`` moved ``px`` to its left (a parallel edge beside it)."""
    d = seg[2:] - seg[:2]
    n = np.array([-d[1], d[0]]) / np.hypot(*d)
    return seg + np.tile(px * n, 2)


def _edge_with_a_neighbour(merged: bool | None, resolved_in: tuple[int, ...] = ()):
    """Tracks of the sequence, edge 0's track, and the crowding with a parallel edge beside edge 0.

    The parallel edge lies 4 px beside edge 0 in frames 2 and 6 (undetected in between) and 9 px away in
    frame 8; frame 1 has a second detection of edge 0 itself half a pixel off (the same edge, not a
    neighbour). Frames ``resolved_in`` have a line 9 px beside edge 0 too.
    """
    from hephaestos.vision.crowding import crowded_observations

    P = _cameras()
    frames = _frames(P)
    tracks = track_lines(frames, P, depth_range=(800.0, 1100.0))
    t = _track_of(tracks, _image(P[0], _EDGES[0]), 0)
    for f, px in ((2, 4.0), (6, -4.0), (8, 9.0), (1, 0.5)) + tuple((f, 9.0) for f in resolved_in):
        frames[f] = np.vstack([frames[f], _beside(_image(P[f], _EDGES[0]), px)])
    options = {} if merged is None else {"merged": merged}
    return tracks, t, crowded_observations(tracks, frames, reach_px=6.0, **options)


def test_an_observation_with_a_parallel_edge_close_beside_it_is_crowded():
    tracks, t, crowded = _edge_with_a_neighbour(merged=False)
    assert np.flatnonzero(crowded[t]).tolist() == [2, 3, 4, 5, 6]
    assert not crowded[np.arange(len(tracks)) != t].any()


def test_a_view_between_two_crowded_ones_with_a_line_resolved_beside_it_is_clear():
    # Frame 4 shows a line 9 px beside edge 0, resolved: the neighbours of frames 2 and 6 were not one edge held
    # within reach through it (panel 312's foot F4a lost eight clear views to one stray piece 2.4 px beside it).
    tracks, t, crowded = _edge_with_a_neighbour(merged=False, resolved_in=(4,))
    assert np.flatnonzero(crowded[t]).tolist() == [2, 3, 5, 6]


def test_views_on_from_a_crowded_run_with_no_neighbour_left_beside_them_are_crowded():
    # The neighbour 4 px beside edge 0 in frames 2-6 is not resolved in frames 1 and 7 (it merged with the edge:
    # it cannot have gone from 4 px to beyond 12 px in one view); frame 0 is a view farther (it may have), and in
    # frame 8 it is 9 px away, resolved again.
    tracks, t, crowded = _edge_with_a_neighbour(merged=True)
    assert np.flatnonzero(crowded[t]).tolist() == [1, 2, 3, 4, 5, 6, 7]
    assert not crowded[np.arange(len(tracks)) != t].any()
    # The default, since the survey's lines are refined onto their edges (docs/benchmarks.md).
    assert np.array_equal(_edge_with_a_neighbour(merged=None)[2], crowded)
