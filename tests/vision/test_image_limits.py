"""Image size from the header before decoding, the pixel limit, decoder errors, 12-bit data in 16-bit files."""

from __future__ import annotations

import struct

import cv2
import numpy as np
import pytest

from hephaestos.vision._image_header import declared_size
from hephaestos.vision.imageio import ImageError, ImageTooLarge, check_image_size, load_image, read_image
from hephaestos.vision.pipeline import detect_image


@pytest.mark.parametrize("ext, colour", [(".png", False), (".png", True), (".jpg", False), (".jpg", True),
                                         (".tif", False), (".tif", True), (".bmp", False), (".bmp", True),
                                         (".pgm", False), (".ppm", True), (".pbm", False)])
def test_the_declared_size_is_the_decoded_size(ext, colour):
    image = np.random.default_rng(2).integers(0, 256, size=(13, 21, 3) if colour else (13, 21), dtype=np.uint8)
    data = cv2.imencode(ext, image)[1].tobytes()
    assert declared_size(data)[1:] == (21, 13)
    assert cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED).shape[:2] == (13, 21)


def test_big_endian_tiff_bigtiff_bitmap_core_header_and_pam():
    # Big-endian TIFF: one IFD with ImageWidth (SHORT) and ImageLength (LONG).
    mm = b"MM\0*" + struct.pack(">I", 8) + struct.pack(">H", 2)
    mm += struct.pack(">HHIHH", 256, 3, 1, 640, 0) + struct.pack(">HHII", 257, 4, 1, 480)
    assert declared_size(mm) == ("TIFF", 640, 480)
    big = b"II+\0" + struct.pack("<HHQ", 8, 0, 16) + struct.pack("<Q", 2)
    big += struct.pack("<HHQQ", 256, 16, 1, 7000) + struct.pack("<HHQQ", 257, 4, 1, 5000)
    assert declared_size(big) == ("TIFF", 7000, 5000)
    core = b"BM" + bytes(12) + struct.pack("<IHH", 12, 300, 200)
    assert declared_size(core) == ("BMP", 300, 200)
    pam = b"P7\nWIDTH 5\nHEIGHT 4\nDEPTH 1\nMAXVAL 255\nTUPLTYPE GRAYSCALE\nENDHDR\n" + bytes(20)
    assert declared_size(pam) == ("PNM", 5, 4)


def test_a_jpeg_frame_header_after_its_metadata_is_found():
    image = np.full((9, 11), 128, np.uint8)
    data = cv2.imencode(".jpg", image)[1].tobytes()
    comment = b"\xff\xfe" + struct.pack(">H", 65535) + bytes(65533)  # a COM segment of 64 kB, twice
    assert declared_size(data[:2] + comment + comment + data[2:]) == ("JPEG", 11, 9)


def test_an_image_over_the_pixel_limit_is_refused_before_decoding(tmp_path, monkeypatch):
    path = tmp_path / "big.png"
    cv2.imwrite(str(path), np.zeros((100, 300), np.uint8))
    with pytest.raises(ImageTooLarge, match=r"big\.png: the PNG header declares 300x100 pixels \(30000\), more than "
                                            r"the 29999 accepted"):
        load_image(path, max_pixels=29_999)
    assert load_image(path, max_pixels=30_000).shape == (100, 300)
    monkeypatch.setenv("HEPHAESTOS_MAX_PIXELS", "1000")
    with pytest.raises(ImageTooLarge):
        load_image(path)
    monkeypatch.setenv("HEPHAESTOS_MAX_PIXELS", "many")
    with pytest.raises(ImageError, match="HEPHAESTOS_MAX_PIXELS='many'"):
        load_image(path)


def test_other_formats_and_empty_sizes_are_refused_by_name(tmp_path):
    webp = cv2.imencode(".webp", np.zeros((4, 4), np.uint8))[1].tobytes()
    with pytest.raises(ImageError, match=r"up\.png: not a readable image \(not a PNG, JPEG, TIFF, BMP or PNM file\)"):
        check_image_size(webp, "up.png")
    empty = b"\x89PNG\r\n\x1a\n" + struct.pack(">I4sII", 13, b"IHDR", 0, 10) + bytes(9)
    with pytest.raises(ImageError, match=r"declares 0x10 pixels"):
        check_image_size(empty, "zero.png")


def test_a_decoder_error_is_an_image_error_naming_the_file(tmp_path):
    # A PGM whose ASCII samples are not numbers used to escape as a plain ValueError.
    path = tmp_path / "text.pgm"
    path.write_bytes(b"P2\n3 2\n255\n12 3\n4 5 \xe02 3\n4 5 6\n")
    with pytest.raises(ImageError, match=r"text\.pgm: not a readable image \(a PNM sample is not a whole number\)"):
        load_image(path)
    tiff = tmp_path / "truncated.tif"
    tiff.write_bytes(cv2.imencode(".tif", np.zeros((40, 40), np.uint8))[1].tobytes()[:60])
    with pytest.raises(ImageError, match=r"truncated\.tif"):
        load_image(tiff)


@pytest.mark.parametrize("ext", [".png", ".tif"])
def test_twelve_bit_data_in_a_sixteen_bit_file_is_scaled_by_4095_and_said(tmp_path, ext):
    rng = np.random.default_rng(3)
    samples = np.full((96, 96), 1200, np.uint16)
    samples[24:72, 24:72] = 3300  # a bright square: well exposed for a 12-bit camera
    samples = (samples + rng.normal(0, 20, samples.shape)).clip(0, 4095).astype(np.uint16)
    path = tmp_path / f"twelve{ext}"
    cv2.imwrite(str(path), samples)
    loaded = read_image(path)
    np.testing.assert_allclose(loaded.grey, samples * (255.0 / 4095.0), rtol=1e-6)
    assert loaded.note == "12-bit samples in a 16-bit file (all below 4096): scaled by 255/4095"
    drawing = detect_image([path]).to_drawing()  # not refused as too dark: its mean is about 100 grey levels
    assert drawing.provenance.parameters["samples"] == loaded.note
    full = samples.astype(np.uint32) * 16  # the same picture using all 16 bits: scaled by its type
    cv2.imwrite(str(path), full.astype(np.uint16))
    assert read_image(path).note is None
