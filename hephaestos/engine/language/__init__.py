"""The rule language: YAML rule base files -> a checked, typed syntax tree (issue 3).

Layers that do not reach back (shared/STYLE.md, Open Policy Agent): ``ast``
(the tree), ``errors`` (diagnostics), ``expressions`` (lexer and parser),
``loader`` (YAML with positions, pydantic validation), ``names`` (the names a
rule may read), ``checker`` (names, kinds, types, units), ``evaluate`` (numpy
evaluation of expressions), ``schema`` (JSON Schema of a rule base file).
"""

from hephaestos.engine.language import ast

__all__ = ["ast"]
