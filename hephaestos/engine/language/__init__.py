"""The rule language: YAML rule base files -> a checked, typed syntax tree (issue 3).

Layers that do not reach back (shared/STYLE.md, Open Policy Agent): ``ast``
(the tree), ``errors`` (diagnostics), ``expressions`` (lexer and parser),
``spec`` (pydantic models of the file structure), ``loader`` (YAML with
positions -> tree), ``names`` (the names a rule may read), ``units``,
``checker`` (names, kinds, types, units), ``evaluate`` (numpy evaluation of
expressions), ``parameters`` (parameter values for a run, with overrides),
``schema`` (JSON Schema of a rule base file).

Entry points: :func:`load_rule_base` (path -> RuleBase, or RuleBaseError with
every error), :func:`load_checked` (path -> CheckedRuleBase with the type of
every name), :func:`lint` (paths -> diagnostics), :func:`evaluate`,
:func:`resolve_parameters` (values for a run), :func:`check_overrides`.
"""

from __future__ import annotations

from pathlib import Path

from hephaestos.engine.language import ast
from hephaestos.engine.language.ast import RuleBase
from hephaestos.engine.language.checker import CheckedRuleBase, NameInfo, RuleInfo, Type, check, check_diagnostics
from hephaestos.engine.language.errors import Diagnostic, EvaluationError, RuleBaseError
from hephaestos.engine.language.evaluate import RelationEnv, evaluate
from hephaestos.engine.language.expressions import ExpressionSyntaxError, parse_expression
from hephaestos.engine.language.loader import attach_sources, read_rule_base
from hephaestos.engine.language.parameters import check_overrides, parse_overrides, resolve_parameters

__all__ = [
    "ast",
    "RuleBase",
    "CheckedRuleBase",
    "RuleInfo",
    "NameInfo",
    "Type",
    "Diagnostic",
    "RuleBaseError",
    "EvaluationError",
    "ExpressionSyntaxError",
    "RelationEnv",
    "load_rule_base",
    "load_checked",
    "lint",
    "check",
    "check_diagnostics",
    "evaluate",
    "parse_expression",
    "parse_overrides",
    "check_overrides",
    "resolve_parameters",
]


def _load(path: str | Path) -> tuple[CheckedRuleBase | None, list[Diagnostic]]:
    tree, diags = read_rule_base(path)
    if tree is None:
        return None, attach_sources(diags)
    checked, more = check_diagnostics(tree)
    return checked, attach_sources(sorted(set(diags + more)))


def lint(paths: list[str | Path]) -> list[Diagnostic]:
    """Every load-time error of every rule base file in ``paths``, sorted, with source lines.

    A directory stands for the ``*.yaml`` files in it.
    """
    out: list[Diagnostic] = []
    for path in paths:
        files = sorted(Path(path).glob("*.yaml")) if Path(path).is_dir() else [path]
        for file in files:
            out.extend(_load(file)[1])
    return sorted(out)


def load_checked(path: str | Path) -> CheckedRuleBase:
    """Load, validate and check the rule base file at ``path``.

    Returns
    -------
    CheckedRuleBase
        The tree with the type of every name and expression, and the parameter order.

    Raises
    ------
    RuleBaseError
        With every error found (YAML, structure, expressions, names, types, units, ...).
    """
    checked, diags = _load(path)
    if diags or checked is None:
        raise RuleBaseError(diags)
    return checked


def load_rule_base(path: str | Path) -> RuleBase:
    """Load, validate and check the rule base file at ``path``; RuleBaseError with every error found."""
    return load_checked(path).rule_base
