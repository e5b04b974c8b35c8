"""A plain install runs every command from any folder: the wheel, installed afresh, not the checkout (issue 8).

A copy of the checkout is built into an sdist, and the wheel is built from the unpacked sdist (as
``python -m build`` does), so neither build leans on the checkout or on its top-level ``rules``
link. The wheel goes into the own site-packages of a new virtual environment made without pip;
the third-party dependencies are this environment's, reached through one ``.pth`` file, because a
fresh install of them needs the package index and compiles durable_rules from its sdist. The
commands then run from a folder outside the repository, and their outputs are compared with the
same commands run from the checkout. The numba kernels compile once in the new install (its
``__pycache__``), which is most of this module's time.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
import tarfile
import zipfile
from pathlib import Path

import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.engine import bundled_rule_bases
from tests.paths import ROOT, SAMPLES

pytestmark = pytest.mark.slow

# What is not source in the checkout: the folders .gitignore names, git's own, and build output.
_NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "out", "build", "dist", "*.egg-info", "__pycache__",
                                     ".pytest_cache")

# One PEP 517 hook (build_sdist or build_wheel into a folder) of the backend pyproject.toml names, in
# this environment: no build isolation, so nothing is fetched.
_BUILD = """
import importlib, sys, tomllib
with open("pyproject.toml", "rb") as f:
    backend = importlib.import_module(tomllib.load(f)["build-system"]["build-backend"])
getattr(backend, sys.argv[1])(sys.argv[2])
"""

# Python 3.12 warns about tar members it would not extract by default from 3.14; 3.11 before 3.11.4 has no filter.
_TAR_FILTER = {"filter": "data"} if hasattr(tarfile, "data_filter") else {}

# The demo (Makefile `demo`) from a folder of its own: each command and the files it writes.
COMMANDS = [
    ("detect scene.png --out scene.d2d --overlay scene-lines.png", ["scene.d2d", "scene-lines.png"]),
    ("enhance scene.png --out scene.enhanced.json --overlay scene-enhanced.png",
     ["scene.enhanced.json", "scene-enhanced.png"]),
    ("enhance scene.d2d --rules linesel-1992 --out scene.linesel.dxf", ["scene.linesel.dxf"]),
    ("db --db domain.sqlite init", ["domain.sqlite"]),
    ("hypotheses workpiece-stiff.png --workpiece WP-STIFF --camera thesis-mx --pose top-down-1m --db domain.sqlite"
     " --out workpiece.hypotheses.json --overlay workpiece-hypotheses.png --dxf workpiece.seams.dxf",
     ["workpiece.hypotheses.json", "workpiece-hypotheses.png", "workpiece.seams.dxf"]),
    ("hypotheses pothole.png --potholes --camera bearcat-pothole --pose bearcat-4ft-12ft --db domain.sqlite"
     " --out pothole.json --overlay pothole-hypotheses.png", ["pothole.json", "pothole-hypotheses.png"]),
    ("reconstruct " + " ".join(f"sequence-stiff/frame-{i:03d}.png" for i in range(20))
     + " --camera thesis-mx --trajectory sweep-xy-1m --workpiece WP-STIFF --db domain.sqlite"
     " --out sequence.lines3d.json --dxf sequence.seams3d.dxf", ["sequence.lines3d.json", "sequence.seams3d.dxf"]),
]
SAMPLE_FILES = ["scene.png", "workpiece-stiff.png", "pothole.png"]
SAMPLE_FOLDERS = ["sequence-stiff"]
JUDGED = {"scene.enhanced.json", "workpiece.hypotheses.json", "pothole.json"}  # outputs a rule base decided


def _environment() -> dict[str, str]:
    """This process's environment without what would lead Python or the commands elsewhere."""
    drop = {"PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "PYTHONUSERBASE", "HEPHAESTOS_DB", "NUMBA_CACHE_DIR"}
    return {k: v for k, v in os.environ.items() if k not in drop}


def _run(args: list[str | Path], cwd: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run ``args`` in ``cwd``; fail the test with its output unless it exits 0."""
    res = subprocess.run([str(a) for a in args], cwd=cwd, env=_environment(), capture_output=True, text=True,
                         timeout=timeout)
    command = " ".join(map(str, args))
    assert res.returncode == 0, f"{command} (in {cwd}): exit {res.returncode}\n{res.stdout}\n{res.stderr}"
    return res


@pytest.fixture(scope="module")
def built(tmp_path_factory) -> tuple[Path, Path]:
    """(sdist, wheel): the sdist of a copy of the checkout, and the wheel built from that sdist unpacked."""
    tmp = tmp_path_factory.mktemp("build")
    checkout, dist, unpacked = tmp / "checkout", tmp / "dist", tmp / "sdist"
    shutil.copytree(ROOT, checkout, symlinks=True, ignore=_NOT_SOURCE)
    _run([sys.executable, "-c", _BUILD, "build_sdist", dist], cwd=checkout)
    (sdist,) = dist.glob("*.tar.gz")
    with tarfile.open(sdist) as tar:
        tar.extractall(unpacked, **_TAR_FILTER)
    (tree,) = unpacked.iterdir()
    _run([sys.executable, "-c", _BUILD, "build_wheel", dist], cwd=tree)
    (wheel,) = dist.glob("*.whl")
    return sdist, wheel


@pytest.fixture(scope="module")
def installed(built, tmp_path_factory) -> Path:
    """A new virtual environment with the wheel in its own site-packages (its folder)."""
    env = tmp_path_factory.mktemp("venv") / "env"
    _run([sys.executable, "-m", "venv", "--without-pip", env], cwd=env.parent)
    python = env / "bin" / "python"
    # This environment's pip installs into the new one; before the .pth below exists, so that it finds
    # no hephaestos there to replace or to call satisfied.
    _run([sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index", "--quiet", built[1]],
         cwd=env.parent)
    purelib = Path(_run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                        cwd=env.parent).stdout.strip())
    # A folder named in a .pth file is only appended to sys.path: the .pth files in it are not run, so the
    # editable install's finder of this environment stays out, and the new site-packages comes first.
    (purelib / "_third_party.pth").write_text("\n".join(site.getsitepackages()) + "\n", encoding="utf-8")
    return env


def _names(built) -> tuple[set[str], set[str]]:
    """The file names in the sdist (without its top folder) and in the wheel."""
    sdist, wheel = built
    with tarfile.open(sdist) as tar:
        in_sdist = {m.name.split("/", 1)[1] for m in tar.getmembers() if "/" in m.name}
    with zipfile.ZipFile(wheel) as whl:
        in_wheel = set(whl.namelist())
    return in_sdist, in_wheel


def test_the_sdist_and_wheel_ship_the_rule_bases_and_fixtures_without_the_rules_link(built):
    in_sdist, in_wheel = _names(built)
    data = {p.relative_to(ROOT).as_posix()
            for folder in ("hephaestos/rules", "hephaestos/domain_db/fixtures") for p in (ROOT / folder).glob("*.yaml")}
    assert len(data) >= 10 and data <= in_wheel and data <= in_sdist
    assert not any(n == "rules" or n.startswith("rules/") for n in in_sdist | in_wheel)
    assert "hephaestos/app/cli.py" in in_wheel
    assert not any("__pycache__" in n or n.endswith(".pyc") for n in in_wheel)


def test_the_commands_import_the_installed_package(installed, tmp_path):
    probe = ("import hephaestos, hephaestos.engine as e, importlib.metadata as m;"
             "print(hephaestos.__file__); print(e.RULES_DIR); print(m.distribution('hephaestos').locate_file(''))")
    paths = [Path(p) for p in _run([installed / "bin" / "python", "-c", probe], cwd=tmp_path).stdout.split()]
    for path in paths:
        assert path.is_relative_to(installed) and not path.is_relative_to(ROOT), path


def test_installed_rule_tests_and_page_files_are_the_packages(installed, tmp_path):
    # `hephaestos test` with no path runs the rule tests shipped beside the installed rule bases.
    res = _run([installed / "bin" / "hephaestos", "test"], cwd=tmp_path)
    assert " 0 failed, " in f" {res.stdout.splitlines()[-1]}" and "passed" in res.stdout
    probe = ("from hephaestos.app.service.ui import STATIC; from hephaestos.engine import RULES_DIR;"
             "print(STATIC); print(sorted(p.name for p in STATIC.iterdir()));"
             "print(len(list((RULES_DIR / 'tests').glob('*.test.yaml'))))")
    static, names, tests = _run([installed / "bin" / "python", "-c", probe], cwd=tmp_path).stdout.splitlines()
    assert Path(static).is_relative_to(installed)
    assert {"index.html", "page.css", "page.js"} <= set(eval(names)) and int(tests) >= 4


def test_installed_rules_lists_the_installed_rule_bases(installed, tmp_path):
    rows = json.loads(_run([installed / "bin" / "hephaestos", "rules", "--json"], cwd=tmp_path).stdout)
    assert [r["name"] for r in rows] == list(bundled_rule_bases())
    for row in rows:
        path = Path(row["path"])
        assert path.is_relative_to(installed) and path.is_file()
        assert path.read_bytes() == bundled_rule_bases()[row["name"]].read_bytes()
    text = _run([installed / "bin" / "hephaestos", "rules"], cwd=tmp_path).stdout
    assert [line.split()[0] for line in text.splitlines()] == list(bundled_rule_bases())


def _split_json(value, sources: list[str]):
    """``value`` without its timings and rule base paths (which go to ``sources``): what two runs share."""
    if isinstance(value, dict):
        sources.extend(v for k, v in value.items() if k == "rule_base_source")
        return {k: _split_json(v, sources) for k, v in value.items() if k not in {"seconds", "rule_base_source"}}
    if isinstance(value, list):
        return [_split_json(v, sources) for v in value]
    return value


def test_installed_commands_run_from_any_folder_as_the_checkout_does(installed, tmp_path, monkeypatch):
    outside, inside = tmp_path / "installed", tmp_path / "checkout"
    for folder in (outside, inside):
        folder.mkdir()
        for name in SAMPLE_FILES:
            shutil.copy(SAMPLES / name, folder)
        for name in SAMPLE_FOLDERS:
            shutil.copytree(SAMPLES / name, folder / name)
    for command, outputs in COMMANDS:
        res = _run([installed / "bin" / "hephaestos", *command.split()], cwd=outside)
        for name in outputs:
            assert (outside / name).stat().st_size > 0, f"{command}: {name} not written"
        monkeypatch.chdir(inside)
        same = CliRunner().invoke(main, command.split(), catch_exceptions=False)
        assert same.exit_code == 0, same.output
        assert res.stdout == same.output, command
        for name in (n for n in outputs if n.endswith(".json")):
            sources: list[str] = []
            installed_doc = _split_json(json.loads((outside / name).read_text()), sources)
            assert installed_doc == _split_json(json.loads((inside / name).read_text()), []), name
            # The rule bases that judged are the installed package's files.
            if name in JUDGED:
                assert sources and all(Path(s).is_relative_to(installed) for s in sources), (name, sources)
