"""Evaluate a rule base on a corpus with ground truth, and compare two (``hephaestos evaluate``).

Every item is surveyed as ``enhance`` does it (lines detected once, then each rule
base run on them) and scored against its truth with the length-weighted matching of
:func:`hephaestos.geometry.matching.score_segments` (2 px, 7.5 degrees):

- precision, recall, F1 of the kept lines;
- the two kinds of mistakes of seed 000, 7.1: *true lines lost* (detected lines that
  match the truth along at least half their length and were rejected) with the *truth
  length lost* (truth the detection matched and the kept lines no longer do), and
  *false lines kept*;
- per-rule firing counts and each rule's contribution: the lines its evidence (or the
  probability it set) moved across the keep threshold 0.5, up and down.

With a second rule base, :func:`diff_items` lists the lines whose status or
probability class (seed 000, figure 7.6) changed, the truth edges gained or lost, and
the rules responsible (those whose firing on the changed lines differs). Items run in
worker processes (:func:`evaluate_corpus`), each loading the rule bases once: local
ones, or the actors of a Ray cluster (:func:`connect_ray`; ``pip install 'hephaestos[ray]'``).
"""

from __future__ import annotations

import logging
import math
import os
import socket
import time
from collections import Counter
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from hephaestos.engine.api import Engine
from hephaestos.formats.drawing import load_drawing
from hephaestos.geometry.matching import score_segments
from hephaestos.geometry.pairs import segment_distance
from hephaestos.models import SceneContext
from hephaestos.probability import PROBABILITY_CLASSES, probability_class
from hephaestos.surveys.corpus import CorpusItem, naming
from hephaestos.vision.pipeline import detect_image  # imported before the workers fork: once, not per worker

__all__ = ["KEEP", "ATTRIBUTES", "TRUE_FRACTION", "evaluate_item", "evaluate_corpus", "connect_ray", "summarise",
           "diff_items", "judge_run", "line_segments", "cached_engine"]

#: The keep threshold: lines below it are filtered (the filtering rules of the bundled rule bases).
KEEP = 0.5
#: Attributes whose distributions for true and false lines the report shows.
ATTRIBUTES = ("length", "contrast", "steepness", "log10_nfa", "steepness_snr", "contrast_snr", "fit_rms", "mos")
# The segments and attributes an item carries are rounded: a thousandth of a pixel and four decimals
# are below any difference a reader or a what-if threshold makes, and the 17-digit floats were half the
# evaluation's JSON and most of the time spent writing it.
SEGMENT_DECIMALS = 3
ATTRIBUTE_DECIMALS = 4
TRUE_FRACTION = 0.5  # a detected line is true when the truth matches this fraction of its length
_ENGINES: dict[str, Any] = {}


def line_segments(lines) -> np.ndarray:
    """(n, 4) x1, y1, x2, y2 of ``lines``."""
    return np.array([[ln.x1, ln.y1, ln.x2, ln.y2] for ln in lines], np.float64).reshape(-1, 4)


def _logit(p: float) -> float:
    p = min(max(p, 1e-12), 1 - 1e-12)
    return math.log(p / (1 - p))


def _contributions(decisions) -> dict[str, list[int]]:
    """Per rule, [lines it moved up across KEEP, lines it moved down]: each line's probability without that rule.

    Without a rule's evidence, the line's log-odds lack its summed ``add_evidence``; without
    the last ``set_probability``, its prior is the one set before (0.5 when none).
    """
    out: dict[str, list[int]] = {}
    for d in decisions:
        if d.origin != "input":
            continue
        evidence: dict[str, float] = {}
        for f in d.fired:
            if f.action == "add_evidence" and f.value is not None:
                evidence[f.rule] = evidence.get(f.rule, 0.0) + f.value
        sets = [f for f in d.fired if f.action == "set_probability" and f.value is not None]
        prior = sets[-1].value if sets else 0.5
        total = sum(evidence.values())
        final = _prob(prior, total)
        counterfactual = {rule: _prob(prior, total - e) for rule, e in evidence.items()}
        if sets:
            counterfactual[sets[-1].rule] = _prob(sets[-2].value if len(sets) > 1 else 0.5, total)
        for rule, without in counterfactual.items():
            moved = out.setdefault(rule, [0, 0])
            if final >= KEEP > without:
                moved[0] += 1
            elif without >= KEEP > final:
                moved[1] += 1
    return out


def _prob(prior: float, evidence: float) -> float:
    """sigmoid(logit(prior) + evidence), exact for a prior with no evidence (as the engine computes it)."""
    return prior if evidence == 0 else 1 / (1 + math.exp(-(_logit(prior) + evidence)))


def judge_run(result, detected_segments: np.ndarray, true_line: np.ndarray, truth: np.ndarray, raw_matched: float,
           firings: bool = False) -> dict:
    """The scores of one rule base's result on one item; with ``firings`` every line's firings too.

    The firings (rule, action, value of every rule on every line) are what a diff between two
    rule bases names the rules responsible from; they are most of an item's size, so a run of
    one rule base leaves them out.
    """
    kept = line_segments(result.drawing.lines)
    score = score_segments(kept, truth)
    decisions = [d for d in result.lines if d.origin == "input"]
    status = np.array([d.status for d in decisions], object)
    p = np.array([d.probability for d in decisions], float)
    length = np.hypot(*(detected_segments[:, 2:] - detected_segments[:, :2]).T) if len(detected_segments) else np.zeros(0)
    lost = true_line & (status == "rejected")
    false_kept = ~true_line & (status != "rejected")
    # lines (and hypotheses) each rule fired on, not its actions: one rule may add several terms
    fired = Counter(rule for d in result.lines for rule in {f.rule for f in d.fired})
    fired.update(rule for h in result.hypotheses for rule in {r.rule for r in h.rules})
    return {
        "precision": score.precision, "recall": score.recall, "f1": score.f1,
        "truth_length": score.truth_length, "matched_truth_length": score.matched_truth_length,
        "kept_length": score.detected_length, "matched_kept_length": score.matched_detected_length,
        "lost_true_lines": int(lost.sum()), "lost_truth_length": max(0.0, raw_matched - score.matched_truth_length),
        "false_lines_kept": int(false_kept.sum()), "false_length_kept": float(length[false_kept].sum()),
        "kept_lines": len(kept), "fired": dict(fired), "contribution": _contributions(result.lines),
        "status": status.tolist(), "probability": p.tolist(), "class": probability_class(p).tolist(),
        "truth_found": (score.truth_matched >= TRUE_FRACTION * np.hypot(*(truth[:, 2:] - truth[:, :2]).T)).tolist(),
        "kept_segments": kept.tolist(),
        **({"fired_by_line": [[(f.rule, f.action, f.value) for f in d.fired] for d in decisions]} if firings else {}),
    }


def cached_engine(path: str):
    """The engine of the rule base file ``path``, loaded once per process."""
    if path not in _ENGINES:
        _ENGINES[path] = Engine.load(path)
    return _ENGINES[path]


def _init_worker(rule_paths: Sequence[str]) -> None:
    for path in rule_paths:
        cached_engine(path)


def evaluate_item(item: CorpusItem, rule_paths: Sequence[str]) -> dict:
    """Survey one item with each rule base of ``rule_paths`` and score it; a JSON-ready dict.

    Raises
    ------
    ValueError
        The item's image or drawing cannot be surveyed; the message names its file.
    """
    try:
        return _evaluate_item(item, rule_paths)
    except ValueError as exc:  # ImageError, DrawingFormatError: the reason, with the item it is about
        raise naming(item.source, exc) from None


def _evaluate_item(item: CorpusItem, rule_paths: Sequence[str]) -> dict:
    start = time.perf_counter()
    if item.is_image:
        drawing = detect_image(str(item.source)).to_drawing()
    else:
        drawing = load_drawing(item.source)
    detected_at = time.perf_counter()
    truth = line_segments(load_drawing(item.truth).lines)
    detected = line_segments(drawing.lines)
    raw = score_segments(detected, truth)
    length = np.hypot(*(detected[:, 2:] - detected[:, :2]).T) if len(detected) else np.zeros(0)
    true_line = raw.detected_matched >= TRUE_FRACTION * np.maximum(length, 1e-9)
    scene = SceneContext(width=drawing.width, height=drawing.height)
    runs = []
    for path in rule_paths:
        result = cached_engine(path).enhance(drawing, scene=scene)
        runs.append(judge_run(result, detected, true_line, truth, raw.matched_truth_length, firings=len(rule_paths) > 1))
    attributes = {name: _rounded([_value(ln, name) for ln in drawing.lines], ATTRIBUTE_DECIMALS) for name in ATTRIBUTES}
    return {
        "name": item.name, "source": str(item.source), "truth": str(item.truth),
        "detected_lines": len(detected), "truth_lines": len(truth), "raw_recall": raw.recall, "raw_precision": raw.precision,
        "true_line": true_line.tolist(), "line_ids": [ln.id for ln in drawing.lines],
        "segments": np.round(detected, SEGMENT_DECIMALS).tolist(),
        "truth_segments": truth.tolist(), "attributes": attributes, "runs": runs,
        "seconds": time.perf_counter() - start, "detect_seconds": detected_at - start,
    }


def _rounded(values: list[float | None], decimals: int) -> list[float | None]:
    return [None if v is None else round(v, decimals) for v in values]


def _value(line, name: str) -> float | None:
    if name == "length":
        return float(math.hypot(line.x2 - line.x1, line.y2 - line.y1))
    value = getattr(line.attributes, name, None)
    return None if value is None else float(value)


def evaluate_corpus(items: Sequence[CorpusItem], rule_paths: Sequence[str | Path], *, jobs: int | None = None,
                    progress: Callable[[dict], None] | None = None, ray_address: str | None = None) -> list[dict]:
    """Evaluate every item (in corpus order) on ``jobs`` worker processes; ``progress`` is called as each finishes.

    Without ``ray_address`` the workers are local processes (default: every local core; 1: this
    process). With it they are actors of the Ray cluster :func:`connect_ray` reaches there
    (default and at most: one per CPU of the cluster); its nodes must see the corpus and rule
    files at the same paths and have hephaestos installed.

    Raises
    ------
    ValueError
        An item cannot be surveyed; the message names its file (:func:`evaluate_item`).
    RuntimeError
        ``ray_address`` is given and Ray is not installed or no cluster answers there.
    """
    paths = [str(Path(p).resolve()) for p in rule_paths]
    if ray_address is not None:
        return _evaluate_on_ray(items, paths, ray_address, jobs, progress)
    jobs = jobs or os.cpu_count() or 1
    out: list[dict | None] = [None] * len(items)
    if jobs == 1 or len(items) == 1:
        for k, item in enumerate(items):
            out[k] = evaluate_item(item, paths)
            if progress:
                progress(out[k])
        return out  # type: ignore[return-value]
    with ProcessPoolExecutor(max_workers=min(jobs, len(items)), initializer=_init_worker, initargs=(paths,)) as pool:
        futures = {pool.submit(evaluate_item, item, paths): k for k, item in enumerate(items)}
        for future in as_completed(futures):
            out[futures[future]] = future.result()
            if progress:
                progress(out[futures[future]])
    return out  # type: ignore[return-value]


def connect_ray(address: str) -> int:
    """Connect this process to a Ray cluster, or keep the connection it has; the cluster's CPUs.

    ``address`` is ``"auto"`` (the cluster this machine belongs to, or ``RAY_ADDRESS``),
    ``"local"`` (start Ray on this machine's cores) or a cluster's address (``host:port``,
    ``ray://host:10001``).

    Raises
    ------
    RuntimeError
        Ray is not installed (the message says how to install it) or no cluster answers at ``address``.
    """
    try:
        import ray
    except ImportError:
        raise RuntimeError("Ray is not installed: pip install 'hephaestos[ray]'") from None
    if not ray.is_initialized():
        _reachable(address)
        try:
            ray.init(address=None if address == "local" else address, include_dashboard=False,
                     log_to_driver=False, logging_level=logging.WARNING)
        except (ConnectionError, ValueError) as exc:
            raise RuntimeError(f"no Ray cluster at {address!r}: {exc}") from None
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def _reachable(address: str, timeout: float = 5.0) -> None:
    """Raise RuntimeError unless something listens at a ``host:port`` address (Ray would retry it for minutes)."""
    host, sep, port = address.rpartition(":")
    if not sep or "://" in address or not port.isdigit():
        return  # auto, local, ray://: Ray answers these itself
    try:
        socket.create_connection((host, int(port)), timeout=timeout).close()
    except OSError as exc:
        raise RuntimeError(f"no Ray cluster at {address!r}: {exc}") from None


class _RayEvaluator:
    """A Ray actor: the rule bases, loaded once when it starts, and the items it is given."""

    def __init__(self, rule_paths: Sequence[str]) -> None:
        self.rule_paths = list(rule_paths)
        _init_worker(self.rule_paths)

    def evaluate(self, item: CorpusItem) -> tuple[bool, Any]:
        """``(True, evaluation)``, or ``(False, message naming the file)``: a bad item is not a Ray traceback."""
        try:
            return True, evaluate_item(item, self.rule_paths)
        except ValueError as exc:
            return False, str(exc)


def _evaluate_on_ray(items: Sequence[CorpusItem], paths: list[str], address: str, jobs: int | None,
                     progress: Callable[[dict], None] | None) -> list[dict]:
    """:func:`evaluate_corpus` on Ray actors, each given its next item when it finishes one."""
    import ray

    cpus = connect_ray(address)
    # an actor holds its CPU for life: more actors than CPUs would wait forever with items queued on them
    actor_class = ray.remote(num_cpus=1)(_RayEvaluator)
    actors = [actor_class.remote(paths) for _ in range(min(jobs or cpus, cpus, len(items)))]
    # the cluster's working directory is not ours: it gets absolute paths, the results keep the corpus's
    queue = iter([(k, CorpusItem(it.name, it.source.resolve(), it.truth.resolve())) for k, it in enumerate(items)])
    running: dict[Any, tuple[int, Any]] = {}
    out: list[dict | None] = [None] * len(items)

    def give(actor) -> None:
        for k, item in queue:  # the next item, if any is left
            running[actor.evaluate.remote(item)] = (k, actor)
            return

    try:
        for actor in actors:
            give(actor)
        while running:
            [done], _ = ray.wait(list(running), num_returns=1)
            k, actor = running.pop(done)
            ok, value = ray.get(done)
            if not ok:
                raise ValueError(value)
            out[k] = {**value, "source": str(items[k].source), "truth": str(items[k].truth)}
            give(actor)
            if progress:
                progress(out[k])
    finally:
        for actor in actors:
            ray.kill(actor)
    return out  # type: ignore[return-value]


def summarise(items: Sequence[dict], run: int = 0) -> dict:
    """Corpus totals of rule base ``run``: length-weighted precision, recall, F1, the mistakes, firing counts, contributions."""
    runs = [it["runs"][run] for it in items]
    truth = sum(r["truth_length"] for r in runs)
    matched_truth = sum(r["matched_truth_length"] for r in runs)
    kept = sum(r["kept_length"] for r in runs)
    matched_kept = sum(r["matched_kept_length"] for r in runs)
    precision = matched_kept / kept if kept else 1.0
    recall = matched_truth / truth if truth else 1.0
    fired: Counter = Counter()
    contribution: dict[str, list[int]] = {}
    for r in runs:
        fired.update(r["fired"])
        for rule, (up, down) in r["contribution"].items():
            c = contribution.setdefault(rule, [0, 0])
            c[0] += up
            c[1] += down
    return {
        "items": len(runs), "precision": precision, "recall": recall,
        "f1": 2 * precision * recall / (precision + recall) if precision + recall else 0.0,
        "lost_true_lines": sum(r["lost_true_lines"] for r in runs),
        "lost_truth_length": sum(r["lost_truth_length"] for r in runs),
        "false_lines_kept": sum(r["false_lines_kept"] for r in runs),
        "false_length_kept": sum(r["false_length_kept"] for r in runs),
        "kept_lines": sum(r["kept_lines"] for r in runs),
        "fired": dict(sorted(fired.items())), "contribution": dict(sorted(contribution.items())),
    }


def _responsible(a: list, b: list) -> list[str]:
    """Rules whose firings on a line differ between two runs (by rule, action and value)."""
    diff = Counter(map(tuple, a))
    diff.subtract(Counter(map(tuple, b)))
    return sorted({rule for (rule, _, _), n in diff.items() if n})


def diff_items(items: Sequence[dict]) -> list[dict]:
    """Per item with changes between run 0 (A) and run 1 (B): the changed lines and the truth edges gained or lost."""
    names = [c.name for c in PROBABILITY_CLASSES]
    out = []
    for it in items:
        a, b = it["runs"][0], it["runs"][1]
        changed = []
        for k, lid in enumerate(it["line_ids"]):
            if a["status"][k] != b["status"][k] or a["class"][k] != b["class"][k]:
                changed.append({"id": lid, "row": k, "true": it["true_line"][k],
                                "a": {"status": a["status"][k], "probability": a["probability"][k], "class": names[a["class"][k]]},
                                "b": {"status": b["status"][k], "probability": b["probability"][k], "class": names[b["class"][k]]},
                                "rules": _responsible(a["fired_by_line"][k], b["fired_by_line"][k])})
        truth = np.asarray(it["truth_segments"], float).reshape(-1, 4)
        edges = []
        rows = [c["row"] for c in changed]
        near = _near_truth(np.asarray(it["segments"], float).reshape(-1, 4)[rows], truth) if rows else np.zeros((0, len(truth)), bool)
        segments = np.asarray(it["segments"], float).reshape(-1, 4)
        for t, (fa, fb) in enumerate(zip(a["truth_found"], b["truth_found"])):
            if fa != fb:
                lines = [changed[k] for k in np.flatnonzero(near[:, t])] if len(near) else []
                ids = [c["id"] for c in lines]
                rules = {r for c in lines for r in c["rules"]}
                if not rules:  # lost or gained through a joined or connected line: the input lines along it
                    along = np.flatnonzero(_near_truth(segments, truth[t:t + 1])[:, 0]) if len(segments) else []
                    ids = ids or [it["line_ids"][k] for k in along]
                    rules = {r for k in along for r in _responsible(a["fired_by_line"][k], b["fired_by_line"][k])}
                edges.append({"truth": t, "segment": truth[t].tolist(), "change": "gained" if fb else "lost",
                              "lines": ids, "rules": sorted(rules)})
        if changed or edges:
            out.append({"name": it["name"], "source": it["source"], "lines": changed, "truth_edges": edges})
    return out


def _near_truth(lines: np.ndarray, truth: np.ndarray, tol: float = 2.0, tol_deg: float = 7.5) -> np.ndarray:
    """(n, m) bool: line i lies along truth edge j (segment distance within ``tol`` px, direction within ``tol_deg``)."""
    n, m = len(lines), len(truth)
    a = np.repeat(lines, m, axis=0)
    b = np.tile(truth, (n, 1))
    close = segment_distance(a, b) <= tol
    da, db = a[:, 2:] - a[:, :2], b[:, 2:] - b[:, :2]
    cos = np.abs((da * db).sum(1)) / np.maximum(np.hypot(*da.T) * np.hypot(*db.T), 1e-12)
    return (close & (cos >= math.cos(math.radians(tol_deg)))).reshape(n, m)
