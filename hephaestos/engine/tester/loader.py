"""Read rule test files: YAML with positions -> validated cases, every error a located Diagnostic.

As for rule base files (:mod:`hephaestos.engine.language.loader`), ruamel.yaml's
round-trip loader keeps the line and column of every key and value, the
structure is validated by pydantic (:mod:`~hephaestos.engine.tester.spec`) and
each error is mapped back to its key or value; names are checked against what
they name (line attributes, scene fields, the rule ids of the tested rule base),
with a "did you mean". Every error of every file is collected.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.constructor import DuplicateKeyError
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from hephaestos.engine.language._yaml_errors import _data_path, _plain, _pos, _Source
from hephaestos.engine.language.ast import Location
from hephaestos.engine.language.errors import Diagnostic, did_you_mean
from hephaestos.engine.tester.spec import ATTRIBUTE_KEYS, SCENE_KEYS, CaseSpec, RuleTestSpec

__all__ = ["TEST_CODES", "TEST_SUFFIX", "Case", "RuleTestFile", "read_test_file", "find_test_files"]

#: The diagnostic codes of test files besides the E1xx of YAML and structure (docs/rule-tests.md lists them).
TEST_CODES: dict[str, str] = {
    "T300": "unknown rule id in an expectation",
    "T301": "cannot read an input file of a case",
    "T302": "the tested rule base cannot be found or loaded",
    "T303": "a case needs exactly one input: lines, drawing or image",
    "T304": "bad parameter override or scene",
}
#: How the name of a rule test file ends.
TEST_SUFFIX = ".test.yaml"


@dataclass
class Case:
    """One case of a test file: its validated spec and where each of its parts is written."""

    spec: CaseSpec
    file: str
    index: int
    places: dict[tuple, Location] = field(default_factory=dict, repr=False)

    @property
    def loc(self) -> Location:
        """Where the case starts."""
        return self.places[()]

    def loc_of(self, *path: Any) -> Location:
        """Where ``path`` (keys below the case, e.g. ``("expect", "lines", 0)``) is written: the nearest written part."""
        for k in range(len(path), -1, -1):
            if path[:k] in self.places:
                return self.places[path[:k]]
        return self.loc


@dataclass
class RuleTestFile:
    """A test file: its path, the rule base file it tests, and its cases."""

    path: Path
    rules: Path | None
    cases: list[Case]


def find_test_files(paths: list[str | Path]) -> list[Path]:
    """The test files of ``paths``: files as given, folders searched for ``*.test.yaml`` (recursively), sorted."""
    out: list[Path] = []
    for path in map(Path, paths):
        out += sorted(path.rglob(f"*{TEST_SUFFIX}")) if path.is_dir() else [path]
    return out


#: Test files larger than this are refused (E112): a case file is hand-written data, not a corpus.
MAX_TEST_FILE_BYTES = 2**20


def _load_yaml(text: str, source: _Source) -> tuple[Any, list[Diagnostic]]:
    """The round-trip YAML document of ``text``, or the located syntax error (E100, E101 duplicate key)."""
    if len(text.encode("utf-8")) > MAX_TEST_FILE_BYTES:
        return None, [Diagnostic(source.file, 1, 1, "E112", f"the test file is larger than {MAX_TEST_FILE_BYTES} bytes")]
    try:
        return YAML(typ="rt").load(text), []
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        code = "E101" if isinstance(err, DuplicateKeyError) else "E100"
        loc = source.at((mark.line, mark.column)) if mark else Location(source.file, 1, 1)
        return None, [Diagnostic.at(loc, code, (err.problem or "invalid YAML").replace("\n", " "))]
    except YAMLError as err:
        return None, [Diagnostic(source.file, 1, 1, "E100", str(err).replace("\n", " "))]


def _places(node: Any, prefix: tuple, pos: tuple[int, int], source: _Source, out: dict) -> None:
    out[prefix] = source.at(pos)
    if isinstance(node, CommentedMap):
        for key in node:
            _places(node[key], prefix + (key,), node.lc.key(key), source, out)
    elif isinstance(node, CommentedSeq):
        for k, item in enumerate(node):
            _places(item, prefix + (k,), node.lc.item(k), source, out)


def _schema_diags(doc: Any, data: Any, err: ValidationError, source: _Source) -> list[Diagnostic]:
    diags = []
    for error in err.errors():
        loc = tuple(x for x in error["loc"] if not (isinstance(x, str) and x.startswith(("list[", "dict[", "float", "str", "bool"))))
        path = _data_path(data, loc)
        kind = error["type"]
        if kind == "missing":
            code, message = "E110", f"missing key '{loc[len(path)]}'"
        elif kind == "extra_forbidden":
            code, message = "E111", f"unknown key '{path[-1]}'"
        else:
            code, message = "E112", f"'{'.'.join(map(str, loc))}': {error['msg']}"
        diags.append(Diagnostic.at(source.at(_pos(doc, path, kind in ("missing", "extra_forbidden"))), code, message))
    return diags


def _name_diags(spec: RuleTestSpec, places: dict, rule_ids: set[str] | None, file: str) -> list[Diagnostic]:
    """Unknown attributes and scene fields; rule ids the tested rule base does not have."""
    diags = []

    def at(path, code, message):
        diags.append(Diagnostic.at(places.get(path, Location(file, 1, 1)), code, message))

    for c, case in enumerate(spec.cases):
        base = ("cases", c)
        for k, line in enumerate(case.lines or []):
            for key in (line.model_extra or {}):
                if key not in ATTRIBUTE_KEYS:
                    at(base + ("lines", k, key), "E111",
                       f"unknown line attribute '{key}'{did_you_mean(key, ATTRIBUTE_KEYS)}")
        for key in case.scene:
            if key not in SCENE_KEYS:
                at(base + ("scene", key), "E111", f"unknown scene field '{key}'{did_you_mean(key, SCENE_KEYS)}")
        inputs = [k for k in ("lines", "drawing", "image") if getattr(case, k) is not None]
        if len(inputs) != 1:
            at(base, "T303", f"case '{case.name}' gives {', '.join(inputs) or 'no input'}: give one of lines, drawing, image")
        if rule_ids is None:
            continue
        named = [(("expect", key), ids) for key, ids in (("fired", case.expect.fired), ("not_fired", case.expect.not_fired))]
        named += [(("expect", "lines", j, key), getattr(e, key)) for j, e in enumerate(case.expect.lines) for key in ("fired", "not_fired")]
        named += [(("expect", "hypotheses", j, key), getattr(e, key)) for j, e in enumerate(case.expect.hypotheses) for key in ("fired", "not_fired")]
        for path, ids in named:
            for k, rule in enumerate(ids):
                if rule not in rule_ids:
                    at(base + path + (k,), "T300", f"no rule '{rule}' in the tested rule base{did_you_mean(rule, rule_ids)}")
    return diags


def resolve_tested_rules(name: str, test_path: Path) -> Path | None:
    """The rule base a test file names: a path relative to it, else a bundled rule base; None when neither exists."""
    from hephaestos.engine.rulebases import default_rules_path

    candidate = (test_path.parent / name)
    if candidate.is_file():
        return candidate
    bundled = default_rules_path(name)
    return bundled if Path(name).suffix == "" and bundled.is_file() else None


def read_test_file(path: str | Path, rule_ids=None) -> tuple[RuleTestFile | None, list[Diagnostic]]:
    """Read and validate the test file at ``path``; the file (None when unusable) and every error found.

    ``rule_ids`` is a function from the tested rule base's path to its rule ids (None:
    the rule ids are not checked); it raises what loading the rule base raises.
    """
    path = Path(path)
    file = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        return None, [Diagnostic(file, 1, 1, "E102", f"cannot read the test file: {err}")]
    source = _Source(file, text)
    doc, diags = _load_yaml(text, source)
    if diags:
        return None, diags
    if not isinstance(doc, CommentedMap):
        return None, [Diagnostic(file, 1, 1, "E112", "a rule test file is a YAML mapping with rules and cases")]
    data = _plain(doc)
    try:
        spec = RuleTestSpec.model_validate(data)
    except ValidationError as err:
        return None, _schema_diags(doc, data, err, source)
    places: dict[tuple, Location] = {}
    _places(doc, (), (0, 0), source, places)
    rules = resolve_tested_rules(spec.rules, path)
    ids = None
    if rules is None:
        diags.append(Diagnostic.at(places[("rules",)], "T302", f"no rule base '{spec.rules}' beside the test file nor bundled"))
    elif rule_ids is not None:
        try:
            ids = set(rule_ids(rules))
        except Exception as err:  # the rule base's own errors: hephaestos lint prints them
            first = str(err).splitlines()
            diags.append(Diagnostic.at(places[("rules",)], "T302", f"the rule base {rules} cannot be loaded: "
                                       f"{first[0] if first else err} (hephaestos lint {rules})"))
    diags += _name_diags(spec, places, ids, file)
    cases = []
    for c, case in enumerate(spec.cases):
        mine = {k[2:]: v for k, v in places.items() if k[:2] == ("cases", c)}
        cases.append(Case(case, file, c, mine))
    return RuleTestFile(path, rules, cases), sorted(diags)
