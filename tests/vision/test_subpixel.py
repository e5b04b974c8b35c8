"""Sub-pixel refinement of detected segments onto their own edge (hephaestos.vision.subpixel)."""

import cv2
import numpy as np
from scipy.special import erf

from hephaestos.vision.edge_search import measure_along
from hephaestos.vision.subpixel import neighbour_clearance, refine_segments

def _image(steps: dict[float, float], base: float = 50.0, shape=(60, 120), noise=0.0, seed=0) -> np.ndarray:
    """Horizontal steps: at each row ``y`` of ``steps`` (sub-pixel, pixel centres at integers) the grey changes by
    ``steps[y]``, blurred as a camera's defocus, with sensor noise of ``noise`` grey levels, then smoothed as the
    detector's preprocessing does."""
    y = np.arange(shape[0], dtype=float)[:, None] + np.zeros((1, shape[1]))
    img = base + y * 0 + sum(h * 0.5 * (1 + erf((y - at) / (np.sqrt(2) * 1.2))) for at, h in steps.items())
    img = img + np.random.default_rng(seed).normal(0, noise, img.shape)
    return cv2.GaussianBlur(img.astype(np.float32), (0, 0), 1.4, borderType=cv2.BORDER_REPLICATE)


def test_a_segment_off_its_edge_is_moved_onto_it():
    img = _image({20.3: 40.0}, noise=1.0)
    seg = np.array([[10.0, 21.0, 110.0, 20.6]])  # 0.7 and 0.3 px off, tilted
    refined, moved = refine_segments(img, seg)
    assert moved[0]
    assert np.abs(refined[0, [1, 3]] - 20.3).max() < 0.05
    assert np.allclose(refined[0, [0, 2]], seg[0, [0, 2]], atol=0.01)  # the extent along the line is kept


def test_the_edge_is_found_without_locking_to_the_pixels():
    # cv2's bicubic remap (a = -0.75) pulls a blurred step's derivative peak towards pixel centres and
    # midpoints by up to 0.07 px; the refinement samples with Lanczos.
    errors, cubic = [], []
    for y0 in np.arange(20.0, 21.0, 0.1):
        img = _image({y0: 40.0})
        seg = np.array([[10.0, 20.5, 110.0, 20.5]])
        errors.append(refine_segments(img, seg)[0][0, 1] - y0)
        cubic.append(20.5 + measure_along(img, seg, search_px=1.5).offset[0] - y0)
    assert np.abs(cubic).max() > 0.05
    assert np.abs(errors).max() < 0.035


def test_the_far_edge_of_a_gap_is_not_taken():
    # A dark gap 2.5 px wide between two plates (a butt seam through a coarse camera): its edges have opposite
    # polarity and the blur pushes each outwards. A segment of the upper edge, wherever it starts in the gap, goes
    # to its own edge or stays: never to the lower edge, nearer to it than its own.
    img = _image({20.0: -40.0, 22.5: 40.0})
    for y in (20.6, 21.0, 21.4):
        refined, moved = refine_segments(img, np.array([[10.0, y, 110.0, y]]))
        assert refined[0, 1] <= y and refined[0, 3] <= y
        if moved[0]:
            assert refined[0, 1] < 20.0
    # The lower edge's segment (the detector runs it the other way: darker side on its right) likewise.
    refined, moved = refine_segments(img, np.array([[110.0, 22.4, 10.0, 22.4]]))
    assert moved[0] and refined[0, 1] > 22.5


def test_a_parallel_edge_of_the_same_polarity_is_out_of_reach():
    # Two steps of the same polarity 5 px apart (a stiffener's top edge beside its foot): the search reaches half
    # way to the neighbour at most, so a segment 1.5 px off towards it never lands on it.
    img = _image({20.0: 30.0, 25.0: 30.0})
    segs = np.array([[10.0, 21.5, 110.0, 21.5], [10.0, 25.0, 110.0, 25.0]])
    assert np.allclose(neighbour_clearance(segs), 3.5)
    refined, moved = refine_segments(img, segs)
    assert refined[0, 1] < 21.75 and refined[0, 3] < 21.75  # not carried on to the neighbour at 25
    assert moved[1] and abs(refined[1, 1] - 25.0) < 0.3


def test_clearance_is_the_nearest_parallel_segment_beside_each():
    segs = np.array([[0.0, 0.0, 100.0, 0.0],     # a
                     [20.0, 4.0, 60.0, 4.0],     # beside a, 4 px
                     [0.0, 0.0, 0.0, 100.0],     # across a: not parallel
                     [200.0, 2.0, 300.0, 2.0]])  # parallel but not beside a
    c = neighbour_clearance(segs)
    assert c[0] == 4.0 and c[1] == 4.0
    assert np.isinf(c[2]) and np.isinf(c[3])


def test_a_segment_whose_edge_does_not_respond_stays_as_detected():
    img = _image({}, noise=1.0)
    seg = np.array([[10.0, 20.0, 110.0, 20.0]])
    refined, moved = refine_segments(img, seg)
    assert not moved[0] and np.array_equal(refined, seg)


def test_measure_along_takes_a_search_width_per_segment():
    img = _image({20.0: 40.0})
    segs = np.array([[10.0, 21.5, 110.0, 21.5], [10.0, 21.5, 110.0, 21.5]])
    m = measure_along(img, segs, search_px=np.array([2.0, 1.0]))
    assert abs(m.offset[0] + 1.5) < 0.05 and np.isnan(m.offset[1])


def test_an_edge_along_the_image_border_is_not_pulled_off_it():
    # A step 3 px inside the last row: Lanczos sampling (8 px support) has no value there past the border. Taken as
    # zeros the missing samples were a false step beside the edge, and the segment was moved 0.8 px off it; now
    # those columns do not respond and it stays as detected, while the same edge 8 px inside is still refined.
    for at, seg_y in ((56.0, 56.3), (51.0, 51.3)):
        img = _image({at: 40.0}, noise=1.0)
        seg = np.array([[110.0, seg_y, 10.0, seg_y]])  # the darker side on its right, as the detector runs it
        refined, moved = refine_segments(img, seg)
        assert np.abs(refined[0, [1, 3]] - at).max() <= 0.3 + 1e-9
        assert moved[0] == (at < 55.0)
        if moved[0]:
            assert np.abs(refined[0, [1, 3]] - at).max() < 0.05
