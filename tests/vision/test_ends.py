"""Line ends on faint scenes (hephaestos.vision.ends): carried out to where the edge's gradient fades."""

from __future__ import annotations

import cv2
import numpy as np

from hephaestos.geometry.matching import score_segments
from hephaestos.vision.ends import extend_ends
from hephaestos.vision.gradient import compute_gradient
from hephaestos.vision.pipeline import detect_image

# A bright square's outline (pixel centres at whole numbers); each edge runs corner to corner.
LO, HI = 60.5, 130.5
EDGES = np.array([[LO, LO, HI, LO], [HI, LO, HI, HI], [HI, HI, LO, HI], [LO, HI, LO, LO]])


def _square(contrast: float, noise: float, blur: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    left = np.arange(192.0) - 0.5  # each pixel's left (top) edge
    cover = np.clip(np.minimum(left + 1.0, HI) - np.maximum(left, LO), 0.0, 1.0)
    image = cv2.GaussianBlur(100.0 + contrast * np.outer(cover, cover), (0, 0), blur)
    return np.clip(np.rint(image + rng.normal(0.0, noise, image.shape)), 0, 255).astype(np.uint8)


def test_a_blurred_square_is_found_out_to_its_corners():
    # Contrast 12 in noise 4 under a blur of 2: the regions stop a few pixels before each corner, where
    # the gradient turns. Before the ends were carried out these 6 draws had a mean recall of 0.961
    # (none above 0.971); with them 0.989 (none below 0.979).
    recalls = []
    for seed in range(6):
        found = detect_image(_square(12.0, 4.0, 2.0, seed)).detection
        assert found.parameters["coarse"] is True  # a faint scene: the ends are carried out
        recalls.append(score_segments(found.endpoints, EDGES).recall)
    assert min(recalls) > 0.975
    assert np.mean(recalls) > 0.98


def test_an_end_stops_at_the_corner_of_a_noiseless_blurred_edge():
    # The top edge of the square (bright below it: walking -x, the darker side, above, is on the right),
    # given as its middle third only: both ends move out to about the corners, where the gradient along
    # the edge's normal is half its middle's, and no farther.
    grey = _square(40.0, 0.0, 2.0, 0).astype(np.float32)
    short = np.array([[HI - 25.0, LO, LO + 25.0, LO]])
    (x1, y1, x2, y2), = extend_ends(compute_gradient(grey), short)
    assert (y1, y2) == (LO, LO)  # along the line only
    assert abs(x1 - HI) <= 1.5 and abs(x2 - LO) <= 1.5


def test_a_line_of_the_other_polarity_or_no_edge_stays():
    grey = _square(40.0, 0.0, 2.0, 0).astype(np.float32)
    gradient = compute_gradient(grey)
    reversed_edge = np.array([[LO + 25.0, LO, HI - 25.0, LO]])  # its darker side on the wrong side
    flat = np.array([[10.0, 10.0, 40.0, 10.0]])  # no edge there
    for line in (reversed_edge, flat):
        np.testing.assert_array_equal(extend_ends(gradient, line), line)
    assert extend_ends(gradient, np.zeros((0, 4))).shape == (0, 4)
