"""Tests of image loading, frame averaging and digests (seed 000, 6.4)."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from hephaestos.vision.imageio import ImageError, average_frames, image_digest, load_image


@pytest.fixture
def grey8() -> np.ndarray:
    return np.random.default_rng(1).integers(0, 256, size=(12, 17), dtype=np.uint8)


@pytest.mark.parametrize("ext", [".png", ".tif", ".pgm", ".bmp"])
def test_load_image_lossless_8bit_formats_give_the_exact_grey_values(tmp_path, grey8, ext):
    path = tmp_path / f"g{ext}"
    assert cv2.imwrite(str(path), grey8)
    grey = load_image(path)
    assert grey.dtype == np.float32 and grey.shape == (12, 17)
    np.testing.assert_array_equal(grey, grey8.astype(np.float32))


def test_load_image_jpeg_is_close_to_the_original(tmp_path):
    smooth = np.tile(np.linspace(40, 200, 32, dtype=np.float32), (32, 1)).astype(np.uint8)
    path = tmp_path / "g.jpg"
    assert cv2.imwrite(str(path), smooth, [cv2.IMWRITE_JPEG_QUALITY, 95])
    assert np.abs(load_image(path) - smooth).max() <= 3


@pytest.mark.parametrize("ext", [".png", ".tif", ".pgm"])
def test_load_image_16bit_is_scaled_to_8bit_units(tmp_path, ext):
    raw = np.array([[0, 257, 65535], [32896, 1000, 65280]], dtype=np.uint16)
    path = tmp_path / f"g16{ext}"
    assert cv2.imwrite(str(path), raw)
    grey = load_image(path)
    np.testing.assert_allclose(grey, raw / 257.0, rtol=1e-6)
    assert grey.max() == pytest.approx(255.0)


def test_load_image_pgm_is_scaled_by_its_maxval(tmp_path):
    # A 12-bit camera's PGM: white is 4095, not 65535.
    samples = np.array([[0, 4095], [2048, 1000]], dtype=">u2")
    path = tmp_path / "t12.pgm"
    path.write_bytes(b"P5\n# 12-bit camera\n2 2\n4095\n" + samples.tobytes())
    np.testing.assert_allclose(load_image(path), samples.astype(float) * 255 / 4095, rtol=1e-6)
    ascii_path = tmp_path / "t100.pgm"
    ascii_path.write_text("P2\n2 1\n100\n0 100\n")
    np.testing.assert_allclose(load_image(ascii_path), [[0.0, 255.0]])
    # A 16-bit colour PPM (red first), and a truncated PGM.
    rgb = np.zeros((1, 1, 3), ">u2")
    rgb[..., 0] = 1000
    (tmp_path / "c.ppm").write_bytes(b"P6 1 1 1000\n" + rgb.tobytes())
    assert load_image(tmp_path / "c.ppm")[0, 0] == pytest.approx(0.299 * 255, abs=0.01)
    (tmp_path / "cut.pgm").write_bytes(b"P5\n4 4\n4095\n" + b"\x00" * 9)
    with pytest.raises(ImageError, match=r"cut\.pgm: not a readable image \(PNM truncated: 4 of 16 samples\)"):
        load_image(tmp_path / "cut.pgm")


def test_load_image_colour_is_converted_with_bt601_weights(tmp_path):
    bgr = np.zeros((4, 4, 3), np.uint8)
    bgr[..., 0], bgr[..., 1], bgr[..., 2] = 200, 100, 50  # blue, green, red
    path = tmp_path / "c.png"
    assert cv2.imwrite(str(path), bgr)
    expected = 0.114 * 200 + 0.587 * 100 + 0.299 * 50
    assert load_image(path) == pytest.approx(np.full((4, 4), expected), abs=0.6)


def test_load_image_colour_with_alpha_and_16bit_colour(tmp_path):
    bgra = np.full((3, 3, 4), 120, np.uint8)
    bgra[..., 3] = 0  # alpha does not count
    assert cv2.imwrite(str(tmp_path / "a.png"), bgra)
    np.testing.assert_allclose(load_image(tmp_path / "a.png"), 120.0, atol=0.6)
    bgr16 = np.full((3, 3, 3), 65535, np.uint16)
    assert cv2.imwrite(str(tmp_path / "c16.tif"), bgr16)
    np.testing.assert_allclose(load_image(tmp_path / "c16.tif"), 255.0, atol=0.01)


def test_load_image_missing_file_names_it(tmp_path):
    with pytest.raises(ImageError, match=r"nope\.png: no such image file"):
        load_image(tmp_path / "nope.png")


def test_load_image_corrupt_and_empty_files_name_them(tmp_path, grey8):
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), grey8)
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
    with pytest.raises(ImageError, match=r"corrupt\.png: not a readable image"):
        load_image(corrupt)
    (tmp_path / "empty.tif").write_bytes(b"")
    with pytest.raises(ImageError, match=r"empty\.tif: the image file is empty"):
        load_image(tmp_path / "empty.tif")
    (tmp_path / "text.pgm").write_text("hello")
    with pytest.raises(ImageError, match=r"text\.pgm"):
        load_image(tmp_path / "text.pgm")
    with pytest.raises(ImageError, match="is a folder"):
        load_image(tmp_path)


def test_average_frames_is_the_mean_of_the_frames(tmp_path, grey8):
    paths = []
    for k in range(4):
        path = tmp_path / f"f{k}.png"
        cv2.imwrite(str(path), np.clip(grey8.astype(int) + k, 0, 255).astype(np.uint8))
        paths.append(path)
    expected = np.mean([np.clip(grey8.astype(int) + k, 0, 255) for k in range(4)], axis=0)
    mean = average_frames(paths)
    assert mean.dtype == np.float32
    np.testing.assert_allclose(mean, expected, rtol=1e-6)


def test_average_frames_reduces_noise_by_sqrt_n():
    rng = np.random.default_rng(2)
    frames = [100 + rng.normal(0, 4, (64, 64)) for _ in range(4)]
    assert np.std(average_frames(frames)) == pytest.approx(2.0, rel=0.1)


def test_one_frame_is_its_own_mean_to_the_bit_and_a_copy():
    # One frame of a type float32 holds exactly skips the float64 sum; the bits are those of that sum over 1.
    rng = np.random.default_rng(5)
    for dtype in (np.uint8, np.int8, np.uint16, np.int16, np.float16, np.float32, np.float64, np.int32, np.bool_):
        info = np.iinfo(dtype) if np.issubdtype(dtype, np.integer) else None
        frame = (rng.integers(info.min, info.max, (5, 7), endpoint=True) if info else rng.normal(0, 1e3, (5, 7))).astype(dtype)
        mean = average_frames([frame])
        assert mean.dtype == np.float32
        np.testing.assert_array_equal(mean.view(np.uint32), (frame.astype(np.float64) / 1).astype(np.float32).view(np.uint32))
        assert not np.shares_memory(mean, frame)


def test_average_frames_size_mismatch_names_the_frame(tmp_path):
    with pytest.raises(ImageError, match=r"frame 3: frame size 5x4 differs from the first frame's 6x4"):
        average_frames([np.zeros((4, 6)), np.zeros((4, 6)), np.zeros((4, 5))])
    with pytest.raises(ImageError, match=r"b\.png: frame size"):
        average_frames([np.zeros((4, 6)), np.zeros((3, 6))], names=["a.png", "b.png"])
    with pytest.raises(ImageError, match="no frames"):
        average_frames([])
    with pytest.raises(ImageError, match="frame 1: a frame must be a 2-D"):
        average_frames([np.zeros((4, 6, 3))])


def test_image_digest_depends_on_values_shape_and_type():
    a = np.arange(12, dtype=np.float32).reshape(3, 4)
    assert image_digest(a) == image_digest(a.copy())
    assert image_digest(a).startswith("sha256:") and len(image_digest(a)) == 7 + 64
    b = a.copy()
    b[1, 1] += 1
    assert image_digest(b) != image_digest(a)
    assert image_digest(a.reshape(4, 3)) != image_digest(a)
    assert image_digest(a.astype(np.float64)) != image_digest(a)
    assert image_digest(np.asfortranarray(a)) == image_digest(a)  # memory layout does not count
