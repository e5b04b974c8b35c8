"""Diagnostics: load-time errors as values with a location (shared/STYLE.md, Open Policy Agent).

A :class:`Diagnostic` has a stable code (:data:`CODES`), the file, the 1-based
line and column, the rule id where there is one, a message saying what was
expected (with a "did you mean" for misspelled names) and the source line, so
it can be printed with a caret under the offending text. A
:class:`RuleBaseError` holds every diagnostic of a load, sorted by place.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field

from hephaestos.engine.language.ast import Location

__all__ = ["CODES", "Diagnostic", "RuleBaseError", "EvaluationError", "did_you_mean"]

#: Every diagnostic code with a short title (docs/rules.md lists them).
CODES: dict[str, str] = {
    "E100": "YAML syntax error",
    "E101": "duplicate key in a YAML mapping",
    "E102": "cannot read the rule base file",
    "E103": "rule base too large (file size, durable_rules paths of a stage)",
    "E104": "YAML anchor or alias (not allowed)",
    "E105": "YAML nested too deep",
    "E106": "YAML explicit tag (not allowed)",
    "E107": "YAML complex or null mapping key (not allowed)",
    "E108": "YAML merge key (not allowed)",
    "E110": "missing key",
    "E111": "unknown key",
    "E112": "wrong type or value",
    "E200": "expression syntax error",
    "E201": "expression nested too deep, or a number too large",
    "E300": "unknown name (attribute, relation field or scene field)",
    "E301": "unknown parameter",
    "E302": "unknown function",
    "E303": "unknown action",
    "E310": "name not available in this kind of rule or expression",
    "E311": "quantifier not allowed here",
    "E312": "action not allowed for this kind of rule",
    "E313": "list-valued attribute used in an expression",
    "E400": "type mismatch (a boolean used as a number, a number as a condition, ...)",
    "E401": "unit mismatch",
    "E402": "wrong number of arguments",
    "E403": "unknown string value",
    "E500": "duplicate rule id",
    "E501": "duplicate stage name",
    "E502": "parameter cycle",
    "E503": "parameter name taken by a line, relation or scene name",
    "E504": "condition cycle",
    "E505": "condition name taken by a built-in name or a parameter",
    "E506": "condition used by no rule",
    "E600": "bad parameter override",
    "E700": "expression cannot be evaluated",
}


@dataclass(frozen=True, slots=True, order=True)
class Diagnostic:
    """One error at one place.

    Ordering (and so sorting) is by file, line, column, code, message.
    ``length`` is how many characters the caret underlines.
    """

    file: str
    line: int
    col: int
    code: str
    message: str
    rule_id: str | None = field(default=None, compare=False)
    source_line: str | None = field(default=None, compare=False)
    length: int = field(default=1, compare=False)

    @classmethod
    def at(cls, loc: Location, code: str, message: str, **kwargs) -> "Diagnostic":
        """A diagnostic at ``loc``."""
        return cls(loc.file, loc.line, loc.col, code, message, **kwargs)

    def __str__(self) -> str:
        """``file:line:col: CODE message [rule id]``: one line, as ``hephaestos lint`` prints."""
        suffix = f" [rule {self.rule_id}]" if self.rule_id else ""
        return f"{self.file}:{self.line}:{self.col}: {self.code} {self.message}{suffix}"

    def format(self, source: bool = True) -> str:
        """The one-line form, followed by the source line and a caret when known and ``source``."""
        text = str(self)
        if source and self.source_line is not None and self.col >= 1:
            line = self.source_line.rstrip("\n").expandtabs(1)
            caret = " " * (self.col - 1) + "^" + "~" * max(0, self.length - 1)
            text += f"\n    {line}\n    {caret}"
        return text


class RuleBaseError(Exception):
    """A rule base (or a parameter override) has errors; ``diagnostics`` holds all of them, sorted."""

    def __init__(self, diagnostics: Iterable[Diagnostic]):
        self.diagnostics: list[Diagnostic] = sorted(set(diagnostics))
        super().__init__(self._summary())

    def _summary(self) -> str:
        n = len(self.diagnostics)
        head = f"{n} error{'s' if n != 1 else ''} in rule base"
        return head + "\n" + "\n".join(d.format() for d in self.diagnostics)


class EvaluationError(ValueError):
    """An expression cannot be evaluated (e.g. ``mm`` without ``scene.px_per_mm``); carries ``loc``."""

    def __init__(self, loc: Location, message: str):
        self.loc = loc
        self.diagnostic = Diagnostic.at(loc, "E700", message)
        super().__init__(str(self.diagnostic))


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""`` when none is close."""
    pool = sorted(set(candidates))
    match = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    if not match:
        lowered = {c.lower(): c for c in pool}
        if word.lower() in lowered:
            match = [lowered[word.lower()]]
    return f"; did you mean '{match[0]}'?" if match else ""
