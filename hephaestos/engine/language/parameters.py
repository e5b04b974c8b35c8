"""Parameter values for one run: defaults, per-run overrides, the scene context (issue 3, item 1).

A parameter's default is a number (in its declared unit) or an expression over
``scene.<field>`` and other parameters; :func:`resolve_parameters` evaluates
them in dependency order (the checker's ``parameter_order``). An override
(``--set NAME=VALUE`` on the command line, ``parameters={...}`` in the API)
replaces a default: a number, a number with a unit (``5mm``), or an
expression; an override of an unknown name, or a value of the wrong unit, is
an error naming the override.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace

from hephaestos.engine.language.ast import Expr, Location, Name, Number, Parameter, walk
from hephaestos.engine.language.checker import CheckedRuleBase, check_diagnostics
from hephaestos.engine.language.errors import Diagnostic, EvaluationError, RuleBaseError, did_you_mean
from hephaestos.engine.language.evaluate import evaluate
from hephaestos.engine.language.loader import attach_sources
from hephaestos.engine.language.expressions import ExpressionSyntaxError, line_locator, parse_expression
from hephaestos.models import SceneContext

__all__ = ["parse_overrides", "check_overrides", "resolve_parameters", "OVERRIDE_FILE"]

#: The "file" of diagnostics about --set overrides; the line is the override's position (1-based).
OVERRIDE_FILE = "--set"


def parse_overrides(items: Sequence[str]) -> dict[str, tuple[str, Location]]:
    """``["NAME=VALUE", ...]`` -> ``{NAME: (VALUE, location of VALUE)}``; RuleBaseError when malformed."""
    out: dict[str, tuple[str, Location]] = {}
    diags = []
    for i, item in enumerate(items, start=1):
        name, eq, value = item.partition("=")
        if not eq or not name.strip() or not value.strip():
            diags.append(Diagnostic(OVERRIDE_FILE, i, 1, "E600", f"'{item}': expected NAME=VALUE", source_line=item, length=len(item)))
            continue
        offset = len(name) + 1 + (len(value) - len(value.lstrip()))
        out[name.strip()] = (value.strip(), Location(OVERRIDE_FILE, i, offset + 1))
    if diags:
        raise RuleBaseError(diags)
    return out


def _override_expr(value: object, where: Location, parameter: Parameter) -> Expr:
    if isinstance(value, bool):
        raise ExpressionSyntaxError(where, "expected a number or an expression, not a boolean")
    if isinstance(value, (int, float)):
        return Number(float(value), parameter.unit, loc=where)
    expr = parse_expression(str(value), line_locator(where.file, where.line, where.col))
    if isinstance(expr, Number) and expr.unit is None:
        expr = replace(expr, unit=parameter.unit)  # a plain number is in the declared unit
    return expr


def _override_items(overrides: Mapping[str, object]) -> list[tuple[str, object, Location]]:
    """(name, value, location of the value) for API overrides (file "parameters") and --set ones."""
    items = []
    for i, (name, raw) in enumerate(overrides.items(), start=1):
        value, where = raw if isinstance(raw, tuple) else (raw, Location("parameters", i, len(name) + 2))
        items.append((name, value, where))
    return items


def _apply_overrides(checked: CheckedRuleBase, overrides: Mapping[str, object]) -> tuple[CheckedRuleBase, list[Diagnostic]]:
    """The rule base re-checked with the overrides as defaults, and the overrides' errors (E600)."""
    rb = checked.rule_base
    names = [p.name for p in rb.parameters]
    new = {p.name: p for p in rb.parameters}
    diags: list[Diagnostic] = []
    texts: dict[tuple[str, int], str] = {}
    for name, value, where in _override_items(overrides):
        text = texts[(where.file, where.line)] = f"{name}={value}"
        if name not in new:
            message = f"unknown parameter '{name}' in an override of rule base '{rb.name}'{did_you_mean(name, names)}"
            diags.append(Diagnostic(where.file, where.line, 1, "E600", message, source_line=text, length=len(name)))
            continue
        try:
            new[name] = replace(new[name], default=_override_expr(value, where, new[name]))
        except ExpressionSyntaxError as err:
            diags.append(Diagnostic.at(err.loc, "E600", f"override of '{name}': {err.message}", source_line=text, length=err.length))
    rechecked, problems = check_diagnostics(replace(rb, parameters=tuple(new[n] for n in names)))
    for d in problems:
        text = texts.get((d.file, d.line))
        if text is None:  # not about an override (a default that reads an overridden parameter)
            diags.append(d)
            continue
        message = f"override of '{text.partition('=')[0]}': {d.message.replace('its default', 'the override')}"
        diags.append(Diagnostic(d.file, d.line, d.col, "E600", message, d.rule_id, text, d.length))
    return rechecked, diags


def _scene_known(parameter: str, default: Expr, env: Mapping[str, object]) -> None:
    """EvaluationError when ``default`` reads a scene field this scene does not give.

    Called when a value came out NaN: ``max(50, 0.5 * scene.longest_expected_line_px)``
    is 50 without the scene field (fmax ignores NaN), a fallback rule authors may want.
    """
    for node in walk(default):
        if isinstance(node, Name) and node.parts[0] == "scene" and env.get(node.dotted) is None:
            raise EvaluationError(
                node.loc,
                f"parameter '{parameter}' reads {node.dotted}, which the scene context does not give; "
                f"give it, or override {parameter}",
            )
    raise EvaluationError(default.loc, f"parameter '{parameter}' evaluates to NaN (not a number)")


def check_overrides(checked: CheckedRuleBase, overrides: Mapping[str, object]) -> CheckedRuleBase:
    """The rule base with ``overrides`` as defaults, checked; no scene needed (nothing is evaluated).

    Raises
    ------
    RuleBaseError
        An override names an unknown parameter, does not parse, or has the wrong
        unit or type (code E600, located in the override).
    """
    rechecked, diags = _apply_overrides(checked, overrides)
    if diags:
        raise RuleBaseError(diags)
    return rechecked


def resolve_parameters(
    checked: CheckedRuleBase,
    scene: SceneContext | None = None,
    overrides: Mapping[str, object] | None = None,
) -> dict[str, float]:
    """The value of every parameter for one run.

    Parameters
    ----------
    checked : CheckedRuleBase
        From :func:`hephaestos.engine.language.load_checked`.
    scene : SceneContext, optional
        Read by defaults as ``scene.<field>``; ``mm`` numbers need ``scene.px_per_mm``.
    overrides : mapping, optional
        NAME -> number or expression string (API), or NAME -> (text, Location) as
        :func:`parse_overrides` gives for ``--set``.

    Returns
    -------
    dict of str to float
        Values in px (lengths, ``mm`` converted), deg, or no unit.

    Raises
    ------
    RuleBaseError
        An override names an unknown parameter, does not parse, or has the wrong unit
        (code E600); a default cannot be evaluated with this scene (E700).
    """
    if overrides:
        checked = check_overrides(checked, overrides)
    env: dict[str, object] = {f"scene.{k}": v for k, v in (scene or SceneContext()).model_dump().items()}
    values: dict[str, float] = {}
    for name in checked.parameter_order:
        default = checked.rule_base.parameter(name).default
        try:
            values[name] = float(evaluate(default, {**env, **values}))
            if math.isnan(values[name]):
                _scene_known(name, default, env)
            if math.isinf(values[name]):  # durable_rules, which gets the values, knows no infinity
                raise EvaluationError(default.loc, f"parameter '{name}' evaluates to {values[name]}, not a finite number")
        except EvaluationError as err:
            raise RuleBaseError(attach_sources([err.diagnostic])) from None
    return {p.name: values[p.name] for p in checked.rule_base.parameters}
