"""The frame of a segment: length, unit direction and unit normal (hephaestos.geometry.frames)."""

from __future__ import annotations

import numpy as np

from hephaestos.geometry import segment_frames


def test_segment_frames_give_length_direction_and_the_normal_turned_plus_90_degrees():
    length, u, n = segment_frames(np.array([[1.0, 2.0, 4.0, 6.0], [3.0, 3.0, 3.0, 3.0]]))
    np.testing.assert_allclose(length, [5.0, 0.0])
    np.testing.assert_allclose(u, [[0.6, 0.8], [0.0, 0.0]])
    np.testing.assert_allclose(n, [[-0.8, 0.6], [0.0, 0.0]])  # (-u_y, u_x); nothing for a point


def test_parallel_beside_names_the_overlapping_parallel_segments_and_their_distance_across():
    from hephaestos.geometry import parallel_beside

    line = np.array([[0.0, 0.0, 10.0, 0.0]])
    others = np.array([
        [5.0, 3.0, 20.0, 3.5],  # parallel within 2 degrees, overlapping x 5..10: 3.0 and 3.1667 across
        [12.0, -2.0, 20.0, -2.0],  # parallel but wholly past the line's end
        [2.0, -1.0, 8.0, 5.0],  # beside, but at 45 degrees
        [8.0, -4.0, 2.0, -4.0],  # parallel, reversed, on the other side
    ])
    beside, ends = parallel_beside(line, others, max_angle_deg=2.0)
    assert beside.tolist() == [[True, False, False, True]]
    np.testing.assert_allclose(ends[0, 0], [3.0, 3.0 + 5.0 / 30.0])
    np.testing.assert_allclose(ends[0, 3], [-4.0, -4.0])
