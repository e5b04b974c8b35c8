"""evaluate --ray: the process pool's results from Ray actors, in corpus order, with bad items named and no traceback."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.engine.rulebases import default_rules_path
from hephaestos.surveys.corpus import read_corpus
from hephaestos.surveys.evaluation import evaluate_corpus
from tests.surveys.corpora import synthesised_corpus

_TIMES = ("seconds", "detect_seconds")
_CLI = [str(Path(sys.executable).with_name("hephaestos"))]


def _without_times(results: list[dict]) -> list[dict]:
    return [{k: v for k, v in it.items() if k not in _TIMES} for it in results]


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return synthesised_corpus(tmp_path_factory.mktemp("corpus"), 3, 160)


@pytest.fixture(scope="module")
def cluster():
    """A 2-CPU single-node Ray cluster in this process (Ray 2.61 has no local mode any more)."""
    ray = pytest.importorskip("ray", reason="ray is not installed: pip install 'hephaestos[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


def test_ray_gives_the_process_pool_results_in_corpus_order(corpus, cluster):
    items = read_corpus(corpus)
    rules = [default_rules_path("default"), default_rules_path("linesel-1992")]
    pool = evaluate_corpus(items, rules, jobs=2)
    finished: list[str] = []
    on_ray = evaluate_corpus(items, rules, ray_address="local", progress=lambda it: finished.append(it["name"]))
    assert [it["name"] for it in on_ray] == ["scene-0000", "scene-0001", "scene-0002"]
    assert _without_times(on_ray) == _without_times(pool)
    assert sorted(finished) == ["scene-0000", "scene-0001", "scene-0002"]  # once each, as they finish
    assert on_ray[0]["source"] == str(items[0].source)  # the corpus's paths, not the absolute ones the actors got


def test_the_cli_reaches_a_running_cluster_by_its_address(corpus, cluster, tmp_path):
    # another process, a driver of its own, as a user's shell would be
    out = subprocess.run(_CLI + ["evaluate", str(corpus), "--rules", "default", "--ray", cluster,
                                 "--json", str(tmp_path / "ray.json")], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "3 items on 2 Ray workers" in out.stdout
    on_ray = json.loads((tmp_path / "ray.json").read_text())
    assert on_ray["ray"] == cluster and on_ray["jobs"] == 2
    pool = evaluate_corpus(read_corpus(corpus), [default_rules_path("default")], jobs=2)
    assert _without_times(on_ray["items"]) == _without_times(json.loads(json.dumps(pool)))  # tuples as JSON has them


def test_a_bad_item_is_named_through_ray_without_a_traceback(corpus, cluster, tmp_path):
    bad = tmp_path / "bad"
    shutil.copytree(corpus, bad)
    (bad / "scene-0001.png").write_bytes((bad / "scene-0001.png").read_bytes()[:100])
    out = CliRunner().invoke(main, ["evaluate", str(bad), "--rules", "default", "--ray", "local"])
    assert out.exit_code == 1 and "scene-0001.png" in out.output and "Traceback" not in out.output
    with pytest.raises(ValueError, match=r"scene-0001\.png"):
        evaluate_corpus(read_corpus(bad), [default_rules_path("default")], ray_address="local")


def test_auto_joins_the_running_cluster_and_a_dead_address_is_a_clear_error(corpus, cluster):
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    out = subprocess.run(_CLI + ["evaluate", str(corpus), "--rules", "default", "--ray", "auto"],
                         capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0 and "3 items on 2 Ray workers (auto)" in out.stdout, out.stderr
    # this process is connected to the cluster already: the address is checked in a process of its own
    out = subprocess.run(_CLI + ["evaluate", str(corpus), "--rules", "default", "--ray", "127.0.0.1:1"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 1 and "--ray 127.0.0.1:1: no Ray cluster at '127.0.0.1:1'" in out.stderr
    assert "Traceback" not in out.stderr


def test_without_ray_installed_the_error_says_how_to_install_it(corpus, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if ray were not installed: importing it fails
    out = CliRunner().invoke(main, ["evaluate", str(corpus), "--rules", "default", "--ray", "auto"])
    assert out.exit_code == 1 and "pip install 'hephaestos[ray]'" in out.output and "Traceback" not in out.output
