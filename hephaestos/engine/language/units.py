"""Units of measure of rule expressions: dimensions px (length) and deg (angle).

A :class:`Unit` is a pair of exponents (of px and of deg); ``mm`` is a length
and is converted to px with ``scene.px_per_mm`` when evaluated. ``None`` in
place of a Unit means *free*: a number written without a unit, or a name
without one (a probability, a grey level), which takes the unit of whatever it
meets. So ``length > 50`` and ``angle < 5`` are fine, ``length > 5 deg`` and
``angle < MAXLINELENGTH`` (a px parameter) are unit mismatches.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

__all__ = ["Unit", "PX", "DEG", "DIMENSIONLESS", "unit_of", "unit_name"]


@dataclass(frozen=True, slots=True)
class Unit:
    """px**px_exp * deg**deg_exp."""

    px: Fraction = Fraction(0)
    deg: Fraction = Fraction(0)

    def __mul__(self, other: "Unit") -> "Unit":
        return Unit(self.px + other.px, self.deg + other.deg)

    def __truediv__(self, other: "Unit") -> "Unit":
        return Unit(self.px - other.px, self.deg - other.deg)

    def root(self) -> "Unit":
        """The unit of a square root."""
        return Unit(self.px / 2, self.deg / 2)

    def __str__(self) -> str:
        parts = []
        for symbol, exp in (("px", self.px), ("deg", self.deg)):
            if exp == 1:
                parts.append(symbol)
            elif exp != 0:
                parts.append(f"{symbol}^{exp}")
        return "*".join(parts) if parts else "dimensionless"


PX = Unit(Fraction(1), Fraction(0))
DEG = Unit(Fraction(0), Fraction(1))
DIMENSIONLESS = Unit()

_BY_SYMBOL = {"px": PX, "mm": PX, "deg": DEG}


def unit_of(symbol: str | None) -> Unit | None:
    """The dimension of a unit symbol (``mm`` is a length, like px); None for no symbol."""
    return None if symbol is None else _BY_SYMBOL[symbol]


def unit_name(unit: Unit | None) -> str:
    """How a message names a unit: ``px``, ``deg``, ``dimensionless``, or ``no unit``."""
    return "no unit" if unit is None else str(unit)
