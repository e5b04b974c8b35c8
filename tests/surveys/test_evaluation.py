"""Corpus writing (synth --corpus) and evaluate: scores, mistakes, contributions, and a diff that catches a lost true line."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from hephaestos.app.cli import main
from hephaestos.engine.rulebases import default_rules_path
from hephaestos.surveys.corpus import read_corpus
from hephaestos.surveys.evaluation import diff_items, evaluate_corpus, summarise
from tests.surveys.corpora import synthesised_corpus


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    return synthesised_corpus(tmp_path_factory.mktemp("corpus"), 2, 200)


def test_synth_writes_a_corpus_with_a_manifest(corpus):
    manifest = json.loads((corpus / "corpus.json").read_text())
    assert manifest["format"] == "hephaestos-corpus" and manifest["family"] == "default"
    assert [i["name"] for i in manifest["items"]] == ["scene-0000", "scene-0001"]
    items = read_corpus(corpus)
    assert [(i.source.name, i.truth.name) for i in items] == [("scene-0000.png", "scene-0000.truth.json"),
                                                             ("scene-0001.png", "scene-0001.truth.json")]
    (corpus / "corpus.json").rename(corpus / "manifest.bak")
    try:  # without a manifest the truth files name the items
        assert [i.name for i in read_corpus(corpus)] == ["scene-0000", "scene-0001"]
    finally:
        (corpus / "manifest.bak").rename(corpus / "corpus.json")


def test_synth_corpus_refuses_scene_options(tmp_path):
    out = CliRunner().invoke(main, ["synth", "--corpus", str(tmp_path), "--count", "1", "--seams", "2"])
    assert out.exit_code == 2 and "--seams" in out.output


def test_a_bad_truth_file_or_item_is_named_before_or_instead_of_a_traceback(corpus, tmp_path):
    import shutil

    bad = tmp_path / "bad"
    shutil.copytree(corpus, bad)
    (bad / "scene-0001.truth.json").write_text('{"lines": []}')  # no width or height
    out = CliRunner().invoke(main, ["evaluate", str(bad), "--rules", "default", "--jobs", "1"])
    assert out.exit_code == 1 and "scene-0001.truth.json" in out.output and "Traceback" not in out.output
    (bad / "corpus.json").write_text("{")
    with pytest.raises(ValueError, match=r"corpus.json:1:2: not JSON"):
        read_corpus(bad)
    shutil.copytree(corpus, tmp_path / "dark")
    (tmp_path / "dark" / "scene-0000.png").write_bytes((tmp_path / "dark" / "scene-0000.png").read_bytes()[:100])
    out = CliRunner().invoke(main, ["evaluate", str(tmp_path / "dark"), "--rules", "default", "--jobs", "2"])
    assert out.exit_code == 1 and "scene-0000.png" in out.output and "Traceback" not in out.output


def test_a_corpus_needs_items(tmp_path):
    with pytest.raises(ValueError, match="no corpus items"):
        read_corpus(tmp_path)


@pytest.fixture(scope="module")
def lossy_rules(tmp_path_factory):
    # linesel-1992 with the filter raised from 0.5 to 0.8: the 0.75 and 0.5 lines, true ones among them, are lost.
    text = default_rules_path("linesel-1992").read_text(encoding="utf-8")
    assert "PIFILTER: {default: 0.5," in text
    path = tmp_path_factory.mktemp("rules") / "linesel-strict.yaml"
    path.write_text(text.replace("PIFILTER: {default: 0.5,", "PIFILTER: {default: 0.8,"), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def compared(corpus, lossy_rules):
    return evaluate_corpus(read_corpus(corpus), [default_rules_path("linesel-1992"), lossy_rules], jobs=2)


def test_evaluation_scores_and_mistakes(compared):
    a = summarise(compared, 0)
    assert a["items"] == 2 and 0 < a["precision"] <= 1 and 0 < a["recall"] <= 1
    assert a["f1"] == pytest.approx(2 * a["precision"] * a["recall"] / (a["precision"] + a["recall"]))
    assert a["fired"]["short-far"] > 0 and a["false_lines_kept"] > 0
    # short-far sets 0.0 (below the keep threshold) on lines that would stay at 0.5 without it
    assert a["contribution"]["short-far"][1] == a["fired"]["short-far"]


def test_diff_catches_a_rule_change_that_loses_a_true_line(compared):
    a, b = summarise(compared, 0), summarise(compared, 1)
    assert b["lost_true_lines"] > a["lost_true_lines"] and b["recall"] < a["recall"]
    diff = diff_items(compared)
    lost = [(d["name"], e) for d in diff for e in d["truth_edges"] if e["change"] == "lost"]
    assert lost and all("drop-unlikely" in e["rules"] for _, e in lost if e["lines"])
    lines = [c for d in diff for c in d["lines"]]
    assert any(c["true"] and c["a"]["status"] == "kept" and c["b"]["status"] == "rejected"
               and "drop-unlikely" in c["rules"] for c in lines)


def test_the_same_rule_base_twice_changes_nothing(corpus):
    path = default_rules_path("linesel-1992")
    results = evaluate_corpus(read_corpus(corpus), [path, path], jobs=1)
    assert diff_items(results) == []


def test_evaluate_command_writes_json_and_a_self_contained_report(corpus, lossy_rules, tmp_path):
    out = CliRunner().invoke(main, ["evaluate", str(corpus), "--rules", "linesel-1992", "--against", str(lossy_rules),
                                    "--json", str(tmp_path / "e.json"), "--html", str(tmp_path / "e.html"), "--jobs", "1"])
    assert out.exit_code == 0, out.output
    assert "true lines lost" in out.output and "LOST truth edge" in out.output
    data = json.loads((tmp_path / "e.json").read_text())
    assert len(data["items"]) == 2 and len(data["summaries"]) == 2 and data["diff"]
    page = (tmp_path / "e.html").read_text()
    assert page.count("<svg") >= 2 and "data:image/png;base64," in page
    assert " on 1 process.</p>" in page
    assert "src=\"http" not in page and "href=" not in page and "<script" not in page


def test_the_json_of_two_workers_holds_every_item_in_corpus_order_as_evaluated(corpus, tmp_path):
    # The items are encoded as the workers finish them, in any order; the file lists them in the corpus's.
    out = CliRunner().invoke(main, ["evaluate", str(corpus), "--rules", "default", "--json", str(tmp_path / "e.json"),
                                    "--jobs", "2"])
    assert out.exit_code == 0, out.output
    written = json.loads((tmp_path / "e.json").read_text())["items"]
    alone = json.loads(json.dumps(evaluate_corpus(read_corpus(corpus), [default_rules_path("default")], jobs=1)))
    timings = ("seconds", "detect_seconds")
    assert [{k: v for k, v in it.items() if k not in timings} for it in written] == \
        [{k: v for k, v in it.items() if k not in timings} for it in alone]
    segments = [v for it in written for s in it["segments"] for v in s]
    assert segments and all(round(v, 3) == v for v in segments)  # a thousandth of a pixel, not 17 digits
    assert any(round(v, 2) != v for v in segments)


def test_an_edge_lost_without_a_changed_line_along_it_names_the_rules_of_the_lines_along_it():
    from hephaestos.surveys.evaluation import diff_items

    run = {"status": ["kept", "kept"], "class": [4, 4], "probability": [0.9, 0.9]}
    item = {"name": "x", "source": "x.png", "line_ids": [1, 2], "true_line": [True, True],
            "segments": [[0, 0, 50, 0], [0, 30, 50, 30]], "truth_segments": [[0, 0, 50, 0]],
            "runs": [{**run, "truth_found": [True], "fired_by_line": [[("join-collinear", "join", None)], []]},
                     {**run, "truth_found": [False], "fired_by_line": [[], []]}]}
    (diff,) = diff_items([item])
    assert diff["lines"] == []  # no line changed status or class: the edge went through a join
    (edge,) = diff["truth_edges"]
    assert edge["change"] == "lost" and edge["lines"] == [1] and edge["rules"] == ["join-collinear"]


def test_the_report_says_what_ran_the_items():
    from hephaestos.surveys.evaluation_report import _workers

    assert _workers({"jobs": 2}) == "2 processes" and _workers({"jobs": 1, "ray": None}) == "1 process"
    assert _workers({"jobs": 4, "ray": "auto"}) == "4 Ray workers (auto)"
