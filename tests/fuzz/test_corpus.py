"""The crashing inputs of issue 12, kept in tests/fuzz/corpus/, run every time: each now a located error, fast.

The file name says which reader gets the file (``rules-``, ``fixture-``, ``dxf-``, ``d2d-``,
``image-``, ``enhance-``: the command line's ``enhance``, in a process of its own, because
these inputs once crashed the rule engine's C code) and the rule base files the code they get.
"""

from __future__ import annotations

import json
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

from hephaestos.domain_db import FixtureError, load_fixture
from hephaestos.domain_db.dxf_import import DxfImportError, import_dxf
from hephaestos.engine.language import check_diagnostics
from hephaestos.engine.language.loader import read_rule_base
from hephaestos.formats.d2d import D2DError, load_d2d
from hephaestos.vision.imageio import ImageError, load_image

CORPUS = Path(__file__).with_name("corpus")
HEPHAESTOS = str(Path(sys.executable).parent / "hephaestos")

#: The code each rule base file of the corpus is refused with.
RULE_CODES = {
    "rules-alias-bomb": "E104", "rules-complex-keys": "E107", "rules-null-key": "E107", "rules-deep-list": "E105",
    "rules-deep-block-list": "E105", "rules-tag-int": "E106", "rules-tag-set": "E106", "rules-tag-custom": "E106",
    "rules-merge-key": "E108", "rules-number-key": "E112", "rules-expression-nested": "E201",
    "rules-expression-sum": "E201", "rules-expression-not": "E201", "rules-huge-number": "E201",
    "rules-durable-paths": "E103",  # 128 rules of an 'or' of four: durable_rules hung building them
}


def _files(prefix: str) -> list[Path]:
    return sorted(CORPUS.glob(prefix + "-*"))


def test_every_corpus_file_is_run():
    known = ("rules-", "fixture-", "dxf-", "d2d-", "image-", "enhance-")
    assert [p.name for p in CORPUS.iterdir() if not p.name.startswith(known)] == []
    assert sorted(p.stem for p in _files("rules")) == sorted(RULE_CODES)


@pytest.mark.parametrize("path", _files("rules"), ids=lambda p: p.stem)
def test_rule_base_corpus_is_refused_with_its_code_at_once(path):
    start = time.perf_counter()
    tree, diags = read_rule_base(path)
    if tree is not None:
        diags = diags + check_diagnostics(tree)[1]
    assert time.perf_counter() - start < 2.0
    assert RULE_CODES[path.stem] in {d.code for d in diags}
    assert all(d.file == str(path) and d.line >= 1 and d.col >= 1 for d in diags)


@pytest.mark.parametrize("path", _files("fixture"), ids=lambda p: p.stem)
def test_fixture_corpus_is_a_fixture_error_with_a_line(path):
    start = time.perf_counter()
    with pytest.raises(FixtureError) as info:
        load_fixture(path)
    assert time.perf_counter() - start < 2.0
    assert all(p.file == str(path) and p.line >= 1 for p in info.value.problems)


@pytest.mark.parametrize("path", _files("dxf"), ids=lambda p: p.stem)
def test_dxf_corpus_is_a_dxf_import_error_naming_the_file(path):
    with pytest.raises(DxfImportError) as info:
        import_dxf(path)
    assert str(info.value).startswith(str(path)) and "not a readable DXF file" in str(info.value)


def test_a_list_of_text_in_d2d_is_refused_where_it_is():
    with pytest.raises(D2DError, match=r"d2d-text-list\.d2d:4: bad value of attribute 'foo'.*quote text"):
        load_d2d(CORPUS / "d2d-text-list.d2d")


@pytest.mark.parametrize("path", _files("image"), ids=lambda p: p.stem)
def test_image_corpus_is_refused_before_decoding(path):
    start = time.perf_counter()
    with pytest.raises(ImageError, match=str(path)):
        load_image(path)
    assert time.perf_counter() - start < 0.1


@pytest.mark.parametrize("name, rc, said", [
    ("enhance-1e-05", 0, "1 rejected of 1"),  # the exponent number durable_rules' C parser crashed on
    ("enhance-1e16", 0, "1 rejected of 1"),
    ("enhance-inf", 1, "line 1: attribute contrast is inf, not a finite number"),
])
def test_facts_that_crashed_the_rule_engine_run_or_are_refused(tmp_path, name, rc, said):
    rules = tmp_path / "reads.yaml"  # a rule base that gives each of these numbers to durable_rules
    rules.write_text('name: reads\nversion: "1"\nstages:\n  - name: s\n    rules:\n      - id: r\n'
                     "        when: length > 1 and sigma_intercept < 1 or contrast > 5\n        then: [reject]\n")
    run = subprocess.run([HEPHAESTOS, "enhance", str(CORPUS / f"{name}.d2d"), "--out", str(tmp_path / "o.json"),
                          "--rules", str(rules)], capture_output=True, text=True, timeout=120)
    assert run.returncode == rc, run.stderr
    assert said in run.stdout + run.stderr and "Traceback" not in run.stderr


def _png_declaring(side: int) -> bytes:
    """A real PNG of ``side`` x ``side`` black pixels: its zlib stream of side * (side + 1) zero bytes is small."""
    compressor, row, parts = zlib.compressobj(9), bytes(side + 1), []
    parts += [compressor.compress(row) for _ in range(side)]
    data = b"".join(parts) + compressor.flush()

    def chunk(kind: bytes, body: bytes) -> bytes:
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", data) + chunk(b"IEND", b""))


_MEASURE = """
import json, resource, sys, time
from hephaestos.vision.imageio import ImageError, load_image
before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
start = time.perf_counter()
try:
    load_image(sys.argv[1])
    said = "decoded"
except ImageError as exc:
    said = str(exc)
print(json.dumps({"seconds": time.perf_counter() - start, "said": said,
                  "grown_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before}))
"""


def test_a_small_png_declaring_20000_by_20000_is_refused_fast_and_small(tmp_path):
    path = tmp_path / "huge.png"
    path.write_bytes(_png_declaring(20000))
    assert path.stat().st_size < 500_000  # the file was 388 kB
    run = subprocess.run([sys.executable, "-c", _MEASURE, str(path)], capture_output=True, text=True, timeout=120)
    measured = json.loads(run.stdout)
    assert "declares 20000x20000 pixels" in measured["said"]
    assert measured["seconds"] < 0.1 and measured["grown_kb"] < 100_000
