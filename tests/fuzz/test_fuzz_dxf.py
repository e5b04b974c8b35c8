"""DXF import: every file gives a workpiece or DxfImportError naming the file, never one of ezdxf's own errors."""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import given

from hephaestos.domain_db import bundled_fixture
from hephaestos.domain_db.dxf_import import DxfImportError, export_dxf, import_dxf
from tests.fuzz.conftest import COUNTS, budget
from tests.fuzz.strategies import near

_FOLDER = Path(tempfile.mkdtemp(prefix="hephaestos-fuzz-dxf-"))
export_dxf(bundled_fixture().workpieces[0], _FOLDER / "seed.dxf")
# A DXF is lines of group codes and values; the edits work on whole lines.
_SEED = (_FOLDER / "seed.dxf").read_text(encoding="utf-8")
SEEDS = [_SEED, _SEED[: len(_SEED) // 3]]
DXF_TOKENS = ["0\n", "SECTION\n", "ENDSEC\n", "EOF\n", "2\n", "HEADER\n", "ENTITIES\n", "BLOCKS\n", "TABLES\n",
              "INSERT\n", "BLOCK\n", "LINE\n", "3DFACE\n", "8\n", "10\n", "-1\n", "1e999\n", "nan\n", "x\n", "\n",
              "999999999\n", "$INSUNITS\n", "70\n", "HPH-plate-P1\n", "1001\n", "HEPHAESTOS\n"]


@budget(1000, deadline_ms=10000)
@given(near(SEEDS, DXF_TOKENS, max_edits=6))
def test_dxf_import_names_the_file(text):
    COUNTS["DXF"] += 1
    path = _FOLDER / "fuzz.dxf"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        import_dxf(path)
    except DxfImportError as err:
        assert err.problems and all(p.file == str(path) for p in err.problems)
