"""The syntax of D2D files (seed 000, 6.7): header words, record patterns and attribute values.

What `hephaestos.formats._d2d_write` writes and `hephaestos.formats._d2d_read`
reads, in one place: the title and header prefixes, the regular expressions
of vertex and line records and of ``name=value`` pairs, and how a value is
parsed and formatted by the type of its `hephaestos.models.LineAttributes`
field (or by its look, for an extra attribute). The rules are those of
`hephaestos.formats.d2d`.
"""

from __future__ import annotations

import json
import re
import types
import typing
from typing import Any

import numpy as np

from hephaestos.models import LineAttributes

_TITLE = "# D2D line drawing (seed 000, 6.7), written by hephaestos"
_IMAGE_PREFIX = "image:"
_PROVENANCE_PREFIX = "provenance:"
_NOISE_PREFIX = "noise:"
#: The words of the noise header and the `LineDrawing` fields they hold.
_NOISE_KEYS = {"sigma": "noise_sigma", "gradient": "gradient_noise"}
_LINES = "Lines:"
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_INT = re.compile(r"[+-]?\d+\Z")
_VERTEX_NUMBER = re.compile(r"\d+\Z")
_BARE = re.compile(r"[^\s\",#]+\Z")
_LINE_RECORD = re.compile(r"(\S+)\s+(\S+?)\s*\.(?:\s+(.*))?\Z")
_PAIR = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)=(\"(?:[^\"\\]|\\.)*\"|[^\s\"]*)(?:\s+|\Z)")
_IMAGE = re.compile(r"width=(\d+)\s+height=(\d+)\Z")


def _field_kinds() -> dict[str, tuple[str, type | None]]:
    """Map each LineAttributes field to (kind, element type): scalar or list."""
    kinds: dict[str, tuple[str, type | None]] = {}
    for name, field in LineAttributes.model_fields.items():
        annotation = field.annotation
        args = [a for a in typing.get_args(annotation) if a is not type(None)]
        if isinstance(annotation, types.UnionType) or typing.get_origin(annotation) is typing.Union:
            annotation = args[0] if len(args) == 1 else annotation
        origin = typing.get_origin(annotation)
        if origin is list:
            (element,) = typing.get_args(annotation) or (str,)
            kinds[name] = ("list", element)
        elif annotation in (float, int, bool, str):
            kinds[name] = ("scalar", annotation)
        else:
            kinds[name] = ("extra", None)
    return kinds


_KINDS = _field_kinds()


def _parse_scalar(text: str, kind: type) -> Any:
    """Parse one value of type ``kind``; ValueError with the reason."""
    if kind is bool:
        if text in ("true", "false"):
            return text == "true"
        raise ValueError(f"{text!r} is not true or false")
    if kind is int:
        if _INT.match(text):
            return int(text)
        raise ValueError(f"{text!r} is not an integer")
    if kind is float:
        try:
            return float(text)
        except ValueError:
            raise ValueError(f"{text!r} is not a number") from None
    return _parse_string(text)


def _parse_string(text: str) -> str:
    if text.startswith('"'):
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            raise ValueError(f"{text} is not a valid double-quoted string") from None
        return value
    return text


def _parse_extra_scalar(text: str) -> Any:
    """An unknown attribute's single value: int, float, bool or string."""
    if text.startswith('"'):
        return _parse_string(text)
    if _INT.match(text):
        return int(text)
    if text in ("true", "false"):
        return text == "true"
    try:
        return float(text)
    except ValueError:
        return text


def _parse_value(name: str, text: str) -> Any:
    """Parse an attribute value by the field's type (or by its look, for extras)."""
    kind, element = _KINDS.get(name, ("extra", None))
    if kind == "scalar":
        return _parse_scalar(text, element)  # type: ignore[arg-type]
    if kind == "list":
        items = text.split(",") if text else []
        if items and items[-1] == "":
            items.pop()  # "5," is a one-element list
        if element is float:
            try:
                return [float(item) for item in items]  # fast path; on failure the slow one names the item
            except ValueError:
                pass
        return [_parse_scalar(item, element) for item in items]  # type: ignore[arg-type]
    if text.startswith('"'):
        return _parse_string(text)
    if "," in text or text == "":
        items = text.split(",") if text else []
        if items and items[-1] == "":
            items.pop()
        values = [_parse_extra_scalar(item) for item in items]
        if any(isinstance(v, str) for v in values):
            # A list of text could not be written back (the writer holds lists of numbers only).
            raise ValueError(f"{text!r} is a list with text in it: a list holds numbers or true/false; "
                             f'quote text that has a comma ("{text}")')
        return values
    return _parse_extra_scalar(text)


def _format_scalar(value: Any) -> str:
    if type(value) is float:  # the common case first: most attributes are floats
        return repr(value)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    if isinstance(value, str):
        # Bare only when it reads back as this very string.
        if _BARE.match(value) and _parse_extra_scalar(value) == value and not value.startswith('"'):
            return value
        return json.dumps(value)
    raise TypeError(type(value).__name__)


def _format_value(name: str, value: Any) -> str:
    kind, _ = _KINDS.get(name, ("extra", None))
    if isinstance(value, (list, tuple, np.ndarray)):
        items = [_format_scalar(v) for v in value]
        if any(isinstance(v, str) for v in value):
            raise TypeError("list of strings")
        text = ",".join(items)
        # An extra one-element list needs the comma to read back as a list.
        return text + "," if kind == "extra" and len(items) == 1 else text
    if kind == "extra" and isinstance(value, str) and value == "":
        return '""'
    return _format_scalar(value)
