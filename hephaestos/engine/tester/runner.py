"""Run rule test cases and check their expectations; every failure names its file:line and explains the line.

One :class:`~hephaestos.engine.Engine` per tested rule base file is loaded and
compiled once and runs every case of it (parameter overrides are per run). A
failed expectation is a :class:`Failure` at the place the expectation is written,
with the explanation of the line or hypothesis it is about: the rules that fired
on it, in order, with their values (``EnhancementResult.lines[i].fired``).

Examples
--------
>>> from hephaestos.engine.tester import run_paths
>>> from hephaestos.engine.rulebases import RULES_DIR
>>> report = run_paths([RULES_DIR / "tests" / "linesel-1992.test.yaml"])
>>> report.failed, report.passed > 10, report.errors
(0, True, [])
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from hephaestos.engine.language.ast import Location
from hephaestos.engine.language.errors import Diagnostic, RuleBaseError
from hephaestos.engine.tester.inputs import case_input
from hephaestos.engine.tester.loader import Case, RuleTestFile, find_test_files, read_test_file
from hephaestos.models import EnhancementResult, Hypothesis, LineDecision

__all__ = ["Failure", "CaseResult", "RuleTestReport", "run_case", "run_paths", "explain_line", "explain_hypothesis"]


@dataclass(frozen=True)
class Failure:
    """One expectation that did not hold: where it is written, what was wrong, and the explanation."""

    loc: Location
    message: str
    explanation: str = ""

    def format(self) -> str:
        text = f"{self.loc.file}:{self.loc.line}: {self.message}"
        return text + ("\n" + "\n".join("    " + ln for ln in self.explanation.splitlines()) if self.explanation else "")


@dataclass
class CaseResult:
    """The outcome of one case: its failures (none: passed), its result and how long it ran."""

    case: Case
    rules: Path
    failures: list[Failure]
    result: EnhancementResult | None
    seconds: float

    @property
    def passed(self) -> bool:
        return not self.failures


@dataclass
class RuleTestReport:
    """The outcome of a run over test files: every case's result, and the errors of files that did not load."""

    cases: list[CaseResult] = field(default_factory=list)
    errors: list[Diagnostic] = field(default_factory=list)
    files: list[RuleTestFile] = field(default_factory=list)
    engines: dict[Path, Any] = field(default_factory=dict, repr=False)
    seconds: float = 0.0

    @property
    def passed(self) -> int:
        return sum(c.passed for c in self.cases)

    @property
    def failed(self) -> int:
        return sum(not c.passed for c in self.cases)

    @property
    def ok(self) -> bool:
        return not self.failed and not self.errors


def explain_line(d: LineDecision) -> str:
    """``line 2 (input): p 0.5, kept; fired: probabilities/medium-far set_probability 0.5, ...``."""
    fired = "; ".join(
        f"{f.stage}/{f.rule} {f.action}" + (f" {f.value:g}" if f.value is not None else "")
        + (f" with {f.other}" if f.other is not None else "") + (f" ({f.detail})" if f.detail else "")
        for f in d.fired
    )
    return f"line {d.id} ({d.origin}): probability {d.probability:.6g}, {d.status}; fired: {fired or 'no rule'}"


def explain_hypothesis(h: Hypothesis) -> str:
    """``hypothesis 1 butt (seam S1): rejected 0.9; rules: support/butt-edge assert_hypothesis 0.9, ...``."""
    rules = "; ".join(f"{r.stage}/{r.rule} {r.action}" + (f" {r.value:g}" if r.value is not None else "")
                      + (f" ({r.detail})" if r.detail else "") for r in h.rules)
    what = f"seam {h.seam}" if h.seam else (f"blob {h.blob}" if h.blob is not None else h.refers_to)
    return f"hypothesis {h.id} {h.kind} ({what}): {h.status} {h.confidence:.6g}; rules: {rules or 'none'}"


def _near(a: float, b: float, tol: float) -> bool:
    return abs(a - b) <= tol


def _check_lines(case: Case, result: EnhancementResult, out: list[Failure]) -> None:
    spec = case.spec
    decisions = {d.id: d for d in result.lines}
    kept = {ln.id: ln for ln in result.drawing.lines}
    for j, e in enumerate(spec.expect.lines):
        loc = case.loc_of("expect", "lines", j)
        d = decisions.get(e.id)
        if d is None:
            out.append(Failure(loc, f"line {e.id}: no such line in the result (lines {sorted(decisions)})"))
            continue
        wrong = []
        if e.probability is not None and not _near(d.probability, e.probability, spec.tolerance):
            wrong.append(f"probability {d.probability:.6g}, expected {e.probability:g} +- {spec.tolerance:g}")
        if e.status is not None and d.status != e.status:
            wrong.append(f"status {d.status}, expected {e.status}")
        if e.merged_into is not None and d.merged_into != e.merged_into:
            wrong.append(f"merged into {d.merged_into}, expected {e.merged_into}")
        if e.at is not None:
            ln = kept.get(e.id)
            got = None if ln is None else [ln.x1, ln.y1, ln.x2, ln.y2]
            if got is None or not all(_near(g, w, spec.at_tolerance) for g, w in zip(got, e.at)):
                wrong.append(f"at {got}, expected {e.at} +- {spec.at_tolerance:g}")
        rules = [f.rule for f in d.fired]
        wrong += [f"rule {r} did not fire" for r in e.fired if r not in rules]
        wrong += [f"rule {r} fired" for r in e.not_fired if r in rules]
        if wrong:
            out.append(Failure(loc, f"line {e.id}: " + "; ".join(wrong), explain_line(d)))


def _fired_anywhere(result: EnhancementResult) -> set[str]:
    return {f.rule for d in result.lines for f in d.fired} | {r.rule for h in result.hypotheses for r in h.rules}


def _check_drawing(case: Case, result: EnhancementResult, out: list[Failure]) -> None:
    ex = case.spec.expect
    decisions = {d.id: d for d in result.lines}
    ids = sorted(ln.id for ln in result.drawing.lines)
    if ex.kept is not None and sorted(ex.kept) != ids:
        explain = "\n".join(explain_line(decisions[i]) for i in sorted(set(ids) ^ set(ex.kept)) if i in decisions)
        out.append(Failure(case.loc_of("expect", "kept"), f"output lines {ids}, expected {sorted(ex.kept)}", explain))
    groups = [sorted(o.sources) for o in result.outputs if len(o.sources) > 1]
    for j, group in enumerate(ex.joins):
        if sorted(group) not in groups:
            explain = "\n".join(explain_line(decisions[i]) for i in group if i in decisions)
            out.append(Failure(case.loc_of("expect", "joins", j),
                               f"lines {sorted(group)} were not joined into one line (joined: {groups or 'none'})", explain))
    pairs = {frozenset((d.id, f.other)) for d in result.lines for f in d.fired if f.action == "connect" and f.other is not None}
    for j, pair in enumerate(ex.connections):
        if frozenset(pair) not in pairs:
            explain = "\n".join(explain_line(decisions[i]) for i in pair if i in decisions)
            out.append(Failure(case.loc_of("expect", "connections", j), f"lines {pair} were not connected", explain))
    fired = _fired_anywhere(result)
    for j, rule in enumerate(ex.fired):
        if rule not in fired:
            out.append(Failure(case.loc_of("expect", "fired", j), f"rule {rule} fired nowhere",
                               f"rules that fired: {', '.join(sorted(fired)) or 'none'}"))
    for j, rule in enumerate(ex.not_fired):
        if rule in fired:
            where = [explain_line(d) for d in result.lines if rule in {f.rule for f in d.fired}]
            where += [explain_hypothesis(h) for h in result.hypotheses if rule in {r.rule for r in h.rules}]
            out.append(Failure(case.loc_of("expect", "not_fired", j), f"rule {rule} fired", "\n".join(where[:5])))


def _matches(h: Hypothesis, e, tol: float) -> bool:
    rules = {r.rule for r in h.rules}
    return ((e.kind is None or h.kind == e.kind) and (e.seam is None or h.seam == e.seam)
            and (e.blob is None or h.blob == e.blob) and (e.status is None or h.status == e.status)
            and (e.confidence is None or _near(h.confidence, e.confidence, tol))
            and all(r in rules for r in e.fired) and not any(r in rules for r in e.not_fired))


def _check_hypotheses(case: Case, result: EnhancementResult, out: list[Failure]) -> None:
    ex = case.spec.expect
    explain = "\n".join(explain_hypothesis(h) for h in result.hypotheses) or "no hypotheses"
    if ex.hypothesis_count is not None and len(result.hypotheses) != ex.hypothesis_count:
        out.append(Failure(case.loc_of("expect", "hypothesis_count"),
                           f"{len(result.hypotheses)} hypotheses, expected {ex.hypothesis_count}", explain))
    for j, e in enumerate(ex.hypotheses):
        if not any(_matches(h, e, case.spec.tolerance) for h in result.hypotheses):
            want = ", ".join(f"{k} {v}" for k, v in e.model_dump(exclude_defaults=True).items())
            out.append(Failure(case.loc_of("expect", "hypotheses", j), f"no hypothesis with {want}", explain))


def check_case(case: Case, result: EnhancementResult) -> list[Failure]:
    """Every expectation of ``case`` that ``result`` does not meet."""
    out: list[Failure] = []
    _check_lines(case, result, out)
    _check_drawing(case, result, out)
    _check_hypotheses(case, result, out)
    return out


def run_case(case: Case, engine, rules: Path) -> CaseResult:
    """Run one case on ``engine`` (the tested rule base, loaded) and check it."""
    start = time.perf_counter()
    try:
        given = case_input(case.spec, Path(case.file).parent)
    except (OSError, ValueError) as err:
        where = next((k for k in ("lines", "drawing", "image", "scene", "blobs") if (k,) in case.places), None)
        failure = Failure(case.loc_of(where) if where else case.loc, f"T301 cannot make the input: {err}")
        return CaseResult(case, rules, [failure], None, time.perf_counter() - start)
    try:
        result = engine.enhance(given.drawing, scene=given.scene, parameters=case.spec.parameters or None,
                                items=given.items or None)
    except RuleBaseError as err:
        text = "; ".join(d.message for d in err.diagnostics)
        return CaseResult(case, rules, [Failure(case.loc_of("parameters"), f"T304 {text}")], None, time.perf_counter() - start)
    return CaseResult(case, rules, check_case(case, result), result, time.perf_counter() - start)


def _engine_loader() -> Callable[[Path], Any]:
    from hephaestos.engine.api import Engine

    cache: dict[Path, Any] = {}

    def load(path: Path):
        key = Path(path).resolve()
        if key not in cache:
            cache[key] = Engine.load(key)
        return cache[key]

    load.cache = cache  # type: ignore[attr-defined]
    return load


def run_paths(paths: Iterable[str | Path], *, progress: Callable[[CaseResult], None] | None = None) -> RuleTestReport:
    """Run every case of the test files of ``paths`` (folders: their ``*.test.yaml``).

    A file with errors (YAML, structure, names, a rule base that does not load) runs
    none of its cases; its diagnostics are in ``RuleTestReport.errors``.
    """
    start = time.perf_counter()
    load = _engine_loader()
    report = RuleTestReport()
    for path in find_test_files(list(paths)):
        test_file, diags = read_test_file(path, rule_ids=lambda p: [r.id for r in load(p).rule_base.rules])
        if diags or test_file is None:
            report.errors += diags
            continue
        report.files.append(test_file)
        engine = load(test_file.rules)
        for case in test_file.cases:
            outcome = run_case(case, engine, test_file.rules)
            report.cases.append(outcome)
            if progress is not None:
                progress(outcome)
    report.engines = {p: e for p, e in load.cache.items()}  # type: ignore[attr-defined]
    report.seconds = time.perf_counter() - start
    return report
