"""Lexer and recursive-descent parser of the rule expression language (never Python eval).

Grammar (lowest precedence first)::

    expr       := or
    or         := and ("or" and)*
    and        := not ("and" not)*
    not        := "not" not | comparison
    comparison := sum (("<" | "<=" | ">" | ">=" | "==" | "!=") sum)*     # chained
    sum        := term (("+" | "-") term)*
    term       := unary (("*" | "/") unary)*
    unary      := "-" unary | primary
    primary    := NUMBER [UNIT] | "true" | "false" | STRING
                | NAME ("." NAME)* ["(" [expr ("," expr)*] ")"] | "(" expr ")"

A ``locate`` function maps an offset in the expression text to a
:class:`Location` in the rule base file, so every node (and every syntax
error) points at the file's line and column. Operator nodes (Binary,
Compare) are located at their (first) operator, other nodes where their text
starts.

Every stage after the parser (checker, evaluator, compiler) walks the tree
recursively, so its depth is bounded: at most :data:`MAX_NESTING`
parentheses, calls, ``not`` and unary ``-`` inside one another, at most
:data:`MAX_DEPTH` levels of operators in all (a sum of 100 terms is 99
levels deep); beyond either, and for a number too large for a float, the
error has code E201.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

from hephaestos.engine.language.ast import (
    COMPARE_OPS,
    UNITS,
    Binary,
    Bool,
    Call,
    Compare,
    Expr,
    Location,
    Name,
    Number,
    String,
    Unary,
)
from hephaestos.engine.language.errors import did_you_mean

__all__ = [
    "ExpressionSyntaxError", "Token", "tokenize", "parse_expression", "line_locator", "MAX_DEPTH", "MAX_NESTING",
]

#: Most levels of operators in one expression (its syntax tree's depth).
MAX_DEPTH = 64
#: Most parentheses, calls, ``not`` and unary ``-`` inside one another.
MAX_NESTING = 32

KEYWORDS = ("and", "or", "not", "true", "false")

_TOKEN = re.compile(
    r"""
    (?P<space>\s+)
  | (?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<string>"[^"\n]*"|'[^'\n]*')
  | (?P<bad>&&|\|\||\*\*)
  | (?P<op><=|>=|==|!=|[-+*/(),.<>])
  | (?P<bad1>=|!|.)
    """,
    re.VERBOSE,
)

# Operators people bring from other languages, with what to write instead.
_ADVICE = {
    "&&": "use 'and'",
    "||": "use 'or'",
    "!": "use 'not' (or '!=')",
    "=": "use '==' to compare",
    "**": "there is no power operator; multiply, or use sqrt",
}


@dataclass(frozen=True, slots=True)
class Token:
    """A token: ``kind`` (number, name, string, op, end), its text and its offset in the expression."""

    kind: str
    text: str
    offset: int


class ExpressionSyntaxError(Exception):
    """A syntax error at ``loc``; ``length`` characters of source are at fault.

    ``code`` is E200 for a syntax error, E201 for an expression past the limits of depth and
    nesting or a number too large.
    """

    def __init__(self, loc: Location, message: str, length: int = 1, code: str = "E200"):
        self.loc = loc
        self.message = message
        self.length = max(1, length)
        self.code = code
        super().__init__(f"{loc}: {message}")


def line_locator(file: str = "<expression>", line: int = 1, col: int = 1) -> Callable[[int], Location]:
    """A locator for an expression written on one line starting at ``line``:``col``."""
    return lambda offset: Location(file, line, col + offset)


def tokenize(text: str, locate: Callable[[int], Location]) -> list[Token]:
    """Split ``text`` into tokens ending with an ``end`` token; ExpressionSyntaxError on a bad character."""
    tokens: list[Token] = []
    for match in _TOKEN.finditer(text):
        kind = match.lastgroup
        if kind == "space":
            continue
        if kind in ("bad", "bad1"):
            bad = match.group()
            if bad in ("'", '"'):
                raise ExpressionSyntaxError(locate(match.start()), "unterminated string (a string ends on its line with the same quote)")
            advice = _ADVICE.get(bad, "expected a number, a name, a string, an operator or a parenthesis")
            raise ExpressionSyntaxError(locate(match.start()), f"unexpected '{bad}': {advice}", len(bad))
        tokens.append(Token(kind, match.group(), match.start()))  # type: ignore[arg-type]
    tokens.append(Token("end", "", len(text.rstrip())))
    return tokens


def parse_expression(text: str, locate: Callable[[int], Location] | None = None) -> Expr:
    """Parse one expression.

    Parameters
    ----------
    text : str
        The expression, e.g. ``"20 <= length <= MAXLINELENGTH and straight"``.
    locate : callable, optional
        Maps an offset in ``text`` to a file Location; by default line 1, column offset+1.

    Returns
    -------
    Expr
        The syntax tree.

    Raises
    ------
    ExpressionSyntaxError
        At the first syntax error, with its location.

    Examples
    --------
    >>> parse_expression("20 <= length <= 50")
    ... # doctest: +NORMALIZE_WHITESPACE +ELLIPSIS
    Compare(operands=(Number(value=20.0, unit=None, loc=...), Name(parts=('length',), loc=...),
    Number(value=50.0, unit=None, loc=...)), ops=('<=', '<='), loc=...)
    >>> parse_expression("length > 10 && straight")
    Traceback (most recent call last):
    ...
    hephaestos.engine.language.expressions.ExpressionSyntaxError: <expression>:1:13: unexpected '&&': use 'and'
    """
    locate = locate or line_locator()
    if not text.strip():
        raise ExpressionSyntaxError(locate(0), "empty expression: expected a condition or a number")
    expr = _Parser(tokenize(text, locate), locate).parse()
    deep = _too_deep(expr, MAX_DEPTH)
    if deep is not None:
        message = (f"expression nested too deep: more than {MAX_DEPTH} levels of operators "
                   "(a chain of +, * or 'and' counts one level per operator); split it with parameters")
        raise ExpressionSyntaxError(deep.loc, message, code="E201")
    return expr


def _children(expr: Expr) -> tuple[Expr, ...]:
    if isinstance(expr, Unary):
        return (expr.operand,)
    if isinstance(expr, Binary):
        return (expr.left, expr.right)
    if isinstance(expr, Compare):
        return expr.operands
    if isinstance(expr, Call):
        return expr.args
    return ()


def _too_deep(expr: Expr, limit: int) -> Expr | None:
    """The first node deeper than ``limit`` levels below the root, found without recursion."""
    stack = [(expr, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > limit:
            return node
        stack.extend((child, depth + 1) for child in _children(node))
    return None


def _describe(token: Token) -> str:
    return "the end of the expression" if token.kind == "end" else f"'{token.text}'"


class _Parser:
    """Recursive descent over a token list; one method per grammar level."""

    def __init__(self, tokens: list[Token], locate: Callable[[int], Location]):
        self.tokens = tokens
        self.pos = 0
        self.locate = locate
        self.nesting = 0

    def nest(self, token: Token) -> None:
        """Enter one more parenthesis, call, ``not`` or unary ``-``: E201 past :data:`MAX_NESTING`."""
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            message = (f"expression nested too deep: more than {MAX_NESTING} parentheses, calls, 'not' or '-' "
                       "inside one another")
            raise ExpressionSyntaxError(self.loc(token), message, len(token.text), code="E201")

    # -- helpers
    @property
    def tok(self) -> Token:
        return self.tokens[self.pos]

    def advance(self) -> Token:
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def at(self, *texts: str) -> bool:
        return self.tok.kind in ("op", "name") and self.tok.text in texts

    def loc(self, token: Token) -> Location:
        return self.locate(token.offset)

    def error(self, token: Token, message: str) -> ExpressionSyntaxError:
        return ExpressionSyntaxError(self.loc(token), message, len(token.text))

    def expect(self, text: str, context: str) -> Token:
        if not self.at(text):
            raise self.error(self.tok, f"expected '{text}' {context}, found {_describe(self.tok)}")
        return self.advance()

    # -- grammar
    def parse(self) -> Expr:
        expr = self.parse_or()
        if self.tok.kind != "end":
            raise self.error(self.tok, f"expected an operator or the end of the expression, found {_describe(self.tok)}")
        return expr

    def parse_or(self) -> Expr:
        left = self.parse_and()
        while self.at("or"):
            op = self.advance()
            left = Binary("or", left, self.parse_and(), loc=self.loc(op))
        return left

    def parse_and(self) -> Expr:
        left = self.parse_not()
        while self.at("and"):
            op = self.advance()
            left = Binary("and", left, self.parse_not(), loc=self.loc(op))
        return left

    def parse_not(self) -> Expr:
        if self.at("not"):
            op = self.advance()
            self.nest(op)
            operand = self.parse_not()
            self.nesting -= 1
            return Unary("not", operand, loc=self.loc(op))
        return self.parse_comparison()

    def parse_comparison(self) -> Expr:
        operands = [self.parse_sum()]
        ops: list[str] = []
        first: Token | None = None
        while self.tok.kind == "op" and self.tok.text in COMPARE_OPS:
            op = self.advance()
            first = first or op
            ops.append(op.text)
            operands.append(self.parse_sum())
        if not ops:
            return operands[0]
        return Compare(tuple(operands), tuple(ops), loc=self.loc(first))  # type: ignore[arg-type]

    def parse_sum(self) -> Expr:
        left = self.parse_term()
        while self.tok.kind == "op" and self.tok.text in ("+", "-"):
            op = self.advance()
            left = Binary(op.text, left, self.parse_term(), loc=self.loc(op))
        return left

    def parse_term(self) -> Expr:
        left = self.parse_unary()
        while self.tok.kind == "op" and self.tok.text in ("*", "/"):
            op = self.advance()
            left = Binary(op.text, left, self.parse_unary(), loc=self.loc(op))
        return left

    def parse_unary(self) -> Expr:
        if self.tok.kind == "op" and self.tok.text == "-":
            op = self.advance()
            self.nest(op)
            operand = self.parse_unary()
            self.nesting -= 1
            return Unary("-", operand, loc=self.loc(op))
        return self.parse_primary()

    def parse_primary(self) -> Expr:
        token = self.tok
        if token.kind == "number":
            return self.parse_number()
        if token.kind == "string":
            self.advance()
            return String(token.text[1:-1], loc=self.loc(token))
        if token.kind == "name":
            if token.text in ("true", "false"):
                self.advance()
                return Bool(token.text == "true", loc=self.loc(token))
            if token.text in KEYWORDS:
                raise self.error(token, f"expected a value before '{token.text}'")
            return self.parse_name()
        if self.at("("):
            self.nest(self.advance())
            expr = self.parse_or()
            self.expect(")", "to close the '('")
            self.nesting -= 1
            return expr
        raise self.error(token, f"expected a number, a name, a string or '(', found {_describe(token)}")

    def parse_number(self) -> Number:
        token = self.advance()
        unit = None
        if self.tok.kind == "name" and self.tok.text not in KEYWORDS:
            unit_token = self.advance()
            if unit_token.text not in UNITS:
                hint = did_you_mean(unit_token.text, UNITS)
                raise self.error(unit_token, f"unknown unit '{unit_token.text}' after a number: expected px, deg or mm{hint}")
            unit = unit_token.text
        value = float(token.text)
        if value == float("inf"):
            raise ExpressionSyntaxError(self.loc(token), f"number {token.text} is too large (at most about 1.8e308)",
                                        len(token.text), code="E201")
        return Number(value, unit, loc=self.loc(token))

    def parse_name(self) -> Expr:
        first = self.advance()
        parts = [first.text]
        while self.at("."):
            self.advance()
            if self.tok.kind != "name":
                raise self.error(self.tok, f"expected a name after '.', found {_describe(self.tok)}")
            parts.append(self.advance().text)
        if not self.at("("):
            return Name(tuple(parts), loc=self.loc(first))
        self.nest(self.advance())
        args: list[Expr] = []
        if not self.at(")"):
            args.append(self.parse_or())
            while self.at(","):
                self.advance()
                args.append(self.parse_or())
        self.expect(")", f"to close the arguments of '{'.'.join(parts)}('")
        self.nesting -= 1
        return Call(".".join(parts), tuple(args), loc=self.loc(first))
