"""What a rule base is for: judging lines, finding seams or finding potholes (issue 12).

A rule base of one kind run where another is wanted runs without error and
says nothing useful (a pothole rule base on a line drawing keeps every line at
its prior), so each place that runs a rule base names the kind it needs and
:func:`check_kind` refuses the others. The kind follows from the targets the
rules are ``for``: blobs are only given by the pothole survey, expected lines
only by the seam survey; a rule base of line and pair rules judges lines.

Examples
--------
>>> from hephaestos.engine import default_rules_path
>>> from hephaestos.engine.language import load_rule_base
>>> [rule_base_kind(load_rule_base(default_rules_path(n))) for n in ("default", "seams", "potholes")]
['lines', 'seams', 'potholes']
>>> check_kind(load_rule_base(default_rules_path("potholes")), "lines", where="enhance")
Traceback (most recent call last):
...
hephaestos.engine.kinds.KindError: rule base 'potholes' is a potholes rule base; enhance needs a lines rule base
"""

from __future__ import annotations

from typing import Literal

from hephaestos.engine.language.ast import RuleBase

__all__ = ["KINDS", "Kind", "KindError", "rule_base_kind", "check_kind"]

Kind = Literal["lines", "seams", "potholes"]

#: The kinds, and the rule target that makes a rule base of that kind (None: the rest).
KINDS: dict[str, str | None] = {"potholes": "blob", "seams": "expected", "lines": None}


class KindError(ValueError):
    """A rule base run where a rule base of another kind is needed."""


def rule_base_kind(rule_base: RuleBase) -> Kind:
    """The kind of ``rule_base``: the ``kind:`` its file declares, else the first of :data:`KINDS` whose target
    one of its rules is for."""
    if rule_base.declared_kind is not None:
        return rule_base.declared_kind  # type: ignore[return-value]
    targets = {rule.target for rule in rule_base.rules}
    return next(kind for kind, target in KINDS.items() if target is None or target in targets)


def check_kind(rule_base: RuleBase, wanted: str | tuple[str, ...], *, where: str) -> None:
    """Refuse ``rule_base`` unless its kind is ``wanted`` (one kind or several).

    Raises
    ------
    KindError
        Naming the rule base, its kind, ``where`` it was to run and the kind needed there.
    """
    allowed = (wanted,) if isinstance(wanted, str) else tuple(wanted)
    kind = rule_base_kind(rule_base)
    if kind not in allowed:
        needed = " or ".join(allowed)
        raise KindError(f"rule base '{rule_base.name}' is a {kind} rule base; {where} needs a {needed} rule base")
