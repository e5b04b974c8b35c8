"""Model-guided edge measurement along expected segments (hephaestos.vision.edge_search)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hephaestos.simulation.workpieces import render_workpiece
from hephaestos.vision.edge_search import guided_segments, measure_along
from hephaestos.vision.pipeline import detect_image
from hephaestos.simulation.scenes import SceneSpec


def step_image(angle_deg: float, offset: float, rise: float = 30.0, shape=(120, 160)) -> np.ndarray:
    """A step through the image centre at ``angle_deg``, ``offset`` px along its normal, blurred as the
    detector's preprocessing blurs (a Gaussian of 1 px)."""
    h, w = shape
    y, x = np.mgrid[0:h, 0:w].astype(float)
    u = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    n = np.array([-u[1], u[0]])
    s = (x - w / 2) * n[0] + (y - h / 2) * n[1] - offset
    erf = np.vectorize(math.erf)
    return (100.0 + rise * 0.5 * (1.0 + erf(s / np.sqrt(2.0)))).astype(np.float32)


def expected_segment(angle_deg: float, shape=(120, 160), half=50.0) -> np.ndarray:
    h, w = shape
    u = np.array([np.cos(np.radians(angle_deg)), np.sin(np.radians(angle_deg))])
    c = np.array([w / 2, h / 2])
    return np.concatenate([c - half * u, c + half * u])[None]


@pytest.mark.parametrize("angle", [0.0, 33.0, 90.0, 151.0])
@pytest.mark.parametrize("offset", [-2.7, 0.0, 1.3])
def test_measure_along_finds_a_step_where_it_is(angle, offset):
    img = step_image(angle, offset)
    m = measure_along(img, expected_segment(angle), search_px=5.0)
    assert abs(m.offset[0] - offset) < 0.15
    assert m.polarity[0] == 1.0 and m.fraction[0] > 0.95 and abs(m.slope[0]) < 0.01


def test_measure_along_takes_the_nearer_of_two_edges_of_either_polarity():
    # a dark band 6 px wide: a falling edge at -3 and a rising one at +3; the model's line at +2
    img = np.maximum(step_image(0.0, 3.0), 230.0 - step_image(0.0, -3.0))
    seg = expected_segment(0.0) + np.array([0.0, 2.0, 0.0, 2.0])
    m = measure_along(img, seg, search_px=8.0)
    assert abs(m.offset[0] - 1.0) < 0.15 and m.polarity[0] == 1.0  # the rising edge, 1 px away
    falling = measure_along(img, seg, search_px=8.0, polarity=-1)
    assert abs(falling.offset[0] + 5.0) < 0.15 and falling.polarity[0] == -1.0


def test_measure_along_finds_nothing_in_noise():
    rng = np.random.default_rng(3)
    img = (100 + rng.normal(0, 4, (120, 160))).astype(np.float32)
    m = measure_along(img, expected_segment(20.0), search_px=6.0)
    assert m.fraction[0] < 0.2


def test_guided_segments_split_at_gaps():
    img = step_image(0.0, 0.0)
    img[:, 70:90] = 100.0  # no edge over 20 px of it
    seg = expected_segment(0.0)
    found, which = guided_segments(seg, measure_along(img, seg, search_px=4.0))
    assert which.tolist() == [0, 0]
    assert found[0, 2] <= 71 and found[1, 0] >= 88
    assert np.allclose(found[:, [1, 3]], 60.0 + 0.0, atol=0.2)


def test_measure_along_bad_input():
    img = np.zeros((20, 20), np.float32)
    with pytest.raises(ValueError, match="2-D"):
        measure_along(np.zeros((2, 20, 20)), np.zeros((1, 4)), search_px=3)
    with pytest.raises(ValueError, match=r"\(M, 4\)"):
        measure_along(img, np.zeros((1, 3)), search_px=3)
    with pytest.raises(ValueError, match="search_px"):
        measure_along(img, np.zeros((1, 4)), search_px=0)
    with pytest.raises(ValueError, match="polarity"):
        measure_along(img, np.zeros((1, 4)), search_px=3, polarity=2)
    empty = measure_along(img, np.zeros((0, 4)), search_px=3)
    assert empty.offset.shape == (0,) and empty.column_t.shape == (0,)


def test_measure_along_finds_a_rendered_seam_within_a_pixel(record):
    """WP-STIFF from 1 m with the benchmark's noise: the fillet seam F1 where the renderer put it,
    and found from a model line 3 px off it too."""
    wp = record("workpieces", "WP-STIFF")
    scene = render_workpiece(wp, record("cameras", "thesis-mx"), record("poses", "top-down-1m"),
                             lighting=record("lighting", "diffuse"), noise=SceneSpec(), seed=7)
    image = detect_image(scene.image).image  # as the detector sees it (stretched, Gaussian filtered)
    truth = max((s for s in scene.truth_seams if s.seam == "F1"), key=lambda s: s.length_px).segment.reshape(1, 4)
    m = measure_along(image, truth, search_px=8.0)
    assert abs(m.offset[0]) <= 1.0 and m.fraction[0] >= 0.5
    d = truth[0, 2:] - truth[0, :2]
    n = np.array([-d[1], d[0]]) / np.hypot(*d)
    for shift in (3.0, -3.0):  # the model 3 px off the image's seam: the edge is found where it is
        moved = truth + shift * np.concatenate([n, n])
        mm = measure_along(image, moved, search_px=8.0)
        assert abs(mm.offset[0] + shift) <= 1.0


def test_a_band_reaching_past_the_border_still_finds_an_edge_inside_it():
    # A vertical step 6 px inside the left border, searched 10 px either side: the band's outer samples have
    # no value, but the edge's own do, so it is found along the whole segment (columns whose band left the
    # image were dropped whole, and guided seams near the border were lost).
    y, x = np.mgrid[0:80, 0:60].astype(float)
    erf = np.vectorize(math.erf)
    img = (100.0 + 30.0 * 0.5 * (1.0 + erf((x - 6.0) / np.sqrt(2.0)))).astype(np.float32)
    m = measure_along(img, np.array([[6.0, 10.0, 6.0, 70.0]]), search_px=10.0)
    assert m.fraction[0] > 0.9
    assert abs(m.offset[0]) < 0.05
